// declash-view: the application: window, camera input, editor/stats/help panels, the solver
// worker, and the headless mode (render frames offscreen, write PNGs, export, exit).
#pragma once

#include <cstdint>
#include <string>

#include "declash/engine/settings.hpp"
#include "renderer.hpp"
#include "scene_setup.hpp"

namespace declash::view {

struct ViewerConfig {
    SceneSetup setup;
    SolverSettings settings;
    ViewOptions view;
    int width = 1280, height = 800; // pixels, window or offscreen image
    bool show_ui = true;            // draw the panels (also into screenshots)
    bool start_paused = false;
    // "cpu": the Solver on a worker thread; "gpu": the GpuSolver on the render thread in the
    // window's context, drawn straight from its storage buffers (gpu_driver.hpp).
    std::string backend = "cpu";
    // Headless mode (no visible window): render `frames` frames, or until the solver rests
    // when until_rest, then write the outputs below and exit.
    bool headless = false;
    int frames = 0;
    bool until_rest = false;
    std::string screenshot, screenshot_first, save_preset, export_path;
    bool overwrite = false;
    bool quiet = false;
};

// Exit code: 0 done; 1 (headless --until-rest) the iteration cap was reached without rest;
// 2 an error (message on stderr).
int run_viewer(const ViewerConfig& config);

} // namespace declash::view
