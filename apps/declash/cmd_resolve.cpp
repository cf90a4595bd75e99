// declash resolve: removes the clashes between the rigid bodies (residues or chains) of any
// PDB/mmCIF file, each body pulled back toward its input pose by an anchor spring, and writes
// the same file with only the coordinates of moved bodies changed.
// Exit 0 clash-free, 1 clashes remain (or the iteration cap was reached), 2 error.
#include <algorithm>
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/builders/assembly.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/runs/runs.hpp"
#include "declash/io/structure_edit.hpp"
#include "declash/io/output_files.hpp"
#include "declash/io/structure_io.hpp"

namespace declash::cli {

namespace {

struct ResolveOptions {
    ResolveJob job; // input, output, fixed, leeways, clash rule, iteration cap, seed, threads, top
    std::string report;
    bool overwrite = false, quiet = false;
};

int run_resolve(const ResolveOptions& o) {
    const ResolveJob& job = o.job;
    make_clash_rule(job.rule, {}, 20.0); // option errors before any work
    structure_format_from_path(job.output); // refuse an unknown extension before any work
    check_distinct_outputs({job.output, o.report}, o.overwrite);

    EditableStructure structure(job.input);
    // Bodies have no leaflet or region: none is ever out of place.
    Progress progress(o.quiet, /*out_of_place=*/false);
    size_t bodies = 0;
    const ResolveRun result = run_resolve_job(
        structure, job,
        [&](const ResolveRun& prepared) {
            for (const std::string& n : prepared.notes) fmt::print(stderr, "note: {}\n", n);
            bodies = prepared.assembly.scene.molecules.size();
        },
        [&](const StepStatus& st, double sec) { progress.update(st, sec, bodies); });
    progress.finish();
    const AtomTable& table = structure.table();
    const AssemblyScene& assembly = result.assembly;
    const RigidUnit unit = result.rule.unit;
    const RunResult& run = result.run;
    const ClashReport& before = result.before;
    const ClashReport& after = result.after;
    const std::vector<double>& shift = result.shift;
    const std::vector<double>& rotation = result.rotation;
    const std::vector<size_t>& order = result.order;
    const size_t fixed_bodies = result.fixed_bodies, moved = result.moved_bodies;
    const uint64_t between_fixed = result.clash_pairs_between_fixed_bodies;
    const bool clean = result.clean;
    auto label = [&](size_t b) {
        const ResidueLabel& f = table.residues[assembly.first_residue[b]];
        const ResidueLabel& l = table.residues[assembly.last_residue[b]];
        return unit == RigidUnit::chain ? fmt::format("chain {} ({}-{})", f.chain, f.seqid, l.seqid)
                                        : fmt::format("{}/{} {}", f.chain, f.seqid, f.name);
    };

    OutputBatch batch(o.overwrite, WriteSettings{job.threads});
    add_structure(batch, job.output, structure);
    if (!o.report.empty()) batch.add_text(o.report, result.report.dump(2) + "\n");
    batch.publish();

    if (between_fixed > 0) fmt::print(stderr, "note: {}\n", result.notes.back());
    if (!result.removed.empty()) {
        fmt::print(stderr, "note: --remove-unresolved: removed {} {} ({} atoms) that still clashed:", result.removed.size(),
                   result.rule.bodies(), result.removed_atoms);
        for (size_t k = 0; k < std::min<size_t>(result.removed.size(), 10); ++k) fmt::print(stderr, " {}", label(result.removed[k]));
        fmt::print(stderr, "{}\n", result.removed.size() > 10 ? " ... (the report lists them all)" : "");
    }
    fmt::print("{} -> {}: {} atoms in {} bodies ({} fixed), {} moved{}\n", job.input, job.output,
               table.x.size(), bodies, fixed_bodies, moved,
               result.removed.empty() ? "" : fmt::format(", {} removed ({} atoms)", result.removed.size(), result.removed_atoms));
    fmt::print("clashing pairs before {} (in {} bodies), after {} (in {} bodies); {} iterations, {:.2f} s{}\n",
               before.clash_pairs, before.bodies_in_clash, after.clash_pairs, after.bodies_in_clash,
               run.iterations, run.seconds, run.converged ? "" : " (iteration cap reached)");
    if (bodies > 0 && moved > 0)
        fmt::print("largest atom shift {:.3f} Å ({}); median body displacement {:.3f} Å, max rotation {:.2f} degrees\n",
                   shift[order[0]], label(order[0]), result.report["displacement"]["median"].get<double>(),
                   *std::max_element(rotation.begin(), rotation.end()));
    for (const ClashPair& p : after.closest) {
        const ResidueLabel& a = table.residues[table.residue[p.atom_a]];
        const ResidueLabel& b = table.residues[table.residue[p.atom_b]];
        fmt::print("  remaining: {:.3f} Å (overlap {:.3f})  {}/{} {} {}  {}/{} {} {}\n", p.distance, p.overlap,
                   a.chain, a.seqid, a.name, table.atom_name[p.atom_a], b.chain, b.seqid, b.name,
                   table.atom_name[p.atom_b]);
    }
    return clean ? exit_ok : exit_not_clean;
}

} // namespace

Subcommand add_resolve_command(CLI::App& parent) {
    CLI::App* app = parent.add_subcommand(
        "resolve", "Remove clashes between the rigid bodies of a PDB/mmCIF file, moving each as little "
                   "as needed (exit 0 clash-free, 1 clashes remain, 2 error)");
    auto o = std::make_shared<ResolveOptions>();
    app->add_option("input", o->job.input, "PDB or mmCIF file (.gz ok)")->required();
    app->add_option("-o,--output", o->job.output, "Output file; format from the extension (.cif, .mmcif, .pdb, .ent; .gz ok)")->required();
    app->add_option("--fixed", o->job.fixed, "Chains or residues that never move: A, A/12, A/10-20, comma-separated");
    app->add_option("--leeway", o->job.leeway, "Å a body may move before its anchor spring pulls it back")
        ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
    app->add_option("--leeway-angle", o->job.leeway_angle, "Degrees a body may turn before its spring turns it back")
        ->capture_default_str()->check(CLI::Range(0.0, 180.0));
    add_clash_rule_options(app, o->job.rule);
    app->add_option("--report", o->report, "Write a JSON report");
    app->add_option("--max-iterations", o->job.max_iterations, "Iteration cap")->capture_default_str()
        ->check(CLI::Range(0, 100000000));
    app->add_option("--seed", o->job.seed, "Random seed (recorded; the resolve pass itself draws no random numbers)")
        ->capture_default_str();
    app->add_option("--threads", o->job.threads, "Threads [default: all cores]")->check(CLI::Range(1, 1024));
    app->add_option("--top", o->job.top, "Bodies listed as the largest moves in the report")->capture_default_str();
    app->add_flag("--remove-unresolved", o->job.remove_unresolved,
                  "If clashes remain, remove the bodies still in clash (never fixed ones), the most clashing first, and write the rest");
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("-q,--quiet", o->quiet, "No progress output");
    return {app, [o] { return run_resolve(*o); }};
}

} // namespace declash::cli
