// declash-view: the application loop, panels, input and headless mode (see viewer_app.hpp).
#include "viewer_app.hpp"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <memory>
#include <stdexcept>

#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <fmt/format.h>
#include <imgui.h>
#include <stb_image_write.h>

#include "camera.hpp"
#include "offscreen.hpp"
#include "declash/engine/preset.hpp"
#include "declash/io/output_files.hpp"
#include "declash/runs/runs.hpp"
#include "solver_worker.hpp"
#if defined(DECLASH_HAVE_GPU)
#include "gpu_driver.hpp"
#else
namespace declash::view { // --backend gpu is refused at start-up in this build
class GpuDriver {
public:
    bool advance(SceneSnapshot&) { return false; }
    void set_paused(bool) {}
    void request_step() {}
};
} // namespace declash::view
#endif

namespace declash::view {

namespace {

using clock_type = std::chrono::steady_clock;

// Set by SIGINT / SIGTERM: the interactive loop closes the window as if its close box was hit.
volatile std::sig_atomic_t close_requested = 0;
extern "C" void request_close(int) { close_requested = 1; }

double ms_between(clock_type::time_point a, clock_type::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// A text field bound to a std::string (ImGui 1.86 edits char buffers).
struct PathField {
    char text[1024] = {};
    void set(const std::string& s) { std::snprintf(text, sizeof text, "%s", s.c_str()); }
    std::string get() const { return text; }
};

struct GlfwSession {
    GlfwSession() {
        glfwSetErrorCallback([](int code, const char* text) {
            std::fprintf(stderr, "declash-view: GLFW error %d: %s\n", code, text);
        });
        if (!glfwInit())
            throw std::runtime_error("cannot initialise GLFW (no display? for pictures without one "
                                     "run the headless mode under xvfb-run -a)");
    }
    ~GlfwSession() { glfwTerminate(); }
};

class Viewer {
public:
    explicit Viewer(const ViewerConfig& config);
    ~Viewer();
    int run();

private:
    // Builds the scene now (start-up, headless) or on a background thread while the current
    // scene keeps running (the editor); install_scene() swaps the built scene in.
    void rebuild(const SceneSetup& setup, const SolverSettings& settings);
    void start_rebuild(const SceneSetup& setup, const SolverSettings& settings);
    void finish_rebuild(); // installs a finished background build, reports its error
    void install_scene(BuiltScene next, const SceneSetup& setup, const SolverSettings& settings);
    void apply_settings(const SolverSettings& settings);
    void start_worker(bool paused);
    void reset_view() { camera_ = OrbitCamera(); camera_.frame(built_.scene.centre, scene_reach_); }
    void render_frame(int width, int height);
    void draw_panels();
    void editor_panel();
    void stats_panel();
    void help_panel();
    void handle_input();
    std::string png_of_current_frame(int width, int height) const;
    void export_model(const std::string& path, bool overwrite) const;
    void save_preset(const std::string& path, bool overwrite) const;
    void save_screenshot(const std::string& path, bool overwrite, int width, int height) const;
    void note(const std::string& message);
    int run_headless();
    int run_interactive();

    ViewerConfig config_;
    GlfwSession glfw_;
    GLFWwindow* window_ = nullptr;
    bool imgui_ready_ = false;
    std::unique_ptr<Renderer> renderer_;
    std::unique_ptr<OffscreenTarget> framebuffer_;

    SceneSetup setup_;          // what the scene was built from
    SolverSettings settings_;   // what the solver runs with
    SceneSetup edit_setup_;     // the editor's values (applied by "Update setup")
    SolverSettings edit_settings_;
    BuiltScene built_;
    std::vector<Leaflet> leaflets_; // per molecule (fixed for a built scene)
    std::unique_ptr<SolverWorker> worker_;
    std::unique_ptr<GpuDriver> gpu_; // --backend gpu instead of worker_
    bool use_gpu() const { return config_.backend == "gpu"; }
    void set_solver_paused(bool paused) {
        if (worker_) worker_->set_paused(paused);
        if (gpu_) gpu_->set_paused(paused);
    }
    void request_solver_step() {
        if (worker_) worker_->request_step();
        if (gpu_) gpu_->request_step();
    }
    std::future<BuiltScene> pending_build_; // a background build (editor), if any
    SceneSetup pending_setup_;
    SolverSettings pending_settings_;
    SceneSnapshot snapshot_;
    std::vector<double> step_ms_; // of every snapshot shown (for the stats)

    OrbitCamera camera_;
    float scene_reach_ = 1.0f; // Å from the scene centre to the farthest atom (for framing)
    ViewOptions view_;
    Palette palette_;
    bool show_help_ = false, paused_ = false, overwrite_ = false;
    bool screenshot_requested_ = false;
    PathField lipid_field_, preset_field_, export_field_, screenshot_field_;
    std::string message_;
};

Viewer::Viewer(const ViewerConfig& config) : config_(config) {
#if !defined(DECLASH_HAVE_GPU)
    if (use_gpu())
        throw std::runtime_error("--backend gpu: this declash-view was built without the GPU backend");
#endif
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_VISIBLE, config.headless ? GLFW_FALSE : GLFW_TRUE);
    window_ = glfwCreateWindow(config.width, config.height, "declash-view", nullptr, nullptr);
    if (!window_)
        throw std::runtime_error(std::string(use_gpu() ? "--backend gpu: no OpenGL 4.5 compute-capable device found: " : "") +
                                 "cannot open an OpenGL 4.5 core window (driver too old? Mesa's "
                                 "llvmpipe provides 4.5)");
    glfwMakeContextCurrent(window_);
    glfwSwapInterval(config.headless ? 0 : 1);
    if (epoxy_gl_version() < 45)
        throw std::runtime_error(fmt::format("OpenGL 4.5 is needed, the context has {}.{}",
                                             epoxy_gl_version() / 10, epoxy_gl_version() % 10));
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr; // no imgui.ini left behind
    ImGui::StyleColorsDark();
    ImGui::GetStyle().Colors[ImGuiCol_WindowBg].w = 0.8f; // the scene shows through the panels
    ImGui_ImplGlfw_InitForOpenGL(window_, true);
    ImGui_ImplOpenGL3_Init("#version 450");
    imgui_ready_ = true;
    renderer_ = std::make_unique<Renderer>();
    if (config.headless) framebuffer_ = std::make_unique<OffscreenTarget>(config.width, config.height);

    view_ = config.view;
    paused_ = config.start_paused;
    overwrite_ = config.overwrite;
    edit_setup_ = config.setup;
    edit_settings_ = config.settings;
    lipid_field_.set(config.setup.lipid);
    preset_field_.set(config.save_preset.empty() ? "declash-view-preset.json" : config.save_preset);
    export_field_.set(config.export_path.empty() ? "declash-view.cif" : config.export_path);
    screenshot_field_.set(config.screenshot.empty() ? "declash-view.png" : config.screenshot);
    rebuild(config.setup, config.settings);
}

Viewer::~Viewer() {
    worker_.reset(); // joins the solver thread before the scene goes
    gpu_.reset();    // its buffers go while the context is current
    renderer_.reset();
    framebuffer_.reset();
    if (imgui_ready_) {
        ImGui_ImplOpenGL3_Shutdown();
        ImGui_ImplGlfw_Shutdown();
        ImGui::DestroyContext();
    }
    if (window_) glfwDestroyWindow(window_);
}

void Viewer::note(const std::string& message) {
    message_ = message;
    if (!config_.quiet) std::fprintf(stderr, "declash-view: %s\n", message.c_str());
}

void Viewer::rebuild(const SceneSetup& setup, const SolverSettings& settings) {
    validate(settings);
    install_scene(build_scene(setup, settings), setup, settings);
}

void Viewer::start_rebuild(const SceneSetup& setup, const SolverSettings& settings) {
    if (pending_build_.valid()) throw std::runtime_error("a scene is being built already");
    validate(settings);
    pending_setup_ = setup;
    pending_settings_ = settings;
    pending_build_ = std::async(std::launch::async, [setup, settings] { return build_scene(setup, settings); });
    note("building the scene (the current one keeps running)...");
}

void Viewer::finish_rebuild() {
    if (!pending_build_.valid() ||
        pending_build_.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
        return;
    try {
        install_scene(pending_build_.get(), pending_setup_, pending_settings_);
        note("scene rebuilt");
    } catch (const std::exception& e) {
        note(std::string("building the scene failed: ") + e.what());
    }
}

void Viewer::install_scene(BuiltScene next, const SceneSetup& setup, const SolverSettings& settings) {
    worker_.reset(); // stops the old scene's solver before its scene goes
    gpu_.reset();
    built_ = std::move(next);
    setup_ = setup;
    settings_ = settings;
    leaflets_.clear();
    for (const Molecule& m : built_.scene.molecules) leaflets_.push_back(m.leaflet);
    renderer_->set_scene(built_.scene);
    scene_reach_ = 1.0f;
    for (const Molecule& m : built_.scene.molecules)
        scene_reach_ = std::max(scene_reach_, glm::length(m.position - built_.scene.centre) +
                                                  built_.scene.types[m.type].bounding_radius);
    reset_view();
    step_ms_.clear();
    start_worker(paused_);
    if (!config_.quiet)
        std::fprintf(stderr, "declash-view: %zu lipids (%zu atoms) from %s, mid-plane radius %.1f Å\n%s",
                     built_.scene.molecules.size(), built_.scene.atom_count(),
                     built_.lipid_path.c_str(), built_.plan.radius, built_.notes.c_str());
}

void Viewer::apply_settings(const SolverSettings& settings) {
    validate(settings); // throws std::invalid_argument naming the parameter
    worker_.reset();    // stops at a step boundary
#if defined(DECLASH_HAVE_GPU)
    if (gpu_) gpu_->solver().sync_scene(); // the new solver starts from the current poses
#endif
    gpu_.reset();
    settings_ = settings;
    start_worker(paused_);
}

void Viewer::start_worker(bool paused) {
#if defined(DECLASH_HAVE_GPU)
    if (use_gpu()) {
        std::vector<std::string> notes;
        settings_ = gpu::gpu_settings(settings_, &notes); // pose trials off, said once
        for (const std::string& n : notes) note(n);
        try {
            gpu_ = std::make_unique<GpuDriver>(built_.scene, settings_);
        } catch (const gpu::GpuUnavailable& e) {
            throw std::runtime_error(
                std::string("--backend gpu: no OpenGL 4.5 compute-capable device found (") + e.what() + ")");
        }
        gpu_->set_paused(paused);
        snapshot_.version = 0;
        return;
    }
#endif
    worker_ = std::make_unique<SolverWorker>(built_.scene, settings_);
    worker_->set_collect_sorted_atoms(view_.sorted_order);
    snapshot_.version = 0; // versions start again with the new worker
    worker_->start(paused);
}

void Viewer::render_frame(int width, int height) {
    const bool was_settled = snapshot_.version > 0 && (snapshot_.resting || snapshot_.capped);
    const bool updated = gpu_ ? gpu_->advance(snapshot_) : worker_->take_latest(snapshot_);
#if defined(DECLASH_HAVE_GPU)
    if (gpu_ && snapshot_.version > 0) // every frame: the solver's buffers, no read-back
        renderer_->update_instances_from_solver(gpu_->solver().pose_buffer(),
                                                gpu_->solver().orientation_buffer(), gpu_->types());
#endif
    if (updated) {
        if (!gpu_) renderer_->update_instances(snapshot_);
        if (snapshot_.iterations > 0) step_ms_.push_back(snapshot_.step_ms);
        if (!was_settled && (snapshot_.resting || snapshot_.capped))
            note(fmt::format("solver {} after {} iterations",
                             snapshot_.resting ? "at rest" : "stopped at its iteration cap",
                             snapshot_.iterations));
    }
    if (framebuffer_) glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_->framebuffer());
    glViewport(0, 0, width, height);
    glClearColor(palette_.background[0], palette_.background[1], palette_.background[2], 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    const float aspect = float(width) / float(std::max(1, height));
    renderer_->draw(camera_.view(), camera_.projection(aspect), view_, palette_);
    if (config_.show_ui) {
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGuiIO& io = ImGui::GetIO();
        if (framebuffer_) { // the offscreen image, not the (hidden) window, is the display
            io.DisplaySize = ImVec2(float(width), float(height));
            io.DisplayFramebufferScale = ImVec2(1, 1);
        }
        ImGui::NewFrame();
        draw_panels();
        ImGui::Render();
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    }
}

std::string Viewer::png_of_current_frame(int width, int height) const {
    const std::vector<uint8_t> pixels =
        framebuffer_ ? read_rgb(framebuffer_->framebuffer(), GL_COLOR_ATTACHMENT0, width, height)
                     : read_rgb(0, GL_BACK, width, height);
    std::string png;
    const int ok = stbi_write_png_to_func(
        [](void* context, void* data, int size) {
            static_cast<std::string*>(context)->append(static_cast<const char*>(data), size_t(size));
        },
        &png, width, height, 3, pixels.data(), width * 3);
    if (!ok) throw std::runtime_error("PNG encoding failed");
    return png;
}

void Viewer::save_screenshot(const std::string& path, bool overwrite, int width, int height) const {
    check_output_path(path, overwrite);
    OutputBatch files(overwrite);
    files.add_text(path, png_of_current_frame(width, height));
    files.publish();
}

void Viewer::export_model(const std::string& path, bool overwrite) const {
#if defined(DECLASH_HAVE_GPU)
    if (gpu_) { // read back once: the poses and the world atoms of the last measurement
        if (snapshot_.version == 0)
            throw std::runtime_error("nothing to export yet (the solver has not measured the scene)");
        check_output_path(path, overwrite);
        gpu::GpuSolver& solver = gpu_->solver();
        solver.sync_scene(); // the scene is the render thread's own on this backend
        OutputBatch files(overwrite);
        files.add_scene_mmcif(path, built_.scene, declash::vesicle_title(built_.scene, built_.plan.radius, 0),
                              solver.world_x().data(), solver.world_y().data(), solver.world_z().data());
        files.publish();
        return;
    }
#endif
    if (snapshot_.version == 0 || snapshot_.positions.size() != built_.scene.molecules.size())
        throw std::runtime_error("nothing to export yet (the solver has not measured the scene)");
    check_output_path(path, overwrite);
    // The model as shown: the snapshot's poses and conformers (the worker owns the live scene).
    Scene model;
    model.types = built_.scene.types; // never changed by the solver
    model.centre = built_.scene.centre;
    model.molecules.resize(snapshot_.positions.size());
    for (size_t m = 0; m < model.molecules.size(); ++m) {
        Molecule& mol = model.molecules[m];
        mol.type = snapshot_.types[m];
        mol.leaflet = leaflets_[m];
        mol.position = snapshot_.positions[m];
        mol.orientation = snapshot_.orientations[m];
    }
    std::vector<float> x, y, z;
    world_coordinates(model, x, y, z);
    OutputBatch files(overwrite);
    files.add_scene_mmcif(path, model, declash::vesicle_title(model, built_.plan.radius, 0), x.data(), y.data(), z.data());
    files.publish();
}

void Viewer::save_preset(const std::string& path, bool overwrite) const {
    check_output_path(path, overwrite);
    OutputBatch files(overwrite);
    files.add_text(path, preset_to_json(settings_));
    files.publish();
}

// ---- panels -------------------------------------------------------------------------------

void Viewer::draw_panels() {
    editor_panel();
    stats_panel();
    if (show_help_) help_panel();
}

void Viewer::editor_panel() {
    ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(380, 0), ImGuiCond_FirstUseEver);
    ImGui::Begin("Editor");
    ImGui::PushItemWidth(170); // leaves room for the labels
    // Each action reports its error in the message line instead of stopping the viewer.
    auto attempt = [&](const char* what, auto&& action) {
        try {
            action();
        } catch (const std::exception& e) {
            note(fmt::format("{} failed: {}", what, e.what()));
        }
    };

    if (ImGui::CollapsingHeader("Setup", ImGuiTreeNodeFlags_DefaultOpen)) {
        ImGui::InputText("molecule file", lipid_field_.text, sizeof lipid_field_.text);
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("FILE[:RESNAME], PDB or mmCIF; empty = Debian's POPC conformers");
        ImGui::InputScalar("molecules", ImGuiDataType_U64, &edit_setup_.lipids);
        if (ImGui::IsItemHovered()) ImGui::SetTooltip("total lipids; 0 = from atoms or radius");
        ImGui::InputScalar("atoms", ImGuiDataType_U64, &edit_setup_.atoms);
        ImGui::InputDouble("sphere radius (A)", &edit_setup_.radius, 0, 0, "%.1f");
        if (ImGui::IsItemHovered()) ImGui::SetTooltip("mid-plane radius; 0 = from the count");
        ImGui::InputDouble("area per lipid (A^2)", &edit_setup_.area_per_lipid, 0, 0, "%.1f");
        ImGui::Checkbox("force (over-full shells)", &edit_setup_.force);
        if (ImGui::Button("Update setup")) {
            edit_setup_.lipid = lipid_field_.get();
            SceneSetup s = edit_setup_;
            if (s.lipids > 0) s.atoms = 0; // the molecule count wins, as --lipids excludes --atoms
            attempt("update setup", [&] { start_rebuild(s, edit_settings_); });
        }
        ImGui::SameLine();
        if (ImGui::Button("Load molecule file")) {
            edit_setup_.lipid = lipid_field_.get();
            attempt("load molecule file", [&] { start_rebuild(edit_setup_, edit_settings_); });
        }
    }

    if (ImGui::CollapsingHeader("Solver", ImGuiTreeNodeFlags_DefaultOpen)) {
        SolverSettings& s = edit_settings_;
        bool changed = false; // applied when a control is released, the solver restarts
        auto applied = [&] { changed |= ImGui::IsItemDeactivatedAfterEdit(); };
        int model = s.force_model == ForceModel::overlap ? 0 : 1;
        if (ImGui::Combo("force model", &model, "overlap\0thesis\0")) {
            s.force_model = model == 0 ? ForceModel::overlap : ForceModel::thesis;
            changed = true;
        }
        ImGui::TextDisabled("thesis model force steps");
        ImGui::SliderFloat("k_force", &s.thesis.k_force, 0.0f, 10.0f, "%.3f"), applied();
        ImGui::SliderFloat("k_torque", &s.thesis.k_torque, 0.0f, 0.01f, "%.5f"), applied();
        ImGui::SliderFloat("k_spring", &s.thesis.k_spring, 0.0f, 0.1f, "%.4f"), applied();
        ImGui::SliderFloat("k_spring_torque", &s.thesis.k_spring_torque, 0.0f, 1.0f, "%.3f"), applied();
        if (ImGui::TreeNode("overlap model gains")) {
            ImGui::SliderFloat("translation gain", &s.overlap.translation_gain, 0.0f, 1.0f), applied();
            ImGui::SliderFloat("rotation gain", &s.overlap.rotation_gain, 0.0f, 1.0f), applied();
            ImGui::SliderFloat("max step (A)", &s.overlap.max_step, 0.01f, 2.0f), applied();
            ImGui::SliderFloat("spring rate", &s.overlap.spring_rate, 0.0f, 1.0f), applied();
            ImGui::SliderFloat("spring angle rate", &s.overlap.spring_angle_rate, 0.0f, 1.0f), applied();
            int interval = int(s.overlap.trial_interval), trials = int(s.overlap.trials);
            if (ImGui::SliderInt("trial interval", &interval, 0, 20)) s.overlap.trial_interval = uint32_t(interval);
            applied();
            if (ImGui::SliderInt("trials", &trials, 1, 128)) s.overlap.trials = uint32_t(trials);
            applied();
            ImGui::TreePop();
        }
        ImGui::SliderFloat("leeway position (A)", &s.leeway_position, 0.0f, 20.0f, "%.2f"), applied();
        ImGui::SliderFloat("leeway angle (deg)", &s.leeway_angle, 0.0f, 90.0f, "%.1f"), applied();
        ImGui::SliderFloat("contact distance (A)", &s.contact_distance, 0.5f, 5.0f, "%.2f"), applied();
        ImGui::SliderFloat("cell size (A)", &s.cell_size, 0.0f, 20.0f, "%.2f"), applied();
        if (ImGui::IsItemHovered()) ImGui::SetTooltip("0 = the contact distance (never smaller)");
        ImGui::InputScalar("max iterations", ImGuiDataType_U32, &s.max_iterations), applied();
        ImGui::InputScalar("seed", ImGuiDataType_U64, &s.seed), applied();
        if (ImGui::IsItemHovered()) ImGui::SetTooltip("pose trials now; vesicle placement on Update setup");
        if (changed) attempt("apply settings", [&] { apply_settings(s); });
    }

    if (ImGui::CollapsingHeader("Run", ImGuiTreeNodeFlags_DefaultOpen)) {
        if (ImGui::Button(paused_ ? "Resume" : "Pause")) {
            paused_ = !paused_;
            set_solver_paused(paused_);
        }
        ImGui::SameLine();
        if (ImGui::Button("Single step")) request_solver_step();
        ImGui::SameLine();
        if (ImGui::Button("Reset")) attempt("reset", [&] { start_rebuild(setup_, settings_); });
    }

    if (ImGui::CollapsingHeader("View")) {
        int colour = int(view_.colour);
        ImGui::RadioButton("state", &colour, 0);
        ImGui::SameLine();
        ImGui::RadioButton("molecule type", &colour, 1);
        ImGui::SameLine();
        ImGui::RadioButton("leaflet", &colour, 2);
        view_.colour = ColourMode(colour);
        ImGui::SliderFloat("atom size", &view_.radius_scale, 0.2f, 2.0f, "%.2f");
        ImGui::Checkbox("grid (every 10th cell)", &view_.show_grid);
        ImGui::SameLine();
        ImGui::Checkbox("axes", &view_.show_axes);
        ImGui::Checkbox("spheres", &view_.spheres);
        ImGui::SameLine();
        ImGui::Checkbox("molecule centres", &view_.molecule_centres);
        ImGui::Checkbox("atom positions", &view_.atom_points);
        ImGui::SameLine();
        if (ImGui::Checkbox("sorted cell order", &view_.sorted_order) && worker_)
            worker_->set_collect_sorted_atoms(view_.sorted_order);
        if (ImGui::Button("Reset view")) reset_view();
    }

    if (ImGui::CollapsingHeader("Files")) {
        ImGui::Checkbox("overwrite existing files", &overwrite_);
        ImGui::InputText("preset", preset_field_.text, sizeof preset_field_.text);
        if (ImGui::Button("Save preset"))
            attempt("save preset", [&] { save_preset(preset_field_.get(), overwrite_); note("wrote " + preset_field_.get()); });
        ImGui::SameLine();
        if (ImGui::Button("Load preset"))
            attempt("load preset", [&] {
                edit_settings_ = load_preset(preset_field_.get());
                apply_settings(edit_settings_);
                note("loaded " + preset_field_.get());
            });
        ImGui::InputText("model", export_field_.text, sizeof export_field_.text);
        if (ImGui::Button("Export mmCIF"))
            attempt("export", [&] { export_model(export_field_.get(), overwrite_); note("wrote " + export_field_.get()); });
        ImGui::InputText("screenshot", screenshot_field_.text, sizeof screenshot_field_.text);
        if (ImGui::Button("Save screenshot")) screenshot_requested_ = true;
    }
    if (!message_.empty()) ImGui::TextWrapped("%s", message_.c_str());
    ImGui::PopItemWidth();
    ImGui::End();
}

void Viewer::stats_panel() {
    const ImGuiIO& io = ImGui::GetIO();
    ImGui::SetNextWindowPos(ImVec2(io.DisplaySize.x - 290, 10), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(280, 0), ImGuiCond_FirstUseEver);
    ImGui::Begin("Stats");
    const SceneSnapshot& s = snapshot_;
    ImGui::Text("atoms            %zu", built_.scene.atom_count());
    ImGui::Text("molecules        %zu", built_.scene.molecules.size());
    ImGui::Text("colliding        %u", s.status.colliding_molecules);
    ImGui::Text("out of place     %u", s.status.out_of_place);
    ImGui::Text("iteration        %u", s.iterations);
    const char* state = s.version == 0 ? "measuring..."
                        : s.resting    ? "at rest"
                        : s.capped     ? "iteration cap reached"
                        : paused_      ? "paused"
                                       : "running";
    ImGui::Text("solver           %s", state);
    ImGui::Text("last step        %.1f ms", s.step_ms);
    ImGui::Text("frames/second    %.1f", io.Framerate);
    if (ImGui::BeginTable("stages", 2, ImGuiTableFlags_BordersInnerH)) {
        for (const StageInfo& stage : pipeline_stages) {
            ImGui::TableNextRow();
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(stage.name);
            ImGui::TableNextColumn();
            ImGui::Text("%8.2f ms", s.profile[stage.stage]);
        }
        ImGui::EndTable();
    }
    ImGui::Separator();
    auto swatch = [](const char* id, const float* rgb, const char* text) {
        ImGui::ColorButton(id, ImVec4(rgb[0], rgb[1], rgb[2], 1.0f), ImGuiColorEditFlags_NoTooltip,
                           ImVec2(14, 14));
        ImGui::SameLine();
        ImGui::TextUnformatted(text);
    };
    switch (view_.colour) {
    case ColourMode::state:
        swatch("##colliding", palette_.colliding, "colliding");
        swatch("##place", palette_.out_of_place, "out of place (no contact)");
        swatch("##rest", palette_.at_rest, "at rest");
        break;
    case ColourMode::leaflet:
        swatch("##outer", palette_.outer_leaflet, "outer leaflet");
        swatch("##inner", palette_.inner_leaflet, "inner leaflet");
        swatch("##none", palette_.no_leaflet, "no leaflet");
        break;
    case ColourMode::molecule_type:
        ImGui::TextUnformatted("one hue per molecule type (conformer)");
        break;
    }
    ImGui::TextDisabled("F1: help");
    ImGui::End();
}

void Viewer::help_panel() {
    ImGui::SetNextWindowPos(ImVec2(380, 10), ImGuiCond_FirstUseEver);
    ImGui::Begin("Help", &show_help_, ImGuiWindowFlags_AlwaysAutoResize);
    static const char* const lines[][2] = {
        {"left drag", "orbit"},           {"right / middle drag", "pan"},
        {"wheel", "zoom"},                {"Space", "pause / resume the solver"},
        {"N", "single step"},             {"F5", "reset the scene (rebuild it)"},
        {"R", "reset the view"},          {"C", "next colour mode"},
        {"G", "grid"},                    {"X", "axes"},
        {"U", "hide / show the panels"},  {"P", "save a screenshot"},
        {"F1 or H", "this help"},         {"Esc", "quit"},
    };
    if (ImGui::BeginTable("keys", 2)) {
        for (const auto& l : lines) {
            ImGui::TableNextRow();
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(l[0]);
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(l[1]);
        }
        ImGui::EndTable();
    }
    ImGui::End();
}

// ---- input --------------------------------------------------------------------------------

void Viewer::handle_input() {
    const ImGuiIO& io = ImGui::GetIO();
    if (!io.WantCaptureMouse) {
        if (io.MouseDown[0] && !io.KeyShift) camera_.orbit(io.MouseDelta.x, io.MouseDelta.y);
        if (io.MouseDown[1] || io.MouseDown[2] || (io.MouseDown[0] && io.KeyShift))
            camera_.pan(io.MouseDelta.x, io.MouseDelta.y, io.DisplaySize.x, io.DisplaySize.y);
        if (io.MouseWheel != 0) camera_.zoom(io.MouseWheel);
    }
    if (io.WantCaptureKeyboard) return;
    auto pressed = [](int key) { return ImGui::IsKeyPressed(key, false); };
    if (pressed(GLFW_KEY_SPACE)) {
        paused_ = !paused_;
        set_solver_paused(paused_);
    }
    if (pressed(GLFW_KEY_N)) request_solver_step();
    if (pressed(GLFW_KEY_F5)) {
        try {
            start_rebuild(setup_, settings_);
        } catch (const std::exception& e) {
            note(std::string("reset failed: ") + e.what());
        }
    }
    if (pressed(GLFW_KEY_R)) {
        reset_view();
        note("view reset");
    }
    if (pressed(GLFW_KEY_C)) view_.colour = ColourMode((int(view_.colour) + 1) % 3);
    if (pressed(GLFW_KEY_G)) view_.show_grid = !view_.show_grid;
    if (pressed(GLFW_KEY_X)) view_.show_axes = !view_.show_axes;
    if (pressed(GLFW_KEY_U)) {
        config_.show_ui = !config_.show_ui;
        note(config_.show_ui ? "panels shown" : "panels hidden");
    }
    if (pressed(GLFW_KEY_P)) screenshot_requested_ = true;
    if (pressed(GLFW_KEY_F1) || pressed(GLFW_KEY_H)) show_help_ = !show_help_;
    if (pressed(GLFW_KEY_ESCAPE)) glfwSetWindowShouldClose(window_, GLFW_TRUE);
}

// ---- loops --------------------------------------------------------------------------------

int Viewer::run_interactive() {
    uint64_t frames = 0;
    while (!glfwWindowShouldClose(window_) && !close_requested) {
        glfwPollEvents();
        int width = 0, height = 0;
        glfwGetFramebufferSize(window_, &width, &height);
        if (width == 0 || height == 0) { // minimised
            glfwWaitEventsTimeout(0.1);
            continue;
        }
        // With the panels hidden ImGui gets no frame, so the keys (U to bring them back) and
        // the camera need one anyway.
        if (!config_.show_ui) {
            ImGui_ImplOpenGL3_NewFrame();
            ImGui_ImplGlfw_NewFrame();
            ImGui::NewFrame();
            ImGui::EndFrame();
        }
        handle_input();
        finish_rebuild();
        render_frame(width, height);
        if (screenshot_requested_) {
            screenshot_requested_ = false;
            try {
                save_screenshot(screenshot_field_.get(), overwrite_, width, height);
                note("wrote " + screenshot_field_.get());
            } catch (const std::exception& e) {
                note(std::string("screenshot failed: ") + e.what());
            }
        }
        glfwSwapBuffers(window_);
        ++frames;
    }
    if (!config_.quiet)
        std::fprintf(stderr, "declash-view: closed after %llu frames at iteration %u (%s)\n",
                     static_cast<unsigned long long>(frames), snapshot_.iterations,
                     snapshot_.resting ? "at rest" : "still running");
    return 0; // the destructor stops the solver thread at its step boundary
}

int Viewer::run_headless() {
    const int w = config_.width, h = config_.height;
    OutputBatch files(config_.overwrite); // everything published together at the end
    if (!config_.save_preset.empty()) files.add_text(config_.save_preset, preset_to_json(settings_));
    // wait_for_snapshot(v): until a snapshot newer than v exists; false when interrupted.
    auto wait_for_snapshot = [&](uint64_t seen) {
        if (gpu_) return !close_requested; // it steps in render_frame, on this thread
        while (!worker_->wait_newer_for(seen, std::chrono::milliseconds(100)))
            if (close_requested || !worker_->running()) return false;
        return !close_requested;
    };
    if (!wait_for_snapshot(0)) // the first frame shows the measured initial state
        throw std::runtime_error("interrupted before the first frame; nothing written");
    std::vector<double> frame_ms;
    for (int frame = 1;; ++frame) {
        if (close_requested) throw std::runtime_error("interrupted; nothing written");
        const auto t0 = clock_type::now();
        render_frame(w, h);
        glFinish();
        frame_ms.push_back(ms_between(t0, clock_type::now()));
        if (frame == 1 && !config_.screenshot_first.empty())
            files.add_text(config_.screenshot_first, png_of_current_frame(w, h));
        const bool settled = snapshot_.resting || snapshot_.capped;
        if (frame >= config_.frames && (!config_.until_rest || settled)) break;
        // Until rest, one frame per solver step (a software renderer would otherwise take the
        // cores from the solver while drawing the same poses again).
        if (config_.until_rest && frame >= config_.frames && !wait_for_snapshot(snapshot_.version))
            throw std::runtime_error("interrupted; nothing written");
    }
    if (!config_.screenshot.empty()) files.add_text(config_.screenshot, png_of_current_frame(w, h));
    if (!config_.export_path.empty()) export_model(config_.export_path, config_.overwrite);
    files.publish();
    if (!config_.quiet) {
        std::vector<double> later(frame_ms.begin() + (frame_ms.size() > 1 ? 1 : 0), frame_ms.end());
        std::fprintf(stderr,
                     "declash-view: %zu frames of %dx%d, median frame %.1f ms (first excluded); "
                     "solver %u iterations, median %.1f ms per step; %s\n",
                     frame_ms.size(), w, h, median(later), snapshot_.iterations, median(step_ms_),
                     snapshot_.resting ? "at rest" : snapshot_.capped ? "iteration cap reached" : "still running");
    }
    if (config_.until_rest && !snapshot_.resting) return 1;
    return 0;
}

int Viewer::run() { return config_.headless ? run_headless() : run_interactive(); }

} // namespace

int run_viewer(const ViewerConfig& config) {
    // Ctrl+C / SIGTERM: the window closes as if its close box was hit; a headless run stops
    // without publishing anything. Set before the (possibly long) scene build.
    std::signal(SIGINT, request_close);
    std::signal(SIGTERM, request_close);
    try {
        Viewer viewer(config);
        return viewer.run();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "declash-view: error: %s\n", e.what());
        return 2;
    }
}

} // namespace declash::view
