// The pack run loop (run_pack: until rest, the cap, or no new low of unresolved molecules) and
// --remove-unresolved (see runs/pack_solve.hpp).
#include <algorithm>
#include <chrono>
#include <numeric>

#include "declash/builders/pack_check.hpp"
#include "declash/runs/pack_solve.hpp"
#include "declash/runs/greedy_removal.hpp"

namespace declash {

PackRunResult run_pack(StepSolver& solver, uint32_t stall_iterations,
                       const std::function<void(const StepStatus&, double)>& progress,
                       const std::function<bool()>& passes_test) {
    const auto start = std::chrono::steady_clock::now();
    auto seconds = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    PackRunResult r;
    r.best_unresolved = std::numeric_limits<uint32_t>::max();
    uint32_t best_at = 0;
    StepStatus status;
    const uint32_t cap = solver.settings().max_iterations;
    uint32_t collision_free = 0, next_test = 1; // steps with only molecules out of place
    while (solver.iterations() < cap) {
        status = solver.step();
        if (progress) progress(status, seconds());
        if (status.resting) break;
        if (passes_test && status.colliding_molecules == 0 && ++collision_free == next_test) {
            next_test += std::min<uint32_t>(next_test, 16);
            solver.sync_scene(); // the test reads the scene
            if (passes_test()) {
                r.passed_test = true;
                break;
            }
        }
        const uint32_t unresolved = status.colliding_molecules + status.out_of_place;
        if (unresolved < r.best_unresolved) {
            r.best_unresolved = unresolved;
            best_at = solver.iterations();
        } else if (stall_iterations > 0 && solver.iterations() - best_at >= stall_iterations) {
            r.stalled = true;
            break;
        }
    }
    if (!status.resting) status = solver.step(/*move=*/false);
    solver.sync_scene(); // the scene holds the final poses (several processes: all of them)
    r.best_unresolved = std::min(r.best_unresolved, status.colliding_molecules + status.out_of_place);
    r.run.iterations = solver.iterations();
    r.run.converged = status.resting;
    r.run.final_status = status;
    r.run.seconds = seconds();
    r.run.total = solver.total_profile();
    return r;
}

void remove_molecules(PackScene& pack, const std::vector<uint8_t>& gone, std::vector<float>* x,
                      std::vector<float>* y, std::vector<float>* z) {
    const std::vector<uint32_t> first = atom_offsets(pack.scene);
    const size_t molecules = pack.scene.molecules.size();
    PackScene kept;
    kept.scene.types = std::move(pack.scene.types);
    kept.scene.type_constraints = std::move(pack.scene.type_constraints);
    kept.scene.periodic = pack.scene.periodic;
    kept.scene.centre = pack.scene.centre;
    kept.uniform_radius = pack.uniform_radius;
    kept.radius_floor = pack.radius_floor;
    kept.notes = std::move(pack.notes);
    std::vector<float> nx, ny, nz;
    for (size_t m = 0; m < molecules; ++m) {
        if (gone[m]) continue;
        kept.scene.molecules.push_back(pack.scene.molecules[m]);
        kept.scene.fixed.push_back(pack.scene.fixed[m]);
        kept.structure_of.push_back(pack.structure_of[m]);
        kept.copy_of.push_back(pack.copy_of[m]);
        for (uint32_t a = first[m]; a < first[m + 1]; ++a) {
            if (x) { nx.push_back((*x)[a]); ny.push_back((*y)[a]); nz.push_back((*z)[a]); }
            kept.atom_radius.push_back(pack.atom_radius[a]);
        }
    }
    pack = std::move(kept);
    if (x) { *x = std::move(nx); *y = std::move(ny); *z = std::move(nz); }
}

std::vector<uint32_t> remove_unresolved(const PackInput& input, PackScene& pack,
                                        std::vector<float>& x, std::vector<float>& y,
                                        std::vector<float>& z, int threads) {
    std::vector<uint32_t> removed;
    for (int round = 0; round < 8; ++round) {
        PackUnresolved u = find_unresolved(input, pack, x.data(), y.data(), z.data(), threads);
        const size_t molecules = pack.scene.molecules.size();
        const std::vector<uint8_t> gone = greedy_removal(std::move(u.score), u.pairs, pack.scene.fixed);
        const bool any = std::find(gone.begin(), gone.end(), 1) != gone.end();
        if (!any) break;
        // Compact the scene and the coordinates.
        remove_molecules(pack, gone, &x, &y, &z);
        // Removed molecules, as indices of the original scene: map through earlier rounds.
        std::vector<uint32_t> index_before; // this round's scene index -> original index
        {
            std::vector<uint32_t> sorted = removed;
            std::sort(sorted.begin(), sorted.end());
            size_t r = 0;
            for (uint32_t orig = 0; index_before.size() < molecules; ++orig) {
                if (r < sorted.size() && sorted[r] == orig) { ++r; continue; }
                index_before.push_back(orig);
            }
        }
        for (size_t m = 0; m < molecules; ++m)
            if (gone[m]) removed.push_back(index_before[m]);
    }
    std::sort(removed.begin(), removed.end());
    return removed;
}

} // namespace declash
