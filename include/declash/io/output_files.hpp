// The files a run writes: checks of an output path before the work, and OutputBatch, which
// writes every file to a temporary beside its path (gzip-compressed for a .gz path) and
// publishes them together (src/io/output_files.cpp; add_scene_mmcif in src/io/mmcif_write.cpp).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "declash/engine/scene.hpp"
#include "declash/io/chunked_output.hpp"

namespace declash {

struct TypeResidues; // mmcif_write.hpp

// Refuses (std::runtime_error) an output path that is a directory, in a missing or unwritable
// directory, or that exists while overwrite is false. Call before any long work.
void check_output_path(const std::string& path, bool overwrite);

// Whether an output path ends in .gz (written gzip-compressed).
bool ends_with_gz(const std::string& path);

// gzip level of every output whose path ends in .gz (see docs/io.md for the measured trade-off).
constexpr int gzip_output_level = 1;

// Output files of one run (a path ending in .gz is written gzip-compressed), each written to a temporary file beside its path and published
// together by publish(): a run that fails before publishing leaves nothing behind, and without
// overwrite no existing file (even one that appeared while the run went on) is replaced.
class OutputBatch {
public:
    // `write`: the threads and chunk size of the structure writers (add_scene_mmcif, and
    // whatever a caller passes write_settings() to).
    explicit OutputBatch(bool overwrite, const WriteSettings& write = {});
    ~OutputBatch(); // removes temporaries that were not published
    OutputBatch(const OutputBatch&) = delete;
    OutputBatch& operator=(const OutputBatch&) = delete;

    void add_text(const std::string& path, const std::string& text);
    // Streams a file: `write` writes its text to the FILE* of the temporary (through zlib for a
    // .gz path). Nothing of the text is held in memory but what `write` holds. A failed write
    // (disk full) throws "PATH: write failed (disk full?)"; the temporary is removed.
    void add_stream(const std::string& path, const std::function<void(std::FILE*)>& write);
    // The scene as mmCIF: one residue per molecule (chains of at most 9999 residues), the
    // original atom names and elements, and exactly the given world coordinates (per atom in
    // molecule order, e.g. the ones the solver verified). Streamed by write_scene_mmcif
    // (mmcif_write.hpp) with write_settings().
    // With `bonds` (per molecule type, kept alive until publish): a _struct_conn loop of them.
    // With `residues` (kept alive until publish): the types it splits written as their residues
    // (TypeResidues, mmcif_write.hpp).
    void add_scene_mmcif(const std::string& path, const Scene& scene, const std::string& title,
                         const float* x, const float* y, const float* z,
                         const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds = nullptr,
                         const std::vector<TypeResidues>* residues = nullptr);
    // A new empty temporary for `path`, published with the rest, that the caller writes itself
    // (several processes at once: runs/distributed_solver.hpp). Returns its name.
    std::string add_temporary(const std::string& path);
    void publish();
    const WriteSettings& write_settings() const { return write_; }

private:
    struct Item {
        std::string path, tmp;
    };
    std::vector<Item> items_;
    bool overwrite_;
    WriteSettings write_;
};

// The text that `write` writes to a FILE*, in memory.
std::string render_text(const std::function<void(std::FILE*)>& write);

// One file written alone through an OutputBatch (replaces an existing file).
void write_file_atomically(const std::string& path, const std::string& text);

} // namespace declash
