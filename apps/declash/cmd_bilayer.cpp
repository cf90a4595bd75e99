// declash bilayer: a planar periodic bilayer (normal along z), optionally with proteins, water
// and ions, resolved clash-free across the periodic boundaries and re-checked on the written
// coordinates. Exit 0: the written file passes every check; 1: it does not (the best try is
// written to OUTPUT_FORCED and the report says what failed); 2: bad input, nothing written.
#include <chrono>
#include <cstdio>
#include <memory>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/runs/runs.hpp"
#include "declash/io/output_files.hpp"
#include "declash/runs/distributed_solver.hpp"

namespace declash::cli {

namespace {

struct BilayerOptions {
    BilayerJob job;        // the request, the output and the solver run's options
    BilayerLayout layout;  // --lipid, --upper, --lower, --size, --protein (parsed into job.request)
    std::string report;
    bool overwrite = false, quiet = false;
};

int run_bilayer_command(BilayerOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    BilayerJob& job = o.job;
    // Under mpirun every process runs the job on its share of the molecules (runs/
    // distributed_solver.hpp); process 0 alone prints and writes, but for the structure itself,
    // which every process writes its share of (add_stream_together).
    const Processes& processes = declash::processes();
    const bool writes = processes.rank == 0;
    if (processes.distributed()) {
        job.solve.make_solver = make_distributed_solver;
        if (!writes) o.quiet = true;
    }
    apply_bilayer_layout(o.layout, job.request);
    const bool gro = job.output.size() > 4 && job.output.compare(job.output.size() - 4, 4, ".gro") == 0;
    check_distinct_outputs({job.output, gro ? bilayer_top_path(job.output, job.top_output) : std::string(), o.report}, o.overwrite);
    auto say = [&](const std::string& line) {
        if (!o.quiet) fmt::print(stderr, "{}\n", line);
    };
    BilayerRun br;
    Progress progress(o.quiet);
    run_bilayer_job(br, job, say, [&](const StepStatus& s, double t) { progress.update(s, t, br.run.pack.scene.molecules.size()); });
    progress.finish();
    const PackRun& r = br.run;
    if (!br.passed) check_output_path(r.target, true);
    if (!br.passed && gro) check_output_path(br.top_target, true);
    const double before_write = elapsed();
    OutputBatch batch(br.passed ? o.overwrite : true, WriteSettings{job.solve.threads});
    const auto bonds = r.format == "mmcif" ? br.bonds_per_type() : std::vector<std::vector<std::pair<uint32_t, uint32_t>>>{};
    if (r.format == "mmcif") add_scene_mmcif_together(batch, r.target, r.pack.scene, r.title, r.fx.data(), r.fy.data(), r.fz.data(), &bonds);
    else if (r.format == "gro") {
        add_stream_together(batch, r.target, [&](TextSink& sink) { br.write_gro(sink, batch.write_settings()); });
        if (writes) batch.add_text(br.top_target, br.top_text());
    } else add_stream_together(batch, r.target, [&](TextSink& sink) { br.write_pdb(sink, batch.write_settings()); });
    if (!o.report.empty() && writes) batch.add_text(o.report, br.report(elapsed() - before_write, elapsed()).dump(2) + "\n");
    batch.publish();
    const BilayerQuality& q = br.quality;
    const BilayerBuild& b = br.build;
    say(fmt::format("area per lipid {:.2f} / {:.2f} Å² (upper / lower), P-P thickness {:.2f} Å, lipid axis cos median {:.3f} / {:.3f}, min {:.3f} / {:.3f}",
                    q.area_per_lipid[0], q.area_per_lipid[1], q.thickness, q.cos_median[0], q.cos_median[1], q.cos_min[0], q.cos_min[1]));
    if (b.patch_cos[0] && b.patch_cos[1])
        say(fmt::format("  the patches' own lipid axes: cos median {:.3f} / {:.3f}, min {:.3f} / {:.3f}", b.patch_cos_median[0],
                        b.patch_cos_median[1], b.patch_cos_min[0], b.patch_cos_min[1]));
    if (b.waters > 0)
        say(fmt::format("water {:.3f} / {:.3f} g/cm³ (upper / lower slab, less the solute volume), bulk {:.3f} / {:.3f} g/cm³; {} water atoms within {:g} Å of the mid-plane",
                        q.water_density[0], q.water_density[1], q.bulk_density[0], q.bulk_density[1], q.water_atoms_in_core, hydrophobic_core));
    for (size_t i = 0; i < b.protein_names.size(); ++i)
        say(fmt::format("{}: displaced {} lipids", b.protein_names[i], b.displaced[i]));
    if (br.passed) {
        if (!r.removed.empty())
            say(fmt::format("note: {} molecules were removed (--remove-unresolved): the report lists them", r.removed.size()));
        say(fmt::format("Success! {} molecules, {} atoms in {} iterations, {:.2f} s; closest pair {:.3f} Å; written {}",
                        r.pack.scene.molecules.size(), r.pack.scene.atom_count(), r.run.run.iterations, elapsed(),
                        r.check.min_distance, r.output));
        return exit_ok;
    }
    if (!writes) return exit_not_clean; // process 0 says why
    const std::string pair_rule = b.radii == "vdw" ? fmt::format("closer than the sum of their radii (--radii vdw, scale {:g})", b.radius_scale)
                                                   : fmt::format("closer than {:g} Å", r.input.tolerance);
    fmt::print(stderr, "declash bilayer: FAILED after {} iterations{}: {} atom pairs {}, {} atoms outside their leeways or slabs, "
                       "{} water atoms in the core\n",
               r.run.run.iterations, r.run.stalled ? " (no progress, stopped early)" : "", r.check.distance_violations,
               pair_rule, r.check.constraint_violations, q.water_atoms_in_core);
    fmt::print(stderr, "The best try is written to {}\n", r.target);
    return exit_not_clean;
}

} // namespace

Subcommand add_bilayer_command(CLI::App& parent) {
    auto o = std::make_shared<BilayerOptions>();
    CLI::App* app = parent.add_subcommand("bilayer", "Build a planar periodic bilayer: lipids, proteins, water and ions, clash-free");
    app->add_option("--lipid", o->layout.lipid, "Lipids of both leaflets: SPECIES[:FRACTION],... (POPC DPPC DOPC POPE DMPC DLPC DLPE or FILE[:RESNAME]) [default: POPC]");
    app->add_option("--upper", o->layout.upper, "Lipids of the upper leaflet (asymmetric bilayers; with --lower)");
    app->add_option("--lower", o->layout.lower, "Lipids of the lower leaflet");
    app->add_option("--size", o->layout.size, "Box edges in the membrane plane: X or XxY (Å)");
    app->add_option("--box", o->job.request.box, "A box that is not whole tiles of the patch: tiles (rounded to whole tiles) or asked (cut from the tiling as asked, from about 200 Å; docs/bilayer.md)")->capture_default_str();
    app->add_option("--lipids", o->job.request.lipids, "Lipids in both leaflets, ceil(N/2) upper and floor(N/2) lower (a square box of N/2 x --apl; instead of --size)");
    app->add_option("--lipids-upper", o->job.request.lipids_upper, "Lipids of the upper leaflet (with --lipids-lower; a square box of their mean x --apl, each leaflet within 2 % of --apl; instead of --size)");
    app->add_option("--lipids-lower", o->job.request.lipids_lower, "Lipids of the lower leaflet (with --lipids-upper)");
    app->add_option("--apl", o->job.request.area_per_lipid, "Area per lipid in each leaflet (Å²), outside proteins")->capture_default_str();
    app->add_option("--water", o->job.request.water, "Water beyond each leaflet's phosphate plane (Å); 0: none")->capture_default_str();
    app->add_option("--salt", o->job.request.salt, "NaCl concentration of the water (mol/L), plus neutralising ions")->capture_default_str();
    app->add_option("--water-file", o->job.request.water_file, "PDB of the water: an equilibrated box (CRYST1, many waters) is tiled over the slab; one molecule is counted into it [default: OpenMM's tip3p.pdb, a box]");
    app->add_option("--protein", o->layout.proteins, "FILE[@X,Y[,Z]][:COUNT]: a PDB protein, z along the membrane normal and its z = 0 at the mid-plane (OPM/PPM orientation); @ its centroid's x, y in the box and a z shift (Å); repeatable");
    app->add_flag("--fixed-protein", o->job.request.fixed_proteins, "Proteins never move (else rigid bodies that keep their orientation)");
    app->add_option("--tolerance", o->job.request.tolerance, "Minimum distance between atoms of different molecules (Å; --radii vdw: the least, that of two hydrogens)")->capture_default_str();
    add_radii_options(app, o->job.request.radii, o->job.request.radius_scale,
                      "uniform (every pair keeps --tolerance) or vdw (a pair keeps the sum of its radii, at least --tolerance; "
                      "radii: hydrogens --hydrogen-radius, other atoms --radius-scale x van der Waals radius, Bondi)");
    app->add_option("--hydrogen-radius", o->job.request.hydrogen_radius, "The hydrogens' radius (Å, --radii vdw)")
        ->capture_default_str();
    app->add_option("--leeway", o->job.request.leeway, "How far a lipid's centroid may leave its height in the leaflet (Å)")->capture_default_str();
    app->add_option("--leeway-angle", o->job.request.leeway_angle, "How far a lipid's axis may tilt from the normal (degrees)")->capture_default_str();
    app->add_option("--gap", o->job.request.leaflet_gap, "Gap between the leaflets' mean chain ends (Å)")->capture_default_str();
    app->add_option("--head", o->job.request.head_atom, "Head atom name of the lipids [default: P]");
    app->add_option("--seed", o->job.request.seed, "Random seed")->capture_default_str();
    app->add_option("-o,--output", o->job.output, "Output: .pdb (CRYST1, CONECT), .cif (_cell, _struct_conn; .gz compresses either) or .gro (GROMACS, with a .top for charmm27)")->capture_default_str();
    app->add_option("--top", o->job.top_output, "With -o OUT.gro: the GROMACS topology's path [default: OUT.top]");
    app->add_option("--gromacs-top", o->job.gromacs_dir, "With -o OUT.gro: GROMACS's top directory holding charmm27.ff [default: $GMXLIB, else $GMXDATA/top, else /usr/share/gromacs/top]");
    app->add_option("--report", o->report, "Write a JSON report");
    app->add_option("--threads", o->job.solve.threads, "OpenMP threads (0 = all, or 1 below 50,000 atoms)")->capture_default_str();
    app->add_option("--max-iterations", o->job.solve.max_iterations, "Iteration cap (0: 20000)")->capture_default_str();
    app->add_option("--stall", o->job.solve.stall, "Stop when the unresolved count has not improved for this many iterations (0: never)")->capture_default_str();
    app->add_option("--trial-interval", o->job.solve.trial_interval, "Pose trials every this many iterations (0: none) [default: 2]")->check(CLI::Range(0, 1000000));
    app->add_option("--trials", o->job.solve.trials, "Poses each colliding molecule tries per round [default: 32; 64 resolves jammed bilayers sooner, docs/bilayer.md]")->check(CLI::Range(1, 100000));
    app->add_flag("--remove-unresolved", o->job.solve.remove_unresolved, "If it fails, remove the molecules still in violation and write the rest");
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("-q,--quiet", o->quiet, "No progress or notes");
    return {app, [o] { return run_bilayer_command(*o); }};
}

} // namespace declash::cli
