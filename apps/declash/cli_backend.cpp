// --backend cpu|gpu of `declash vesicle` and `declash bench`: the headless OpenGL context of the
// GPU backend (EGL, no display needed) and the solver of the chosen backend. A missing device or
// driver is an error (exit 2), never a silent fall back to the CPU.
#include <fmt/format.h>

#include "cli_common.hpp"

#if defined(DECLASH_HAVE_GPU)
#include "declash/gpu/gpu_backend.hpp"
#endif

namespace declash::cli {

void add_backend_option(CLI::App* app, std::string& backend) {
    app->add_option("--backend", backend,
                    "Solver backend: cpu, or gpu (OpenGL 4.5 compute through a headless EGL "
                    "context; no pose trials, see ARCHITECTURE.md)")
        ->capture_default_str()->check(CLI::IsMember({"cpu", "gpu"}));
}

std::shared_ptr<void> open_backend(const std::string& backend, bool quiet) {
    if (backend != "gpu") return nullptr;
#if defined(DECLASH_HAVE_GPU)
    try {
        auto context = std::make_shared<gpu::HeadlessContext>();
        if (!quiet) fmt::print(stderr, "gpu: {}\n", context->renderer());
        return context;
    } catch (const gpu::GpuUnavailable& e) {
        throw BackendUnavailable(fmt::format(
            "--backend gpu: no OpenGL 4.5 compute-capable device found ({})", e.what()));
    }
#else
    (void)quiet;
    throw BackendUnavailable("--backend gpu: this declash was built without the GPU backend "
                             "(libepoxy was not found when it was configured)");
#endif
}

SolverSettings backend_settings(const std::string& backend, const SolverSettings& settings,
                                std::vector<std::string>* notes) {
#if defined(DECLASH_HAVE_GPU)
    if (backend == "gpu") return gpu::gpu_settings(settings, notes);
#endif
    (void)backend;
    (void)notes;
    return settings;
}

std::unique_ptr<StepSolver> make_step_solver(const std::string& backend, Scene& scene,
                                             const SolverSettings& settings) {
#if defined(DECLASH_HAVE_GPU)
    if (backend == "gpu") {
        try {
            return std::make_unique<gpu::GpuSolver>(scene, settings);
        } catch (const gpu::GpuUnavailable& e) {
            throw BackendUnavailable(fmt::format("--backend gpu: {}", e.what()));
        }
    }
#endif
    (void)backend;
    return std::make_unique<Solver>(scene, settings);
}

} // namespace declash::cli
