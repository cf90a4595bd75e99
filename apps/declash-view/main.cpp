// declash-view: entry point. Parses the options (the same vesicle options and presets as
// `declash vesicle`), refuses bad ones with exit code 2, then opens the viewer or runs headless.
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "declash/engine/preset.hpp"
#include "declash/io/output_files.hpp"
#include "viewer_app.hpp"

namespace {

constexpr int exit_usage = 2;

int parse_and_run(int argc, char** argv) {
    using namespace declash;
    using namespace declash::view;
    CLI::App app{fmt::format(
        "declash-view: watch and edit the clash resolution of a lipid vesicle.\n"
        "Opens a window (OpenGL 4.5) with the default vesicle of ~{} atoms (smaller than the CLI's "
        "1M default so software rendering stays usable). Keys: F1 in the window.\n"
        "Headless (for pictures and tests): --frames N and/or --until-rest with --screenshot OUT.png",
        default_view_atoms)};
    ViewerConfig c;
    std::string preset, colour = "state";
    bool no_ui = false;
    uint64_t seed = 0;
    int threads = 0;
    app.add_option("--preset", preset, "Solver settings from a preset JSON file (as declash vesicle --preset)")
        ->check(CLI::ExistingFile);
    app.add_option("--lipid", c.setup.lipid,
                   "Lipid source FILE[:RESNAME] [default: Debian python3-simtk POPC.pdb:POP]");
    app.add_option("--head", c.setup.head_atom, "Head atom name for the up axis [default: P]");
    app.add_option("--radius", c.setup.radius, "Mid-plane radius (Å)")->check(CLI::Range(1.0, 1e5));
    auto* lipids = app.add_option("--lipids", c.setup.lipids, "Total number of lipids")
                       ->check(CLI::Range(uint64_t(1), uint64_t(50'000'000)));
    auto* atoms = app.add_option("--atoms", c.setup.atoms,
                                 fmt::format("Approximate total number of atoms [default: {}]", default_view_atoms))
                      ->check(CLI::Range(uint64_t(1), uint64_t(4'000'000'000)));
    lipids->excludes(atoms);
    app.add_option("--apl", c.setup.area_per_lipid, "Area per lipid (Å²)")->capture_default_str()
        ->check(CLI::Range(10.0, 1000.0));
    app.add_flag("--force", c.setup.force, "Build even when the lipids do not fit the shells");
    app.add_option("--seed", seed, "Random seed [default: preset's, 1]");
    app.add_option("--threads", threads, "Solver threads [default: all cores]")->check(CLI::Range(1, 1024));
    app.add_option("--backend", c.backend,
                   "Solver backend: cpu (a worker thread) or gpu (OpenGL compute in the window's "
                   "context, drawn straight from the solver's buffers; no pose trials)")
        ->capture_default_str()->check(CLI::IsMember({"cpu", "gpu"}));
    app.add_option("--width", c.width, "Window / image width (pixels)")->capture_default_str()
        ->check(CLI::Range(64, 8192));
    app.add_option("--height", c.height, "Window / image height (pixels)")->capture_default_str()
        ->check(CLI::Range(64, 8192));
    app.add_option("--colour", colour, "Colour by state, type or leaflet")->capture_default_str()
        ->check(CLI::IsMember({"state", "type", "leaflet"}));
    app.add_flag("--no-ui", no_ui, "Hide the panels (press U in the window to show them)");
    app.add_flag("--paused", c.start_paused, "Start with the solver paused");
    app.add_flag("--grid", c.view.show_grid, "Show every 10th cell of the grid");
    app.add_flag("--axes", c.view.show_axes, "Show the axes");
    app.add_flag("--centres", c.view.molecule_centres, "Debug view: a point at each molecule's centre");
    app.add_flag("--atom-points", c.view.atom_points, "Debug view: every atom as a point");
    app.add_flag("--sorted-order", c.view.sorted_order, "Debug view: a line through the atoms in cell order");
    bool no_spheres = false;
    app.add_flag("--no-spheres", no_spheres, "Do not draw the atoms as spheres (with the debug views)");
    app.add_option("--frames", c.frames, "Headless: render this many frames (solver running)")
        ->check(CLI::Range(1, 1'000'000));
    app.add_flag("--until-rest", c.until_rest,
                 "Headless: render until the solver rests (or hits its cap: exit 1), then one frame");
    app.add_option("--screenshot", c.screenshot, "Headless: write the last frame as PNG");
    app.add_option("--screenshot-first", c.screenshot_first, "Headless: write the first frame as PNG");
    app.add_option("--save-preset", c.save_preset, "Headless: write the settings used as a preset JSON file");
    app.add_option("--export", c.export_path, "Headless: write the final model as mmCIF");
    app.add_flag("--overwrite", c.overwrite, "Replace existing output files");
    app.add_flag("-q,--quiet", c.quiet, "No messages on stderr");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : exit_usage;
    }
    try {
        c.show_ui = !no_ui;
        c.view.spheres = !no_spheres;
        c.view.colour = colour == "type" ? ColourMode::molecule_type
                        : colour == "leaflet" ? ColourMode::leaflet : ColourMode::state;
        if (!preset.empty()) c.settings = load_preset(preset);
        if (app.count("--seed")) c.settings.seed = seed;
        if (app.count("--threads")) c.settings.threads = threads;
        validate(c.settings);
        if (c.until_rest && c.start_paused)
            throw std::invalid_argument("--until-rest with --paused would wait for ever");
        const std::vector<std::string> outputs_given = {c.screenshot, c.screenshot_first, c.save_preset, c.export_path};
        c.headless = c.frames > 0 || c.until_rest;
        bool any_output = false;
        for (const std::string& o : outputs_given) any_output |= !o.empty();
        if (any_output && !c.headless) c.frames = 1; // outputs only make sense headless
        c.headless = c.frames > 0 || c.until_rest;
        // Refuse unusable or clashing output paths before any long work.
        std::vector<std::string> outputs;
        for (const std::string& o : outputs_given)
            if (!o.empty()) outputs.push_back(o);
        for (size_t a = 0; a < outputs.size(); ++a) {
            check_output_path(outputs[a], c.overwrite);
            for (size_t b = 0; b < a; ++b)
                if (std::filesystem::weakly_canonical(outputs[a]) == std::filesystem::weakly_canonical(outputs[b]))
                    throw std::invalid_argument(outputs[a] + " is named for two outputs");
        }
    } catch (const std::exception& e) {
        fmt::print(stderr, "declash-view: error: {}\n", e.what());
        return exit_usage;
    }
    return run_viewer(c);
}

} // namespace

int main(int argc, char** argv) { return parse_and_run(argc, argv); }
