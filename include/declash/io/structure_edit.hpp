// A structure file read for editing: its atoms for the solver, and a writer that changes only
// the coordinates of the atoms it is told to move (declash resolve). mmCIF input keeps its
// whole document: only the Cartn_x/y/z values of moved atoms' _atom_site rows are replaced, so
// every other category survives. PDB input written as PDB is edited in place as text too (only
// columns 31-54 of moved atoms' ATOM/HETATM lines change; REMARK, CONECT, ... stay), unless its
// lines cannot be matched one to one to the atoms gemmi read: then gemmi writes the PDB (the
// records it knows: CRYST1, atoms, TER, SEQRES, SSBOND/LINK; not CONECT). Conversions between
// the formats go through gemmi. gemmi is included only by src/io/structure_edit.cpp.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "declash/io/output_files.hpp"
#include "declash/io/structure_io.hpp"

namespace declash {

// The rigid motion of one body in double precision: new = rotation * (old - from) + to.
struct RigidMotion {
    double rotation[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}; // row-major
    double from[3] = {0, 0, 0};
    double to[3] = {0, 0, 0};
    bool identity = true; // the body did not move: its atoms keep their input values exactly
};

enum class StructureFormat { pdb, mmcif };

// Format of a path from its extension (.pdb/.ent or .cif/.mmcif, each optionally .gz).
// Throws std::runtime_error for any other extension.
StructureFormat structure_format_from_path(const std::string& path);

class EditableStructure {
public:
    // Reads PDB or mmCIF (plain or .gz; the format from the content). Throws std::runtime_error
    // naming the file on any problem (missing, empty, unreadable, no atoms, non-finite
    // coordinates). Only the first model is edited; its atoms are table().
    explicit EditableStructure(const std::string& path);
    ~EditableStructure();
    EditableStructure(const EditableStructure&) = delete;
    EditableStructure& operator=(const EditableStructure&) = delete;

    StructureFormat input_format() const;

    // Atoms of the first model that take part in clashes (no alternate location, or the first
    // one of their residue), with their residues; float coordinates relative to the table's
    // origin, as `declash check` reads them. notes: several models, alternate locations, unit
    // cell, missing hydrogens, unknown elements, a very large extent.
    const AtomTable& table() const;

    // Input coordinates (Å, double) of the table's atoms.
    const std::vector<double>& x() const;
    const std::vector<double>& y() const;
    const std::vector<double>& z() const;

    // Moves every atom of the first model (alternate locations included) by the motion of its
    // residue: motions[body_of_residue[r]] for the residue r of table().residues. Computed from
    // the input coordinates each time (calling it twice does not add up the motions).
    void apply_motions(const std::vector<uint32_t>& body_of_residue,
                       const std::vector<RigidMotion>& motions);

    // Leaves the residues with gone[r] != 0 (r: table().residues) out of the output, every atom of
    // theirs (alternate locations too), with what refers to them: in a PDB edited as text their
    // ATOM/HETATM lines and the ANISOU/SIGATM/SIGUIJ lines after them, and their serials in
    // CONECT records (a record left with no partner, or about a removed atom, goes); in an mmCIF
    // their _atom_site and _atom_site_anisotrop rows and the _struct_conn rows that name them;
    // through gemmi (conversions), the residues and their connections. Other models are written
    // as they were. Replaces any earlier call's selection.
    void remove_residues(const std::vector<uint8_t>& gone);

    // Coordinates of the table's atoms as the output file will hold them (rounded to 0.001 Å
    // for moved atoms; unmoved atoms keep their input values).
    void output_coordinates(std::vector<double>& x, std::vector<double>& y,
                            std::vector<double>& z) const;

    // Streams the file in `format` with the current coordinates to `out`. The same format as
    // the input is formatted in parallel chunks of settings.chunk_atoms atoms (PDB lines) or rows
    // (each mmCIF loop), written in order; a conversion from PDB to mmCIF too, from mmCIF to PDB
    // streams gemmi's PDB writer. Throws std::runtime_error when the coordinates do not fit the
    // format (PDB: -999.999 to 9999.999 Å; checked before anything is written) or a write fails.
    void write(std::FILE* out, StructureFormat format, const WriteSettings& settings = {}) const;
    // The same text in memory.
    std::string text(StructureFormat format) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Adds the structure to the batch at `path`, in the format of its extension, streamed with the
// batch's write_settings().
void add_structure(OutputBatch& batch, const std::string& path, const EditableStructure& structure);

} // namespace declash
