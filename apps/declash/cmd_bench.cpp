// declash bench: the thesis's Table 5.1 (ms per iteration, grid vs brute force, by atom count),
// Table 5.2 (ms per stage at 3M atoms) and Figure 5.1 (a log-y plot), measured on this machine.
//
// Each size is the vesicle a user gets from `declash vesicle --atoms N` (real POPC conformers at
// the default area per lipid). An iteration is one full Solver::step() on every atom (the
// solver's skipping of resting molecules is switched off, so every iteration does the work the
// thesis's GPU did); it is timed with a steady clock after `--warmup` iterations.
//
// Beside that full-pass figure, what a user sees: each size up to `--amortised-max` is also run
// as `declash vesicle --atoms N` runs it (run_vesicle_job: the same build, the default settings
// with their active-set steps and pose trials, plus --seed, --threads, --model when given) from
// the vesicle's start to rest or `--amortised-cap` iterations; amortised_ms is its solve seconds
// per iteration and bytes_per_atom its Solver::memory_bytes() per atom at the end (the vesicle
// report's solver_bytes_per_atom).
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <omp.h>

#include "cli_common.hpp"
#include "declash/engine/simd.hpp"
#include "declash/engine/solver.hpp"
#include "declash/io/output_files.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/builders/vesicle.hpp"
#include "declash/runs/runs.hpp"
#if defined(DECLASH_HAVE_GPU)
#include "declash/gpu/gpu_backend.hpp"
#endif

namespace declash::cli {

namespace {

struct BenchOptions {
    std::string atoms = "50k,100k,200k,400k,1M,2M,4M";
    std::string brute_max = "200k";
    std::string stages_at = "3M";
    std::string amortised_max = "1M"; // largest size also run from its start to rest (0: none)
    uint32_t amortised_cap = SolverSettings{}.max_iterations; // that run's iteration cap
    int iterations = 20;
    int warmup = 3;
    int brute_iterations = 2;
    int threads = -1;
    uint64_t seed = 1;
    std::string model = "thesis";
    std::string csv, plot;
    std::string backend = "cpu";
    bool overwrite = false, quiet = false;
};

// The thesis's Table 5.1 (GTX 970, ms per iteration).
struct ThesisRow {
    uint64_t atoms;
    double grid_ms, brute_ms;
};
constexpr ThesisRow thesis_table_5_1[] = {
    {50'000, 9, 61},          {100'000, 10, 280},       {200'000, 11, 977},
    {400'000, 16, 4'530},     {1'000'000, 28, 25'392},  {2'000'000, 44, 102'604},
    {4'000'000, 78, 599'236},
};

// The thesis's row for a vesicle of `atoms` (within 5 % of its size), or null.
const ThesisRow* thesis_row_near(uint64_t atoms) {
    for (const ThesisRow& t : thesis_table_5_1)
        if (t.atoms * 95 <= atoms * 100 && atoms * 100 <= t.atoms * 105) return &t;
    return nullptr;
}

// "50k", "1M", "1.5M", "200000" -> atoms.
uint64_t parse_count(const std::string& text) {
    std::string t = text;
    double scale = 1;
    if (!t.empty() && (t.back() == 'k' || t.back() == 'K')) { scale = 1e3; t.pop_back(); }
    else if (!t.empty() && (t.back() == 'm' || t.back() == 'M')) { scale = 1e6; t.pop_back(); }
    size_t used = 0;
    double v = 0;
    try {
        v = std::stod(t, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (t.empty() || used != t.size() || !(v * scale >= 1000) || v * scale > 2e9)
        throw std::invalid_argument("'" + text + "' is not an atom count between 1k and 2000M "
                                    "(e.g. 50k, 1M, 200000)");
    return uint64_t(v * scale + 0.5);
}

std::vector<uint64_t> parse_counts(const std::string& list) {
    std::vector<uint64_t> out;
    std::stringstream ss(list);
    for (std::string item; std::getline(ss, item, ',');) out.push_back(parse_count(item));
    if (out.empty()) throw std::invalid_argument("--atoms needs at least one size");
    std::sort(out.begin(), out.end());
    return out;
}

std::string cpu_model() {
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("model name", 0) == 0) {
            const size_t colon = line.find(':');
            if (colon != std::string::npos) return line.substr(colon + 2);
        }
    return "unknown CPU";
}

// Peak resident memory since the last reset (VmHWM), in bytes.
uint64_t peak_rss_bytes() {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("VmHWM:", 0) == 0) return uint64_t(std::stoull(line.substr(6))) * 1024;
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return uint64_t(u.ru_maxrss) * 1024;
}
uint64_t current_rss_bytes() {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("VmRSS:", 0) == 0) return uint64_t(std::stoull(line.substr(6))) * 1024;
    return 0;
}
// Resets VmHWM to the current RSS (Linux: "5" to clear_refs), so each size gets its own peak.
bool reset_peak_rss() {
    std::ofstream out("/proc/self/clear_refs");
    out << "5";
    return bool(out.flush());
}

double process_cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

struct Timing {
    double median = 0, min = 0, max = 0;
    double contacts_per_atom = 0; // mean directed atom contacts per atom
    double cpu_median = 0; // CPU time of all threads per iteration (robust to a busy machine)
    StageProfile mean; // summed over the timed iterations
};

Timing time_iterations(StepSolver& solver, size_t atoms, int warmup, int iterations) {
    for (int k = 0; k < warmup; ++k) solver.step();
    std::vector<double> ms, cpu;
    StageProfile sum;
    Timing t;
    for (int k = 0; k < iterations; ++k) {
        const double c0 = process_cpu_ms();
        const auto t0 = std::chrono::steady_clock::now();
        const StepStatus status = solver.step();
        t.contacts_per_atom += double(status.atom_contacts) / double(std::max<size_t>(1, atoms)) / iterations;
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        cpu.push_back(process_cpu_ms() - c0);
        sum.add(solver.last_profile());
    }
    std::sort(ms.begin(), ms.end());
    std::sort(cpu.begin(), cpu.end());
    t.cpu_median = cpu[cpu.size() / 2];
    const size_t n = ms.size();
    t.median = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
    t.min = ms.front();
    t.max = ms.back();
    t.mean = sum; // summed; divided by the iteration count where printed
    return t;
}

struct Row {
    uint64_t atoms = 0, molecules = 0;
    Timing grid;
    bool brute_run = false;
    Timing brute;
    uint64_t peak_rss = 0, baseline_rss = 0;
    size_t solver_bytes = 0;
    // The real run from the vesicle's start (the default settings), when it ran.
    bool amortised_run = false;
    uint32_t amortised_iterations = 0;
    bool amortised_converged = false;
    double amortised_seconds = 0; // RunResult::seconds: the solve, without build and re-check
    double amortised_ms = 0;      // amortised_seconds * 1000 / iterations
    bool have_bytes_per_atom = false; // the CPU solver only (the GPU's buffers are not counted)
    double bytes_per_atom = 0;    // that run's Solver::memory_bytes() / atoms at its end
    // Peak resident memory beyond what was resident before the scene was built, per atom.
    double rss_bytes_per_atom() const {
        return double(peak_rss > baseline_rss ? peak_rss - baseline_rss : 0) / double(atoms);
    }
};

std::string fmt_or_empty(bool have, double v, const char* spec = "{:.3f}") {
    return have ? fmt::format(fmt::runtime(spec), v) : std::string();
}

void write_plot(const std::string& path, const std::vector<Row>& rows, const std::string& title) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() /
                         fmt::format("declash-plot-{}-{}", getpid(), std::chrono::steady_clock::now().time_since_epoch().count());
    fs::create_directories(dir);
    {
        std::ofstream ours(dir / "ours.dat"), thesis(dir / "thesis.dat");
        for (const Row& r : rows)
            ours << r.atoms << ' ' << r.grid.median << ' '
                 << (r.brute_run ? fmt::format("{}", r.brute.median) : std::string("NaN")) << '\n';
        for (const ThesisRow& t : thesis_table_5_1)
            thesis << t.atoms << ' ' << t.grid_ms << ' ' << t.brute_ms << '\n';
        std::ofstream gp(dir / "plot.gp");
        gp << "set terminal pngcairo size 1000,650 enhanced font 'sans,11'\n"
           << "set output '" << path << "'\n"
           << "set title '" << title << "'\n"
           << "set xlabel 'atoms (millions)'\nset ylabel 'ms per iteration (log scale)'\n"
           << "set logscale y\nset grid\nset key top left\nset datafile missing 'NaN'\n"
           << "plot '" << (dir / "ours.dat").string() << "' using ($1/1e6):2 with linespoints lw 2 pt 7 title 'declash grid (this machine)', "
           << "'' using ($1/1e6):3 with linespoints lw 2 pt 5 title 'declash brute force (this machine)', "
           << "'" << (dir / "thesis.dat").string() << "' using ($1/1e6):2 with linespoints dt 2 lw 2 pt 6 title 'thesis FFRNN (GTX 970)', "
           << "'' using ($1/1e6):3 with linespoints dt 2 lw 2 pt 4 title 'thesis brute force (GTX 970)'\n";
    }
    const std::string command = fmt::format("gnuplot '{}' 2>&1", (dir / "plot.gp").string());
    std::string output;
    int status = -1;
    if (FILE* p = popen(command.c_str(), "r")) {
        char buf[256];
        while (fgets(buf, sizeof buf, p)) output += buf;
        status = pclose(p);
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
    if (status != 0)
        throw std::runtime_error("gnuplot failed to write " + path +
                                 (output.empty() ? std::string(" (is gnuplot installed?)") : ": " + output));
}

int run_bench(const BenchOptions& o, CLI::App& app) {
    const std::vector<uint64_t> sizes = parse_counts(o.atoms);
    const uint64_t brute_max = o.brute_max == "0" ? 0 : parse_count(o.brute_max);
    const bool want_stages = o.stages_at != "0";
    const uint64_t amortised_max = o.amortised_max == "0" ? 0 : parse_count(o.amortised_max);
    const uint64_t stages_at = want_stages ? parse_count(o.stages_at) : 0;
    SolverSettings settings;
    if (!parse_force_model(o.model, settings.force_model))
        throw std::invalid_argument("--model must be 'overlap' or 'thesis'");
    settings.seed = o.seed;
    if (app.count("--threads")) settings.threads = o.threads;
    validate(settings);
    std::vector<std::string> outputs;
    if (!o.csv.empty()) outputs.push_back(o.csv);
    if (!o.plot.empty()) outputs.push_back(o.plot);
    for (const std::string& path : outputs) check_output_path(path, o.overwrite);
    if (outputs.size() == 2 && std::filesystem::weakly_canonical(outputs[0]) ==
                                   std::filesystem::weakly_canonical(outputs[1]))
        throw std::invalid_argument("--csv and --plot name the same file");
    const int threads = settings.threads > 0 ? settings.threads : omp_get_max_threads();
    const bool gpu = o.backend == "gpu";
    // The real runs: `declash vesicle`'s settings for the same options (its default model unless
    // --model is given), capped at --amortised-cap iterations.
    SolverChoices real_choices;
    real_choices.seed = o.seed;
    if (app.count("--threads")) real_choices.threads = o.threads;
    if (app.count("--model")) real_choices.model = o.model;
    real_choices.max_iterations = o.amortised_cap;
    std::vector<std::string> backend_notes;
    const SolverSettings real_settings =
        backend_settings(o.backend, settle_solver_settings(real_choices), &backend_notes);
    settings = backend_settings(o.backend, settings, &backend_notes);
    // Both settings give the backend's notes (gpu: pose trials off): each is printed once.
    for (size_t i = 0; i < backend_notes.size(); ++i)
        if (std::find(backend_notes.begin(), backend_notes.begin() + i, backend_notes[i]) ==
            backend_notes.begin() + i)
            fmt::print(stderr, "note: {}\n", backend_notes[i]);
    // The GPU's headless context lives until the end (exit 2 when there is none).
    const std::shared_ptr<void> context = open_backend(o.backend, true);
    std::string renderer;
#if defined(DECLASH_HAVE_GPU)
    if (gpu) renderer = gpu::current_renderer();
#endif

    const std::vector<MoleculeType> lipids =
        read_molecule_types(lipid_selection("", "", settings.contact_distance / 2.0f));

    const std::string machine =
        gpu ? fmt::format("{}, {} hardware threads; --backend gpu on '{}' (one host thread "
                          "drives it; brute force is CPU only and not run)",
                          cpu_model(), std::thread::hardware_concurrency(), renderer)
            : fmt::format("{}, {} hardware threads, {} threads used, SIMD path {}", cpu_model(),
                          std::thread::hardware_concurrency(), threads, to_string(simd_path()));
    fmt::print("declash bench: {} model, every atom every iteration; {} warm-up + {} timed "
               "iterations (brute force: {})\nmachine: {}\n\n",
               to_string(settings.force_model), o.warmup, o.iterations, o.brute_iterations, machine);
    if (amortised_max > 0)
        fmt::print("real runs up to {} atoms: as `declash vesicle` runs them ({} model, "
                   "active-set steps {}), from the start to rest or {} iterations\n\n",
                   amortised_max, to_string(real_settings.force_model),
                   real_settings.active_set_fraction > 0 ? "on" : "off", real_settings.max_iterations);
    std::fflush(stdout);

    auto make_scene = [&](uint64_t atoms) {
        VesicleRequest request;
        request.atoms = atoms;
        request.leaflet_gap = settings.contact_distance;
        VesiclePlan plan;
        try {
            plan = plan_vesicle(lipids, request);
        } catch (const std::invalid_argument& e) {
            throw std::invalid_argument(fmt::format("size {}: {}", atoms, e.what()));
        }
        return build_vesicle(lipids, plan, settings.seed, threads);
    };

    // One real run of a vesicle of `atoms`, built and solved as `declash vesicle --atoms N` does.
    auto real_run = [&](uint64_t atoms, Row& r) {
        VesicleJob job;
        job.atoms = atoms;
        job.solver = real_choices;
        job.settings = real_settings;
        if (gpu)
            job.make_solver = [&](Scene& s, const SolverSettings& st) {
                return make_step_solver(o.backend, s, st);
            };
        VesicleSetup setup;
        try {
            setup = plan_vesicle_job(job);
        } catch (const std::invalid_argument& e) {
            throw std::invalid_argument(fmt::format("size {}: {}", atoms, e.what()));
        }
        const VesicleRun run = run_vesicle_job(std::move(setup), job, {}, {});
        r.amortised_run = true;
        r.amortised_iterations = run.result.iterations;
        r.amortised_converged = run.result.converged;
        r.amortised_seconds = run.result.seconds;
        r.amortised_ms = run.result.seconds * 1e3 / double(std::max<uint32_t>(1, run.result.iterations));
        if (run.report.contains("solver_bytes_per_atom")) {
            r.have_bytes_per_atom = true;
            r.bytes_per_atom = run.report["solver_bytes_per_atom"].get<double>();
        }
    };

    std::vector<Row> rows;
    for (uint64_t atoms : sizes) {
        Row r;
        {
            reset_peak_rss();
            r.baseline_rss = current_rss_bytes();
            Scene scene = make_scene(atoms);
            r.atoms = scene.atom_count();
            r.molecules = scene.molecules.size();
            if (!o.quiet) fmt::print(stderr, "  {} atoms: grid...\n", r.atoms);
            if (gpu) { // evaluates every atom every iteration anyway
                Scene work = scene;
                const std::unique_ptr<StepSolver> solver = make_step_solver(o.backend, work, settings);
                r.grid = time_iterations(*solver, r.atoms, o.warmup, o.iterations);
                r.peak_rss = peak_rss_bytes();
            } else {
                Scene work = scene;
                Solver solver(work, settings);
                solver.set_evaluate_all(true);
                r.grid = time_iterations(solver, r.atoms, o.warmup, o.iterations);
                r.solver_bytes = solver.memory_bytes();
                r.peak_rss = peak_rss_bytes();
            }
            if (atoms <= brute_max && !gpu) { // the requested size (the vesicle's count is close to it)
                if (!o.quiet) fmt::print(stderr, "  {} atoms: brute force...\n", r.atoms);
                Scene work = scene;
                Solver solver(work, settings, NeighbourSearch::brute_force);
                r.brute = time_iterations(solver, r.atoms, 0, o.brute_iterations); // nothing to warm up
                r.brute_run = true;
            }
        } // the full-pass scene is freed before the real run
        if (atoms <= amortised_max) { // the requested size, as for the brute force
            if (!o.quiet) fmt::print(stderr, "  {} atoms: real run from the start...\n", r.atoms);
            real_run(atoms, r);
        }
        rows.push_back(r);
    }

    // Table 5.1
    fmt::print("Table 5.1: ms per iteration (median [min, max]) — this machine vs the thesis's GTX 970\n");
    fmt::print("{:>10} {:>9} {:>26} {:>12} {:>11} {:>11} {:>12} {:>12} {:>9} {:>9} {:>9}\n", "atoms",
               "molecules", "grid ms", "brute ms", "brute/grid", "RSS MB", "B/atom RSS",
               "B/atom solv", "thesis", "th.brute", "cpu ms");
    for (const Row& r : rows) {
        const ThesisRow* t = thesis_row_near(r.atoms);
        fmt::print("{:>10} {:>9} {:>26} {:>12} {:>11} {:>11.1f} {:>12.1f} {:>12.1f} {:>9} {:>9} {:>9.3f}\n",
                   r.atoms, r.molecules,
                   fmt::format("{:.3f} [{:.3f}, {:.3f}]", r.grid.median, r.grid.min, r.grid.max),
                   r.brute_run ? fmt::format("{:.1f}", r.brute.median) : std::string("not run"),
                   r.brute_run ? fmt::format("{:.1f}", r.brute.median / r.grid.median) : std::string("-"),
                   double(r.peak_rss) / 1e6, r.rss_bytes_per_atom(),
                   double(r.solver_bytes) / double(r.atoms),
                   t ? fmt::format("{:g}", t->grid_ms) : std::string("-"),
                   t ? fmt::format("{:g}", t->brute_ms) : std::string("-"), r.grid.cpu_median);
    }
    fmt::print("(cpu ms: median CPU time of all threads per grid iteration; RSS MB: peak resident memory of the process while this size ran; B/atom RSS: that "
               "peak minus the memory before the scene was built, per atom; B/atom solv: the "
               "solver's own buffers per atom)\n\n");
    if (amortised_max > 0) {
        fmt::print("Real runs from the vesicle's start ({} model, default settings): amortised ms per "
                   "iteration beside the full pass\n", to_string(real_settings.force_model));
        fmt::print("{:>10} {:>10} {:>10} {:>10} {:>13} {:>13} {:>12}\n", "atoms", "iterations",
                   "at rest", "solve s", "amortised ms", "full-pass ms", "B/atom solv");
        for (const Row& r : rows) {
            if (!r.amortised_run) continue;
            fmt::print("{:>10} {:>10} {:>10} {:>10.3f} {:>13.4f} {:>13.4f} {:>12}\n", r.atoms,
                       r.amortised_iterations, r.amortised_converged ? "yes" : "no",
                       r.amortised_seconds, r.amortised_ms, r.grid.median,
                       r.have_bytes_per_atom ? fmt::format("{:.3f}", r.bytes_per_atom) : std::string("-"));
        }
        fmt::print("(amortised ms: solve seconds / iterations of the whole run, active-set steps "
                   "included; full-pass ms: the median grid iteration above ({} model, every atom); "
                   "B/atom solv: the real run's solver buffers per atom at its end)\n\n",
                   to_string(settings.force_model));
    }
    std::fflush(stdout);

    // Table 5.2
    if (want_stages) {
        if (!o.quiet) fmt::print(stderr, "  {} atoms: stages...\n", stages_at);
        Scene scene = make_scene(stages_at);
        std::unique_ptr<StepSolver> solver;
        if (gpu) {
            solver = make_step_solver(o.backend, scene, settings);
        } else {
            auto cpu = std::make_unique<Solver>(scene, settings);
            cpu->set_evaluate_all(true);
            solver = std::move(cpu);
        }
        const Timing t = time_iterations(*solver, scene.atom_count(), o.warmup, o.iterations);
        const double k = double(o.iterations);
        const StageProfile& p = t.mean;
        struct StageRow {
            const char* name;
            double ms;
            const char* thesis;
        };
        const StageRow stage_rows[] = {
            {"transform atoms to world", p[Stage::transform] / k, "-"},
            {"cell of each atom + count", (p[Stage::cell_assign] + p[Stage::cell_count]) / k, "1 (insert atoms)"},
            {"prefix sum", p[Stage::prefix_sum] / k, "8"},
            {"counting-sort scatter", p[Stage::scatter] / k, "3 (sort particles)"},
            {"contacts and forces", p[Stage::contacts] / k, "40 (detect collisions)"},
            {"per-molecule sum + springs", p[Stage::accumulate] / k, "7 + 0"},
            {"pose trials (overlap model)", p[Stage::pose_trials] / k, "-"},
            {"integrate", p[Stage::integrate] / k, "1 (apply forces)"},
        };
        fmt::print("Table 5.2: mean ms per stage at {} atoms ({} molecules), {} iterations\n",
                   scene.atom_count(), scene.molecules.size(), o.iterations);
        fmt::print("{:<30} {:>10}   {}\n", "stage", "this (ms)", "thesis GTX 970 at 3M (ms)");
        for (const StageRow& s : stage_rows)
            fmt::print("{:<30} {:>10.3f}   {}\n", s.name, s.ms, s.thesis);
        fmt::print("{:<30} {:>10.3f}   {}\n", "sum of stages", p.total() / k, "60 (12 + 48)");
        fmt::print("{:<30} {:>10.3f}   (median wall time of one step)\n", "iteration", t.median);
        fmt::print("{:<30} {:>10.2f}\n\n", "contacts per atom", t.contacts_per_atom);
    }

    if (!o.csv.empty()) {
        std::string csv = "atoms,molecules,grid_ms_median,grid_ms_min,grid_ms_max,brute_ms_median,"
                          "brute_over_grid,peak_rss_bytes,bytes_per_atom_rss,solver_bytes_per_atom,"
                          "thesis_grid_ms,thesis_brute_ms,threads,model,grid_cpu_ms_median,backend,"
                          "amortised_ms,bytes_per_atom\n";
        for (const Row& r : rows) {
            const ThesisRow* t = thesis_row_near(r.atoms);
            csv += fmt::format("{},{},{:.4f},{:.4f},{:.4f},{},{},{},{:.1f},{:.1f},{},{},{},{},{:.4f},{},{},{}\n",
                               r.atoms, r.molecules, r.grid.median, r.grid.min, r.grid.max,
                               fmt_or_empty(r.brute_run, r.brute.median),
                               fmt_or_empty(r.brute_run, r.brute.median / r.grid.median, "{:.2f}"),
                               r.peak_rss, r.rss_bytes_per_atom(),
                               double(r.solver_bytes) / double(r.atoms),
                               t ? fmt::format("{:g}", t->grid_ms) : "",
                               t ? fmt::format("{:g}", t->brute_ms) : "", threads,
                               to_string(settings.force_model), r.grid.cpu_median, o.backend,
                               fmt_or_empty(r.amortised_run, r.amortised_ms, "{:.4f}"),
                               fmt_or_empty(r.have_bytes_per_atom, r.bytes_per_atom));
        }
        OutputBatch files(o.overwrite);
        files.add_text(o.csv, csv);
        files.publish();
        fmt::print("wrote {}\n", o.csv);
    }
    if (!o.plot.empty()) {
        if (std::filesystem::exists(o.plot) && !o.overwrite)
            throw std::runtime_error(o.plot + " exists (use --overwrite)");
        write_plot(o.plot, rows, fmt::format("declash vs thesis (Figure 5.1): {}", cpu_model()));
        fmt::print("wrote {}\n", o.plot);
    }
    return exit_ok;
}

} // namespace

Subcommand add_bench_command(CLI::App& parent) {
    CLI::App* app = parent.add_subcommand(
        "bench", "Measure ms per iteration by atom count (thesis Tables 5.1, 5.2, Figure 5.1)");
    auto o = std::make_shared<BenchOptions>();
    app->add_option("--atoms", o->atoms, "Comma-separated sizes (k, M suffixes)")->capture_default_str();
    app->add_option("--brute-max", o->brute_max, "Largest size also run by brute force (0: none)")
        ->capture_default_str();
    app->add_option("--stages-at", o->stages_at, "Size of the per-stage table (0: no table)")
        ->capture_default_str();
    app->add_option("--amortised-max", o->amortised_max,
                    "Largest size also run from its start to rest as `declash vesicle` runs it "
                    "(amortised ms per iteration, solver bytes per atom; 0: none)")
        ->capture_default_str();
    app->add_option("--amortised-cap", o->amortised_cap, "Iteration cap of those runs")
        ->capture_default_str()->check(CLI::Range(uint32_t(1), uint32_t(100'000'000)));
    app->add_option("--iterations", o->iterations, "Timed iterations per size")
        ->capture_default_str()->check(CLI::Range(1, 100000));
    app->add_option("--warmup", o->warmup, "Untimed iterations before timing")
        ->capture_default_str()->check(CLI::Range(0, 100000));
    app->add_option("--brute-iterations", o->brute_iterations, "Timed brute-force iterations")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    app->add_option("--threads", o->threads, "Threads [default: all cores]")->check(CLI::Range(1, 1024));
    app->add_option("--seed", o->seed, "Scene seed")->capture_default_str();
    app->add_option("--model", o->model, "Force model: thesis (as the thesis measured) or overlap")
        ->capture_default_str()->check(CLI::IsMember({"overlap", "thesis"}));
    app->add_option("--csv", o->csv, "Write one CSV row per size");
    app->add_option("--plot", o->plot, "Write a PNG plot like the thesis's Figure 5.1 (gnuplot)");
    add_backend_option(app, o->backend);
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("-q,--quiet", o->quiet, "No progress on stderr");
    return {app, [o, app] { return run_bench(*o, *app); }};
}

} // namespace declash::cli
