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
#include <stdexcept>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/runs/runs.hpp"
#include "declash/io/output_files.hpp"
#include "declash/runs/distributed_solver.hpp"

namespace declash::cli {

namespace {

struct PackOptions {
    std::string input, input_option, report; // input_option: -i (Packmol 21's `packmol -i in.inp`)
    PackJob job; // output, threads, iteration cap, stall, trials, remove_unresolved
    bool overwrite = false, quiet = false;
};

// The packing's coordinates (run.x, y, z) as `path` in the run's format (PackRun::write: PDB,
// xyz or mmCIF), by process 0 alone.
void add_packing(OutputBatch& batch, const PackRun& run, const std::string& path) {
    batch.add_stream(path, [&run, &batch](std::FILE* f) {
        FileSink sink(f);
        run.write(sink, batch.write_settings());
    });
}

int run_pack_command(PackOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    PackJob job = o.job;
    // Under mpirun every process runs the job on its share of the molecules (runs/
    // distributed_solver.hpp); process 0 alone prints and writes, but for the output itself,
    // which every process writes its share of (add_stream_together).
    const Processes& processes = declash::processes();
    const bool writes = processes.rank == 0;
    if (processes.distributed()) {
        if (o.input.empty() || o.input == "-")
            throw std::invalid_argument("mpirun: give the input as a file (mpirun hands standard input to process 0 only)");
        job.make_solver = make_distributed_solver;
        if (!writes) o.quiet = true;
    }
    if (o.input.empty() || o.input == "-") {
        std::ostringstream ss;
        ss << std::cin.rdbuf();
        job.text = ss.str();
        job.input_name = "<stdin>";
    } else {
        std::ifstream f(o.input, std::ios::binary);
        if (!f) throw std::runtime_error(o.input + ": cannot open the input file");
        std::ostringstream ss;
        ss << f.rdbuf();
        job.text = ss.str();
        job.input_name = o.input;
        job.input_dir = std::filesystem::path(o.input).parent_path().string();
    }
    PackRun r = prepare_pack_job(job);
    std::vector<std::string> outputs = {r.output, o.report};
    if (!r.input.restart_to.empty()) outputs.push_back(r.input.restart_to);
    for (const PackStructure& st : r.input.structures)
        if (!st.restart_to.empty()) outputs.push_back(st.restart_to);
    check_distinct_outputs(outputs, o.overwrite);
    auto say = [&](const std::string& line) {
        if (!o.quiet) fmt::print(stderr, "{}\n", line);
    };
    // writeout N / writebad: the try so far, every N iterations, to OUTPUT_FORCED (the name of a
    // try that is not a solution), with the restart_to files; unchecked, so never the output's
    // own name. Removed again when the run succeeds.
    const std::string try_path = r.output + "_FORCED";
    bool try_written = false;
    if (r.input.writeout > 0) {
        check_output_path(try_path, true);
        job.write_try = [&](const PackRun& run, uint32_t iteration) {
            try_written = true;
            if (!writes) return;
            OutputBatch tries(true, WriteSettings{job.threads});
            add_packing(tries, run, try_path);
            for (const auto& [path, text] : run.restart_files()) tries.add_text(path, text);
            tries.publish();
            try_written = true;
            say(fmt::format("writeout: iteration {}: the try so far is written to {} (not checked)", iteration, try_path));
        };
    }
    Progress progress(o.quiet);
    run_pack_job(r, job, say, [&](const StepStatus& s, double t) { progress.update(s, t, r.pack.scene.molecules.size()); });
    progress.finish();
    const PackInput& in = r.input;
    const PackCheck& check = r.check;
    if (!check.passed) check_output_path(r.target, true);
    const double before_write = elapsed();
    // The outputs were checked free (or --overwrite) before the run; after writeout tries, the
    // restart_to files that exist are this run's own, and are replaced.
    OutputBatch batch(check.passed ? o.overwrite || try_written : true, WriteSettings{job.threads});
    add_stream_together(batch, r.target, [&](TextSink& sink) { r.write(sink, batch.write_settings()); });
    if (writes) {
        for (const auto& [path, text] : r.restart_files()) batch.add_text(path, text);
        if (!o.report.empty()) batch.add_text(o.report, r.report(job.input_name, elapsed() - before_write, elapsed()).dump(2) + "\n");
    }
    batch.publish();
    const PackScene& pack = r.pack;
    if (check.passed) {
        if (try_written && writes) {
            std::error_code ec;
            std::filesystem::remove(try_path, ec);
            say(fmt::format("note: the run succeeded: its writeout try {} is removed", try_path));
        }
        if (!r.removed.empty())
            say(fmt::format("note: {} molecules were removed (--remove-unresolved): the report lists them", r.removed.size()));
        say(fmt::format("Success! {} molecules, {} atoms packed in {} iterations, {:.2f} s; closest pair {:.3f} Å; written {}",
                        pack.scene.molecules.size(), pack.scene.atom_count(), r.run.run.iterations, elapsed(), check.min_distance, r.output));
        return exit_ok;
    }
    if (o.quiet && !writes) return exit_not_clean; // process 0 says why
    fmt::print(stderr, "declash pack: FAILED to satisfy the input after {} iterations{}: {} atom pairs closer than the tolerance, {} atoms outside their regions (largest penalty {:.3g})\n",
               r.run.run.iterations, r.run.stalled ? " (no progress, stopped early)" : "",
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
    for (size_t st = 0; st < r.unresolved_per_structure.size(); ++st)
        if (r.unresolved_per_structure[st] > 0)
            fmt::print(stderr, "  structure {} ('{}', line {}): {} of its {} molecules are still in clash or outside their region\n",
                       st + 1, in.structures[st].path, in.structures[st].line, r.unresolved_per_structure[st],
                       in.structures[st].number);
    if (r.run.stalled)
        fmt::print(stderr, "  the run stopped making progress: the region may be over-full (fewer molecules, a larger region or --remove-unresolved)\n");
    fmt::print(stderr, "The best try is written to {}\n", r.target);
    return exit_not_clean;
}

} // namespace

Subcommand add_pack_command(CLI::App& parent) {
    auto o = std::make_shared<PackOptions>();
    CLI::App* app = parent.add_subcommand("pack", "Run a Packmol input file: pack molecules into regions, clash-free");
    app->add_option("input", o->input, "Packmol input file (.inp); omitted or -: read standard input");
    app->add_option("-i", o->input_option, "Packmol input file, as `packmol -i IN -o OUT` (instead of INPUT)");
    app->add_option("-o,--output", o->job.output, "Output file (overrides the input's 'output'; .pdb, .xyz or .cif, .gz compresses; else the input's filetype)");
    app->add_option("--report", o->report, "Write a JSON report");
    app->add_option("--threads", o->job.threads, "OpenMP threads (0 = all, or 1 below 50,000 atoms)")->capture_default_str();
    app->add_option("--max-iterations", o->job.max_iterations, "Iteration cap (0: nloop x maxit of the input, else 20000)")->capture_default_str();
    app->add_option("--stall", o->job.stall, "Stop when the unresolved count has not improved for this many iterations (0: never)")->capture_default_str();
    app->add_option("--trial-interval", o->job.trial_interval, "Pose trials every this many iterations (0: none) [default: 2]")->check(CLI::Range(0, 1000000));
    app->add_option("--trials", o->job.trials, "Poses each jammed molecule tries per round [default: 32]")->check(CLI::Range(1, 100000));
    app->add_flag("--remove-unresolved", o->job.remove_unresolved, "If the packing fails, remove the molecules still in violation (the most violating first) and write the rest");
    app->add_flag("--overwrite", o->overwrite, "Replace existing output files");
    app->add_flag("-q,--quiet", o->quiet, "No progress or notes");
    return {app, [o] {
                if (!o->input_option.empty()) {
                    if (!o->input.empty()) throw std::invalid_argument("the input is given twice (INPUT and -i): give it once");
                    o->input = o->input_option;
                }
                return run_pack_command(*o);
            }};
}

} // namespace declash::cli
