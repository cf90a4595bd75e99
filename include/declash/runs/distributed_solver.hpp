// Runs over several processes (issue 23): `mpirun -np N declash vesicle ...` splits the solve
// among N processes by space and writes the same bytes as one process.
//
// Every process builds the same scene (the builders are deterministic), then owns the molecules
// whose centroids lie in its domain of space: boxes from recursive bisection (each cut along the
// longest extent of the centroids it divides, placed so each side holds its processes' share of
// the atoms: a vesicle is a hollow shell, so equal volumes would not balance). A step runs one
// Solver (engine/solver.hpp) per process on a part of the scene: the molecules it owns and halo copies of the others' molecules that its own could touch in the
// step, pose trials included (ScenePart). After the step each process sends the molecules it
// owned to every process whose halo held them before the step or holds them now, with the
// state that pose trials read (MoleculeRunState); a molecule whose centroid left the domain is
// then owned by the process it moved to. Nothing of a step depends on which process computes
// a molecule: contact sums are in fixed point (order-free), trial draws follow the molecule's
// index in the whole scene, and the rest decision joins every process's counts. So the poses
// are the same bits for any number of processes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"
#include "declash/engine/solver.hpp"
#include "declash/io/mmcif_write.hpp"
#include "declash/io/output_files.hpp"

namespace declash {

// This process among those of its run: one unless launched by mpirun from a build with MPI.
struct Processes {
    int rank = 0;
    int count = 1;
    int on_this_host = 1; // processes of the run on this machine (threads are shared among them)
    bool distributed() const { return count > 1 || mpi; }
    bool mpi = false;     // MPI was started (mpirun, even with one process)
};

// Starts MPI when the process was launched by mpirun (and the build has MPI) and ends it when
// destroyed. Elsewhere nothing happens and processes() is one process. Keep one, in main.
class ProcessSession {
public:
    ProcessSession(int& argc, char**& argv);
    ~ProcessSession();
    ProcessSession(const ProcessSession&) = delete;
    ProcessSession& operator=(const ProcessSession&) = delete;
};

const Processes& processes();
// Whether this build can run distributed (it was configured with MPI).
bool have_mpi();
// Ends every process of the run with this exit code (MPI_Abort), after a failure on this one,
// so no process waits forever on the others. With one process it returns.
void abort_processes(int code);

// The solver of a run over processes(): every process calls it with the same scene. Throws
// std::logic_error in a build without MPI.
std::unique_ptr<StepSolver> make_distributed_solver(Scene& scene, const SolverSettings& settings);

// A file of `batch` written by every process at once: `write` writes its text to a sink in which
// process 0 makes the temporary and writes the text around the chunked tables (TextSink::put),
// and each process formats its share of every table's chunks (a contiguous run of chunks,
// TextSink::chunks) and writes it at its offset (the shares' lengths gathered before). Every
// process calls it with the same `write` over the same data; one process (or a .gz path, which
// cannot be written at offsets) writes alone, as OutputBatch::add_stream. A process streams its
// share of each table to a file of its own beside the temporary and copies it in, so it holds
// no table's text. A process whose `write` throws aborts them all (main.cpp).
void add_stream_together(OutputBatch& batch, const std::string& path, const std::function<void(TextSink&)>& write);

// The scene as mmCIF (OutputBatch::add_scene_mmcif's text), by add_stream_together.
void add_scene_mmcif_together(OutputBatch& batch, const std::string& path, const Scene& scene,
                              const std::string& title, const float* x, const float* y, const float* z,
                              const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds = nullptr,
                              const std::vector<TypeResidues>* residues = nullptr);

// What the exchange between processes cost, for the report (summed over the run's steps).
struct ExchangeStats {
    int processes = 1;
    float halo_width = 0;             // Å, around each domain
    uint64_t steps = 0;
    uint64_t owned_atoms = 0;         // this process's, at the last step
    uint64_t halo_atoms = 0;          // this process's halo copies' atoms, at the last step
    uint64_t molecules_sent = 0;      // records sent by this process, all steps
    uint64_t bytes_sent = 0;
    uint64_t migrations = 0;          // molecules whose owner changed (all processes)
    uint64_t part_builds = 0;         // parts (and their solvers) made: at the start and when one had to grow
    double exchange_seconds = 0;      // in the exchanges and joins (this process)
    double part_seconds = 0;          // building each step's part and its solver (this process)
};

// Per-process figures of a DistributedSolver's run as one JSON object (every process calls it:
// it gathers to all). Empty when the solver is not distributed.
nlohmann::json exchange_report(const StepSolver& solver);

} // namespace declash
