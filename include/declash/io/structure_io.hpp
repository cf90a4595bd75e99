// Reading molecules from PDB/mmCIF (plain or .gz) and writing scenes as mmCIF, through gemmi.
// gemmi is included only by src/io/structure_io.cpp (its headers compile slowly).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "declash/engine/elements.hpp"
#include "declash/engine/scene.hpp"

namespace declash {

// The embedded default lipid source: Debian's python3-simtk POPC patch (128 conformers).
extern const char* const default_lipid_file;
extern const char* const default_lipid_residue;

struct MoleculeSelection {
    std::string path;
    std::string residue_name; // empty: the most common residue name that is not water or an ion
    std::string head_atom;    // empty: P if present, else the atom farthest from the centroid
    float atom_radius = 1.0f; // Å, radius given to every atom
};

// "FILE[:RESNAME]" -> path and residue name.
MoleculeSelection parse_molecule_spec(const std::string& spec);

// The lipid of a vesicle: `spec` as "FILE[:RESNAME]", or the default lipid file and residue when
// it is empty; every atom gets `atom_radius` (Å). Used by the viewer and the benchmarks.
MoleculeSelection lipid_selection(const std::string& spec, const std::string& head_atom,
                                  float atom_radius);

// One molecule type per selected residue (first model; first alternate location). The up axis
// runs from the tail point to the head atom: the tail point is the midpoint of the two terminal
// tail carbons (CHARMM/Lipid-style names C2n and C3n, largest n) when both exist, otherwise the
// centroid. Throws std::runtime_error with a message naming the file on any problem.
// `notes` receives what was chosen on the user's behalf.
std::vector<MoleculeType> read_molecule_types(const MoleculeSelection& selection,
                                              std::vector<std::string>* notes = nullptr);

// Number n of a CHARMM-style tail carbon name "C<chain><n>" for chain '2' or '3', else -1 (the
// terminal tail carbons are the largest n of each chain).
int tail_carbon_index(const std::string& name, char chain);

// Atoms of a structure file with the residue each belongs to, for clash checks.
struct ResidueLabel {
    std::string chain, name, seqid; // seqid includes the insertion code
};
struct AtomTable {
    // Å, relative to `origin` (the centre of the atoms' bounding box), so that floats keep
    // their precision in files placed far from 0; file coordinate = origin + x.
    std::vector<float> x, y, z;
    double origin[3] = {0, 0, 0};
    std::vector<uint32_t> residue;     // index into residues
    std::vector<std::string> atom_name;
    std::vector<std::string> element;  // element symbol as gemmi reads it ("X" when unknown)
    std::vector<ResidueLabel> residues;
    std::vector<std::string> notes;    // choices made while reading (models, altlocs)
};
AtomTable read_atom_table(const std::string& path);

// Refuses (std::runtime_error, naming the path) an input path that does not exist, is a
// directory or is an empty file.
void check_input_file(const std::string& path);

// Refuses (std::runtime_error) an output path that is a directory, in a missing or unwritable
// directory, or that exists while overwrite is false. Call before any long work.
void check_output_path(const std::string& path, bool overwrite);

// gzip level of every output whose path ends in .gz (see docs/io.md for the measured trade-off).
constexpr int gzip_output_level = 1;

// Output files of one run (a path ending in .gz is written gzip-compressed), each written to a temporary file beside its path and published
// together by publish(): a run that fails before publishing leaves nothing behind, and without
// overwrite no existing file (even one that appeared while the run went on) is replaced.
class OutputBatch {
public:
    explicit OutputBatch(bool overwrite);
    ~OutputBatch(); // removes temporaries that were not published
    OutputBatch(const OutputBatch&) = delete;
    OutputBatch& operator=(const OutputBatch&) = delete;

    void add_text(const std::string& path, const std::string& text);
    // Streams a file: `write` writes its text to the FILE* of the temporary (a .gz path is
    // written to memory first, then compressed). Nothing of the text is held in memory otherwise.
    void add_stream(const std::string& path, const std::function<void(std::FILE*)>& write);
    // The scene as mmCIF: one residue per molecule (chains of at most 9999 residues), the
    // original atom names and elements, and exactly the given world coordinates (per atom in
    // molecule order, e.g. the ones the solver verified).
    void add_scene_mmcif(const std::string& path, const Scene& scene, const std::string& title,
                         const float* x, const float* y, const float* z);
    void publish();

private:
    struct Item {
        std::string path, tmp;
    };
    std::vector<Item> items_;
    bool overwrite_;
};

// The mmCIF text add_scene_mmcif writes. Its _atom_site rows are formatted straight into the
// text (`fast`, the default), or by gemmi's document writer (`gemmi`: the same bytes, about
// twice the time and far more memory; kept as the reference the fast rows are tested against).
enum class MmcifRows { fast, gemmi };
std::string scene_mmcif_text(const Scene& scene, const std::string& title, const float* x,
                             const float* y, const float* z, MmcifRows rows = MmcifRows::fast);

// The text that `write` writes to a FILE*, in memory.
std::string render_text(const std::function<void(std::FILE*)>& write);

// One-file conveniences (replace an existing file).
void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title);
void write_file_atomically(const std::string& path, const std::string& text);

} // namespace declash
