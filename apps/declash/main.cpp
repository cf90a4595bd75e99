// declash: one binary, one file per subcommand (cmd_*.cpp), dispatched here.
#include <cstdio>
#include <exception>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/engine/simd.hpp"
#include "declash/runs/distributed_solver.hpp"

namespace {

// A failure under mpirun ends every process (the others would wait for this one forever).
int failed(int code) {
    declash::abort_processes(code);
    return code;
}

} // namespace

int main(int argc, char** argv) {
    using namespace declash::cli;
    const declash::ProcessSession session(argc, argv); // MPI, when launched by mpirun
    CLI::App app{"declash: detect and resolve steric clashes between rigid molecules"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "declash 0.1.0");
    const Subcommand commands[] = {add_vesicle_command(app), add_check_command(app),
                                   add_bench_command(app), add_resolve_command(app),
                                   add_pack_command(app), add_bilayer_command(app)};
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? exit_ok : exit_error;
    }
    // DECLASH_SIMD (engine/simd.hpp): an unknown path, or one this CPU cannot run, is refused
    // before any work.
    try {
        (void)declash::simd_path();
    } catch (const std::exception& e) {
        fmt::print(stderr, "declash: {}\n", e.what());
        return exit_error;
    }
    // Under mpirun with several processes only vesicle splits its work; the others would run
    // the same job N times and write the same files at once.
    const declash::Processes& processes = declash::processes();
    if (processes.count > 1 && !commands[0].app->parsed()) {
        if (processes.rank == 0)
            fmt::print(stderr, "declash: error: only `declash vesicle` runs over several processes so far "
                               "(mpirun -np {}); run this command as one process\n", processes.count);
        return exit_error;
    }
    const std::string who = processes.count > 1 ? fmt::format(" (process {} of {})", processes.rank, processes.count) : "";
    try {
        for (const Subcommand& c : commands)
            if (c.app->parsed()) return c.run();
    } catch (const BackendUnavailable& e) {
        fmt::print(stderr, "declash{}: {}\n", who, e.what());
        return failed(exit_error);
    } catch (const std::exception& e) {
        fmt::print(stderr, "declash{}: error: {}\n", who, e.what());
        return failed(exit_error);
    }
    return exit_error;
}
