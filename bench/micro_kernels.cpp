// Google Benchmark micro-benchmarks of the solver's kernels on the real test scene (a dense POPC
// vesicle of the requested size): the cell-grid build from molecule order and from the previous
// cell order, its prefix sum alone, the pair pass with the per-molecule sums fused in, and one
// full solver step. Built with the project (target declash_micro_bench), never run by the tests.
//   build/declash_micro_bench --benchmark_filter=Pair --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "declash/engine/cell_grid.hpp"
#include "declash/engine/contacts.hpp"
#include "declash/engine/solver.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/builders/vesicle.hpp"

namespace {

using namespace declash;

// One vesicle per size, built once and shared by all benchmarks.
const Scene& vesicle(uint64_t atoms) {
    static std::map<uint64_t, std::unique_ptr<Scene>> cache;
    auto& slot = cache[atoms];
    if (!slot) {
        const std::vector<MoleculeType> lipids =
            read_molecule_types(lipid_selection("", "", SolverSettings{}.contact_distance / 2.0f));
        VesicleRequest request;
        request.atoms = atoms;
        slot = std::make_unique<Scene>(build_vesicle(lipids, plan_vesicle(lipids, request), 1, 2));
    }
    return *slot;
}

struct Atoms {
    std::vector<float> x, y, z;
    std::vector<uint32_t> body;
    std::vector<uint32_t> first_atom;
    std::vector<Vec3> centres;
};

Atoms world_atoms(const Scene& scene) {
    Atoms a;
    world_coordinates(scene, a.x, a.y, a.z);
    a.first_atom = atom_offsets(scene);
    a.body.resize(a.x.size());
    for (size_t m = 0; m + 1 < a.first_atom.size(); ++m)
        for (uint32_t i = a.first_atom[m]; i < a.first_atom[m + 1]; ++i) a.body[i] = uint32_t(m);
    for (const Molecule& m : scene.molecules) a.centres.push_back(m.position);
    return a;
}

int threads_arg(const benchmark::State& state) { return int(state.range(1)); }

void BM_CellBuildFromMoleculeOrder(benchmark::State& state) {
    const Atoms a = world_atoms(vesicle(uint64_t(state.range(0))));
    CellGrid g;
    for (auto _ : state)
        build_cell_grid(g, a.x.data(), a.y.data(), a.z.data(), a.body.data(), a.x.size(), 2.0f,
                        threads_arg(state));
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(a.x.size()));
}

void BM_CellBuildFromCellOrder(benchmark::State& state) {
    const Atoms a = world_atoms(vesicle(uint64_t(state.range(0))));
    CellGrid first;
    build_cell_grid(first, a.x.data(), a.y.data(), a.z.data(), a.body.data(), a.x.size(), 2.0f, 1);
    // The solver's input: atoms in the previous build's cell order.
    const std::vector<float> x = first.x, y = first.y, z = first.z;
    const std::vector<uint32_t> body = first.body, atom = first.sorted_atom;
    CellGrid g;
    const int threads = threads_arg(state);
    for (auto _ : state) {
        grid_assign_cells(g, x.data(), y.data(), z.data(), x.size(), 2.0f,
                          default_max_cells(x.size()), threads);
        grid_count(g, threads);
        grid_prefix_sum(g, threads);
        grid_scatter(g, x.data(), y.data(), z.data(), body.data(), atom.data(), threads);
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(x.size()));
}

void BM_PrefixSum(benchmark::State& state) {
    const Atoms a = world_atoms(vesicle(uint64_t(state.range(0))));
    CellGrid g;
    grid_assign_cells(g, a.x.data(), a.y.data(), a.z.data(), a.x.size(), 2.0f,
                      default_max_cells(a.x.size()), 1);
    for (auto _ : state) {
        state.PauseTiming();
        grid_count(g, threads_arg(state));
        state.ResumeTiming();
        grid_prefix_sum(g, threads_arg(state));
    }
    state.counters["cells"] = double(g.cell_count());
}

// The pair pass over every molecule, with the per-molecule sums (the thesis's "detect
// collisions" plus "sum forces").
void BM_PairPassAndMoleculeSums(benchmark::State& state) {
    const Atoms a = world_atoms(vesicle(uint64_t(state.range(0))));
    CellGrid g;
    build_cell_grid(g, a.x.data(), a.y.data(), a.z.data(), a.body.data(), a.x.size(), 2.0f, 1);
    std::vector<uint32_t> all(a.centres.size());
    for (size_t m = 0; m < all.size(); ++m) all[m] = uint32_t(m);
    std::vector<MoleculeContact> sums(all.size());
    SolverSettings settings;
    settings.force_model = ForceModel::thesis;
    const ContactInput in{a.centres.data(), a.first_atom.data(), a.centres.size()};
    for (auto _ : state)
        contacts_grid(g, in, {all.data(), all.size()}, settings, {sums.data()}, threads_arg(state));
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(a.x.size()));
}

// One full iteration of the thesis model on every atom (what `declash bench` times).
void BM_SolverStep(benchmark::State& state) {
    Scene scene = vesicle(uint64_t(state.range(0)));
    SolverSettings settings;
    settings.force_model = ForceModel::thesis;
    settings.threads = threads_arg(state);
    Solver solver(scene, settings);
    solver.set_evaluate_all(true);
    solver.step();
    for (auto _ : state) solver.step();
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(scene.atom_count()));
}

void sizes(benchmark::internal::Benchmark* b) {
    for (int64_t atoms : {50'000, 200'000, 1'000'000})
        for (int64_t threads : {1, 2}) b->Args({atoms, threads});
    b->ArgNames({"atoms", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(BM_CellBuildFromMoleculeOrder)->Apply(sizes);
BENCHMARK(BM_CellBuildFromCellOrder)->Apply(sizes);
BENCHMARK(BM_PrefixSum)->Apply(sizes);
BENCHMARK(BM_PairPassAndMoleculeSums)->Apply(sizes);
BENCHMARK(BM_SolverStep)->Apply(sizes);

} // namespace

BENCHMARK_MAIN();
