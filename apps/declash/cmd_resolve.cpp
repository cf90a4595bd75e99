// declash resolve: removes the clashes between the rigid bodies (residues or chains) of any
// PDB/mmCIF file, each body pulled back toward its input pose by an anchor spring, and writes
// the same file with only the coordinates of moved bodies changed.
// Exit 0 clash-free, 1 clashes remain (or the iteration cap was reached), 2 error.
#include <algorithm>
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/assembly.hpp"
#include "declash/clash_check.hpp"
#include "declash/preset.hpp"
#include "declash/springs.hpp"
#include "declash/structure_edit.hpp"
#include "declash/structure_io.hpp"

namespace declash::cli {

namespace {

// Written coordinates are rounded to 0.001 Å, which moves a pair's distance by up to
// 2 * sqrt(3) * 0.0005 = 0.0018 Å: the solver resolves with this much extra clearance so that
// the rounded file is clash-free by the user's criterion.
constexpr double rounding_margin = 0.002; // Å

struct ResolveOptions {
    std::string input, output, report;
    std::string fixed;
    double leeway = 1.0;        // Å
    double leeway_angle = 10.0; // degrees
    std::shared_ptr<ClashRuleOptions> rule = std::make_shared<ClashRuleOptions>(ClashRuleOptions{"vdw"});
    uint32_t max_iterations = 20000;
    uint64_t seed = 1;
    int threads = 0;
    size_t top = 10;
    bool overwrite = false, quiet = false;
};

nlohmann::json clash_json(const ClashReport& r) {
    return {{"pairs", r.clash_pairs},
            {"bodies_in_clash", r.bodies_in_clash},
            {"min_distance", r.has_min_distance ? nlohmann::json(r.min_distance) : nlohmann::json(nullptr)},
            {"worst_overlap", r.closest.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.closest[0].overlap)}};
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

int run_resolve(const ResolveOptions& o) {
    make_clash_rule(*o.rule, {}, 20.0); // option errors before any work
    structure_format_from_path(o.output); // refuse an unknown extension before any work
    check_output_path(o.output, o.overwrite);
    if (!o.report.empty()) {
        check_output_path(o.report, o.overwrite);
        if (o.report == o.output) throw std::runtime_error("the report and the output are the same file");
    }

    EditableStructure structure(o.input);
    const AtomTable& table = structure.table();
    const ClashRule rule = make_clash_rule(*o.rule, table.element, 20.0);
    const RadiusMode mode = rule.mode;
    const RigidUnit unit = rule.unit;
    const bool vdw = mode == RadiusMode::vdw;
    const double tolerance = rule.tolerance;
    std::vector<std::string> notes = table.notes;
    const std::vector<uint8_t> fixed_residues =
        o.fixed.empty() ? std::vector<uint8_t>{} : select_residues(table.residues, o.fixed);
    AssemblyScene assembly = build_assembly_scene(table, structure.x().data(), structure.y().data(),
                                                  structure.z().data(), unit, fixed_residues);
    const size_t bodies = assembly.scene.molecules.size();
    const size_t fixed_bodies = size_t(std::count(assembly.fixed.begin(), assembly.fixed.end(), 1));
    if (fixed_bodies == bodies) notes.push_back("every body is fixed: nothing can move");
    if (!fixed_residues.empty()) {
        size_t widened = 0; // fixed bodies with residues the selection did not name
        for (size_t r = 0; r < fixed_residues.size(); ++r)
            widened += !fixed_residues[r] && assembly.fixed[assembly.body_of_residue[r]];
        if (widened > 0)
            notes.push_back(fmt::format("--fixed fixes whole bodies: {} residues not named are fixed "
                                        "with the {} they belong to", widened, rule.bodies()));
    }
    if (bodies == 1) notes.push_back("the structure is a single rigid body: there is nothing to resolve");

    // The user's clash criterion, for the counts before and after.
    const ClashCriterion criterion = rule.criterion();
    auto count_clashes = [&](const std::vector<double>& x, const std::vector<double>& y,
                             const std::vector<double>& z, size_t keep) {
        std::vector<float> fx, fy, fz;
        shifted_coordinates(assembly, x, y, z, fx, fy, fz);
        return find_clashes(fx.data(), fy.data(), fz.data(), assembly.body_of_atom.data(), fx.size(),
                            criterion, keep, o.threads);
    };
    const ClashReport before = count_clashes(structure.x(), structure.y(), structure.z(), 1);
    {
        // Pairs of different bodies closer than 0.6 x the sum of their van der Waals radii are
        // most likely covalent bonds between bodies (peptide bonds with --rigid residue).
        std::vector<float> bond_radius = vdw_radii(table.element, 0.6f);
        std::vector<float> fx, fy, fz;
        shifted_coordinates(assembly, structure.x(), structure.y(), structure.z(), fx, fy, fz);
        ClashCriterion bonded;
        bonded.radius = bond_radius.data();
        bonded.overlap_tolerance = 0.0f;
        const ClashReport b = find_clashes(fx.data(), fy.data(), fz.data(), assembly.body_of_atom.data(),
                                           fx.size(), bonded, 0, o.threads);
        if (b.clash_pairs > 0)
            notes.push_back(fmt::format(
                "{} pairs of atoms of different bodies are closer than 0.6 x their van der Waals "
                "radii: covalent bonds between bodies{}, or bodies deep inside each other; they "
                "count as clashes and will be pulled apart", b.clash_pairs, unit == RigidUnit::residue ? " (use --rigid chain for polymers)" : ""));
    }
    for (const std::string& n : notes) fmt::print(stderr, "note: {}\n", n);

    SolverSettings s;
    s.force_model = ForceModel::overlap;
    s.radii.mode = mode;
    s.radii.scale = float(o.rule->radius_scale);
    s.radii.tolerance = float(tolerance - rounding_margin);
    s.contact_distance = float(vdw ? SolverSettings{}.contact_distance : tolerance + rounding_margin);
    s.leeway_position = float(o.leeway);
    s.leeway_angle = float(o.leeway_angle);
    s.max_iterations = o.max_iterations;
    s.seed = o.seed;
    s.threads = o.threads;
    s.overlap.trial_interval = 0; // bodies are all different: no conformers to swap
    Solver solver(assembly.scene, s);
    Progress progress(o.quiet);
    const RunResult run = run_until_rest(solver, [&](const StepStatus& st, double sec) {
        progress.update(st, sec, bodies);
    });
    progress.finish();

    const std::vector<RigidMotion> motions = body_motions(assembly);
    structure.apply_motions(assembly.body_of_residue, motions);
    std::vector<double> ox, oy, oz;
    structure.output_coordinates(ox, oy, oz);
    const ClashReport after = count_clashes(ox, oy, oz, std::max<size_t>(o.top, 1));

    // Per-body displacement (centroid, Å), rotation (degrees) and largest atom shift (Å).
    std::vector<double> shift(bodies, 0.0), displacement(bodies), rotation(bodies);
    for (size_t i = 0; i < ox.size(); ++i) {
        const double dx = ox[i] - structure.x()[i], dy = oy[i] - structure.y()[i], dz = oz[i] - structure.z()[i];
        double& s_b = shift[assembly.body_of_atom[i]];
        s_b = std::max(s_b, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
    for (size_t b = 0; b < bodies; ++b) {
        const AnchorError e = anchor_error(assembly.scene.molecules[b], assembly.scene.anchors[b]);
        displacement[b] = motions[b].identity ? 0.0 : e.distance;
        rotation[b] = motions[b].identity ? 0.0 : e.angle * 180.0 / pi;
    }
    auto label = [&](size_t b) {
        const ResidueLabel& f = table.residues[assembly.first_residue[b]];
        const ResidueLabel& l = table.residues[assembly.last_residue[b]];
        return unit == RigidUnit::chain ? fmt::format("chain {} ({}-{})", f.chain, f.seqid, l.seqid)
                                        : fmt::format("{}/{} {}", f.chain, f.seqid, f.name);
    };
    std::vector<size_t> order(bodies);
    for (size_t b = 0; b < bodies; ++b) order[b] = b;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return shift[a] > shift[b]; });
    const size_t moved = size_t(std::count_if(motions.begin(), motions.end(), [](const RigidMotion& m) { return !m.identity; }));

    OutputBatch batch(o.overwrite);
    add_structure(batch, o.output, structure);
    const bool clean = after.clash_pairs == 0;
    // Clashes between two fixed bodies cannot be resolved: count them apart.
    uint64_t between_fixed = 0;
    if (!clean && fixed_bodies >= 2) {
        std::vector<double> fx, fy, fz;
        std::vector<uint32_t> fbody;
        std::vector<float> fradius;
        for (size_t i = 0; i < ox.size(); ++i)
            if (assembly.fixed[assembly.body_of_atom[i]]) {
                fx.push_back(ox[i]); fy.push_back(oy[i]); fz.push_back(oz[i]);
                fbody.push_back(assembly.body_of_atom[i]);
                if (vdw) fradius.push_back(rule.radius[i]);
            }
        std::vector<float> sx, sy, sz;
        shifted_coordinates(assembly, fx, fy, fz, sx, sy, sz);
        ClashCriterion c = criterion;
        if (vdw) c.radius = fradius.data();
        between_fixed = find_clashes(sx.data(), sy.data(), sz.data(), fbody.data(), sx.size(), c, 0,
                                     o.threads).clash_pairs;
        if (between_fixed > 0)
            notes.push_back(fmt::format("{} of the remaining clashing pairs are between fixed bodies, "
                                        "which never move", between_fixed));
    }
    if (!o.report.empty()) {
        nlohmann::json j;
        j["input"] = o.input;
        j["output"] = o.output;
        j["rigid"] = o.rule->rigid;
        j["radii"] = o.rule->radii;
        j["radius_scale"] = o.rule->radius_scale;
        j["tolerance"] = tolerance;
        j["leeway"] = o.leeway;
        j["leeway_angle"] = o.leeway_angle;
        j["atoms"] = table.x.size();
        j["bodies"] = bodies;
        j["fixed_bodies"] = fixed_bodies;
        j["moved_bodies"] = moved;
        j["clashes_before"] = clash_json(before);
        j["clashes_after"] = clash_json(after);
        j["clash_free"] = clean;
        j["clash_pairs_between_fixed_bodies"] = between_fixed;
        j["converged"] = run.converged;
        j["iterations"] = run.iterations;
        j["seconds"] = run.seconds;
        j["threads"] = solver.threads();
        j["displacement"] = {{"max", displacement.empty() ? 0.0 : *std::max_element(displacement.begin(), displacement.end())},
                             {"median", median(displacement)}};
        j["rotation_degrees"] = {{"max", rotation.empty() ? 0.0 : *std::max_element(rotation.begin(), rotation.end())},
                                 {"median", median(rotation)}};
        j["max_atom_shift"] = shift.empty() ? 0.0 : *std::max_element(shift.begin(), shift.end());
        auto body_json = [&](size_t b) {
            const ResidueLabel& f = table.residues[assembly.first_residue[b]];
            const ResidueLabel& l = table.residues[assembly.last_residue[b]];
            return nlohmann::json{{"body", b}, {"chain", f.chain}, {"first", f.seqid}, {"last", l.seqid},
                                  {"residue", f.name}, {"atoms", assembly.atoms[b]},
                                  {"fixed", assembly.fixed[b] != 0}, {"displacement", displacement[b]},
                                  {"rotation_degrees", rotation[b]}, {"max_atom_shift", shift[b]}};
        };
        nlohmann::json largest = nlohmann::json::array(), all = nlohmann::json::array();
        for (size_t k = 0; k < std::min(o.top, bodies); ++k) largest.push_back(body_json(order[k]));
        for (size_t b = 0; b < bodies; ++b) all.push_back(body_json(b));
        j["largest"] = largest;
        j["per_body"] = all;
        j["notes"] = notes;
        j["settings"] = nlohmann::json::parse(preset_to_json(s));
        batch.add_text(o.report, j.dump(2) + "\n");
    }
    batch.publish();

    if (between_fixed > 0) fmt::print(stderr, "note: {}\n", notes.back());
    fmt::print("{} -> {}: {} atoms in {} bodies ({} fixed), {} moved\n", o.input, o.output,
               table.x.size(), bodies, fixed_bodies, moved);
    fmt::print("clashing pairs before {} (in {} bodies), after {} (in {} bodies); {} iterations, {:.2f} s{}\n",
               before.clash_pairs, before.bodies_in_clash, after.clash_pairs, after.bodies_in_clash,
               run.iterations, run.seconds, run.converged ? "" : " (iteration cap reached)");
    if (bodies > 0 && moved > 0)
        fmt::print("largest atom shift {:.3f} Å ({}); median body displacement {:.3f} Å, max rotation {:.2f} degrees\n",
                   shift[order[0]], label(order[0]), median(displacement),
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
    app->add_option("input", o->input, "PDB or mmCIF file (.gz ok)")->required();
    app->add_option("-o,--output", o->output, "Output file; format from the extension (.cif, .mmcif, .pdb, .ent; .gz ok)")->required();
    app->add_option("--fixed", o->fixed, "Chains or residues that never move: A, A/12, A/10-20, comma-separated");
    app->add_option("--leeway", o->leeway, "Å a body may move before its anchor spring pulls it back")
        ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
    app->add_option("--leeway-angle", o->leeway_angle, "Degrees a body may turn before its spring turns it back")
        ->capture_default_str()->check(CLI::Range(0.0, 180.0));
    add_clash_rule_options(app, o->rule);
    app->add_option("--report", o->report, "Write a JSON report");
    app->add_option("--max-iterations", o->max_iterations, "Iteration cap")->capture_default_str()
        ->check(CLI::Range(0, 100000000));
    app->add_option("--seed", o->seed, "Random seed (recorded; the resolve pass itself draws no random numbers)")
        ->capture_default_str();
    app->add_option("--threads", o->threads, "Threads [default: all cores]")->check(CLI::Range(1, 1024));
    app->add_option("--top", o->top, "Bodies listed as the largest moves in the report")->capture_default_str();
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("-q,--quiet", o->quiet, "No progress output");
    return {app, [o] { return run_resolve(*o); }};
}

} // namespace declash::cli
