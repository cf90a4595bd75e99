// declash vesicle as a library call (runs.hpp): species and plan, then build, resolve, the
// independent re-check of the final coordinates and the report. Printing and files stay in
// apps/declash/cmd_vesicle.cpp.
#include <omp.h>

#include <cstdio>
#include <stdexcept>

#include <fmt/format.h>

#include "declash/builders/solution.hpp"
#include "declash/engine/preset.hpp"
#include "declash/engine/simd.hpp"
#include "declash/runs/distributed_solver.hpp"
#include "declash/runs/runs.hpp"

namespace declash {

SolverSettings settle_solver_settings(const SolverChoices& c) {
    SolverSettings settings;
    if (!c.preset.empty()) settings = load_preset(c.preset);
    if (c.seed) settings.seed = *c.seed;
    if (c.threads) settings.threads = *c.threads;
    if (c.max_iterations) settings.max_iterations = *c.max_iterations;
    if (!c.model.empty() && !parse_force_model(c.model, settings.force_model))
        throw std::invalid_argument("model must be 'overlap' or 'thesis'");
    if (c.contact_distance) settings.contact_distance = float(*c.contact_distance);
    validate(settings);
    return settings;
}

VesicleSetup plan_vesicle_job(const VesicleJob& job) {
    VesicleSetup setup;
    if (job.lipid.empty()) {
        LipidSpeciesSpec popc;
        popc.selection.path = default_lipid_file;
        popc.selection.residue_name = default_lipid_residue;
        popc.label = default_lipid_residue;
        setup.specs.push_back(popc);
    } else {
        setup.specs = parse_lipid_mix(job.lipid, &setup.notes);
    }
    setup.species = read_lipid_mix(setup.specs, job.head_atom, job.settings.contact_distance / 2.0f,
                                   &setup.notes);
    VesicleRequest request;
    request.radius = job.radius;
    request.lipids = job.lipids;
    request.atoms = job.atoms;
    if (job.radius == 0 && job.lipids == 0 && job.atoms == 0) request.atoms = default_vesicle_atoms;
    request.area_per_lipid = job.apl;
    request.leaflet_gap = job.settings.contact_distance;
    request.points = job.placement;
    request.conformer_share = job.conformer_share;
    setup.plan = plan_vesicle(setup.species, request);
    if (!job.proteins.empty())
        setup.proteins = plan_vesicle_proteins(job.proteins, setup.plan.radius, job.settings.contact_distance, job.settings.seed);
    return setup;
}

std::string vesicle_title(const Scene& scene, double radius, size_t protein_copies) {
    size_t lipids = 0;
    for (const Molecule& m : scene.molecules) lipids += m.leaflet != Leaflet::none;
    const size_t others = scene.molecules.size() - lipids; // protein copies (one body each), water, ions
    const size_t solvent = others > protein_copies ? others - protein_copies : 0;
    std::string title = "declash vesicle: " + std::to_string(lipids) + " lipids";
    if (protein_copies > 0) title += ", " + std::to_string(protein_copies) + " proteins";
    if (solvent > 0) title += ", " + std::to_string(solvent) + " waters and ions";
    char tail[64];
    std::snprintf(tail, sizeof tail, ", mid-plane radius %.1f A", radius);
    return title + tail;
}

VesicleRun run_vesicle_job(VesicleSetup setup, const VesicleJob& job,
                           const std::function<void(const Scene&, const StepSolver&)>& started,
                           const ProgressCallback& progress) {
    const SolverSettings& settings = job.settings;
    const VesiclePlan& plan = setup.plan;
    VesicleRun out;
    nlohmann::json species_report = nlohmann::json::array();
    for (size_t s = 0; s < setup.species.size(); ++s)
        species_report.push_back({{"name", setup.species[s].name},
                                  {"source", setup.specs[s].selection.path},
                                  {"residue_in_file", setup.species[s].conformers.front().name},
                                  {"fraction", setup.species[s].fraction},
                                  {"conformers", setup.species[s].conformers.size()},
                                  {"outer_lipids", plan.outer_by_species[s]},
                                  {"inner_lipids", plan.inner_by_species[s]}});
    out.scene = build_vesicle(std::move(setup.species), plan, settings.seed,
                              settings.threads > 0 ? settings.threads : omp_get_max_threads());
    Scene& scene = out.scene;
    const size_t lipid_types = scene.types.size(); // the conformers (proteins, water come after)
    nlohmann::json protein_report = nlohmann::json::array();
    if (!setup.proteins.proteins.empty()) {
        const float radius = scene.types.front().atoms.front().radius;
        VesicleProteinTypes types = insert_vesicle_proteins(scene, setup.proteins, job.apl, radius, settings.contact_distance);
        out.residues = std::move(types.residues);
        out.bonds = std::move(types.bonds);
        for (const VesicleProtein& p : setup.proteins.proteins) {
            nlohmann::json copies = nlohmann::json::array();
            nlohmann::json displaced = nlohmann::json::array();
            for (const VesicleProteinCopy& c : p.copies) {
                displaced.push_back(c.displaced);
                copies.push_back({{"normal", {c.normal.x, c.normal.y, c.normal.z}},
                                  {"spin_degrees", double(c.spin) * 180.0 / pi},
                                  {"lipids_displaced", c.displaced}});
            }
            protein_report.push_back({{"name", p.spec.path},
                                      {"atoms", p.read.file.x.size()},
                                      {"copies", p.copies.size()},
                                      {"lipids_displaced", displaced},
                                      {"placed", copies}});
        }
        out.proteins = std::move(setup.proteins);
    }
    // The lipids' bonds for the mmCIF's _struct_conn (OpenMM builds no bonds for a lipid from
    // its name); the proteins' types keep theirs.
    if (job.lipid_bonds) {
        auto lipid_bonds = lipid_type_bonds(scene, lipid_types);
        out.bonds.resize(scene.types.size());
        for (size_t t = 0; t < lipid_bonds.size(); ++t) out.bonds[t] = std::move(lipid_bonds[t]);
    }
    std::unique_ptr<StepSolver> made = job.make_solver ? job.make_solver(scene, settings)
                                                       : std::make_unique<Solver>(scene, settings);
    StepSolver& solver = *made;
    out.threads = solver.threads();
    if (started) started(scene, solver);
    out.result = run_until_rest(solver, out.iteration_log.recorder(solver, progress));
    out.iteration_log.finish(solver, out.result);
    out.quiet_steps = out.iteration_log.quiet_steps(scene.atom_count(), scene.molecules.size()); // before the water
    const RunResult& result = out.result;
    out.converged = result.converged;
    StepSolver* last = &solver;
    std::unique_ptr<StepSolver> water_solver;
    if (job.water.thickness > 0) {
        // The lipids rest (run_until_rest left their poses in the scene): water and ions around
        // and inside them, resolved with the lipids fixed.
        bool builtin = job.lipid.empty(); // Debian's POPC patch, or every species named by its built-in name
        if (!builtin) {
            builtin = true;
            for (const LipidSpeciesSpec& s : setup.specs) builtin = builtin && s.builtin;
        }
        const float radius = scene.types.front().atoms.front().radius;
        // The proteins' net charge, for the counter-ions.
        VesicleWaterRequest water = job.water;
        std::vector<std::string> charge_notes;
        for (const VesicleProtein& p : out.proteins.proteins) {
            std::string note;
            water.net_charge += protein_net_charge(p.read.file, p.spec.path, note) * double(p.copies.size());
            charge_notes.push_back(fmt::format("{} (x {} copies)", note, p.copies.size()));
        }
        out.water = add_vesicle_water(scene, water, radius, settings.contact_distance, builtin, settings.seed);
        out.water.notes.insert(out.water.notes.begin(), charge_notes.begin(), charge_notes.end());
        out.has_water = true;
        made.reset();
        water_solver = job.make_solver ? job.make_solver(scene, settings) : std::make_unique<Solver>(scene, settings);
        out.water_result = run_until_rest(*water_solver, progress);
        out.converged = out.converged && out.water_result.converged;
        last = water_solver.get();
    }

    // What the report needs of the last solver; then every solver is released before the
    // check, whose own grid is as large as the solver's (its dense cells over a hollow shell:
    // at 137M atoms both together passed 24 GB).
    out.x = last->world_x();
    out.y = last->world_y();
    out.z = last->world_z();
    const std::vector<uint32_t> body = last->atom_body();
    const std::string backend = last->backend();
    const SolverSettings settings_run = last->settings();
    out.report["processes"] = exchange_report(*last); // every process takes part (a gather)
    if (const Solver* cpu = dynamic_cast<const Solver*>(last))
        out.report["solver_bytes_per_atom"] = double(cpu->memory_bytes()) / double(std::max<size_t>(1, scene.atom_count()));
    last = nullptr;
    made.reset();
    water_solver.reset();

    // Independent verification of the final coordinates (a separate pass from the solver's), at
    // the minimum image when the water made the box periodic.
    ClashCriterion criterion;
    criterion.distance = settings.contact_distance;
    criterion.periodic = scene.periodic.enabled() ? &scene.periodic : nullptr;
    out.check = find_clashes(out.x.data(), out.y.data(), out.z.data(), body.data(), out.x.size(),
                             criterion, 0, out.threads);
    size_t protein_copies = 0;
    for (const VesicleProtein& p : out.proteins.proteins) protein_copies += p.copies.size();
    out.title = vesicle_title(scene, plan.radius, protein_copies);
    const double divisor = std::max<uint32_t>(1, result.iterations);
    const ClashReport& check = out.check;

    nlohmann::json& report = out.report;
    report["atoms"] = scene.atom_count();
    report["molecules"] = scene.molecules.size();
    report["iterations"] = result.iterations;
    report["seconds"] = result.seconds;
    report["converged"] = out.converged;
    report["clashes_remaining"] = check.clash_pairs;
    report["min_distance"] = check.has_min_distance ? nlohmann::json(check.min_distance)
                                                    : nlohmann::json(nullptr);
    report["colliding_molecules"] = result.final_status.colliding_molecules;
    report["molecules_out_of_place"] = result.final_status.out_of_place;
    report["threads"] = out.threads;
    report["backend"] = backend;
    report["simd"] = to_string(simd_path()); // the kernels' SIMD path (engine/simd.hpp)
    report["stage_ms"] = profile_json(result.total, divisor);
    report["stage_ms_total"] = profile_json(result.total, 1.0);
    report["contact_distance"] = settings.contact_distance;
    report["force_model"] = to_string(settings.force_model);
    report["seed"] = settings.seed;
    report["vesicle"] = {{"radius", plan.radius},
                         {"outer_lipids", plan.outer},
                         {"inner_lipids", plan.inner},
                         {"area_per_lipid", job.apl},
                         {"placement", enum_name(sphere_points_names, plan.points)},
                         {"conformer_share", plan.conformer_share},
                         {"conformers", scene.types.size() - out.proteins.proteins.size()}, // (not the protein types)
                         {"species", species_report}};
    report["settings"] = nlohmann::json::parse(preset_to_json(settings_run)); // as run
    if (!out.proteins.proteins.empty()) report["proteins"] = protein_report;
    report["iteration_log"] = out.iteration_log.json();
    report["quiet_steps"] = IterationLog::quiet_json(out.quiet_steps);
    if (out.has_water) {
        const VesicleWater& w = out.water;
        report["water"] = {{"box", w.box},
                           {"lumen_radius", w.lumen_radius},
                           {"shell_radius", w.shell_radius},
                           {"lumen_waters", w.lumen_waters},
                           {"outer_waters", w.outer_waters},
                           {"sodium", w.sodium},
                           {"chloride", w.chloride},
                           {"left_out_near_lipids", w.near_lipids},
                           {"left_out_at_seams", w.near_copies},
                           {"box_density", w.box_density},
                           {"water_file", job.water.water_file.empty() ? std::string(default_water_box) : job.water.water_file},
                           {"salt", job.water.salt},
                           {"iterations", out.water_result.iterations},
                           {"seconds", out.water_result.seconds},
                           {"converged", out.water_result.converged},
                           {"colliding_molecules", out.water_result.final_status.colliding_molecules},
                           {"molecules_out_of_place", out.water_result.final_status.out_of_place},
                           {"notes", w.notes}};
    }
    report["jams"] = jams_json(result.final_status);
    return out;
}

} // namespace declash
