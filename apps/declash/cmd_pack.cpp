// declash pack: runs a Packmol input file (or stdin, as `packmol < input.inp`), resolves it with
// the solver, re-checks the written coordinates with Packmol's success test, and writes the
// result in Packmol's formats. Exit 0: the written file passes; 1: it does not (the best try is
// written to OUTPUT_FORCED, as Packmol does, and the report says what is violated); 2: bad or
// infeasible input, nothing written.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/pack.hpp"
#include "declash/pack_output.hpp"
#include "declash/preset.hpp"
#include "declash/structure_io.hpp"

namespace declash::cli {

namespace {

struct PackOptions {
    std::string input, output, report;
    int threads = 0;
    uint32_t max_iterations = 0; // 0: the input's budget or the default
    uint32_t stall = 2000;
    int trial_interval = -1, trials = -1; // -1: the solver's defaults
    bool overwrite = false, quiet = false, remove_unresolved = false;
};

std::string output_format(const std::string& path, const std::string& filetype) {
    std::string p = path;
    if (p.size() > 3 && p.compare(p.size() - 3, 3, ".gz") == 0) p.resize(p.size() - 3);
    const std::string ext = std::filesystem::path(p).extension().string();
    if (ext == ".cif" || ext == ".mmcif") return "mmcif";
    if (ext == ".xyz") return "xyz";
    if (ext == ".pdb" || ext == ".ent") return "pdb";
    return filetype;
}

nlohmann::json violation_json(const PackViolation& v, const PackScene& pack, const PackInput& in) {
    auto mol = [&](uint32_t m) {
        const uint32_t s = pack.structure_of[m];
        return nlohmann::json{{"molecule", m + 1}, {"structure", s + 1},
                              {"file", in.structures[s].path}, {"copy", pack.copy_of[m] + 1}};
    };
    nlohmann::json j{{"what", v.what}, {"a", mol(v.molecule_a)}};
    j["a"]["atom"] = v.atom_a + 1;
    if (v.what == "distance") {
        j["b"] = mol(v.molecule_b);
        j["b"]["atom"] = v.atom_b + 1;
        j["distance"] = v.value;
    } else {
        j["penalty"] = v.value;
        j["constraint"] = v.constraint;
    }
    return j;
}

int run_pack_command(const PackOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    // ---- the input ----
    std::string text, input_dir, input_name;
    if (o.input.empty() || o.input == "-") {
        std::ostringstream ss;
        ss << std::cin.rdbuf();
        text = ss.str();
        input_name = "<stdin>";
    } else {
        std::ifstream f(o.input, std::ios::binary);
        if (!f) throw std::runtime_error(o.input + ": cannot open the input file");
        std::ostringstream ss;
        ss << f.rdbuf();
        text = ss.str();
        input_name = o.input;
        input_dir = std::filesystem::path(o.input).parent_path().string();
    }
    PackInput in;
    try {
        in = parse_pack_input(text);
    } catch (const PackInputError& e) {
        if (o.output.empty() || e.line != 0 || std::string(e.what()).find("no 'output'") == std::string::npos)
            throw std::runtime_error(input_name + ": " + e.what());
        // No `output` in the file, but -o gives it: parse again with one appended.
        in = parse_pack_input(text + "\noutput " + o.output + "\n");
    }
    const std::string output = o.output.empty() ? in.output : o.output;
    const std::string format = output_format(output, in.filetype);
    const std::string forced = output + "_FORCED";
    check_output_path(output, o.overwrite);
    if (!o.report.empty()) {
        check_output_path(o.report, o.overwrite);
        if (o.report == output) throw std::runtime_error("the report and the output are the same file");
    }
    auto say = [&](const std::string& line) {
        if (!o.quiet) fmt::print(stderr, "{}\n", line);
    };
    for (const std::string& n : in.notes) say("note: " + n);
    uint64_t seed = in.seed;
    if (in.seed_from_clock) {
        seed = uint64_t(std::chrono::system_clock::now().time_since_epoch().count());
        say(fmt::format("note: seed -1: seed {} from the clock", seed));
    }
    // ---- structure files ----
    std::vector<PackStructureFile> files;
    for (const PackStructure& st : in.structures) {
        const std::string path = resolve_pack_path(st.path, input_dir);
        if (path.empty())
            throw std::runtime_error(fmt::format("{}: line {}: the structure file '{}' does not exist (looked in the working directory{})",
                                                 input_name, st.line, st.path, input_dir.empty() ? "" : " and in " + input_dir));
        try {
            files.push_back(read_pack_structure(path, in.filetype, st.line, !in.ignore_conect, in.non_standard_conect));
        } catch (const PackInputError& e) {
            throw std::runtime_error(input_name + ": " + e.what());
        }
        if (format == "pdb" && !files.back().pdb)
            throw std::runtime_error(fmt::format("{}: line {}: PDB output needs PDB structure files ('{}' is xyz); write .xyz or .cif", input_name, st.line, st.path));
    }
    const double t_read = elapsed();
    PackScene pack;
    try {
        pack = build_pack_scene(in, files, seed);
    } catch (const PackInputError& e) {
        throw std::runtime_error(input_name + ": " + e.what());
    }
    for (const std::string& n : pack.notes) say("note: " + n);
    const size_t molecules = pack.scene.molecules.size(), atoms = pack.scene.atom_count();
    say(fmt::format("declash pack: {} structures, {} molecules, {} atoms, tolerance {:g} Å{}",
                    in.structures.size(), molecules, atoms, in.tolerance,
                    in.periodic ? fmt::format(", periodic box {:g} x {:g} x {:g} Å", in.pbc_hi[0] - in.pbc_lo[0],
                                              in.pbc_hi[1] - in.pbc_lo[1], in.pbc_hi[2] - in.pbc_lo[2]) : ""));
    const double t_place = elapsed();
    // ---- solve ----
    // Threads: as asked; by default one for small packings, where waking threads for each
    // stage costs more than the stage (results are identical for any count).
    const int threads = o.threads > 0 ? o.threads : atoms < 50000 ? 1 : 0;
    SolverSettings settings = pack_solver_settings(in, pack, seed, threads);
    if (o.max_iterations > 0) settings.max_iterations = o.max_iterations;
    if (o.trial_interval >= 0) settings.overlap.trial_interval = uint32_t(o.trial_interval);
    if (o.trials > 0) settings.overlap.trials = uint32_t(o.trials);
    Progress progress(o.quiet);
    int solver_threads = 0;
    auto solve = [&](uint32_t stall) {
        Solver solver(pack.scene, settings);
        solver_threads = solver.threads();
        const size_t n = pack.scene.molecules.size();
        PackRunResult r = run_pack(solver, stall, [&](const StepStatus& s, double t) { progress.update(s, t, n); });
        progress.finish();
        return r;
    };
    PackRunResult run = solve(o.stall);
    // ---- the coordinates as they will be written, and Packmol's test on them ----
    std::vector<double> x, y, z;
    std::vector<float> fx, fy, fz;
    const bool pdb_rounding = format == "pdb" || format == "mmcif";
    auto measure = [&] {
        world_coordinates(pack.scene, fx, fy, fz);
        const size_t n = fx.size();
        x.resize(n); y.resize(n); z.resize(n);
        for (size_t i = 0; i < n; ++i) {
            x[i] = pdb_rounding ? round_to_pdb(fx[i]) : fx[i];
            y[i] = pdb_rounding ? round_to_pdb(fy[i]) : fy[i];
            z[i] = pdb_rounding ? round_to_pdb(fz[i]) : fz[i];
            fx[i] = float(x[i]); fy[i] = float(y[i]); fz[i] = float(z[i]);
        }
        return check_packing(in, pack, fx.data(), fy.data(), fz.data(), threads);
    };
    const double t_solve = elapsed();
    PackCheck check = measure();
    // Where the packing is over-full: molecules still in violation, per structure.
    std::vector<uint64_t> unresolved_per_structure;
    std::vector<std::string> removed_names;
    if (!check.passed) {
        unresolved_per_structure = find_unresolved(in, pack, fx.data(), fy.data(), fz.data(), threads).per_structure;
        if (o.remove_unresolved) {
            // As membrane builders do: remove the most violating tenth of the molecules still in
            // violation, resolve again, and repeat; a last greedy pass removes what remains.
            auto name_of = [&](size_t m) {
                return fmt::format("{} copy {}", in.structures[pack.structure_of[m]].path, pack.copy_of[m] + 1);
            };
            for (int round = 0; round < 40 && !check.passed; ++round) {
                const PackUnresolved u = find_unresolved(in, pack, fx.data(), fy.data(), fz.data(), threads);
                std::vector<uint32_t> candidates;
                for (uint32_t m = 0; m < u.score.size(); ++m)
                    if (u.score[m] > 0 && !pack.scene.fixed[m]) candidates.push_back(m);
                if (candidates.empty()) break;
                std::sort(candidates.begin(), candidates.end(), [&](uint32_t a, uint32_t b) {
                    return u.score[a] != u.score[b] ? u.score[a] > u.score[b] : a < b;
                });
                const size_t k = std::max<size_t>(1, candidates.size() / 10);
                std::vector<uint8_t> gone(pack.scene.molecules.size(), 0);
                for (size_t i = 0; i < k; ++i) {
                    gone[candidates[i]] = 1;
                    removed_names.push_back(name_of(candidates[i]));
                }
                remove_molecules(pack, gone);
                const PackRunResult again = solve(std::min<uint32_t>(o.stall, 300));
                run.run.iterations += again.run.iterations;
                run.run.final_status = again.run.final_status;
                run.run.converged = again.run.converged;
                check = measure();
            }
            if (!check.passed) {
                const std::vector<uint32_t> structure_before = pack.structure_of, copy_before = pack.copy_of;
                for (uint32_t m : remove_unresolved(in, pack, fx, fy, fz, threads))
                    removed_names.push_back(fmt::format("{} copy {}", in.structures[structure_before[m]].path, copy_before[m] + 1));
                const size_t kept_atoms = fx.size();
                x.resize(kept_atoms); y.resize(kept_atoms); z.resize(kept_atoms);
                for (size_t i = 0; i < kept_atoms; ++i) { x[i] = fx[i]; y[i] = fy[i]; z[i] = fz[i]; }
                check = check_packing(in, pack, fx.data(), fy.data(), fz.data(), threads);
            }
            say(fmt::format("--remove-unresolved: removed {} molecules; the rest {}", removed_names.size(),
                            check.passed ? "passes" : "still fails"));
        }
    }
    const double t_check = elapsed();
    const std::string target = check.passed ? output : forced;
    if (!check.passed) check_output_path(forced, true);
    const std::string title = fmt::format("Built with declash pack from {}", input_name);
    OutputBatch batch(check.passed ? o.overwrite : true);
    if (format == "pdb") {
        batch.add_stream(target, [&](std::FILE* f) { write_pack_pdb(f, in, pack, files, x.data(), y.data(), z.data(), title); });
    } else if (format == "xyz") {
        batch.add_stream(target, [&](std::FILE* f) { write_pack_xyz(f, pack, files, x.data(), y.data(), z.data(), title); });
    } else {
        batch.add_scene_mmcif(target, pack.scene, title, fx.data(), fy.data(), fz.data());
    }
    const double t_write = elapsed();
    if (!o.report.empty()) {
        nlohmann::json j;
        j["phase_seconds"] = {{"read", t_read}, {"place", t_place - t_read}, {"solve", t_solve - t_place},
                              {"check", t_check - t_solve}, {"format", t_write - t_check}};
        j["input"] = input_name;
        j["output"] = target;
        j["success"] = check.passed;
        j["structures"] = in.structures.size();
        j["molecules"] = molecules;
        j["atoms"] = atoms;
        j["tolerance"] = in.tolerance;
        j["precision"] = in.precision;
        j["seed"] = seed;
        j["periodic"] = in.periodic;
        j["iterations"] = run.run.iterations;
        j["converged"] = run.run.converged;
        j["stalled"] = run.stalled;
        j["solve_seconds"] = run.run.seconds;
        j["seconds"] = elapsed();
        j["threads"] = solver_threads;
        j["distance_violations"] = check.distance_violations;
        j["constraint_violations"] = check.constraint_violations;
        j["min_distance"] = check.min_distance >= 0 ? nlohmann::json(check.min_distance) : nlohmann::json(nullptr);
        j["max_distance_measure"] = check.max_distance_measure;
        j["max_constraint_penalty"] = check.max_penalty;
        nlohmann::json worst = nlohmann::json::array();
        for (const PackViolation& v : check.worst) worst.push_back(violation_json(v, pack, in));
        j["violations"] = worst;
        nlohmann::json over = nlohmann::json::array();
        for (size_t st = 0; st < unresolved_per_structure.size(); ++st)
            if (unresolved_per_structure[st] > 0)
                over.push_back({{"structure", st + 1}, {"file", in.structures[st].path},
                                {"line", in.structures[st].line}, {"molecules_unresolved", unresolved_per_structure[st]}});
        j["unresolved_by_structure"] = over;
        j["removed"] = removed_names;
        j["molecules_written"] = pack.scene.molecules.size();
        nlohmann::json notes = nlohmann::json::array();
        for (const std::string& n : in.notes) notes.push_back(n);
        for (const std::string& n : pack.notes) notes.push_back(n);
        j["notes"] = notes;
        j["stage_ms"] = profile_json(run.run.total, run.run.iterations);
        j["settings"] = nlohmann::json::parse(preset_to_json(settings));
        batch.add_text(o.report, j.dump(2) + "\n");
    }
    batch.publish();
    if (check.passed) {
        if (!removed_names.empty())
            say(fmt::format("note: {} molecules were removed (--remove-unresolved): the report lists them", removed_names.size()));
        say(fmt::format("Success! {} molecules, {} atoms packed in {} iterations, {:.2f} s; closest pair {:.3f} Å; written {}",
                        pack.scene.molecules.size(), pack.scene.atom_count(), run.run.iterations, elapsed(), check.min_distance, output));
        return exit_ok;
    }
    fmt::print(stderr, "declash pack: FAILED to satisfy the input after {} iterations{}: {} atom pairs closer than the tolerance, {} atoms outside their regions (largest penalty {:.3g})\n",
               run.run.iterations, run.stalled ? " (no progress, stopped early)" : "",
               check.distance_violations, check.constraint_violations, check.max_penalty);
    for (size_t i = 0; i < check.worst.size() && i < 5; ++i) {
        const PackViolation& v = check.worst[i];
        const uint32_t sa = pack.structure_of[v.molecule_a];
        if (v.what == "distance")
            fmt::print(stderr, "  {:.3f} Å between atom {} of molecule {} ({}) and atom {} of molecule {} ({})\n", v.value,
                       v.atom_a + 1, v.molecule_a + 1, in.structures[sa].path, v.atom_b + 1, v.molecule_b + 1,
                       in.structures[pack.structure_of[v.molecule_b]].path);
        else
            fmt::print(stderr, "  atom {} of molecule {} ({}): penalty {:.3g} for '{}'\n", v.atom_a + 1,
                       v.molecule_a + 1, in.structures[sa].path, v.value, v.constraint);
    }
    for (size_t st = 0; st < unresolved_per_structure.size(); ++st)
        if (unresolved_per_structure[st] > 0)
            fmt::print(stderr, "  structure {} ('{}', line {}): {} of its {} molecules are still in clash or outside their region\n",
                       st + 1, in.structures[st].path, in.structures[st].line, unresolved_per_structure[st],
                       in.structures[st].number);
    if (run.stalled)
        fmt::print(stderr, "  the run stopped making progress: the region may be over-full (fewer molecules, a larger region or --remove-unresolved)\n");
    fmt::print(stderr, "The best try is written to {}\n", forced);
    return exit_not_clean;
}

} // namespace

Subcommand add_pack_command(CLI::App& parent) {
    auto o = std::make_shared<PackOptions>();
    CLI::App* app = parent.add_subcommand("pack", "Run a Packmol input file: pack molecules into regions, clash-free");
    app->add_option("input", o->input, "Packmol input file (.inp); omitted or -: read standard input");
    app->add_option("-o,--output", o->output, "Output file (overrides the input's 'output'; .pdb, .xyz or .cif)");
    app->add_option("--report", o->report, "Write a JSON report");
    app->add_option("--threads", o->threads, "OpenMP threads (0 = all, or 1 below 50,000 atoms)")->capture_default_str();
    app->add_option("--max-iterations", o->max_iterations, "Iteration cap (0: nloop x maxit of the input, else 20000)")->capture_default_str();
    app->add_option("--stall", o->stall, "Stop when the unresolved count has not improved for this many iterations (0: never)")->capture_default_str();
    app->add_option("--trial-interval", o->trial_interval, "Pose trials every this many iterations (0: none) [default: 2]")->check(CLI::Range(0, 1000000));
    app->add_option("--trials", o->trials, "Poses each jammed molecule tries per round [default: 32]")->check(CLI::Range(1, 100000));
    app->add_flag("--remove-unresolved", o->remove_unresolved, "If the packing fails, remove the molecules still in violation (the most violating first) and write the rest");
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("-q,--quiet", o->quiet, "No progress or notes");
    return {app, [o] { return run_pack_command(*o); }};
}

} // namespace declash::cli
