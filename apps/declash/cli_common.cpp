#include "cli_common.hpp"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

namespace declash::cli {

Progress::Progress(bool quiet, bool out_of_place)
    : quiet_(quiet), terminal_(isatty(STDERR_FILENO) != 0), out_of_place_(out_of_place) {}

void Progress::update(const StepStatus& s, double seconds, size_t molecules) {
    if (quiet_) return;
    ++steps_;
    last_ = s;
    last_seconds_ = seconds;
    last_molecules_ = molecules;
    pending_ = true;
    // On a terminal the first step and then at most 5 lines a second; in a log a line every
    // 10 s; the resting step (the run's last) always.
    const double interval = terminal_ ? 0.2 : 10.0;
    const bool due = seconds - last_print_ >= interval || (terminal_ && steps_ == 1);
    if (due || s.resting) print(s, seconds, molecules);
}

void Progress::print(const StepStatus& s, double seconds, size_t molecules) {
    // Seconds per iteration since the newest mark at least `window` seconds old, or since the
    // start: on a terminal over the last 5 s or so, in a log since the line before.
    const double window = terminal_ ? 5.0 : 0.0;
    size_t drop = 0;
    while (drop + 1 < marks_.size() && seconds - marks_[drop + 1].second >= window) ++drop;
    marks_.erase(marks_.begin(), marks_.begin() + std::ptrdiff_t(drop));
    const auto [mark_steps, mark_seconds] = marks_.front();
    std::string pace;
    if (steps_ > mark_steps)
        pace = fmt::format("  {:>8.3g} s/it", (seconds - mark_seconds) / double(steps_ - mark_steps));
    std::string line = fmt::format("iteration {:>6}  colliding {:>8}/{}", s.iteration,
                                   s.colliding_molecules, molecules);
    if (out_of_place_) line += fmt::format("  out of place {:>8}", s.out_of_place);
    if (s.active_atoms > 0) line += fmt::format("  active atoms {:>10}", s.active_atoms);
    // Jams: molecules colliding for jam_iterations steps in a row now, and those freed so far.
    if (s.jammed > 0 || s.jams_broken.total() > 0)
        line += fmt::format("  jammed {:>7}  jams broken {:>7}", s.jammed, s.jams_broken.total());
    line += fmt::format("{}  {:7.1f} s", pace, seconds);
    if (terminal_) {
        // Blank what a longer earlier line left behind.
        const size_t width = line.size();
        if (width < width_) line.append(width_ - width, ' ');
        width_ = width;
        fmt::print(stderr, "\r{}", line);
    } else {
        fmt::print(stderr, "{}\n", line);
    }
    std::fflush(stderr);
    last_print_ = seconds;
    pending_ = false;
    marks_.emplace_back(steps_, seconds);
}

void Progress::finish() {
    if (quiet_) return;
    if (pending_) print(last_, last_seconds_, last_molecules_);
    if (terminal_ && width_ > 0) fmt::print(stderr, "\n");
    width_ = 0;
}

std::string profile_table(const StageProfile& p, double divisor) {
    const double d = divisor > 0 ? divisor : 1.0;
    std::string out;
    for (const StageInfo& s : pipeline_stages)
        out += fmt::format("  {:<12} {:9.3f} ms\n", s.name, p[s.stage] / d);
    out += fmt::format("  {:<12} {:9.3f} ms\n", "total", p.total() / d);
    return out;
}

void add_radii_options(CLI::App* app, std::string& radii, double& radius_scale, const std::string& radii_help) {
    app->add_option("--radii", radii, radii_help)->capture_default_str()->check(CLI::IsMember({"uniform", "vdw"}));
    app->add_option("--radius-scale", radius_scale, "Factor on the van der Waals radii (--radii vdw)")
        ->capture_default_str()->check(CLI::Range(0.1, 3.0));
}

void add_clash_rule_options(CLI::App* app, ClashRuleOptions& rule) {
    ClashRuleOptions* o = &rule;
    add_radii_options(app, o->radii, o->radius_scale,
                      "uniform (one clash distance) or vdw (per-element van der Waals radii, Bondi)");
    app->add_option("--tolerance", o->tolerance,
                    "uniform radii: the clash distance (Å) [default: 2.0]; vdw radii: the overlap "
                    "allowed, clash when d < r1 + r2 - tolerance (Å) [default: 0.4]")
        ->check(CLI::Range(0.0, 100.0))
        ->each([o](const std::string&) { o->tolerance_given = true; });
    app->add_option("--rigid", o->rigid,
                    "One body per residue or per chain (by chain name); pairs within a body never clash")
        ->capture_default_str()->check(CLI::IsMember({"residue", "chain"}));
}

uint64_t physical_memory_bytes() {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    return pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) : 0;
}

} // namespace declash::cli
