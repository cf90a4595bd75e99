// Output files: the checks of an output path, and OutputBatch (every file of a run written to
// a temporary beside its path, gzip-compressed for a .gz path, and published together).
// No gemmi here: the mmCIF text is made in mmcif_write.cpp.
#include "declash/io/output_files.hpp"

#include <sys/stat.h>
#include <zlib.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace declash {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }


fs::path directory_of(const fs::path& p) { return p.has_parent_path() ? p.parent_path() : fs::path("."); }

} // namespace

void check_output_path(const std::string& path, bool overwrite) {
    if (path.empty()) fail("the output path is empty");
    std::error_code ec;
    const fs::path p(path);
    if (fs::is_directory(p, ec)) fail(path + ": is a directory; give a file name");
    const fs::path dir = directory_of(p);
    if (!fs::is_directory(dir, ec)) fail(path + ": the directory " + dir.string() + " does not exist");
    if (access(dir.c_str(), W_OK) != 0) fail(path + ": the directory " + dir.string() + " is not writable");
    if (fs::exists(p, ec) && !overwrite)
        fail(path + ": exists already; pass --overwrite to replace it");
}

bool ends_with_gz(const std::string& path) {
    return path.size() > 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
}

namespace {

// Writes `text` to `file`, gzip-compressed at `gzip_output_level` (a speed-for-size choice:
// level 1 compresses 1M atoms of mmCIF in about a second to 30 % of the text; level 6, gzip's
// default, takes four times longer for 23 %).
void write_gzip(const std::string& file, const std::string& path, const std::string& text) {
    gzFile gz = gzopen(file.c_str(), ("wb" + std::to_string(gzip_output_level)).c_str());
    if (!gz) fail(path + ": cannot write " + file);
    bool ok = true;
    for (size_t done = 0; ok && done < text.size();) {
        const unsigned chunk = unsigned(std::min<size_t>(text.size() - done, size_t(1) << 30));
        ok = gzwrite(gz, text.data() + done, chunk) == int(chunk);
        done += chunk;
    }
    if (gzclose(gz) != Z_OK || !ok) fail(path + ": write failed (disk full?)");
}

// A new empty temporary file beside `path`, with the usual permissions; returns its name.
std::string make_temporary(const std::string& path) {
    const fs::path p(path);
    std::string name = "."; // built in steps: GCC 12 warns (-Wrestrict) of "." + name + ".tmp..."
    name += p.filename().string();
    name += ".tmpXXXXXX";
    std::string tmp = (directory_of(p) / name).string();
    const int fd = mkstemp(tmp.data());
    if (fd < 0) fail(path + ": cannot create a temporary file: " + std::strerror(errno));
    close(fd);
    // mkstemp makes the file private; give it the usual permissions.
    const mode_t mask = umask(0);
    umask(mask);
    chmod(tmp.c_str(), 0666 & ~mask);
    return tmp;
}

// Writes `text` into a new temporary file beside `path` (gzip-compressed when `path` ends in
// .gz); returns the temporary's name.
std::string write_temporary(const std::string& path, const std::string& text) {
    const std::string tmp = make_temporary(path);
    try {
        if (ends_with_gz(path)) {
            write_gzip(tmp, path, text);
        } else {
            std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
            if (!os) fail(path + ": cannot write " + tmp);
            os.write(text.data(), std::streamsize(text.size()));
            os.flush();
            if (!os) fail(path + ": write failed (disk full?)");
        }
    } catch (...) {
        std::remove(tmp.c_str());
        throw;
    }
    return tmp;
}

// Moves a finished temporary into place. Without overwrite, a file that appeared at `path`
// meanwhile is kept (link fails with EEXIST) instead of being replaced.
void publish_file(const std::string& tmp, const std::string& path, bool overwrite) {
    if (overwrite) {
        if (std::rename(tmp.c_str(), path.c_str()) != 0)
            fail(path + ": cannot move the finished file into place: " + std::strerror(errno));
        return;
    }
    if (link(tmp.c_str(), path.c_str()) != 0)
        fail(path + (errno == EEXIST ? ": appeared while declash ran; kept it (use --overwrite)"
                                     : ": cannot move the finished file into place: " +
                                           std::string(std::strerror(errno))));
    unlink(tmp.c_str());
}

} // namespace

OutputBatch::OutputBatch(bool overwrite, const WriteSettings& write) : overwrite_(overwrite), write_(write) {}

OutputBatch::~OutputBatch() {
    for (const Item& item : items_)
        if (!item.tmp.empty()) std::remove(item.tmp.c_str());
}

void OutputBatch::add_text(const std::string& path, const std::string& text) {
    items_.push_back({path, write_temporary(path, text)});
}

namespace {
// The write function of render_text's stream (glibc's fopencookie): appends to a std::string,
// which grows by doubling. glibc's open_memstream, used before, grew its buffer in small steps:
// 36 MB written in 330 KB pieces took 0.33-0.44 s through it here, 0.19 s this way
// (docs/benchmarks.md, "The shared write"). A failed allocation is a failed write (ENOMEM).
ssize_t append_to_string(void* text, const char* data, size_t size) {
    try {
        static_cast<std::string*>(text)->append(data, size);
        return ssize_t(size);
    } catch (...) {
        errno = ENOMEM;
        return -1;
    }
}
} // namespace

std::string render_text(const std::function<void(std::FILE*)>& write) {
    std::string text;
    cookie_io_functions_t io{};
    io.write = append_to_string;
    std::FILE* f = fopencookie(&text, "w", io);
    if (!f) fail("out of memory");
    try {
        write(f);
    } catch (...) {
        std::fclose(f);
        throw;
    }
    if (std::fclose(f) != 0) fail("out of memory (the text did not fit)");
    return text;
}

namespace {
// A FILE* whose writes go through zlib into `gz` (glibc's fopencookie): the writers stream a .gz
// output as they stream a plain one. Closing it closes `gz` and fails when zlib did.
struct GzCookie {
    gzFile gz;
    bool ok = true;
};
ssize_t gz_cookie_write(void* cookie, const char* data, size_t size) {
    GzCookie& c = *static_cast<GzCookie*>(cookie);
    for (size_t done = 0; done < size;) {
        const unsigned chunk = unsigned(std::min<size_t>(size - done, size_t(1) << 30));
        if (gzwrite(c.gz, data + done, chunk) != int(chunk)) {
            c.ok = false;
            return -1;
        }
        done += chunk;
    }
    return ssize_t(size);
}
int gz_cookie_close(void* cookie) {
    GzCookie* c = static_cast<GzCookie*>(cookie);
    const bool ok = gzclose(c->gz) == Z_OK && c->ok;
    delete c;
    return ok ? 0 : -1;
}
} // namespace

std::string OutputBatch::add_temporary(const std::string& path) {
    items_.push_back({path, make_temporary(path)});
    return items_.back().tmp;
}

void OutputBatch::add_stream(const std::string& path, const std::function<void(std::FILE*)>& write) {
    const std::string tmp = make_temporary(path);
    items_.push_back({path, tmp}); // removed by the destructor unless published
    std::FILE* f = nullptr;
    if (ends_with_gz(path)) {
        gzFile gz = gzopen(tmp.c_str(), ("wb" + std::to_string(gzip_output_level)).c_str());
        if (!gz) fail(path + ": cannot write " + tmp);
        GzCookie* cookie = new GzCookie{gz};
        f = fopencookie(cookie, "wb", cookie_io_functions_t{nullptr, gz_cookie_write, nullptr, gz_cookie_close});
        if (!f) {
            gzclose(gz);
            delete cookie;
            fail(path + ": cannot write " + tmp);
        }
    } else {
        f = std::fopen(tmp.c_str(), "wb");
        if (!f) fail(path + ": cannot write " + tmp);
    }
    static thread_local std::vector<char> buffer(size_t(1) << 22);
    std::setvbuf(f, buffer.data(), _IOFBF, buffer.size());
    try {
        write(f);
    } catch (...) {
        const bool io_error = std::ferror(f) != 0;
        std::fclose(f);
        if (io_error) fail(path + ": write failed (disk full?)");
        throw;
    }
    if (std::ferror(f) != 0) {
        std::fclose(f);
        fail(path + ": write failed (disk full?)");
    }
    if (std::fclose(f) != 0) fail(path + ": write failed (disk full?)");
}

void OutputBatch::publish() {
    if (!overwrite_)
        for (const Item& item : items_)
            if (fs::exists(item.path)) fail(item.path + ": exists already; pass --overwrite to replace it");
    for (Item& item : items_) {
        publish_file(item.tmp, item.path, overwrite_);
        item.tmp.clear();
    }
}

void write_file_atomically(const std::string& path, const std::string& text) {
    OutputBatch batch(/*overwrite=*/true);
    batch.add_text(path, text);
    batch.publish();
}

} // namespace declash
