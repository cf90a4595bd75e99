// The GPU backend: the solver's pipeline (pipeline.hpp) as OpenGL 4.5 compute shaders, in the
// library declash_gpu (src/gpu/, built when libepoxy is found; DECLASH_HAVE_GPU is then defined
// for its users). It runs on any OpenGL 4.5 driver with compute shaders and doubles
// (ARB_gpu_shader_fp64, core in 4.0): a GPU, or Mesa's llvmpipe on the CPU (the tests).
//
// What it runs: the grid pass in open space with one uniform contact distance, both force
// models, leaflet springs, integration. What it refuses (std::invalid_argument, naming the
// setting): per-atom radii, periodic boxes, region constraints, anchors and fixed molecules.
// Pose trials are not implemented on the GPU: gpu_settings() turns them off (trial_interval 0)
// and says so in a note; the GpuSolver itself refuses settings with trials on.
//
// Determinism: no float atomics anywhere. Counts and status counters are integer atomics; the
// scatter's order within a cell is made canonical (ascending atom index) by sorting each cell's
// slot range; per-atom results are written to their own element and each molecule's sums are a
// sequential sum over its atoms in atom order (a segmented reduction, one invocation per
// molecule). Two runs of the same input on the same driver give identical bits.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "declash/engine/contacts.hpp"
#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"
#include "declash/engine/solver.hpp"

namespace declash::gpu {

// No usable OpenGL 4.5 compute device or driver (what() says why).
struct GpuUnavailable : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// A headless OpenGL 4.5 core context through EGL (Mesa's surfaceless platform, else the device
// platform), current on the creating thread while it lives. Throws GpuUnavailable.
class HeadlessContext {
public:
    HeadlessContext();
    ~HeadlessContext();
    HeadlessContext(const HeadlessContext&) = delete;
    HeadlessContext& operator=(const HeadlessContext&) = delete;
    std::string renderer() const; // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"

private:
    void* display_ = nullptr;
    void* context_ = nullptr;
};

// Throws GpuUnavailable when the current context lacks OpenGL 4.5, compute shaders or doubles.
void require_compute_context();
// GL_RENDERER of the current context.
std::string current_renderer();

// Throws std::invalid_argument when the scene or settings need what the GPU backend lacks.
void check_gpu_support(const Scene& scene, const SolverSettings& settings);
// The settings the GPU backend runs for `settings`: pose trials off. Appends a note per change.
SolverSettings gpu_settings(const SolverSettings& settings, std::vector<std::string>* notes);

// The solver on the GPU. Needs a current OpenGL 4.5 context (HeadlessContext, or the viewer's
// window) on the calling thread for its whole life. The scene's molecules stay in GPU buffers
// between steps; sync_scene() writes them back, world_x() reads the world positions back.
class GpuSolver : public StepSolver {
public:
    GpuSolver(Scene& scene, const SolverSettings& settings);
    ~GpuSolver() override;
    GpuSolver(const GpuSolver&) = delete;
    GpuSolver& operator=(const GpuSolver&) = delete;

    StepStatus step(bool move = true) override;
    uint32_t iterations() const override { return iterations_; }
    const StageProfile& last_profile() const override { return last_; }
    const StageProfile& total_profile() const override { return total_; }
    const SolverSettings& settings() const override { return settings_; }
    int threads() const override { return 1; } // one host thread drives the device
    const std::vector<float>& world_x() const override { sync_world(); return x_; }
    const std::vector<float>& world_y() const override { sync_world(); return y_; }
    const std::vector<float>& world_z() const override { sync_world(); return z_; }
    const std::vector<uint32_t>& atom_body() const override { return body_; }
    void sync_scene() override;
    const char* backend() const override { return "gpu"; }

    // Per molecule, from the last step (read back on request).
    std::vector<MoleculeContact> molecule_contacts() const;
    std::vector<uint8_t> colliding() const;

    // The storage buffers (GL names) a renderer may bind in the same context: per molecule
    // vec4 (position xyz Å, state: 0 resting, 1 colliding, 2 out of place) and vec4 quaternion
    // (x, y, z, w), in molecule order; per type index uint, per molecule.
    unsigned pose_buffer() const;
    unsigned orientation_buffer() const;

    struct Impl;

private:
    void sync_world() const;

    Scene& scene_;
    SolverSettings settings_;
    uint32_t iterations_ = 0;
    StageProfile last_, total_;
    std::vector<uint32_t> body_;
    mutable std::vector<float> x_, y_, z_;
    mutable bool world_stale_ = true;
    std::unique_ptr<Impl> impl_;
};

// The contact stages alone (count, prefix sum, scatter, contacts, per-molecule sums) on given
// world positions, for tests: the same kernels as GpuSolver. x, y, z, body per atom in molecule
// order (body = molecule index, molecules contiguous and ascending), centres per molecule.
struct GpuContactResult {
    std::vector<AtomContact> atoms;          // atom order
    std::vector<MoleculeContact> molecules;
    // With want_pairs: every directed contact (i, j), i's list in the GPU's visiting order.
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
};
GpuContactResult gpu_contacts_for_positions(const std::vector<float>& x, const std::vector<float>& y,
                                            const std::vector<float>& z,
                                            const std::vector<uint32_t>& body,
                                            const std::vector<Vec3>& centres,
                                            const SolverSettings& settings, bool want_pairs);

} // namespace declash::gpu
