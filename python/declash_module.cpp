// The compiled part of the Python package `declash` (pybind11): the fixed-radius pair search,
// the Scene / Solver of the library with NumPy views, and the work of the three CLI commands
// (runs.hpp). python/declash/__init__.py wraps the command functions (gemmi.Structure in and
// out) and documents them; the functions here take and return file paths and text.
//
// The GIL is released while C++ works; Solver.run checks for Ctrl-C between steps.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "declash/engine/neighbours.hpp"
#include "declash/engine/preset.hpp"
#include "declash/runs/runs.hpp"
#include "declash/engine/solver.hpp"
#include "declash/io/mmcif_write.hpp"
#include "declash/io/output_files.hpp"
#include "declash/io/structure_io.hpp"

namespace py = pybind11;
using namespace declash;

namespace {

// ---- helpers ---------------------------------------------------------------------------------

// A NumPy array that owns a std::vector (moved into a capsule: no copy).
template <class T>
py::array_t<T> owning_array(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
    auto* owned = new std::vector<T>(std::move(data));
    py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    return py::array_t<T>(shape, owned->data(), free_when_done);
}

std::string shape_text(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

// An (n, columns) C-contiguous array of T converted from anything array-like, or ValueError.
template <class T>
py::array_t<T, py::array::c_style | py::array::forcecast> table_of(const py::handle& object, py::ssize_t columns,
                                                                    const char* what) {
    py::array_t<T, py::array::c_style | py::array::forcecast> a;
    try {
        a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(object);
    } catch (const py::error_already_set&) {
        a = {};
    }
    if (!a) throw py::value_error(std::string(what) + " must be a numeric array");
    if (a.ndim() != 2 || a.shape(1) != columns)
        throw py::value_error(std::string(what) + " must be an (n, " + std::to_string(columns) +
                              ") array, got shape " + shape_text(a));
    return a;
}

void require_finite(const float* v, size_t count, const char* what) {
    for (size_t k = 0; k < count; ++k)
        if (!std::isfinite(v[k])) throw py::value_error(std::string(what) + " must be finite (found NaN or infinity)");
}

py::object json_to_python(const nlohmann::json& j) {
    return py::module_::import("json").attr("loads")(j.dump());
}

// Library errors about the caller's values become ValueError with the library's message.
template <class F>
auto values_checked(F&& f) {
    try {
        return f();
    } catch (const std::invalid_argument& e) {
        throw py::value_error(e.what());
    }
}

// ---- neighbours ------------------------------------------------------------------------------

py::object neighbours(const py::object& points, double radius, const py::object& groups,
                      const py::object& box, bool distances, int threads) {
    auto p = table_of<double>(points, 3, "points");
    const size_t n = size_t(p.shape(0));
    NeighbourQuery q;
    q.radius = radius;
    q.distances = distances;
    q.threads = threads;
    py::array_t<int64_t, py::array::c_style | py::array::forcecast> g;
    if (!groups.is_none()) {
        g = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(groups);
        if (!g || g.ndim() != 1 || size_t(g.shape(0)) != n)
            throw py::value_error("groups must be a 1-d integer array with one id per point (" +
                                  std::to_string(n) + ")");
        q.groups = g.data();
    }
    py::array_t<double, py::array::c_style | py::array::forcecast> b;
    if (!box.is_none()) {
        b = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(box);
        if (!b || b.ndim() != 1 || b.shape(0) != 3)
            throw py::value_error("box must hold 3 edge lengths (an orthorhombic box)");
        q.box = b.data();
    }
    if (threads < 0) throw py::value_error("threads must be 0 (all) or more");
    NeighbourPairs found;
    {
        py::gil_scoped_release release;
        found = values_checked([&] { return find_neighbour_pairs(p.data(), n, q); });
    }
    const py::ssize_t m = py::ssize_t(found.count());
    py::array_t<int64_t> pairs = owning_array(std::move(found.pairs), {m, 2});
    if (!distances) return py::object(std::move(pairs));
    return py::make_tuple(pairs, owning_array(std::move(found.distance), {m}));
}

// ---- Scene -----------------------------------------------------------------------------------

// Scene built from NumPy arrays. Held by shared_ptr so that views and solvers keep it alive.
std::shared_ptr<Scene> make_scene(const py::list& type_atoms, const py::object& type_index,
                                  const py::object& positions, const py::object& orientations,
                                  const py::object& elements, const py::object& names,
                                  const py::object& centre) {
    auto scene = std::make_shared<Scene>();
    if (type_atoms.empty()) throw py::value_error("types must name at least one molecule type");
    for (size_t t = 0; t < type_atoms.size(); ++t) {
        const std::string what = "types[" + std::to_string(t) + "]";
        auto a = table_of<float>(type_atoms[t], 3, what.c_str());
        if (a.shape(0) == 0) throw py::value_error(what + " has no atoms");
        require_finite(a.data(), size_t(a.size()), what.c_str());
        MoleculeType type;
        type.name = "T" + std::to_string(t);
        if (!names.is_none()) type.name = py::cast<std::string>(py::list(names)[t]);
        type.source = "declash.Scene types[" + std::to_string(t) + "]";
        std::vector<std::string> element;
        if (!elements.is_none()) {
            element = py::cast<std::vector<std::string>>(py::list(elements)[t]);
            if (element.size() != size_t(a.shape(0)))
                throw py::value_error("elements[" + std::to_string(t) + "] must have one symbol per atom of " + what);
        }
        for (py::ssize_t k = 0; k < a.shape(0); ++k) {
            BodyAtom atom;
            atom.position = Vec3(a.at(k, 0), a.at(k, 1), a.at(k, 2));
            atom.element = element.empty() ? "C" : element[size_t(k)];
            atom.name = atom.element;
            type.bounding_radius = std::max(type.bounding_radius, glm::length(atom.position));
            type.atoms.push_back(atom);
        }
        scene->types.push_back(std::move(type));
    }
    auto index = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(type_index);
    if (!index || index.ndim() != 1) throw py::value_error("type must be a 1-d integer array (one type per molecule)");
    const size_t n = size_t(index.shape(0));
    if (n == 0) throw py::value_error("a scene needs at least one molecule (type is empty)");
    auto p = table_of<float>(positions, 3, "positions");
    auto q = table_of<float>(orientations, 4, "orientations");
    if (size_t(p.shape(0)) != n || size_t(q.shape(0)) != n)
        throw py::value_error("type, positions and orientations must have one row per molecule (" +
                              std::to_string(n) + ", " + std::to_string(p.shape(0)) + ", " +
                              std::to_string(q.shape(0)) + ")");
    require_finite(p.data(), 3 * n, "positions");
    require_finite(q.data(), 4 * n, "orientations");
    scene->molecules.resize(n);
    for (size_t m = 0; m < n; ++m) {
        const int64_t t = index.at(py::ssize_t(m));
        if (t < 0 || size_t(t) >= scene->types.size())
            throw py::value_error("type[" + std::to_string(m) + "] = " + std::to_string(t) +
                                  " is not a type index (0 to " + std::to_string(scene->types.size() - 1) + ")");
        Molecule& mol = scene->molecules[m];
        mol.type = uint32_t(t);
        mol.position = Vec3(p.at(m, 0), p.at(m, 1), p.at(m, 2));
        const Quat o(q.at(m, 0), q.at(m, 1), q.at(m, 2), q.at(m, 3)); // w, x, y, z
        const float norm = glm::length(o);
        if (!(norm > 1e-6f)) throw py::value_error("orientations[" + std::to_string(m) + "] is not a rotation (zero quaternion)");
        mol.orientation = o / norm;
    }
    if (!centre.is_none()) {
        auto c = py::cast<std::vector<float>>(centre);
        if (c.size() != 3) throw py::value_error("centre must hold 3 coordinates");
        scene->centre = Vec3(c[0], c[1], c[2]);
    }
    return scene;
}

// A zero-copy strided view of `count` floats per molecule at `offset` bytes into each Molecule.
py::array molecule_view(const std::shared_ptr<Scene>& scene, size_t offset, py::ssize_t count) {
    py::object owner = py::cast(scene); // the view keeps the Scene alive
    const py::ssize_t n = py::ssize_t(scene->molecules.size());
    auto* base = reinterpret_cast<float*>(reinterpret_cast<char*>(scene->molecules.data()) + offset);
    return py::array_t<float>({n, count}, {py::ssize_t(sizeof(Molecule)), py::ssize_t(sizeof(float))}, base, owner);
}

// ---- Solver ----------------------------------------------------------------------------------

py::dict status_dict(const StepStatus& s) {
    py::dict d;
    d["iteration"] = s.iteration;
    d["colliding_molecules"] = s.colliding_molecules;
    d["out_of_place"] = s.out_of_place;
    d["atom_contacts"] = s.atom_contacts;
    d["resting"] = s.resting;
    return d;
}

// The library's Solver with what Python needs around it: the Scene kept alive, and a copy of
// the molecules as of the last step, so that poses changed through the NumPy views are noticed
// (Solver::invalidate) before the next step.
class PySolver {
public:
    PySolver(std::shared_ptr<Scene> scene, const py::dict& settings) : scene_(std::move(scene)) {
        const std::string text = py::cast<std::string>(py::module_::import("json").attr("dumps")(settings));
        SolverSettings s;
        try {
            s = preset_from_json(text);
        } catch (const std::exception& e) {
            throw py::value_error(std::string("solver settings: ") + e.what());
        }
        solver_ = values_checked([&] { return std::make_unique<Solver>(*scene_, s); });
        seen_ = scene_->molecules;
    }

    py::dict step(bool move) {
        StepStatus s;
        {
            py::gil_scoped_release release;
            s = guarded_step(move);
        }
        return status_dict(s);
    }

    py::dict run(bool until_rest, std::optional<uint32_t> max_iterations, const py::object& callback) {
        const uint32_t cap = max_iterations ? *max_iterations : solver_->settings().max_iterations;
        const uint32_t first = solver_->iterations();
        std::optional<py::error_already_set> interrupted; // a KeyboardInterrupt or the callback's error
        auto stop = [&]() -> bool {
            if (solver_->iterations() - first >= cap) return true;
            py::gil_scoped_acquire acquire;
            if (PyErr_CheckSignals() != 0) interrupted.emplace();
            return interrupted.has_value();
        };
        auto progress = [&](const StepStatus& s, double seconds) {
            if (callback.is_none() || interrupted) return;
            py::gil_scoped_acquire acquire;
            try {
                py::object answer = callback(status_dict(s), seconds);
                if (!answer.is_none() && !py::bool_(answer)) stop_asked_ = true;
            } catch (py::error_already_set& e) {
                interrupted.emplace(std::move(e));
            }
        };
        RunResult r;
        {
            py::gil_scoped_release release;
            stop_asked_ = false;
            notice_changes();
            auto stop_or_asked = [&] { return stop_asked_ || stop(); };
            if (until_rest) {
                r = run_until_rest(*solver_, progress, stop_or_asked);
            } else {
                const auto start = std::chrono::steady_clock::now();
                StepStatus s;
                while (!stop_or_asked()) {
                    s = solver_->step();
                    progress(s, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
                }
                if (!s.resting) s = solver_->step(false);
                r.iterations = solver_->iterations();
                r.converged = s.resting;
                r.final_status = s;
                r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                r.total = solver_->total_profile();
            }
            seen_ = scene_->molecules;
        }
        if (interrupted) throw std::move(*interrupted); // the scene is valid: the step finished
        py::dict d;
        d["iterations"] = r.iterations - first;
        d["total_iterations"] = r.iterations;
        d["converged"] = r.converged;
        d["final_status"] = status_dict(r.final_status);
        d["seconds"] = r.seconds;
        return d;
    }

    py::dict profile() const {
        py::dict d;
        d["last"] = json_to_python(profile_json(solver_->last_profile(), 1.0));
        d["total"] = json_to_python(profile_json(solver_->total_profile(), 1.0));
        d["per_iteration"] = json_to_python(
            profile_json(solver_->total_profile(), std::max<uint32_t>(1, solver_->iterations())));
        return d;
    }

    py::array world_coordinates() const {
        std::vector<float> x, y, z;
        world_coordinates_of(*scene_, x, y, z);
        std::vector<float> xyz(3 * x.size());
        for (size_t i = 0; i < x.size(); ++i) { xyz[3 * i] = x[i]; xyz[3 * i + 1] = y[i]; xyz[3 * i + 2] = z[i]; }
        return owning_array(std::move(xyz), {py::ssize_t(x.size()), 3});
    }

    py::array colliding() const {
        std::vector<uint8_t> c = solver_->colliding();
        const py::ssize_t n = py::ssize_t(c.size());
        return owning_array(std::move(c), {n});
    }

    uint32_t iterations() const { return solver_->iterations(); }
    int threads() const { return solver_->threads(); }
    std::string settings_json() const { return preset_to_json(solver_->settings()); }

private:
    static void world_coordinates_of(const Scene& s, std::vector<float>& x, std::vector<float>& y,
                                     std::vector<float>& z) {
        declash::world_coordinates(s, x, y, z);
    }
    void notice_changes() {
        if (std::memcmp(seen_.data(), scene_->molecules.data(), seen_.size() * sizeof(Molecule)) == 0) return;
        for (const Molecule& m : scene_->molecules) {
            const float v[7] = {m.position.x, m.position.y, m.position.z, m.orientation.w,
                                m.orientation.x, m.orientation.y, m.orientation.z};
            for (float f : v)
                if (!std::isfinite(f)) throw std::invalid_argument("scene positions and orientations must be finite (found NaN or infinity)");
        }
        solver_->invalidate();
    }
    StepStatus guarded_step(bool move) {
        // Runs without the GIL: errors are rethrown by pybind11's translators after reacquiring it.
        notice_changes();
        StepStatus s = solver_->step(move);
        seen_ = scene_->molecules;
        return s;
    }

    std::shared_ptr<Scene> scene_;
    std::unique_ptr<Solver> solver_;
    std::vector<Molecule> seen_;
    bool stop_asked_ = false;
};

// ---- the CLI's commands ----------------------------------------------------------------------

ClashRuleOptions rule_options(const std::string& rigid, const std::string& radii, double radius_scale,
                              std::optional<double> tolerance) {
    ClashRuleOptions r;
    r.rigid = rigid;
    r.radii = radii;
    r.radius_scale = radius_scale;
    if (!(radius_scale >= 0.1 && radius_scale <= 3.0)) throw py::value_error("radius_scale must be 0.1 to 3");
    if (tolerance) {
        if (!(*tolerance >= 0.0 && *tolerance <= 100.0)) throw py::value_error("tolerance must be 0 to 100 Å");
        r.tolerance = *tolerance;
        r.tolerance_given = true;
    }
    return r;
}

// make_clash_rule's option errors are ValueError here (the CLI reports them as errors, exit 2).
ClashRule checked_rule(const ClashRuleOptions& o, const std::vector<std::string>& elements, double uniform_max) {
    try {
        return make_clash_rule(o, elements, uniform_max);
    } catch (const std::runtime_error& e) {
        std::string m = e.what();
        for (const char* option : {"--radii", "--rigid", "--tolerance"}) // the Python keyword names
            if (m.rfind(option, 0) == 0) m = std::string(option + 2) + m.substr(std::strlen(option));
        throw py::value_error(m);
    }
}

void check_threads(int threads) {
    if (threads < 0 || threads > 1024) throw py::value_error("threads must be 0 (all) to 1024");
}

py::tuple vesicle(const std::string& lipid, const std::string& head, std::optional<double> radius,
                  std::optional<uint64_t> lipids, std::optional<uint64_t> atoms, double apl,
                  std::optional<uint64_t> seed, std::optional<int> threads, const std::string& preset,
                  std::optional<int64_t> max_iterations, const std::string& model,
                  std::optional<double> contact_distance, const std::string& output,
                  const std::string& report, bool overwrite, bool force) {
    // The CLI's option ranges.
    if (radius && !(*radius >= 1.0 && *radius <= 1e5)) throw py::value_error("radius must be 1 to 100000 Å");
    if (lipids && !(*lipids >= 1 && *lipids <= 50'000'000)) throw py::value_error("lipids must be 1 to 50000000");
    if (atoms && !(*atoms >= 1 && *atoms <= 4'000'000'000ull)) throw py::value_error("atoms must be 1 to 4000000000");
    if (lipids && atoms) throw py::value_error("give lipids or atoms, not both");
    if (!(apl >= 10.0 && apl <= 1000.0)) throw py::value_error("apl must be 10 to 1000 Å²");
    if (threads && !(*threads >= 1 && *threads <= 1024)) throw py::value_error("threads must be 1 to 1024 (None: all cores)");
    if (max_iterations && !(*max_iterations >= 0 && *max_iterations <= 100'000'000))
        throw py::value_error("max_iterations must be 0 to 100000000");
    if (contact_distance && !(*contact_distance >= 0.1 && *contact_distance <= 20.0))
        throw py::value_error("contact_distance must be 0.1 to 20 Å");
    // Settings: defaults, then the preset, then explicit options (as the CLI).
    SolverSettings settings;
    if (!preset.empty()) {
        if (!std::filesystem::is_regular_file(preset)) throw py::value_error("preset " + preset + " is not a file");
        settings = load_preset(preset);
    }
    if (seed) settings.seed = *seed;
    if (threads) settings.threads = *threads;
    if (max_iterations) settings.max_iterations = uint32_t(*max_iterations);
    if (!model.empty() && !parse_force_model(model, settings.force_model))
        throw py::value_error("model must be 'overlap' or 'thesis'");
    if (contact_distance) settings.contact_distance = float(*contact_distance);
    values_checked([&] { validate(settings); return 0; });
    if (!output.empty()) check_output_path(output, overwrite);
    if (!report.empty()) {
        check_output_path(report, overwrite);
        if (!output.empty() && std::filesystem::weakly_canonical(report) == std::filesystem::weakly_canonical(output))
            throw py::value_error(report + " is named for two outputs");
    }

    VesicleJob job;
    job.lipid = lipid;
    job.head_atom = head;
    job.radius = radius.value_or(0.0);
    job.lipids = lipids.value_or(0);
    job.atoms = atoms.value_or(0);
    job.apl = apl;
    job.settings = settings;
    const auto t0 = std::chrono::steady_clock::now();
    std::string text;
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        VesicleSetup setup = values_checked([&] { return plan_vesicle_job(job); });
        if (!setup.plan.fits && !force)
            throw std::invalid_argument(setup.plan.problem + "; use force=True to build it anyway");
        std::vector<std::string> notes = setup.notes;
        VesicleRun run = run_vesicle_job(std::move(setup), job, {}, {});
        text = scene_mmcif_text(run.scene, run.title, run.x.data(), run.y.data(), run.z.data());
        j = std::move(run.report);
        j["total_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        j["output"] = output;
        OutputBatch files(overwrite);
        if (!output.empty()) files.add_text(output, text);
        if (!report.empty()) files.add_text(report, j.dump(2) + "\n");
        files.publish();
        j["notes"] = notes; // only in the returned dict (the CLI prints them)
    }
    return py::make_tuple(py::bytes(text), json_to_python(j));
}

py::tuple resolve(const std::string& path, const std::string& input_label, const std::string& output,
                  const std::string& report, const std::string& fixed, double leeway, double leeway_angle,
                  const std::string& rigid, const std::string& radii, double radius_scale,
                  std::optional<double> tolerance, uint32_t max_iterations, uint64_t seed, int threads,
                  size_t top, bool overwrite) {
    ResolveJob job;
    job.input = input_label.empty() ? path : input_label;
    job.output = output;
    job.fixed = fixed;
    if (!(leeway >= 0.0 && leeway <= 1000.0)) throw py::value_error("leeway must be 0 to 1000 Å");
    if (!(leeway_angle >= 0.0 && leeway_angle <= 180.0)) throw py::value_error("leeway_angle must be 0 to 180 degrees");
    if (max_iterations > 100'000'000) throw py::value_error("max_iterations must be 0 to 100000000");
    check_threads(threads);
    job.leeway = leeway;
    job.leeway_angle = leeway_angle;
    job.rule = rule_options(rigid, radii, radius_scale, tolerance);
    job.max_iterations = max_iterations;
    job.seed = seed;
    job.threads = threads;
    job.top = top;
    checked_rule(job.rule, {}, 20.0); // option errors before any work
    if (!output.empty()) {
        structure_format_from_path(output);
        check_output_path(output, overwrite);
    }
    if (!report.empty()) {
        check_output_path(report, overwrite);
        if (report == output) throw py::value_error("the report and the output are the same file");
    }
    std::string text, format;
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        EditableStructure structure(path);
        checked_rule(job.rule, structure.table().element, 20.0);
        ResolveRun run = run_resolve_job(structure, job, {}, {});
        const StructureFormat f = output.empty() ? structure.input_format() : structure_format_from_path(output);
        format = f == StructureFormat::pdb ? "pdb" : "mmcif";
        text = structure.text(f);
        OutputBatch batch(overwrite);
        if (!output.empty()) add_structure(batch, output, structure);
        if (!report.empty()) batch.add_text(report, run.report.dump(2) + "\n");
        batch.publish();
        j = std::move(run.report);
    }
    return py::make_tuple(py::bytes(text), format, json_to_python(j));
}

py::object check(const std::string& path, const std::string& input_label, const std::string& radii,
                 double radius_scale, std::optional<double> tolerance, const std::string& rigid, size_t top,
                 int threads, const std::string& report, bool overwrite) {
    const ClashRuleOptions rule = rule_options(rigid, radii, radius_scale, tolerance);
    check_threads(threads);
    checked_rule(rule, {}, 100.0);
    if (!report.empty()) check_output_path(report, overwrite);
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        const AtomTable table = read_atom_table(path);
        checked_rule(rule, table.element, 100.0);
        const CheckRun run = run_check_job(table, input_label.empty() ? path : input_label, rule, top, threads);
        if (!report.empty()) write_file_atomically(report, run.report.dump(2) + "\n");
        j = run.report;
    }
    return json_to_python(j);
}

py::tuple pack(const std::string& text, const std::string& input_name, const std::string& input_dir,
               const std::string& output, const std::string& report, int threads, uint32_t max_iterations,
               uint32_t stall, bool remove_unresolved, bool overwrite) {
    check_threads(threads);
    PackJob job;
    job.text = text;
    job.input_name = input_name.empty() ? "<input>" : input_name;
    job.input_dir = input_dir;
    job.output = output;
    job.threads = threads;
    job.max_iterations = max_iterations;
    job.stall = stall;
    job.remove_unresolved = remove_unresolved;
    std::string rendered, format;
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        PackRun r = prepare_pack_job(job);
        const bool write = !output.empty();
        if (write) check_output_path(r.output, overwrite);
        if (!report.empty()) check_output_path(report, overwrite);
        run_pack_job(r, job, {}, {});
        format = r.format;
        if (r.format == "mmcif") {
            rendered = scene_mmcif_text(r.pack.scene, r.title, r.fx.data(), r.fy.data(), r.fz.data());
        } else {
            rendered = render_text([&](std::FILE* f) { r.write(f); });
        }
        j = r.report(job.input_name, 0.0, 0.0);
        OutputBatch batch(r.check.passed ? overwrite : true);
        if (write) batch.add_text(r.target, rendered);
        if (!report.empty()) batch.add_text(report, j.dump(2) + "\n");
        batch.publish();
    }
    return py::make_tuple(py::bytes(rendered), format, json_to_python(j));
}

} // namespace

PYBIND11_MODULE(_declash, m) {
    m.doc() = "declash: resolve steric clashes between rigid molecules (compiled part; "
              "use the package `declash`)";

    m.def("neighbours", &neighbours, py::arg("points"), py::arg("radius"), py::arg("groups") = py::none(),
          py::arg("box") = py::none(), py::arg("distances") = false, py::arg("threads") = 0,
          R"(Fixed-radius pairs: an (m, 2) int64 array of every pair i < j with |p_i - p_j| < radius,
sorted by i then j (and an (m,) float64 array of their distances when distances=True).

points: (n, 3) array (converted to float64); radius: > 0; groups: optional (n,) integer ids,
pairs with equal ids are left out; box: optional 3 orthorhombic periodic edge lengths
(each > 2 * radius), distances at the minimum image; threads: 0 = all cores.
The result does not depend on the number of threads.)");

    py::class_<Scene, std::shared_ptr<Scene>>(m, "Scene", R"(Rigid molecules: molecule types (body-frame atoms)
and placed molecules (type index, centroid position, unit quaternion). `positions` and
`orientations_xyzw` are zero-copy NumPy views onto the molecules.)")
        .def(py::init(&make_scene), py::arg("types"), py::arg("type"), py::arg("positions"),
             py::arg("orientations"), py::arg("elements") = py::none(), py::arg("names") = py::none(),
             py::arg("centre") = py::none(),
             R"(types: list of (k, 3) float arrays, the body-frame atoms of each type (Å, relative to the
point `positions` places); type: (n,) type index per molecule; positions: (n, 3) Å;
orientations: (n, 4) unit quaternions in the order w, x, y, z (normalised here);
elements: optional list (per type) of element symbols per atom (for radii="vdw"; default "C");
names: optional residue name per type; centre: optional (3,) centre of the leaflet springs.
Raises ValueError for wrong shapes, empty arrays, NaN/inf or type indices out of range.)")
        .def_property_readonly("positions", [](const std::shared_ptr<Scene>& s) {
                return molecule_view(s, offsetof(Molecule, position), 3); },
             "(n, 3) float32 zero-copy view of the molecules' positions (Å); writes move the molecules.")
        .def_property_readonly("orientations_xyzw", [](const std::shared_ptr<Scene>& s) {
                return molecule_view(s, offsetof(Molecule, orientation), 4); },
             "(n, 4) float32 zero-copy view of the orientations in the C++ memory order x, y, z, w "
             "(glm::quat); keep them unit length when writing.")
        .def("orientations_wxyz", [](const Scene& s) {
                std::vector<float> q(4 * s.molecules.size());
                for (size_t m = 0; m < s.molecules.size(); ++m) {
                    const Quat& o = s.molecules[m].orientation;
                    q[4 * m] = o.w; q[4 * m + 1] = o.x; q[4 * m + 2] = o.y; q[4 * m + 3] = o.z;
                }
                return owning_array(std::move(q), {py::ssize_t(s.molecules.size()), 4}); },
             "A copy of the orientations in the order w, x, y, z (the constructor's order).")
        .def_property_readonly("type", [](const Scene& s) {
                std::vector<int64_t> t(s.molecules.size());
                for (size_t m = 0; m < t.size(); ++m) t[m] = s.molecules[m].type;
                const py::ssize_t n = py::ssize_t(t.size());
                return owning_array(std::move(t), {n}); }, "(n,) copy of the type index of every molecule.")
        .def_property_readonly("molecule_count", [](const Scene& s) { return s.molecules.size(); },
                               "Number of molecules.")
        .def_property_readonly("atom_count", &Scene::atom_count, "Number of atoms of all molecules.")
        .def("world_coordinates", [](const Scene& s) {
                std::vector<float> x, y, z;
                world_coordinates(s, x, y, z);
                std::vector<float> xyz(3 * x.size());
                for (size_t i = 0; i < x.size(); ++i) { xyz[3 * i] = x[i]; xyz[3 * i + 1] = y[i]; xyz[3 * i + 2] = z[i]; }
                return owning_array(std::move(xyz), {py::ssize_t(x.size()), 3}); },
             "(atoms, 3) float32 world coordinates, molecule by molecule (a copy).")
        .def("molecule_of_atom", [](const Scene& s) {
                std::vector<int64_t> body;
                for (size_t m = 0; m < s.molecules.size(); ++m)
                    body.insert(body.end(), s.types[s.molecules[m].type].atoms.size(), int64_t(m));
                const py::ssize_t n = py::ssize_t(body.size());
                return owning_array(std::move(body), {n}); },
             "(atoms,) molecule index of every atom of world_coordinates().");

    py::class_<PySolver>(m, "Solver", R"(The clash-resolution solver on a Scene (which it keeps alive).
Settings are the keys of a declash preset (see Solver.settings()), e.g. contact_distance=2.0,
force_model="overlap", max_iterations=10000, threads=0, overlap={"trials": 32}.)")
        .def(py::init([](std::shared_ptr<Scene> scene, const py::kwargs& settings) {
                 return new PySolver(std::move(scene), py::dict(settings)); }),
             py::arg("scene"))
        .def("step", &PySolver::step, py::arg("move") = true,
             "One iteration; returns the status measured before its move: {iteration, "
             "colliding_molecules, out_of_place, atom_contacts, resting}. move=False only measures.")
        .def("run", &PySolver::run, py::arg("until_rest") = true, py::arg("max_iterations") = py::none(),
             py::arg("callback") = py::none(),
             "Steps until rest (or, until_rest=False, exactly max_iterations steps), at most "
             "max_iterations (default: the settings' cap); callback(status, seconds) after every step "
             "may return False to stop. Ctrl-C stops after the current step (scene valid) and raises "
             "KeyboardInterrupt. Returns {iterations, total_iterations, converged, final_status, seconds}.")
        .def("profile", &PySolver::profile,
             "Milliseconds per stage: {'last': last step, 'total': all steps, 'per_iteration': mean}.")
        .def("world_coordinates", &PySolver::world_coordinates,
             "(atoms, 3) float32 world coordinates of the scene now (a copy).")
        .def("colliding", &PySolver::colliding, "(n,) uint8: 1 for molecules colliding at the last step.")
        .def_property_readonly("iterations", &PySolver::iterations, "Steps that moved molecules so far.")
        .def_property_readonly("threads", &PySolver::threads, "OpenMP threads the solver uses.")
        .def("settings", [](const PySolver& s) {
                return py::module_::import("json").attr("loads")(s.settings_json()); },
             "The settings in use, as a preset dict.");

    m.def("_vesicle", &vesicle, py::arg("lipid"), py::arg("head"), py::arg("radius"), py::arg("lipids"),
          py::arg("atoms"), py::arg("apl"), py::arg("seed"), py::arg("threads"), py::arg("preset"),
          py::arg("max_iterations"), py::arg("model"), py::arg("contact_distance"), py::arg("output"),
          py::arg("report"), py::arg("overwrite"), py::arg("force"),
          "declash vesicle: returns (mmCIF bytes, report dict); see declash.vesicle.");
    m.def("_resolve", &resolve, py::arg("path"), py::arg("input_label"), py::arg("output"), py::arg("report"),
          py::arg("fixed"), py::arg("leeway"), py::arg("leeway_angle"), py::arg("rigid"), py::arg("radii"),
          py::arg("radius_scale"), py::arg("tolerance"), py::arg("max_iterations"), py::arg("seed"),
          py::arg("threads"), py::arg("top"), py::arg("overwrite"),
          "declash resolve: returns (text bytes, 'pdb' or 'mmcif', report dict); see declash.resolve.");
    m.def("_pack", &pack, py::arg("text"), py::arg("input_name"), py::arg("input_dir"), py::arg("output"),
          py::arg("report"), py::arg("threads"), py::arg("max_iterations"), py::arg("stall"),
          py::arg("remove_unresolved"), py::arg("overwrite"),
          "declash pack: returns (text bytes, 'pdb'/'xyz'/'mmcif', report dict); see declash.pack.");
    m.def("_check", &check, py::arg("path"), py::arg("input_label"), py::arg("radii"), py::arg("radius_scale"),
          py::arg("tolerance"), py::arg("rigid"), py::arg("top"), py::arg("threads"), py::arg("report"),
          py::arg("overwrite"), "declash check: returns the report dict; see declash.check.");
}
