// declash vesicle: build a lipid-bilayer vesicle from real conformers, resolve its clashes,
// write mmCIF and a JSON report.
#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <omp.h>

#include "cli_common.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/builders/lipid_mix.hpp"
#include "declash/builders/vesicle_water.hpp"
#include "declash/engine/preset.hpp"
#include "declash/engine/solver.hpp"
#include "declash/io/output_files.hpp"
#include "declash/runs/distributed_solver.hpp"
#include "declash/runs/runs.hpp"
#include "declash/builders/vesicle.hpp"

namespace declash::cli {

namespace {

struct VesicleOptions {
    VesicleJob job; // lipids, size, solver choices (job.settings is settled from them)
    std::string save_preset;
    std::string output = "vesicle.cif";
    std::string report;
    std::string backend = "cpu";
    std::string placement = "spiral"; // --placement, checked by CLI11, parsed into job.placement
    bool overwrite = false, force = false, quiet = false, profile = false, plan_only = false;
};


int run_vesicle(VesicleOptions& o) {
    parse_enum_name(sphere_points_names, o.placement, o.job.placement);
    const auto t0 = std::chrono::steady_clock::now();
    auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    VesicleJob& job = o.job;
    // Under mpirun every process runs this job on its share of the molecules (runs/
    // distributed_solver.hpp); process 0 alone prints and writes.
    const Processes& processes = declash::processes();
    if (processes.distributed()) {
        if (o.backend != "cpu") throw std::invalid_argument("mpirun: the processes run the cpu backend only");
        if (processes.rank != 0) o.quiet = true;
    }
    // Settings: defaults, then the preset, then explicit options.
    std::vector<std::string> backend_notes;
    job.settings = backend_settings(o.backend, settle_solver_settings(job.solver), &backend_notes);
    const SolverSettings& settings = job.settings;

    // Refuse unusable or clashing output paths before any long work.
    if (!o.plan_only) check_output_path(o.output, o.overwrite); // the one output that is not optional: "" is refused
    check_distinct_outputs({o.plan_only ? "" : o.output, o.plan_only ? "" : o.report, o.save_preset},
                           o.overwrite);
    OutputBatch files(o.overwrite, WriteSettings{settings.threads}); // published together at the end
    if (!job.water.water_file.empty() && job.water.thickness <= 0) throw std::invalid_argument("--water-file needs --water THICKNESS");
    if (job.water.thickness > 0 && o.backend != "cpu")
        throw std::invalid_argument("--water needs --backend cpu (the GPU backend has no periodic boxes or fixed molecules)");
    if (job.water.thickness > 0) check_vesicle_water_request(job.water); // the water file is read now, not after the lipids rest
    if (!job.proteins.empty() && o.backend != "cpu")
        throw std::invalid_argument("--protein needs --backend cpu (the GPU backend cannot keep a protein's orientation)");

    VesicleSetup setup = plan_vesicle_job(job);
    for (const std::string& n : setup.notes) fmt::print(stderr, "note: {}\n", n);
    for (const std::string& n : backend_notes) fmt::print(stderr, "note: {}\n", n);
    const std::vector<LipidSpeciesSpec>& specs = setup.specs;
    const std::vector<LipidSpecies>& species = setup.species;
    const VesiclePlan plan = setup.plan;
    const double memory_needed = double(plan.expected_atoms) * vesicle_run_bytes_per_atom;
    const uint64_t memory = physical_memory_bytes();
    if (!o.quiet) {
        for (size_t s = 0; s < species.size(); ++s)
            fmt::print(stderr, "vesicle: {} conformers of {} from {} ({:.4g} of each leaflet: "
                               "{} outer, {} inner)\n",
                       species[s].conformers.size(), species[s].name, specs[s].selection.path,
                       species[s].fraction, plan.outer_by_species[s], plan.inner_by_species[s]);
        fmt::print(stderr,
                   "  mid-plane radius {:.1f} Å, {} outer + {} inner lipids (~{} atoms, ~{:.2g} GB "
                   "of memory), {:.1f} Å² per lipid\n",
                   plan.radius, plan.outer, plan.inner, plan.expected_atoms, memory_needed / 1e9, job.apl);
        for (const VesicleProtein& p : setup.proteins.proteins)
            fmt::print(stderr, "  proteins: {} x {} ({} atoms, {:.1f} Å from its axis), across the bilayer along the local normal; "
                               "the lipids in their footprints are removed\n",
                       p.copies.size(), p.spec.path, p.read.file.x.size(), p.read.lateral_radius);
    }
    if (memory_needed > double(memory) && memory > 0 && !o.plan_only) {
        const std::string problem = fmt::format(
            "the vesicle needs about {:.1f} GB of memory ({:.0f} B per atom) and this machine has {:.1f} GB",
            memory_needed / 1e9, vesicle_run_bytes_per_atom, double(memory) / 1e9);
        if (!o.force) {
            fmt::print(stderr, "declash: error: {}; use --force to build it anyway\n", problem);
            return exit_error;
        }
        fmt::print(stderr, "warning: {} (--force given: building it anyway)\n", problem);
    }
    if (!plan.fits) {
        if (!o.force) {
            fmt::print(stderr, "declash: error: {}; use --force to build it anyway\n", plan.problem);
            return exit_error;
        }
        fmt::print(stderr, "warning: {} (--force given: building it anyway)\n", plan.problem);
    }
    const bool writes = processes.rank == 0; // under mpirun process 0 alone writes
    if (!o.save_preset.empty() && writes) files.add_text(o.save_preset, preset_to_json(settings));
    if (o.plan_only) {
        files.publish();
        return exit_ok;
    }

    // The GPU's headless context lives until the run is done (exit 2 when there is none).
    const std::shared_ptr<void> backend = open_backend(o.backend, o.quiet);
    if (o.backend != "cpu")
        job.make_solver = [&](Scene& scene, const SolverSettings& s) {
            return make_step_solver(o.backend, scene, s);
        };
    if (processes.distributed())
        job.make_solver = make_distributed_solver;
    Progress progress(o.quiet);
    size_t molecules = 0; // of the built scene, for the progress line
    VesicleRun run = run_vesicle_job(
        std::move(setup), job,
        [&](const Scene& scene, const StepSolver& solver) {
            molecules = scene.molecules.size();
            if (!o.quiet)
                fmt::print(stderr, "resolving {} atoms in {} molecules ({} model, {}{})\n",
                           scene.atom_count(), scene.molecules.size(),
                           to_string(settings.force_model),
                           std::string(solver.backend()) == "gpu"
                               ? std::string("gpu backend")
                               : fmt::format("{} threads", solver.threads()),
                           processes.distributed() ? fmt::format(" in each of {} processes", processes.count) : "");
        },
        [&](const StepStatus& s, double sec) { progress.update(s, sec, molecules); });
    progress.finish();
    const Scene& scene = run.scene;
    const RunResult& result = run.result;
    const ClashReport& check = run.check;
    const double solve_seconds = result.seconds;
    // The file holds exactly the coordinates just verified.
    const double before_write = elapsed();
    // Under mpirun every process writes its share of the rows (add_scene_mmcif_together).
    add_scene_mmcif_together(files, o.output, scene, run.title, run.x.data(), run.y.data(), run.z.data(),
                             run.bonds.empty() ? nullptr : &run.bonds, run.residues.empty() ? nullptr : &run.residues);
    const double write_seconds = elapsed() - before_write;
    const double divisor = std::max<uint32_t>(1, result.iterations);

    nlohmann::json report = run.report;
    report["write_seconds"] = write_seconds; // formatting and writing the structure file
    report["total_seconds"] = elapsed();
    report["output"] = o.output;
    if (!o.report.empty() && writes) files.add_text(o.report, report.dump(2) + "\n");
    files.publish();

    if (!o.quiet) {
        fmt::print(stderr,
                   "{} after {} iterations in {:.2f} s: {} clashing pairs (< {:.2f} Å), "
                   "min distance {}, {} molecules out of place\n",
                   result.converged ? "converged" : "NOT converged", result.iterations,
                   solve_seconds, check.clash_pairs, settings.contact_distance,
                   check.has_min_distance ? fmt::format("{:.3f} Å", check.min_distance)
                                          : std::string("> 3 Å"),
                   result.final_status.out_of_place);
        if (o.profile) {
            fmt::print(stderr, "mean stage times per iteration:\n{}",
                       profile_table(result.total, divisor));
            const IterationLog::QuietSteps& q = run.quiet_steps;
            fmt::print(stderr, "steps with at most 1 % of the molecules colliding: {} active-set steps, median {:.3f} ms; "
                               "{} full steps, median {:.3f} ms{}\n",
                       q.active_set_steps, q.active_set_median_ms, q.full_steps, q.full_median_ms,
                       q.active_set_steps > 0 && q.full_steps > 0
                           ? fmt::format(" (an active-set step costs {:.1f} % of a full one)",
                                         100.0 * q.active_set_median_ms / q.full_median_ms)
                           : std::string());
        }
        fmt::print(stderr, "wrote {}{} ({:.1f} s in all)\n", o.output,
                   o.report.empty() ? "" : " and " + o.report, elapsed());
    }
    if (!o.quiet)
        for (const VesicleProtein& p : run.proteins.proteins)
            for (size_t k = 0; k < p.copies.size(); ++k)
                fmt::print(stderr, "{} copy {}: displaced {} lipids\n", p.spec.path, k + 1, p.copies[k].displaced);
    if (!o.quiet && run.has_water)
        fmt::print(stderr, "water: {} in the lumen (r < {:.1f} Å) and {} outside (r > {:.1f} Å), {} Na+ and {} Cl-, in a {:.1f} Å periodic box; "
                           "resolved with the lipids fixed in {} iterations ({})\n",
                   run.water.lumen_waters, run.water.lumen_radius, run.water.outer_waters, run.water.shell_radius, run.water.sodium,
                   run.water.chloride, run.water.box, run.water_result.iterations,
                   run.water_result.converged ? "converged" : "NOT converged");
    if (!o.quiet && run.has_water)
        for (const std::string& n : run.water.notes) fmt::print(stderr, "note: {}\n", n);
    return run.converged && check.clash_pairs == 0 ? exit_ok : exit_not_clean;
}

} // namespace

Subcommand add_vesicle_command(CLI::App& parent) {
    CLI::App* app = parent.add_subcommand(
        "vesicle", "Build a lipid-bilayer vesicle, resolve its clashes, write mmCIF");
    auto o = std::make_shared<VesicleOptions>();
    app->add_option("--lipid", o->job.lipid,
                    "Lipid species: NAME or FILE[:RESNAME] (PDB/mmCIF, .gz ok; each residue is one "
                    "conformer), or a mix SPECIES:FRACTION,... (e.g. POPC:0.7,DOPC:0.2,POPE:0.1); "
                    "NAME is one of POPC DPPC DOPC POPE DMPC DLPC DLPE (Debian python3-simtk) "
                    "[default: POPC.pdb:POP]");
    app->add_option("--head", o->job.head_atom, "Head atom name for the up axis [default: P]");
    auto* radius = app->add_option("--radius", o->job.radius, "Mid-plane radius (Å)")
                       ->check(CLI::Range(1.0, 1e5));
    auto* lipids = app->add_option("--lipids", o->job.lipids, "Total number of lipids")
                       ->check(CLI::Range(uint64_t(1), uint64_t(50'000'000)));
    auto* atoms = app->add_option("--atoms", o->job.atoms,
                                  "Approximate total number of atoms [default: 1000000]")
                      ->check(CLI::Range(uint64_t(1), uint64_t(4'000'000'000)));
    lipids->excludes(atoms);
    (void)radius;
    app->add_option("--apl", o->job.apl, "Area per lipid (Å²)")->capture_default_str()
        ->check(CLI::Range(10.0, 1000.0));
    app->add_option("--placement", o->placement,
                    "How each leaflet's lipids are laid on its sphere: spiral (a golden-angle spiral, "
                    "turned at random: even density at every scale) or random (the thesis's Alg. 4.2 "
                    "samples, spread; starts with denser patches, so the solve takes longer) "
                    "[default: spiral]")
        ->check(CLI::IsMember({"spiral", "random"}));
    app->add_option("--conformer-share", o->job.conformer_share,
                    "Share of each species' conformers the lipids start as, by shape: the outer "
                    "leaflet the widest-headed, the inner the narrowest (1 = any conformer; pose "
                    "trials may later pick any)")
        ->capture_default_str()->check(CLI::Range(0.01, 1.0));
    app->add_option("--seed", o->job.solver.seed, "Random seed [default: preset's, 1]");
    app->add_option("--threads", o->job.solver.threads, "Threads [default: all cores]")
        ->check(CLI::Range(1, 1024));
    app->add_option("--preset", o->job.solver.preset, "Load solver settings from a preset JSON file")
        ->check(CLI::ExistingFile);
    app->add_option("--save-preset", o->save_preset, "Write the settings used as a preset JSON file");
    app->add_option("--max-iterations", o->job.solver.max_iterations, "Iteration cap [default: preset's, 10000]")
        ->check(CLI::Range(int64_t(0), int64_t(100'000'000)));
    app->add_option("--model", o->job.solver.model, "Force model: overlap (default) or thesis")
        ->check(CLI::IsMember({"overlap", "thesis"}));
    app->add_option("--contact-distance", o->job.solver.contact_distance,
                    "Atoms of different molecules closer than this collide (Å) [default: 2.0]")
        ->check(CLI::Range(0.1, 20.0));
    app->add_option("--water", o->job.water.thickness,
                    "Fill the lumen and a shell this thick outside (Å beyond the farthest lipid atom) with water, "
                    "in a cubic periodic box [default: 0, no water]")
        ->check(CLI::Range(3.0, 1000.0));
    app->add_option("--salt", o->job.water.salt, "NaCl in the water (mol/L)")->capture_default_str()->check(CLI::Range(0.0, 5.0));
    app->add_option("--water-file", o->job.water.water_file,
                    "An equilibrated water box to tile (PDB with CRYST1) [default: OpenMM's tip3p.pdb]");
    app->add_option("--protein", o->job.proteins,
                    "FILE[:COUNT]: COUNT copies (default 1) of a PDB membrane protein across the bilayer, z along the "
                    "membrane normal and its z = 0 at the mid-plane (OPM/PPM orientation, as bilayer --protein), "
                    "spread over the vesicle; the lipids in their footprints are removed; repeatable");
    app->add_flag("--bonds", o->job.lipid_bonds,
                  "Write each lipid's bonds in the mmCIF (_struct_conn), so OpenMM builds a System from the file "
                  "(gemmi then reads a solvated vesicle very slowly)");
    app->add_option("-o,--output", o->output, "Output mmCIF file")->capture_default_str();
    app->add_option("--report", o->report, "Write a JSON report");
    add_backend_option(app, o->backend);
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("--force", o->force, "Build even when the lipids do not fit the shells, or the run needs more memory than the machine has");
    app->add_flag("-q,--quiet", o->quiet, "No progress or summary on stderr");
    app->add_flag("--profile", o->profile, "Print the mean time of each stage per iteration, and what a quiet step (at most 1 % of the molecules colliding) costs on the active set against a full step");
    app->add_flag("--plan-only", o->plan_only,
                  "Print the vesicle plan (and write --save-preset), build nothing");
    return {app, [o] { return run_vesicle(*o); }};
}

} // namespace declash::cli
