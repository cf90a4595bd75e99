// declash: one binary, one file per subcommand (cmd_*.cpp), dispatched here.
#include <chrono>
#include <cstdio>
#include <exception>
#include <new>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/engine/simd.hpp"
#include "declash/runs/distributed_solver.hpp"

namespace {

// Prints the failure and returns its exit code. Under mpirun with several processes it ends
// every process (the others would wait for this one forever). Bad input fails every process
// alike: the others wait a second, so that process 0 prints the message once and its abort
// ends them first; a failure of one process alone is still printed, naming it.
int failed(int code, const std::string& message) {
    const declash::Processes& p = declash::processes();
    if (p.count > 1 && p.rank != 0) std::this_thread::sleep_for(std::chrono::seconds(1));
    const std::string who = p.count > 1 ? fmt::format(" (process {} of {})", p.rank, p.count) : "";
    fmt::print(stderr, "declash{}: {}\n", who, message);
    std::fflush(stderr);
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
    // Under mpirun with several processes vesicle, pack and bilayer split their work; the others
    // would run the same job N times and write the same files at once.
    const declash::Processes& processes = declash::processes();
    const bool splits = commands[0].app->parsed() || commands[4].app->parsed() || commands[5].app->parsed();
    if (processes.count > 1 && !splits) {
        if (processes.rank == 0)
            fmt::print(stderr, "declash: error: only `declash vesicle`, `pack` and `bilayer` run over several processes "
                               "(mpirun -np {}); run this command as one process\n", processes.count);
        return exit_error;
    }
    try {
        for (const Subcommand& c : commands)
            if (c.app->parsed()) return c.run();
    } catch (const BackendUnavailable& e) {
        return failed(exit_error, e.what());
    } catch (const std::bad_alloc&) {
        return failed(exit_error, "error: out of memory (std::bad_alloc)");
    } catch (const std::exception& e) {
        return failed(exit_error, std::string("error: ") + e.what());
    }
    return exit_error;
}
