// declash check: count pairs of atoms of different residues (or chains) closer than a uniform
// distance or than their van der Waals radii allow, and the clashscore (MolProbity-style:
// serious van der Waals overlaps per 1000 atoms).
// Exit 0 when clash-free, 1 when not, 2 on error.
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/builders/assembly.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/runs/runs.hpp"
#include "declash/io/output_files.hpp"
#include "declash/io/structure_io.hpp"

namespace declash::cli {

namespace {

struct CheckOptions {
    CheckJob job; // input, clash rule, top, threads
    std::string report;
    bool overwrite = false;
};

int run_check(const CheckOptions& o) {
    const CheckJob& job = o.job;
    make_clash_rule(job.rule, {}, 100.0); // option errors before reading the file
    check_distinct_outputs({o.report}, o.overwrite);
    const AtomTable table = read_atom_table(job.input);
    for (const std::string& n : table.notes) fmt::print(stderr, "note: {}\n", n);
    const CheckRun run = run_check_job(table, job);
    const ClashRule& rule = run.rule;
    const bool vdw = rule.mode == RadiusMode::vdw;
    const double tolerance = rule.tolerance;
    const ClashReport& r = run.clashes;
    const ClashReport& cs = run.serious;
    const std::vector<float>& bondi = run.bondi;
    const double clashscore = run.clashscore;
    auto describe = [&](uint32_t atom) {
        const ResidueLabel& res = table.residues[table.residue[atom]];
        return fmt::format("{}/{} {} {}", res.chain, res.seqid, res.name, table.atom_name[atom]);
    };
    // The van der Waals overlap r1 + r2 - d of a pair (find_clashes' overlap is beyond its allowance).
    auto vdw_overlap = [&](const ClashPair& p) { return bondi[p.atom_a] + bondi[p.atom_b] - p.distance; };
    const char* bodies = rule.bodies();
    fmt::print("{}: {} atoms in {} {}\n", job.input, r.atoms, r.bodies, bodies);
    if (vdw)
        fmt::print("{} clashing pairs (atoms of different {} overlapping by more than {:.2f} Å, "
                   "van der Waals radii x {:.2f}) in {} {}\n",
                   r.clash_pairs, bodies, tolerance, job.rule.radius_scale, r.bodies_in_clash, bodies);
    else
        fmt::print("{} clashing pairs (atoms of different {} closer than {:.2f} Å) in {} {}\n",
                   r.clash_pairs, bodies, tolerance, r.bodies_in_clash, bodies);
    if (r.has_min_distance)
        fmt::print("minimum distance between {}: {:.3f} Å\n", bodies, r.min_distance);
    else
        fmt::print("minimum distance between {}: more than {:.1f} Å\n", bodies, r.search_radius);
    const size_t shown = std::min(job.top, r.closest.size());
    if (shown > 0) fmt::print("worst pairs:\n");
    for (size_t k = 0; k < shown; ++k)
        fmt::print("  {:>8.3f} Å  overlap {:6.3f} Å  {:<24} {}\n", r.closest[k].distance,
                   r.closest[k].overlap, describe(r.closest[k].atom_a), describe(r.closest[k].atom_b));
    fmt::print("clashscore {:.2f}: {} serious overlaps (van der Waals overlap >= {:.1f} Å between "
               "different {}, Bondi radii incl. hydrogen) per 1000 of {} atoms\n",
               clashscore, cs.clash_pairs, serious_overlap, bodies, cs.atoms);
    const size_t serious_shown = std::min(job.top, cs.closest.size());
    if (serious_shown > 0) fmt::print("worst serious overlaps:\n");
    for (size_t k = 0; k < serious_shown; ++k)
        fmt::print("  overlap {:6.3f} Å  {:>8.3f} Å  {:<24} {}\n", vdw_overlap(cs.closest[k]),
                   cs.closest[k].distance, describe(cs.closest[k].atom_a),
                   describe(cs.closest[k].atom_b));

    if (!o.report.empty()) write_file_atomically(o.report, run.report.dump(2) + "\n");
    return r.clash_pairs == 0 ? exit_ok : exit_not_clean;
}

} // namespace

Subcommand add_check_command(CLI::App& parent) {
    CLI::App* app = parent.add_subcommand(
        "check", "Count clashes between residues of a PDB/mmCIF file (exit 0 clean, 1 clashes, 2 error)");
    auto o = std::make_shared<CheckOptions>();
    app->add_option("file", o->job.input, "PDB or mmCIF file (.gz ok)")->required();
    add_clash_rule_options(app, o->job.rule);
    app->add_option("--report,--json", o->report, "Write a JSON report (counts, worst pairs, clashscore)");
    app->add_option("--top", o->job.top, "Worst pairs to print (and of the clashscore, to report)")
        ->capture_default_str();
    app->add_flag("--periodic", o->job.periodic,
                  "Distances at the minimum image of the file's unit cell (CRYST1 / _cell; any angles)");
    app->add_option("--threads", o->job.threads, "Threads [default: all cores]")
        ->check(CLI::Range(1, 1024));
    app->add_flag("--overwrite", o->overwrite, "Replace an existing report");
    return {app, [o] { return run_check(*o); }};
}

} // namespace declash::cli
