// Parallel chunk formatting, written in order (see chunked_output.hpp). The threads claim chunks
// in order and format each into one of 4 x threads slots; whichever thread finds the next chunk
// to write ready writes it and every ready chunk after it (the others go on formatting), so a
// thread that is slow on one chunk (another process took its core) holds the others back only
// once they are 4 x threads chunks ahead. Rejected: an OpenMP `ordered` loop (a chunk waits for
// the one before it to be written: one thread descheduled for a time slice stalls all), and
// formatting a batch then writing it (every other thread idles while one writes).
#include "declash/io/chunked_output.hpp"

#include <omp.h>

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <cstdint>
#include <exception>
#include <mutex>
#include <new>
#include <stdexcept>
#include <vector>

namespace declash {

namespace {
// 0 once the text is written, else the errno of the failed write (EIO if the C library set none).
int write_all(std::FILE* out, const std::string& text) {
    errno = 0;
    if (text.empty() || std::fwrite(text.data(), 1, text.size(), out) == text.size()) return 0;
    return errno != 0 ? errno : EIO;
}
// A write that failed for want of memory (an in-memory FILE that cannot grow, a buffer that
// cannot be allocated) is std::bad_alloc, which the commands report as out of memory; any
// other failure names its cause.
[[noreturn]] void write_failed(int error) {
    if (error == ENOMEM) throw std::bad_alloc();
    throw std::runtime_error(std::string("writing the output failed (") + std::strerror(error) +
                             (error == ENOSPC ? ": disk full)" : ")"));
}
} // namespace

void put_text(std::FILE* out, const std::string& text) {
    if (const int error = write_all(out, text)) write_failed(error);
}

int write_threads(const WriteSettings& settings) {
    return std::max(1, settings.threads > 0 ? settings.threads : omp_get_max_threads());
}

void write_chunks(std::FILE* out, size_t count, const WriteSettings& settings,
                  const std::function<void(size_t chunk, std::string& text)>& format) {
    const int threads = int(std::min<size_t>(size_t(write_threads(settings)), std::max<size_t>(count, 1)));
    // Chunk c is formatted into slot c % slots once chunk c - slots is written. The slots are
    // kept from call to call (per calling thread): a new buffer's pages fault in as it grows.
    const size_t slots = threads == 1 ? 1 : 4 * size_t(threads);
    thread_local std::vector<std::string> kept;
    if (kept.size() < slots) kept.resize(slots);
    std::vector<std::string>& text = kept;
    struct Trim { // an unusually large chunk's buffer is not kept
        std::vector<std::string>& text;
        ~Trim() {
            for (std::string& t : text)
                if (t.capacity() > (size_t(8) << 20)) std::string().swap(t);
        }
    } trim{text};
    if (threads == 1) {
        for (size_t c = 0; c < count; ++c) {
            text[0].clear();
            format(c, text[0]);
            put_text(out, text[0]);
        }
        return;
    }
    std::vector<std::exception_ptr> thrown(slots);
    std::vector<char> ready(slots, 0);
    std::mutex mutex;
    std::condition_variable changed;
    size_t next = 0, written = 0; // chunks claimed, chunks written
    bool writing = false, stop = false;
    int failed = 0; // errno of the failed write
    std::exception_ptr error;
#pragma omp parallel num_threads(threads)
    for (;;) {
        size_t c;
        {
            std::unique_lock<std::mutex> lock(mutex);
            changed.wait(lock, [&] { return stop || next >= count || next < written + slots; });
            if (stop || next >= count) break;
            c = next++;
        }
        const size_t s = c % slots;
        text[s].clear();
        try {
            format(c, text[s]);
        } catch (...) {
            thrown[s] = std::current_exception();
        }
        std::unique_lock<std::mutex> lock(mutex);
        ready[s] = 1;
        if (writing) continue; // the writing thread takes it when its turn comes
        // This thread writes every chunk that is ready in order, the lock released meanwhile.
        writing = true;
        while (!stop && written < count && ready[written % slots]) {
            const size_t w = written % slots;
            if (thrown[w]) {
                error = thrown[w];
                stop = true;
                break;
            }
            lock.unlock();
            const int write_error = write_all(out, text[w]);
            lock.lock();
            ready[w] = 0;
            ++written;
            if (write_error) {
                failed = write_error;
                stop = true;
            }
            changed.notify_all();
        }
        writing = false;
        changed.notify_all();
    }
    if (error) std::rethrow_exception(error);
    if (failed) write_failed(failed);
}

} // namespace declash
