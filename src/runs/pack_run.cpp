// The work of `declash pack` as a library call (see runs.hpp), shared by the command line
// (apps/declash/cmd_pack.cpp: options, files, messages) and the Python module (declash.pack).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>

#include <fmt/format.h>

#include "declash/io/pack_output.hpp"
#include "declash/engine/preset.hpp"
#include "declash/engine/simd.hpp"
#include "declash/runs/distributed_solver.hpp"
#include "declash/runs/runs.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/io/surface_read.hpp"

namespace declash {

namespace {
// The output's format: its extension's (.pdb/.ent, .cif/.mmcif, .xyz, each also with .gz), else
// the input's `filetype` (Packmol's rule), else the first structure file's format.
std::string output_format(const std::string& path, const PackInput& in) {
    const std::string by_name = pack_structure_format(path, "");
    if (!by_name.empty()) return by_name;
    std::string name = std::filesystem::path(path).filename().string();
    if (name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0) name.resize(name.size() - 3);
    const std::string ext = std::filesystem::path(name).extension().string();
    if (!ext.empty())
        throw std::runtime_error(fmt::format("{}: the output's extension '{}' is not one declash pack writes (.pdb/.ent, .cif/.mmcif or .xyz, each optionally .gz)", path, ext));
    if (in.filetype_given) return in.filetype;
    return pack_structure_format(in.structures.at(0).path, in.filetype);
}

// The first atom name that repeats within a residue of a structure file with bonds (empty: none).
std::string repeated_bonded_atom_name(const PackStructureFile& f) {
    bool bonded = false;
    for (const std::vector<uint32_t>& b : f.conect) bonded = bonded || !b.empty();
    if (!bonded) return "";
    std::set<std::string> names;
    for (size_t a = 0; a < f.names.size(); ++a) {
        if (a > 0 && (f.residue_numbers[a] != f.residue_numbers[a - 1] || f.residue_names[a] != f.residue_names[a - 1] ||
                      f.chains[a] != f.chains[a - 1] || f.insertion_codes[a] != f.insertion_codes[a - 1]))
            names.clear();
        if (!names.insert(f.names[a]).second) return f.names[a];
    }
    return "";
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
} // namespace

PackRun prepare_pack_job(const PackJob& job) {
    PackRun r;
    try {
        r.input = parse_pack_input(job.text);
    } catch (const PackInputError& e) {
        if (job.output.empty() || e.line != 0 || std::string(e.what()).find("no 'output'") == std::string::npos)
            throw std::runtime_error(job.input_name + ": " + e.what());
        // No `output` in the file, but the job gives one: parse again with it appended.
        r.input = parse_pack_input(job.text + "\noutput " + job.output + "\n");
    }
    r.output = job.output.empty() ? r.input.output : job.output;
    r.format = output_format(r.output, r.input);
    r.target = r.output;
    return r;
}

void run_pack_job(PackRun& r, const PackJob& job, const std::function<void(const std::string&)>& say,
                  const ProgressCallback& progress) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    const PackInput& in = r.input;
    const std::string& input_name = job.input_name;
    auto tell = [&](const std::string& line) { if (say) say(line); };
    for (const std::string& n : in.notes) tell("note: " + n);
    r.seed = in.seed;
    if (in.seed_from_clock) {
        r.seed = uint64_t(std::chrono::system_clock::now().time_since_epoch().count());
        tell(fmt::format("note: seed -1: seed {} from the clock", r.seed));
    }
    // ---- structure files ----
    std::vector<PackStructureFile>& files = r.files;
    for (const PackStructure& st : in.structures) {
        const std::string path = resolve_pack_path(st.path, job.input_dir);
        if (path.empty())
            throw std::runtime_error(fmt::format("{}: line {}: the structure file '{}' does not exist (looked in the working directory{})",
                                                 input_name, st.line, st.path, job.input_dir.empty() ? "" : " and in " + job.input_dir));
        try {
            files.push_back(read_pack_structure(path, in.filetype, st.line, !in.ignore_conect, in.non_standard_conect));
        } catch (const PackInputError& e) {
            throw std::runtime_error(input_name + ": " + e.what());
        }
        for (const std::string& n : files.back().notes) tell("note: " + n);
        if (r.format == "mmcif" && !in.ignore_conect && st.connect) {
            const std::string name = repeated_bonded_atom_name(files.back());
            if (!name.empty())
                tell(fmt::format("note: '{}': the atom name {} repeats within a residue, so the mmCIF's "
                                 "_struct_conn rows (which name atoms) cannot tell its bonds apart; "
                                 "the PDB output's CONECT can", st.path, name));
        }
        if (r.format == "pdb" && !files.back().pdb)
            throw std::runtime_error(fmt::format("{}: line {}: PDB output needs PDB structure files ('{}' is xyz); write .xyz or .cif", input_name, st.line, st.path));
    }
    // ---- surface meshes (`inside|outside surface FILE`) ----
    try {
        for (const std::string& n : load_pack_surfaces(r.input, job.input_dir)) tell("note: " + n);
    } catch (const PackInputError& e) {
        throw std::runtime_error(input_name + ": " + e.what());
    }
    // ---- counts from concentrations (`molarity`) and counter-ions ----
    try {
        for (const std::string& n : resolve_pack_concentrations(r.input, files)) tell("note: " + n);
    } catch (const PackInputError& e) {
        throw std::runtime_error(input_name + ": " + e.what());
    }
    // ---- restart files (restart_from): the poses some or all molecules start from ----
    std::vector<std::vector<PackRestartPose>> start_poses(in.structures.size());
    auto read_restart = [&](const std::string& given, int line, size_t molecules) {
        const std::string path = resolve_pack_path(given, job.input_dir);
        if (path.empty())
            throw std::runtime_error(fmt::format("{}: line {}: the restart file '{}' does not exist (looked in the working directory{})",
                                                 input_name, line, given, job.input_dir.empty() ? "" : " and in " + job.input_dir));
        try {
            return read_pack_restart(path, molecules, line);
        } catch (const PackInputError& e) {
            throw std::runtime_error(input_name + ": " + e.what());
        }
    };
    if (!in.restart_from.empty()) {
        // The whole system: every free molecule, structures in input order (Packmol's order).
        size_t free_molecules = 0;
        for (const PackStructure& st : in.structures)
            if (!st.fixed) free_molecules += st.number;
        const std::vector<PackRestartPose> all = read_restart(in.restart_from, in.restart_from_line, free_molecules);
        size_t next = 0;
        for (size_t s = 0; s < in.structures.size(); ++s) {
            if (in.structures[s].fixed) continue;
            start_poses[s].assign(all.begin() + ptrdiff_t(next), all.begin() + ptrdiff_t(next + in.structures[s].number));
            next += in.structures[s].number;
        }
        tell(fmt::format("note: every free molecule starts from the restart file '{}'", in.restart_from));
    }
    for (size_t s = 0; s < in.structures.size(); ++s) {
        const PackStructure& st = in.structures[s];
        if (st.restart_from.empty()) continue;
        start_poses[s] = read_restart(st.restart_from, st.restart_from_line, st.number);
        tell(fmt::format("note: the {} molecules of '{}' start from the restart file '{}'", st.number, st.path, st.restart_from));
    }
    const double t_read = elapsed();
    PackScene& pack = r.pack;
    try {
        pack = build_pack_scene(in, files, r.seed, start_poses);
    } catch (const PackInputError& e) {
        throw std::runtime_error(input_name + ": " + e.what());
    }
    for (const std::string& n : pack.notes) tell("note: " + n);
    const size_t molecules = pack.scene.molecules.size(), atoms = pack.scene.atom_count();
    r.molecules_requested = molecules;
    r.atoms_requested = atoms;
    tell(fmt::format("declash pack: {} structures, {} molecules, {} atoms, tolerance {:g} Å{}",
                    in.structures.size(), molecules, atoms, in.tolerance,
                    in.periodic && in.cell.triclinic ? fmt::format(", periodic cell '{}'", in.cell_keyword)
                    : in.periodic ? fmt::format(", periodic box {:g} x {:g} x {:g} Å", in.pbc_hi[0] - in.pbc_lo[0],
                                              in.pbc_hi[1] - in.pbc_lo[1], in.pbc_hi[2] - in.pbc_lo[2]) : ""));
    const double t_place = elapsed();
    r.phase[0] = t_read;
    r.phase[1] = t_place - t_read;
    r.title = fmt::format("Built with declash pack from {}", input_name);
    solve_pack_run(r, job, say, progress);
}

void solve_pack_run(PackRun& r, const PackJob& job, const std::function<void(const std::string&)>& say,
                    const ProgressCallback& progress, const std::function<void(SolverSettings&)>& adjust,
                    const std::function<void(Scene&)>& solved) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    auto tell = [&](const std::string& line) { if (say) say(line); };
    const PackInput& in = r.input;
    PackScene& pack = r.pack;
    const size_t atoms = pack.scene.atom_count();
    // ---- solve ----
    // Threads: as asked; by default one for small packings, where waking threads for each
    // stage costs more than the stage (results are identical for any count).
    const int threads = job.threads > 0 ? job.threads : atoms < 50000 ? 1 : 0;
    r.threads = threads;
    SolverSettings& settings = r.settings;
    settings = pack_solver_settings(in, pack, r.seed, threads);
    if (job.max_iterations > 0) settings.max_iterations = job.max_iterations;
    if (job.trial_interval >= 0) settings.overlap.trial_interval = uint32_t(job.trial_interval);
    if (job.trials > 0) settings.overlap.trials = uint32_t(job.trials);
    if (in.check) settings.max_iterations = 0; // Packmol's `check`: the starting point as it is
    if (adjust) adjust(settings);
    int solver_threads = 0;
    // The runs of --remove-unresolved continue the first one's iterations and seconds, in the
    // progress callback as in the report's iterations and iteration_log.
    uint32_t iterations_before = 0;
    double seconds_before = 0;
    uint32_t best_written = std::numeric_limits<uint32_t>::max(); // writeout: the lowest count written
    uint32_t last_written = 0;                                     // and the iteration of the last write
    r.iteration_log = IterationLog{};
    // ---- the coordinates as they will be written, and Packmol's test on them ----
    std::vector<double>& x = r.x; std::vector<double>& y = r.y; std::vector<double>& z = r.z;
    std::vector<float>& fx = r.fx; std::vector<float>& fy = r.fy; std::vector<float>& fz = r.fz;
    auto measure = [&] {
        if (solved) solved(pack.scene);
        r.take_coordinates();
        return check_packing(in, pack, fx.data(), fy.data(), fz.data(), threads);
    };
    // A plain pack run may stop as soon as the coordinates as written pass Packmol's test; a
    // bilayer's (`solved` given) may not: its lipids are also held by leaflet leeways, which
    // Packmol's test does not judge, and `solved` edits the scene.
    std::function<bool()> passes_test;
    if (!solved) passes_test = [&] { return measure().passed; };
    auto solve = [&](uint32_t stall) {
        std::unique_ptr<StepSolver> made = job.make_solver ? job.make_solver(pack.scene, settings)
                                                           : std::make_unique<Solver>(pack.scene, settings);
        StepSolver& solver = *made;
        solver_threads = solver.threads();
        if (const Solver* cpu = dynamic_cast<const Solver*>(&solver))
            r.solver_bytes = std::max(r.solver_bytes, cpu->memory_bytes());
        IterationLog::Callback continued;
        const uint32_t writeout = job.write_try ? uint32_t(std::clamp<int64_t>(in.writeout, 0, 1000000000)) : 0;
        if (progress || writeout > 0)
            continued = [&, writeout](const StepStatus& s, double seconds) {
                StepStatus c = s;
                c.iteration += iterations_before;
                if (progress) progress(c, seconds_before + seconds);
                // writeout: the try so far (after this step's moves), if a new low (writebad: always).
                const uint32_t unresolved = s.colliding_molecules + s.out_of_place;
                if (writeout > 0 && !s.resting && c.iteration > last_written && c.iteration % writeout == 0 &&
                    (in.writebad || unresolved < best_written)) {
                    best_written = std::min(best_written, unresolved);
                    last_written = c.iteration;
                    solver.sync_scene(); // several processes: every pose, in every process
                    r.take_coordinates();
                    job.write_try(r, c.iteration);
                }
            };
        PackRunResult result = run_pack(solver, stall, r.iteration_log.recorder(solver, continued), passes_test);
        r.iteration_log.finish(solver, result.run);
        r.processes = exchange_report(solver); // every process takes part (a gather)
        iterations_before += result.run.iterations;
        seconds_before += result.run.seconds;
        return result;
    };
    PackRunResult& run = r.run;
    run = solve(job.stall);
    const double t_solve = elapsed();
    PackCheck& check = r.check;
    check = measure();
    // Where the packing is over-full: molecules still in violation, per structure.
    std::vector<uint64_t>& unresolved_per_structure = r.unresolved_per_structure;
    std::vector<std::string>& removed_names = r.removed;
    if (!check.passed) {
        unresolved_per_structure = find_unresolved(in, pack, fx.data(), fy.data(), fz.data(), threads).per_structure;
        if (job.remove_unresolved) {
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
                const PackRunResult again = solve(std::min<uint32_t>(job.stall, 300));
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
            tell(fmt::format("--remove-unresolved: removed {} molecules; the rest {}", removed_names.size(),
                            check.passed ? "passes" : "still fails"));
        }
    }
    const double t_check = elapsed();
    r.phase[2] = t_solve;
    r.phase[3] = t_check - t_solve;
    r.solver_threads = solver_threads;
    r.target = check.passed ? r.output : r.output + "_FORCED";
}

void PackRun::take_coordinates() {
    const bool pdb_rounding = format == "pdb" || format == "mmcif";
    world_coordinates(pack.scene, fx, fy, fz);
    const size_t n = fx.size();
    x.resize(n); y.resize(n); z.resize(n);
    for (size_t i = 0; i < n; ++i) {
        if (format == "gro") { // declash bilayer -o .gro: 0.001 nm
            x[i] = round_to_gro(fx[i]);
            y[i] = round_to_gro(fy[i]);
            z[i] = round_to_gro(fz[i]);
        } else {
            x[i] = pdb_rounding ? round_to_pdb(fx[i]) : fx[i];
            y[i] = pdb_rounding ? round_to_pdb(fy[i]) : fy[i];
            z[i] = pdb_rounding ? round_to_pdb(fz[i]) : fz[i];
        }
        fx[i] = float(x[i]); fy[i] = float(y[i]); fz[i] = float(z[i]);
    }
}

void PackRun::write(TextSink& out, const WriteSettings& settings) const {
    if (format == "pdb") write_pack_pdb(out, input, pack, files, x.data(), y.data(), z.data(), title, settings);
    else if (format == "mmcif") write_pack_mmcif(out, input, pack, files, fx.data(), fy.data(), fz.data(), title, settings);
    else write_pack_xyz(out, pack, files, x.data(), y.data(), z.data(), title, settings);
}

std::vector<std::pair<std::string, std::string>> PackRun::restart_files() const {
    std::vector<std::pair<std::string, std::string>> files_out;
    if (!input.restart_to.empty()) files_out.emplace_back(input.restart_to, format_pack_restart(pack_restart_poses(pack, -1)));
    for (size_t s = 0; s < input.structures.size(); ++s)
        if (!input.structures[s].restart_to.empty())
            files_out.emplace_back(input.structures[s].restart_to, format_pack_restart(pack_restart_poses(pack, int64_t(s))));
    return files_out;
}

nlohmann::json PackRun::report(const std::string& input_name, double format_seconds, double seconds) const {
    const size_t molecules_asked = molecules_requested, atoms_asked = atoms_requested;
    nlohmann::json j;
    j["phase_seconds"] = {{"read", phase[0]}, {"place", phase[1]}, {"solve", phase[2]},
                          {"check", phase[3]}, {"format", format_seconds}};
    j["input"] = input_name;
    j["output"] = target;
    j["success"] = check.passed;
    j["structures"] = input.structures.size();
    j["molecules"] = molecules_asked;
    j["atoms"] = atoms_asked;
    j["tolerance"] = input.tolerance;
    j["precision"] = input.precision;
    j["seed"] = seed;
    j["periodic"] = input.periodic;
    j["iterations"] = run.run.iterations;
    j["converged"] = run.run.converged;
    j["stalled"] = run.stalled;
    j["stopped_on_packmol_test"] = run.passed_test;
    j["solve_seconds"] = run.run.seconds;
    j["seconds"] = seconds;
    j["threads"] = solver_threads;
    j["processes"] = processes; // mpirun: ranks, halos, exchange (runs/distributed_solver.hpp)
    j["simd"] = to_string(simd_path());
    j["distance_violations"] = check.distance_violations;
    j["constraint_violations"] = check.constraint_violations;
    j["min_distance"] = check.min_distance >= 0 ? nlohmann::json(check.min_distance) : nlohmann::json(nullptr);
    j["max_distance_measure"] = check.max_distance_measure;
    j["max_constraint_penalty"] = check.max_penalty;
    nlohmann::json worst = nlohmann::json::array();
    for (const PackViolation& v : check.worst) worst.push_back(violation_json(v, pack, input));
    j["violations"] = worst;
    nlohmann::json over = nlohmann::json::array();
    for (size_t st = 0; st < unresolved_per_structure.size(); ++st)
        if (unresolved_per_structure[st] > 0)
            over.push_back({{"structure", st + 1}, {"file", input.structures[st].path},
                            {"line", input.structures[st].line}, {"molecules_unresolved", unresolved_per_structure[st]}});
    j["unresolved_by_structure"] = over;
    j["removed"] = removed;
    j["molecules_written"] = pack.scene.molecules.size();
    nlohmann::json notes = nlohmann::json::array();
    for (const std::string& n : input.notes) notes.push_back(n);
    for (const std::string& n : pack.notes) notes.push_back(n);
    j["notes"] = notes;
    j["stage_ms"] = profile_json(run.run.total, run.run.iterations);
    j["settings"] = nlohmann::json::parse(preset_to_json(settings));
    j["iteration_log"] = iteration_log.json();
    j["jams"] = jams_json(run.run.final_status);
    j["solver_bytes_per_atom"] = pack.scene.atom_count() ? double(solver_bytes) / double(pack.scene.atom_count()) : 0.0;
    return j;
}

} // namespace declash
