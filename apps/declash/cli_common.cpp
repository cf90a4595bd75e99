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

std::string profile_table(const StageProfile& p, double divisor) {
    const double d = divisor > 0 ? divisor : 1.0;
    std::string out;
    for (const StageInfo& s : pipeline_stages)
        out += fmt::format("  {:<12} {:9.3f} ms\n", s.name, p[s.stage] / d);
    out += fmt::format("  {:<12} {:9.3f} ms\n", "total", p.total() / d);
    return out;
}

void add_clash_rule_options(CLI::App* app, ClashRuleOptions& rule) {
    ClashRuleOptions* o = &rule;
    app->add_option("--radii", o->radii,
                    "uniform (one clash distance) or vdw (per-element van der Waals radii, Bondi)")
        ->capture_default_str()->check(CLI::IsMember({"uniform", "vdw"}));
    app->add_option("--radius-scale", o->radius_scale, "Factor on the van der Waals radii (--radii vdw)")
        ->capture_default_str()->check(CLI::Range(0.1, 3.0));
    app->add_option("--tolerance", o->tolerance,
                    "uniform radii: the clash distance (Å) [default: 2.0]; vdw radii: the overlap "
                    "allowed, clash when d < r1 + r2 - tolerance (Å) [default: 0.4]")
        ->check(CLI::Range(0.0, 100.0))
        ->each([o](const std::string&) { o->tolerance_given = true; });
    app->add_option("--rigid", o->rigid,
                    "One body per residue or per chain (by chain name); pairs within a body never clash")
        ->capture_default_str()->check(CLI::IsMember({"residue", "chain"}));
}

} // namespace declash::cli
