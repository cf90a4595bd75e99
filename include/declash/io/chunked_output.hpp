// Output text formatted in parallel chunks and written in order (src/io/chunked_output.cpp).
// Every structure writer cuts its atoms (rows) into chunks of WriteSettings::chunk_atoms; each
// thread formats one chunk at a time into its own buffer, and the chunks are written to the file
// in order as soon as they and those before them are done. Memory holds one chunk's text per
// thread, never the whole file, and the bytes do not depend on the thread count or chunk size.
#pragma once

#include <cstddef>
#include <cstdio>
#include <functional>
#include <string>

namespace declash {

struct WriteSettings {
    // Threads that format chunks; 0: OpenMP's default (OMP_NUM_THREADS, else one per core).
    int threads = 0;
    // Atoms per chunk (unit: atoms; rows of a table for the writers that write rows, >= 1).
    // About 90 bytes an atom of mmCIF, 81 of PDB: 370 KB of text a chunk by default (1,024 to
    // 16,384 atoms format equally fast; the 4 x threads buffers are kept from call to call).
    size_t chunk_atoms = 4096;
};

// The threads write_chunks uses for `settings` (at least 1).
int write_threads(const WriteSettings& settings);

// Calls format(chunk, text) for chunk = 0 .. count - 1 (text empty on entry) on
// write_threads(settings) threads and writes each chunk's text to `out` in chunk order. An
// exception thrown by format is rethrown (the one of the lowest chunk; later chunks are neither
// formatted nor written), and a failed write throws std::runtime_error.
void write_chunks(std::FILE* out, size_t count, const WriteSettings& settings,
                  const std::function<void(size_t chunk, std::string& text)>& format);

// Writes `text` to `out`; throws std::runtime_error when the write fails (disk full?).
void put_text(std::FILE* out, const std::string& text);

// Where a structure writer's text goes: the text around its tables (put, alike in every caller)
// and its tables (chunks: chunk c's text from format(c, text), in chunk order). FileSink writes
// both to a FILE*; runs/distributed_solver.cpp has processes write their shares of one file.
class TextSink {
public:
    virtual ~TextSink() = default;
    virtual void put(const std::string& text) = 0;
    virtual void chunks(size_t count, const WriteSettings& settings,
                        const std::function<void(size_t chunk, std::string& text)>& format) = 0;
};

// put_text and write_chunks on a FILE*.
class FileSink final : public TextSink {
public:
    explicit FileSink(std::FILE* out) : out_(out) {}
    void put(const std::string& text) override { put_text(out_, text); }
    void chunks(size_t count, const WriteSettings& settings,
                const std::function<void(size_t chunk, std::string& text)>& format) override {
        write_chunks(out_, count, settings, format);
    }

private:
    std::FILE* out_;
};

// put_text and write_chunks on a sink: a writer written against these writes to a FILE*
// (FileSink) or to a file that several processes share (runs/distributed_solver.hpp).
inline void put_text(TextSink& out, const std::string& text) { out.put(text); }
inline void write_chunks(TextSink& out, size_t count, const WriteSettings& settings,
                         const std::function<void(size_t chunk, std::string& text)>& format) {
    out.chunks(count, settings, format);
}

// The number of chunks of `size` that hold `items` items.
inline size_t chunk_count(size_t items, size_t size) { return (items + size - 1) / size; }

} // namespace declash
