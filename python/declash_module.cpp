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

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <cctype>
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

// A new, uninitialised C-contiguous array of T. Large ones (4 MB and more, Linux) live in an
// anonymous mapping with transparent huge pages asked for (madvise), unmapped by the array's
// capsule: on the shared VM the first touch of 4 kB pages cost about 2.7 ms per MB (70 ms for the
// 26 MB of 1.66M pairs), of 2 MB pages about 0.2 ms per MB. NumPy's own madvise did not reliably
// get huge pages for its malloc'd block (6-50 ms for the same array).
template <class T>
py::array_t<T> uninitialised_array(const std::vector<py::ssize_t>& shape) {
    size_t count = 1;
    for (py::ssize_t d : shape) count *= size_t(d);
    const size_t bytes = count * sizeof(T);
#if defined(__linux__)
    constexpr size_t huge_page = size_t(2) << 20;
    if (bytes >= 2 * huge_page) {
        struct Mapping {
            void* base;
            size_t length;
        };
        const size_t length = bytes + huge_page; // room to start at a 2 MB boundary
        void* base = mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (base != MAP_FAILED) {
            auto* start = reinterpret_cast<T*>((reinterpret_cast<uintptr_t>(base) + huge_page - 1) & ~(huge_page - 1));
            madvise(start, bytes, MADV_HUGEPAGE); // a hint: without it the array still works
            py::capsule unmap(new Mapping{base, length}, [](void* m) {
                auto* mapping = static_cast<Mapping*>(m);
                munmap(mapping->base, mapping->length);
                delete mapping;
            });
            return py::array_t<T>(shape, start, unmap);
        }
    }
#endif
    return py::array_t<T>(shape);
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
    // The search allocates the NumPy arrays (under the GIL) once it knows the count: written
    // once, in place, never copied or zero-filled.
    py::array_t<int64_t> pairs;
    py::array_t<double> distance;
    {
        py::gil_scoped_release release;
        values_checked([&] {
            return find_neighbour_pairs_into(p.data(), n, q, [&](size_t count) {
                py::gil_scoped_acquire acquire;
                const py::ssize_t m = py::ssize_t(count);
                pairs = uninitialised_array<int64_t>({m, 2});
                if (distances) distance = uninitialised_array<double>({m});
                return PairArrays{pairs.mutable_data(), distances ? distance.mutable_data() : nullptr};
            });
        });
    }
    if (!distances) return py::object(std::move(pairs));
    return py::make_tuple(pairs, distance);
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
// python/declash/__init__.py passes each command's keyword arguments as a dict; they are read
// straight into the fields of the library's job struct (runs.hpp), so a keyword left out (or
// None) keeps the job's default, the CLI's. The CLI's option ranges are checked here.

// Names the CLI's options in a library message as the Python keywords: "--radius-scale" becomes
// "radius_scale", a leading "-o " becomes "output ".
std::string keyword_names(std::string m) {
    if (m.rfind("-o ", 0) == 0) m = "output " + m.substr(3);
    std::string out;
    for (size_t i = 0; i < m.size(); ++i) {
        if (m.compare(i, 2, "--") == 0 && i + 2 < m.size() && std::islower(static_cast<unsigned char>(m[i + 2]))) {
            i += 2;
            for (; i < m.size() && (std::islower(static_cast<unsigned char>(m[i])) || m[i] == '-'); ++i)
                out += m[i] == '-' ? '_' : m[i];
            --i;
        } else {
            out += m[i];
        }
    }
    return out;
}

// The keyword arguments of one call. get() reads a key into a field when it is given and not
// None (returning whether it was); done() refuses keys no get() asked for.
class Keywords {
public:
    explicit Keywords(py::dict d) : d_(std::move(d)) {}
    template <class T>
    bool get(const char* name, T& field) {
        asked_.insert(name);
        if (!d_.contains(name)) return false;
        const py::object v = d_[name];
        if (v.is_none()) return false;
        try {
            field = py::cast<T>(v);
        } catch (const py::cast_error&) {
            throw py::type_error(std::string(name) + ": cannot take " + py::cast<std::string>(py::repr(v)));
        }
        return true;
    }
    void done() const {
        for (const auto& item : d_) {
            const std::string key = py::cast<std::string>(py::str(item.first));
            if (!asked_.count(key)) throw py::type_error("unknown option " + key);
        }
    }

private:
    py::dict d_;
    std::set<std::string> asked_;
};

void check_threads(int threads) {
    if (threads < 0 || threads > 1024) throw py::value_error("threads must be 0 (all) to 1024");
}

// The clash rule's keywords (radii, radius_scale, tolerance, rigid) into `rule`.
void read_rule(Keywords& k, ClashRuleOptions& rule) {
    k.get("radii", rule.radii);
    k.get("rigid", rule.rigid);
    if (k.get("radius_scale", rule.radius_scale) && !(rule.radius_scale >= 0.1 && rule.radius_scale <= 3.0))
        throw py::value_error("radius_scale must be 0.1 to 3");
    if (k.get("tolerance", rule.tolerance)) {
        if (!(rule.tolerance >= 0.0 && rule.tolerance <= 100.0)) throw py::value_error("tolerance must be 0 to 100 Å");
        rule.tolerance_given = true;
    }
}

// make_clash_rule's option errors are ValueError here (the CLI reports them as errors, exit 2).
ClashRule checked_rule(const ClashRuleOptions& o, const std::vector<std::string>& elements, double uniform_max) {
    try {
        return make_clash_rule(o, elements, uniform_max);
    } catch (const std::runtime_error& e) {
        throw py::value_error(keyword_names(e.what()));
    }
}

// A uint32 keyword with the CLI's range 0 to `max` (a Python int may not fit the field).
bool get_count(Keywords& k, const char* name, uint32_t& field, int64_t min, int64_t max) {
    int64_t v = 0;
    if (!k.get(name, v)) return false;
    if (v < min || v > max)
        throw py::value_error(std::string(name) + " must be " + std::to_string(min) + " to " + std::to_string(max));
    field = uint32_t(v);
    return true;
}

py::tuple vesicle(const py::dict& keywords) {
    Keywords k(keywords);
    VesicleJob job;
    std::string output, report, save_preset;
    bool overwrite = false, force = false;
    k.get("lipid", job.lipid);
    k.get("head", job.head_atom);
    std::string placement;
    if (k.get("placement", placement) && !parse_enum_name(sphere_points_names, placement, job.placement))
        throw py::value_error("placement must be \"spiral\" or \"random\", got \"" + placement + "\"");
    if (k.get("conformer_share", job.conformer_share) && !(job.conformer_share >= 0.01 && job.conformer_share <= 1.0))
        throw py::value_error("conformer_share must be 0.01 to 1");
    // The CLI's option ranges.
    if (k.get("radius", job.radius) && !(job.radius >= 1.0 && job.radius <= 1e5))
        throw py::value_error("radius must be 1 to 100000 Å");
    const bool lipids = k.get("lipids", job.lipids), atoms = k.get("atoms", job.atoms);
    if (lipids && !(job.lipids >= 1 && job.lipids <= 50'000'000)) throw py::value_error("lipids must be 1 to 50000000");
    if (atoms && !(job.atoms >= 1 && job.atoms <= 4'000'000'000ull)) throw py::value_error("atoms must be 1 to 4000000000");
    if (lipids && atoms) throw py::value_error("give lipids or atoms, not both");
    if (k.get("apl", job.apl) && !(job.apl >= 10.0 && job.apl <= 1000.0)) throw py::value_error("apl must be 10 to 1000 Å²");
    SolverChoices& solver = job.solver;
    k.get("seed", solver.seed);
    int threads = 0; // 0: all cores (the CLI: --threads omitted)
    if (k.get("threads", threads) && threads != 0) {
        if (!(threads >= 1 && threads <= 1024)) throw py::value_error("threads must be 0 (all cores) to 1024");
        solver.threads = threads;
    }
    if (k.get("preset", solver.preset) && !std::filesystem::is_regular_file(solver.preset))
        throw py::value_error("preset " + solver.preset + " is not a file");
    uint32_t max_iterations = 0;
    if (get_count(k, "max_iterations", max_iterations, 0, 100'000'000)) solver.max_iterations = max_iterations;
    k.get("model", solver.model);
    if (k.get("contact_distance", solver.contact_distance) &&
        !(*solver.contact_distance >= 0.1 && *solver.contact_distance <= 20.0))
        throw py::value_error("contact_distance must be 0.1 to 20 Å");
    k.get("water", job.water.thickness);
    k.get("salt", job.water.salt);
    k.get("water_file", job.water.water_file);
    k.get("protein", job.proteins);
    k.get("bonds", job.lipid_bonds);
    k.get("output", output);
    k.get("report", report);
    k.get("save_preset", save_preset);
    k.get("overwrite", overwrite);
    k.get("force", force);
    k.done();
    if (!job.water.water_file.empty() && job.water.thickness <= 0) throw py::value_error("water_file needs water (a thickness in Å)");
    if (job.water.thickness > 0) values_checked([&] { check_vesicle_water_request(job.water); return 0; });
    // Settings: defaults, then the preset, then explicit options (as the CLI).
    job.settings = settle_solver_settings(job.solver);
    check_distinct_outputs({output, report, save_preset}, overwrite);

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
        const WriteSettings settings{job.settings.threads};
        const auto before_write = std::chrono::steady_clock::now();
        text = scene_mmcif_text(run.scene, run.title, run.x.data(), run.y.data(), run.z.data(),
                                MmcifRows::fast, settings, run.bonds.empty() ? nullptr : &run.bonds,
                                run.residues.empty() ? nullptr : &run.residues);
        j = std::move(run.report);
        j["write_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - before_write).count(); // formatting (in memory)
        j["total_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        j["output"] = output;
        OutputBatch files(overwrite);
        if (!output.empty()) files.add_text(output, text);
        if (!report.empty()) files.add_text(report, j.dump(2) + "\n");
        if (!save_preset.empty()) files.add_text(save_preset, preset_to_json(job.settings));
        files.publish();
        j["notes"] = notes; // only in the returned dict (the CLI prints them)
    }
    return py::make_tuple(py::bytes(text), json_to_python(j));
}

py::tuple resolve(const std::string& path, const std::string& input_label, const py::dict& keywords) {
    Keywords k(keywords);
    ResolveJob job;
    std::string report;
    bool overwrite = false;
    job.input = input_label.empty() ? path : input_label;
    k.get("output", job.output);
    k.get("report", report);
    k.get("fixed", job.fixed);
    if (k.get("leeway", job.leeway) && !(job.leeway >= 0.0 && job.leeway <= 1000.0))
        throw py::value_error("leeway must be 0 to 1000 Å");
    if (k.get("leeway_angle", job.leeway_angle) && !(job.leeway_angle >= 0.0 && job.leeway_angle <= 180.0))
        throw py::value_error("leeway_angle must be 0 to 180 degrees");
    read_rule(k, job.rule);
    get_count(k, "max_iterations", job.max_iterations, 0, 100'000'000);
    k.get("seed", job.seed);
    k.get("threads", job.threads);
    check_threads(job.threads);
    k.get("top", job.top);
    k.get("remove_unresolved", job.remove_unresolved);
    k.get("overwrite", overwrite);
    k.done();
    checked_rule(job.rule, {}, 20.0); // option errors before any work
    if (!job.output.empty()) structure_format_from_path(job.output);
    check_distinct_outputs({job.output, report}, overwrite);
    std::string text, format;
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        EditableStructure structure(path);
        checked_rule(job.rule, structure.table().element, 20.0);
        ResolveRun run = run_resolve_job(structure, job, {}, {});
        const StructureFormat f = job.output.empty() ? structure.input_format() : structure_format_from_path(job.output);
        format = f == StructureFormat::pdb ? "pdb" : "mmcif";
        text = render_text([&](std::FILE* out) { structure.write(out, f, WriteSettings{job.threads}); });
        OutputBatch batch(overwrite);
        if (!job.output.empty()) batch.add_text(job.output, text); // text is in job.output's format
        if (!report.empty()) batch.add_text(report, run.report.dump(2) + "\n");
        batch.publish();
        j = std::move(run.report);
    }
    return py::make_tuple(py::bytes(text), format, json_to_python(j));
}

py::object check(const std::string& path, const std::string& input_label, const py::dict& keywords) {
    Keywords k(keywords);
    CheckJob job;
    std::string report;
    bool overwrite = false;
    job.input = input_label.empty() ? path : input_label;
    read_rule(k, job.rule);
    k.get("top", job.top);
    k.get("threads", job.threads);
    check_threads(job.threads);
    k.get("periodic", job.periodic);
    k.get("report", report);
    k.get("overwrite", overwrite);
    k.done();
    checked_rule(job.rule, {}, 100.0);
    check_distinct_outputs({report}, overwrite);
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        const AtomTable table = read_atom_table(path);
        checked_rule(job.rule, table.element, 100.0);
        const CheckRun run = run_check_job(table, job);
        if (!report.empty()) write_file_atomically(report, run.report.dump(2) + "\n");
        j = run.report;
    }
    return json_to_python(j);
}

// The solver run's keywords of pack and bilayer (PackJob's threads, iteration cap, stall, pose
// trials, remove_unresolved), with the CLI's ranges.
void read_pack_solve(Keywords& k, PackJob& job) {
    k.get("threads", job.threads);
    check_threads(job.threads);
    k.get("max_iterations", job.max_iterations);
    k.get("stall", job.stall);
    if (k.get("trial_interval", job.trial_interval) && !(job.trial_interval >= 0 && job.trial_interval <= 1'000'000))
        throw py::value_error("trial_interval must be 0 to 1000000");
    if (k.get("trials", job.trials) && !(job.trials >= 1 && job.trials <= 100'000))
        throw py::value_error("trials must be 1 to 100000");
    k.get("remove_unresolved", job.remove_unresolved);
}

py::tuple pack(const std::string& text, const std::string& input_name, const std::string& input_dir,
               const py::dict& keywords) {
    Keywords k(keywords);
    PackJob job;
    std::string report;
    bool overwrite = false;
    job.text = text;
    if (!input_name.empty()) job.input_name = input_name;
    job.input_dir = input_dir;
    k.get("output", job.output);
    k.get("report", report);
    read_pack_solve(k, job);
    k.get("overwrite", overwrite);
    k.done();
    const bool write = !job.output.empty();
    std::string rendered, format;
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        PackRun r = prepare_pack_job(job);
        // restart_to files are written with the output, as the CLI writes them
        std::vector<std::string> outputs{write ? r.output : "", report};
        if (write) {
            if (!r.input.restart_to.empty()) outputs.push_back(r.input.restart_to);
            for (const PackStructure& st : r.input.structures)
                if (!st.restart_to.empty()) outputs.push_back(st.restart_to);
        }
        check_distinct_outputs(outputs, overwrite);
        run_pack_job(r, job, {}, {});
        format = r.format;
        const WriteSettings settings{job.threads};
        rendered = render_text([&](std::FILE* f) {
            FileSink sink(f);
            r.write(sink, settings);
        });
        j = r.report(job.input_name, 0.0, 0.0);
        const std::vector<std::pair<std::string, std::string>> restarts = r.restart_files();
        OutputBatch batch(r.check.passed ? overwrite : true);
        if (write) batch.add_text(r.target, rendered);
        if (write)
            for (const auto& [path, restart] : restarts) batch.add_text(path, restart);
        if (!report.empty()) batch.add_text(report, j.dump(2) + "\n");
        batch.publish();
        // The returned dict (not the report file) also holds the restart texts, by path.
        if (!restarts.empty()) {
            nlohmann::json texts = nlohmann::json::object();
            for (const auto& [path, restart] : restarts) texts[path] = restart;
            j["restart_to"] = texts;
        }
    }
    return py::make_tuple(py::bytes(rendered), format, json_to_python(j));
}

py::tuple bilayer(const py::dict& keywords) {
    Keywords k(keywords);
    BilayerJob job;
    BilayerLayout layout;
    BilayerRequest& rq = job.request;
    std::string output, report;
    bool overwrite = false;
    k.get("lipid", layout.lipid);
    k.get("upper", layout.upper);
    k.get("lower", layout.lower);
    k.get("size", layout.size);
    k.get("protein", layout.proteins);
    k.get("lipids", rq.lipids);
    k.get("box", rq.box);
    k.get("lipids_upper", rq.lipids_upper);
    k.get("lipids_lower", rq.lipids_lower);
    k.get("apl", rq.area_per_lipid);
    k.get("water", rq.water);
    k.get("salt", rq.salt);
    k.get("water_file", rq.water_file);
    k.get("fixed_protein", rq.fixed_proteins);
    k.get("tolerance", rq.tolerance);
    k.get("radii", rq.radii);
    k.get("radius_scale", rq.radius_scale);
    k.get("hydrogen_radius", rq.hydrogen_radius);
    k.get("leeway", rq.leeway);
    k.get("leeway_angle", rq.leeway_angle);
    k.get("gap", rq.leaflet_gap);
    k.get("head", rq.head_atom);
    k.get("seed", rq.seed);
    k.get("output", output);
    k.get("report", report);
    read_pack_solve(k, job.solve);
    k.get("overwrite", overwrite);
    k.done();
    try {
        apply_bilayer_layout(layout, rq);
    } catch (const std::runtime_error& e) {
        throw py::value_error(keyword_names(e.what()));
    }
    if (!output.empty()) job.output = output; // else the default's format (.pdb), not written
    if (output.size() > 4 && output.compare(output.size() - 4, 4, ".gro") == 0)
        throw py::value_error("output=" + output + ": GROMACS .gro + .top are written by the command line (declash bilayer -o OUT.gro), not by the module yet");
    check_distinct_outputs({output, report}, overwrite);
    std::string rendered, format;
    nlohmann::json j;
    {
        py::gil_scoped_release release;
        BilayerRun br;
        try {
            run_bilayer_job(br, job, {}, {});
        } catch (const std::runtime_error& e) {
            throw std::runtime_error(keyword_names(e.what()));
        }
        const PackRun& r = br.run;
        format = r.format;
        const WriteSettings settings{job.solve.threads};
        if (r.format == "mmcif") {
            const auto bonds = br.bonds_per_type(); // _struct_conn, as the command line writes
            rendered = render_text([&](std::FILE* f) {
                write_scene_mmcif(f, r.pack.scene, r.title, r.fx.data(), r.fy.data(), r.fz.data(), settings, &bonds);
            });
        } else {
            rendered = render_text([&](std::FILE* f) {
                FileSink sink(f);
                br.write_pdb(sink, settings);
            });
        }
        j = br.report(0.0, 0.0);
        OutputBatch batch(br.passed ? overwrite : true);
        if (!output.empty()) batch.add_text(r.target, rendered);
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

    m.def("_vesicle", &vesicle, py::arg("keywords"),
          "declash vesicle: returns (mmCIF bytes, report dict); see declash.vesicle.");
    m.def("_resolve", &resolve, py::arg("path"), py::arg("input_label"), py::arg("keywords"),
          "declash resolve: returns (text bytes, 'pdb' or 'mmcif', report dict); see declash.resolve.");
    m.def("_pack", &pack, py::arg("text"), py::arg("input_name"), py::arg("input_dir"), py::arg("keywords"),
          "declash pack: returns (text bytes, 'pdb'/'xyz'/'mmcif', report dict); see declash.pack.");
    m.def("_bilayer", &bilayer, py::arg("keywords"),
          "declash bilayer: returns (text bytes, 'pdb' or 'mmcif', report dict); see declash.bilayer.");
    m.def("_check", &check, py::arg("path"), py::arg("input_label"), py::arg("keywords"),
          "declash check: returns the report dict; see declash.check.");
}
