#include "cli_common.hpp"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

namespace declash::cli {

Progress::Progress(bool quiet) : quiet_(quiet), terminal_(isatty(STDERR_FILENO) != 0) {}

void Progress::update(const StepStatus& s, double seconds, size_t molecules) {
    if (quiet_) return;
    const double interval = terminal_ ? 0.2 : 10.0;
    if (seconds - last_print_ < interval && !s.resting) return;
    last_print_ = seconds;
    const std::string line =
        fmt::format("iteration {:>6}  colliding {:>8}/{}  out of place {:>8}  {:7.1f} s",
                    s.iteration, s.colliding_molecules, molecules, s.out_of_place, seconds);
    if (terminal_) {
        fmt::print(stderr, "\r{}", line);
        printed_line_ = true;
    } else {
        fmt::print(stderr, "{}\n", line);
    }
    std::fflush(stderr);
}

void Progress::finish() {
    if (printed_line_) fmt::print(stderr, "\n");
    printed_line_ = false;
}

nlohmann::json profile_json(const StageProfile& p, double divisor) {
    nlohmann::json j = nlohmann::json::object();
    const double d = divisor > 0 ? divisor : 1.0;
    for (int s = 0; s < StageProfile::stage_count; ++s)
        j[StageProfile::stage_name(s)] = p.stage(s) / d;
    j["total"] = p.total() / d;
    return j;
}

std::string profile_table(const StageProfile& p, double divisor) {
    const double d = divisor > 0 ? divisor : 1.0;
    std::string out;
    for (int s = 0; s < StageProfile::stage_count; ++s)
        out += fmt::format("  {:<12} {:9.3f} ms\n", StageProfile::stage_name(s), p.stage(s) / d);
    out += fmt::format("  {:<12} {:9.3f} ms\n", "total", p.total() / d);
    return out;
}

} // namespace declash::cli
