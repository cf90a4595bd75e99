// declash resolve as a library call (runs.hpp): bodies and anchors from the structure, the
// solver with anchor springs, the motions applied to the structure, the clash counts before and
// after, and the report. Printing and files stay in apps/declash/cmd_resolve.cpp.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "declash/engine/preset.hpp"
#include "declash/engine/simd.hpp"
#include "declash/runs/greedy_removal.hpp"
#include "declash/runs/runs.hpp"
#include "declash/engine/springs.hpp"

namespace declash {

namespace {

// Written coordinates are rounded to 0.001 Å, which moves a pair's distance by up to
// 2 * sqrt(3) * 0.0005 = 0.0018 Å: the solver resolves with this much extra clearance so that
// the rounded file is clash-free by the user's criterion.
constexpr double rounding_margin = 0.002; // Å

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


// --remove-unresolved: removes bodies that still clash (greedy_removal over every clashing pair
// of the written coordinates; pairs of two fixed bodies cannot be helped and are left), then
// counts the clashes again on the atoms kept (pair indices mapped back to table atoms).
void remove_unresolved_bodies(ResolveRun& out, EditableStructure& structure, const ResolveJob& o,
                              const std::vector<double>& ox, const std::vector<double>& oy, const std::vector<double>& oz) {
    const AssemblyScene& assembly = out.assembly;
    const AtomTable& table = structure.table();
    const size_t bodies = assembly.scene.molecules.size();
    const ClashCriterion criterion = out.rule.criterion();
    std::vector<float> fx, fy, fz;
    shifted_coordinates(assembly, ox, oy, oz, fx, fy, fz);
    const ClashReport all = find_clashes(fx.data(), fy.data(), fz.data(), assembly.body_of_atom.data(), fx.size(),
                                         criterion, out.after.clash_pairs, o.threads);
    std::vector<uint32_t> score(bodies, 0);
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    for (const ClashPair& p : all.closest) {
        const uint32_t a = assembly.body_of_atom[p.atom_a], b = assembly.body_of_atom[p.atom_b];
        if (assembly.fixed[a] && assembly.fixed[b]) continue;
        pairs.emplace_back(a, b);
        ++score[a];
        ++score[b];
    }
    const std::vector<uint8_t> gone = greedy_removal(std::move(score), pairs, assembly.fixed);
    for (size_t b = 0; b < bodies; ++b)
        if (gone[b]) out.removed.push_back(b);
    if (out.removed.empty()) return;
    std::vector<uint8_t> gone_residue(table.residues.size(), 0);
    for (size_t r = 0; r < gone_residue.size(); ++r) gone_residue[r] = gone[assembly.body_of_residue[r]];
    structure.remove_residues(gone_residue);
    // The clash count of the atoms written.
    std::vector<uint32_t> kept;
    for (uint32_t i = 0; i < fx.size(); ++i)
        if (!gone[assembly.body_of_atom[i]]) kept.push_back(i);
    out.removed_atoms = fx.size() - kept.size();
    std::vector<float> kx, ky, kz, kr;
    std::vector<uint32_t> kb;
    for (uint32_t i : kept) {
        kx.push_back(fx[i]); ky.push_back(fy[i]); kz.push_back(fz[i]);
        kb.push_back(assembly.body_of_atom[i]);
        if (criterion.radius) kr.push_back(criterion.radius[i]);
    }
    ClashCriterion c = criterion;
    if (criterion.radius) c.radius = kr.data();
    out.after = find_clashes(kx.data(), ky.data(), kz.data(), kb.data(), kx.size(), c, std::max<size_t>(o.top, 1), o.threads);
    for (ClashPair& p : out.after.closest) {
        p.atom_a = kept[p.atom_a];
        p.atom_b = kept[p.atom_b];
    }
    out.notes.push_back("--remove-unresolved: removed " + std::to_string(out.removed.size()) + " " + out.rule.bodies() +
                        " (" + std::to_string(out.removed_atoms) + " atoms) that still clashed; the report lists them");
}

} // namespace

ResolveRun run_resolve_job(EditableStructure& structure, const ResolveJob& o,
                           const std::function<void(const ResolveRun&)>& prepared,
                           const ProgressCallback& progress) {
    ResolveRun out;
    const AtomTable& table = structure.table();
    out.rule = make_clash_rule(o.rule, table.element, 20.0);
    const ClashRule& rule = out.rule;
    const RadiusMode mode = rule.mode;
    const RigidUnit unit = rule.unit;
    const bool vdw = mode == RadiusMode::vdw;
    const double tolerance = rule.tolerance;
    std::vector<std::string>& notes = out.notes;
    notes = table.notes;
    const std::vector<uint8_t> fixed_residues =
        o.fixed.empty() ? std::vector<uint8_t>{} : select_residues(table.residues, o.fixed);
    out.assembly = build_assembly_scene(table, structure.x().data(), structure.y().data(),
                                        structure.z().data(), unit, fixed_residues);
    AssemblyScene& assembly = out.assembly;
    const size_t bodies = assembly.scene.molecules.size();
    const size_t fixed_bodies = size_t(std::count(assembly.fixed.begin(), assembly.fixed.end(), 1));
    out.fixed_bodies = fixed_bodies;
    if (fixed_bodies == bodies) notes.push_back("every body is fixed: nothing can move");
    if (!fixed_residues.empty()) {
        size_t widened = 0; // fixed bodies with residues the selection did not name
        for (size_t r = 0; r < fixed_residues.size(); ++r)
            widened += !fixed_residues[r] && assembly.fixed[assembly.body_of_residue[r]];
        if (widened > 0)
            notes.push_back("--fixed fixes whole bodies: " + std::to_string(widened) +
                            " residues not named are fixed with the " + rule.bodies() +
                            " they belong to");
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
    out.before = count_clashes(structure.x(), structure.y(), structure.z(), 1);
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
            notes.push_back(
                std::to_string(b.clash_pairs) +
                " pairs of atoms of different bodies are closer than 0.6 x their van der Waals "
                "radii: covalent bonds between bodies" +
                (unit == RigidUnit::residue ? " (use --rigid chain for polymers)" : "") +
                ", or bodies deep inside each other; they count as clashes and will be pulled apart");
    }
    if (prepared) prepared(out);

    SolverSettings& s = out.settings;
    s.force_model = ForceModel::overlap;
    s.radii.mode = mode;
    s.radii.scale = float(o.rule.radius_scale);
    s.radii.tolerance = float(tolerance - rounding_margin);
    s.contact_distance = float(vdw ? SolverSettings{}.contact_distance : tolerance + rounding_margin);
    s.leeway_position = float(o.leeway);
    s.leeway_angle = float(o.leeway_angle);
    s.max_iterations = o.max_iterations;
    s.seed = o.seed;
    s.threads = o.threads;
    s.overlap.trial_interval = 0; // bodies are all different: no conformers to swap
    Solver solver(assembly.scene, s);
    out.threads = solver.threads();
    out.run = run_until_rest(solver, out.iteration_log.recorder(solver, progress));
    out.iteration_log.finish(solver, out.run);
    const RunResult& run = out.run;

    const std::vector<RigidMotion> motions = body_motions(assembly);
    structure.apply_motions(assembly.body_of_residue, motions);
    std::vector<double> ox, oy, oz;
    structure.output_coordinates(ox, oy, oz);
    out.after = count_clashes(ox, oy, oz, std::max<size_t>(o.top, 1));
    if (out.after.clash_pairs > 0 && o.remove_unresolved) remove_unresolved_bodies(out, structure, o, ox, oy, oz);

    // Per-body displacement (centroid, Å), rotation (degrees) and largest atom shift (Å).
    std::vector<double>& shift = out.shift;
    std::vector<double>& displacement = out.displacement;
    std::vector<double>& rotation = out.rotation;
    shift.assign(bodies, 0.0);
    displacement.resize(bodies);
    rotation.resize(bodies);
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
    std::vector<size_t>& order = out.order;
    order.resize(bodies);
    for (size_t b = 0; b < bodies; ++b) order[b] = b;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return shift[a] > shift[b]; });
    out.moved_bodies = size_t(std::count_if(motions.begin(), motions.end(), [](const RigidMotion& m) { return !m.identity; }));

    out.clean = out.after.clash_pairs == 0;
    // Clashes between two fixed bodies cannot be resolved: count them apart.
    uint64_t between_fixed = 0;
    if (!out.clean && fixed_bodies >= 2) {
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
            notes.push_back(std::to_string(between_fixed) + " of the remaining clashing pairs are "
                            "between fixed bodies, which never move");
    }
    out.clash_pairs_between_fixed_bodies = between_fixed;

    nlohmann::json& j = out.report;
    j["input"] = o.input;
    j["output"] = o.output;
    j["rigid"] = o.rule.rigid;
    j["radii"] = o.rule.radii;
    j["radius_scale"] = o.rule.radius_scale;
    j["tolerance"] = tolerance;
    j["leeway"] = o.leeway;
    j["leeway_angle"] = o.leeway_angle;
    j["atoms"] = table.x.size();
    j["bodies"] = bodies;
    j["fixed_bodies"] = fixed_bodies;
    j["moved_bodies"] = out.moved_bodies;
    j["clashes_before"] = clash_json(out.before);
    j["clashes_after"] = clash_json(out.after);
    j["clash_free"] = out.clean;
    j["clash_pairs_between_fixed_bodies"] = between_fixed;
    j["converged"] = run.converged;
    j["iterations"] = run.iterations;
    j["seconds"] = run.seconds;
    j["threads"] = out.threads;
    j["simd"] = to_string(simd_path());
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
    nlohmann::json removed = nlohmann::json::array();
    for (size_t b : out.removed) removed.push_back(body_json(b));
    j["remove_unresolved"] = o.remove_unresolved;
    j["removed"] = removed;
    j["removed_atoms"] = out.removed_atoms;
    j["per_body"] = all;
    j["notes"] = notes;
    j["settings"] = nlohmann::json::parse(preset_to_json(s));
    j["iteration_log"] = out.iteration_log.json();
    j["jams"] = jams_json(out.run.final_status);
    return out;
}

} // namespace declash
