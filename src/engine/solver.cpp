// The solver step: Solver::step runs the stages of pipeline_order (engine/pipeline.hpp) through
// run_stage, each timed into its StageProfile slot:
//   cell_assign (grid box) -> transform (world positions, cell of each atom) -> cell_count ->
//   prefix_sum -> scatter (counting sort into cell order) -> contacts -> accumulate (springs,
//   step, status) -> pose_trials (every trial_interval steps) -> integrate.
// Invariants: atoms of molecule m are [first_atom_[m], first_atom_[m+1]) in atom order; the grid
// input is in the previous step's cell order (molecule order on the first step); every parallel
// loop writes only its own elements and sums in a fixed order, so results are bit-identical for
// any thread count. All buffers are owned and reused: no allocation inside a step once the first
// step has sized them.
// Active sets (issue 19): late in a run few molecules move, yet the full pipeline re-grids every
// atom. So a step may instead keep grid_ as it was last built (the "resting" grid), take the
// molecules moved since out of it (grid_remove_atom: their slots get NaN coordinates), and bin
// only their atoms, at their current positions, into active_grid_, a grid of its own sized to
// them; contacts and pose trials search both (contacts_active_set). The active set only grows
// until the whole grid is rebuilt, which happens when its atoms pass
// settings.active_set_fraction of all atoms, when the atoms it bins beyond those that still move
// have added up to settings.active_set_rebuild_ratio times all atoms (active_surplus_), after
// the scene was changed from outside, or when the search distance outgrew the resting grid's
// cells (choose_active_set). Stages of an
// active-set step: cell_assign (choose, take the newly moved out of grid_, size active_grid_)
// -> transform (the active molecules' atoms only, into the atom-order positions and
// active_grid_'s input) -> cell_count, prefix_sum, scatter of active_grid_ -> contacts (both
// grids) -> accumulate, pose_trials, integrate as in a full step. The contacts are exactly
// those of a full step (tests/test_active_set.cpp checks every iteration against a full pass
// and the brute force), and so are the sums, bit for bit: they take their candidates in another
// order, but add them in fixed point (contacts.cpp; tests/test_active_set.cpp's BitForBit
// runs compare whole runs with full-pass runs). Atom-order positions
// of every atom are kept in x_ (open space; gathered once from grid_ when a step first uses
// the active set after a rebuild) or in_x_ (periodic: the grid input is in atom order anyway).
// Periodic boxes (Scene::periodic): molecules are never wrapped. The grid is sized to the box,
// holds each atom at its image inside it plus ghost images in the padding (cell_grid.hpp), and
// the grid input stays in molecule order (it is also the atom-order real positions the contact
// pass reads for lever arms and world_x() returns). Pose trials find images through
// for_each_atom_near, which wraps the trial atom into the box.
// Orientation bounds (ConstraintSet::orientation_bounds, Packmol's constrain_rotation): integrate
// projects a bounded molecule's new orientation back into them, and pose trials draw their
// random orientations inside them and project the others (engine/orientation_bounds.hpp); a
// fixed_orientation type is only translated.
#include "declash/engine/solver.hpp"
#include "declash/engine/unit_cell.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <omp.h>

#include "declash/engine/springs.hpp"
#include "declash/engine/elements.hpp"

namespace declash {

namespace {

int resolve_threads(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

} // namespace

// ---- StageProfile ---------------------------------------------------------------------------

double StageProfile::total() const {
    double t = 0;
    for (double v : ms) t += v;
    return t;
}

void StageProfile::add(const StageProfile& o) {
    for (int s = 0; s < pipeline_stage_count; ++s) ms[s] += o.ms[s];
}

// ---- Solver ---------------------------------------------------------------------------------

Solver::Solver(Scene& scene, const SolverSettings& settings, NeighbourSearch search)
    : scene_(scene), settings_(settings), search_(search),
      threads_(resolve_threads(settings.threads)) {
    validate(settings_);
    grid_.sparse_cells_per_atom = active_grid_.sparse_cells_per_atom = settings_.sparse_cells_per_atom;
    if (scene.leaflet_normal != Vec3(0.0f) && settings_.force_model == ForceModel::thesis)
        throw std::invalid_argument("planar leaflets need the overlap force model (the thesis's spring pulls toward a centre)");
    type_first_.assign(scene.types.size() + 1, 0);
    for (size_t t = 0; t < scene.types.size(); ++t) {
        if (scene.types[t].atoms.empty())
            throw std::invalid_argument("molecule type '" + scene.types[t].name + "' has no atoms");
        type_first_[t + 1] = type_first_[t] + uint32_t(scene.types[t].atoms.size());
        for (const BodyAtom& a : scene.types[t].atoms) {
            body_x_.push_back(a.position.x);
            body_y_.push_back(a.position.y);
            body_z_.push_back(a.position.z);
        }
    }
    if (!scene.type_constraints.empty()) {
        if (scene.type_constraints.size() != scene.types.size())
            throw std::invalid_argument("the scene's constraint sets must be empty or one per molecule type");
        for (size_t t = 0; t < scene.types.size(); ++t)
            for (const ConstraintSet::Entry& e : scene.type_constraints[t].entries)
                for (uint32_t a : e.atoms)
                    if (a >= scene.types[t].atoms.size())
                        throw std::invalid_argument("a constraint names an atom that molecule type '" +
                                                    scene.types[t].name + "' does not have");
    }
    for (const Molecule& m : scene.molecules)
        if (m.type >= scene.types.size())
            throw std::invalid_argument("a molecule refers to a missing molecule type");
    if ((!scene.anchors.empty() && scene.anchors.size() != scene.molecules.size()) ||
        (!scene.fixed.empty() && scene.fixed.size() != scene.molecules.size()))
        throw std::invalid_argument("the scene's anchors and fixed flags must be empty or one per molecule");
    if (settings_.radii.mode == RadiusMode::vdw)
        for (const MoleculeType& t : scene.types)
            for (const BodyAtom& a : t.atoms)
                body_radius_.push_back(vdw_radius(a.element) * settings_.radii.scale);
    if (settings_.radii.mode == RadiusMode::atom)
        for (const MoleculeType& t : scene.types)
            for (const BodyAtom& a : t.atoms) {
                if (!(a.radius >= 0.0f) || !std::isfinite(a.radius))
                    throw std::invalid_argument("atom radii must be finite and not negative");
                body_radius_.push_back(a.radius * settings_.radii.scale);
            }
    if (scene.periodic.enabled()) {
        // Every edge at least twice the largest contact distance any pair can have.
        float largest = settings_.contact_distance;
        if (!body_radius_.empty())
            largest = std::max(2.0f * *std::max_element(body_radius_.begin(), body_radius_.end()) -
                                   settings_.radii.tolerance, settings_.radii.floor);
        if (scene.periodic.triclinic) {
            const double width = cell_min_width(scene.periodic);
            if (!std::isfinite(width) || !(width >= 2.0 * double(largest)))
                throw std::invalid_argument(
                    "the periodic cell's smallest width between opposite faces (" + std::to_string(width) +
                    " Å) must be at least twice the largest contact distance (2 x " +
                    std::to_string(largest) + " Å)");
        }
        const Vec3 length = scene.periodic.length();
        const float edges[3] = {length.x, length.y, length.z};
        for (int a = 0; a < 3; ++a)
            if (!std::isfinite(edges[a]) || !std::isfinite(scene.periodic.lo[a]) ||
                !(edges[a] >= 2.0f * largest))
                throw std::invalid_argument(
                    "the periodic box's " + std::string(1, "xyz"[a]) + " edge (" +
                    std::to_string(edges[a]) + " Å) must be at least twice the largest contact distance (2 x " +
                    std::to_string(largest) + " Å)");
    }
    first_atom_ = atom_offsets(scene);
    const size_t atoms = first_atom_.back();
    const size_t molecules = scene.molecules.size();
    body_.resize(atoms);
    for (size_t m = 0; m < molecules; ++m)
        std::fill(body_.begin() + first_atom_[m], body_.begin() + first_atom_[m + 1], uint32_t(m));
    if (search_ == NeighbourSearch::brute_force) {
        x_.resize(atoms); y_.resize(atoms); z_.resize(atoms);
    } else {
        in_x_.resize(atoms); in_y_.resize(atoms); in_z_.resize(atoms);
        in_body_.resize(atoms); in_atom_.resize(atoms);
    }
    molecule_contacts_.resize(molecules);
    centres_.resize(molecules);
    rotations_.resize(molecules);
    translation_.resize(molecules);
    rotation_.resize(molecules);
    colliding_.resize(molecules);
    out_of_place_.resize(molecules);
    new_pose_.resize(molecules);
    trial_overlap_.assign(molecules, std::numeric_limits<double>::infinity());
    collide_streak_.assign(molecules, 0);
    jam_move_.assign(molecules, 0);
    moved_.assign(molecules, 1);
    active_.assign(molecules, 0);
    evaluated_.resize(molecules);
    touched_.resize(molecules);
    subset_.reserve(molecules);
    // Per type, the box of its body-frame atoms (centre and half extents), for the grid's box.
    for (const MoleculeType& t : scene.types) {
        Vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
        for (const BodyAtom& a : t.atoms) {
            lo = glm::min(lo, a.position);
            hi = glm::max(hi, a.position);
        }
        type_box_centre_.push_back(0.5f * (lo + hi));
        type_box_half_.push_back(0.5f * (hi - lo));
    }
    // Per type, its atoms in a golden-ratio stride (a permutation: the stride is coprime to n),
    // the order of the first trial round; later rounds learn theirs (reorder_trial_atoms).
    trial_order_.resize(body_x_.size());
    trial_hits_.assign(body_x_.size(), 0);
    trial_checks_.assign(body_x_.size(), 0);
    trial_stops_.assign(body_x_.size(), 0);
    trial_type_used_.assign(scene.types.size(), 0);
    for (size_t t = 0; t < scene.types.size(); ++t) {
        const uint32_t n = type_first_[t + 1] - type_first_[t];
        uint32_t stride = std::max<uint32_t>(1, uint32_t(std::lround(0.618 * n)));
        while (std::gcd(stride, n) != 1) ++stride;
        for (uint32_t i = 0; i < n; ++i)
            trial_order_[type_first_[t] + i] = type_first_[t] + uint32_t((uint64_t(i) * stride) % n);
    }
    // Interchangeable conformers: the same residue name and atom count. Types with region
    // constraints are never interchanged (each carries its own regions, e.g. one per Packmol
    // structure).
    twins_.resize(scene.types.size());
    for (size_t a = 0; a < scene.types.size(); ++a)
        for (size_t b = 0; b < scene.types.size(); ++b)
            if (a == b ||
                (scene.type_constraints.empty() && scene.types[a].name == scene.types[b].name &&
                 scene.types[a].atoms.size() == scene.types[b].atoms.size()) ||
                (!scene.type_constraints.empty() && scene.type_constraints[a].conformer_group >= 0 &&
                 scene.type_constraints[a].conformer_group == scene.type_constraints[b].conformer_group &&
                 scene.types[a].atoms.size() == scene.types[b].atoms.size()))
                twins_[a].push_back(uint32_t(b));
}

namespace {
template <class T>
size_t bytes_of(const std::vector<T>& v) { return v.capacity() * sizeof(T); }
} // namespace

size_t Solver::memory_bytes() const {
    size_t b = bytes_of(type_first_) + bytes_of(body_x_) + bytes_of(body_y_) + bytes_of(body_z_) +
               bytes_of(first_atom_) + bytes_of(body_) + bytes_of(x_) + bytes_of(y_) + bytes_of(z_) +
               bytes_of(centres_) + bytes_of(rotations_) + bytes_of(in_x_) + bytes_of(in_y_) +
               bytes_of(in_z_) + bytes_of(in_body_) + bytes_of(in_atom_) +
               bytes_of(molecule_contacts_) + bytes_of(atom_contacts_) + bytes_of(translation_) +
               bytes_of(rotation_) + bytes_of(colliding_) + bytes_of(out_of_place_) +
               bytes_of(moved_) + bytes_of(evaluated_) + bytes_of(touched_) + bytes_of(subset_) +
               bytes_of(new_pose_) + bytes_of(radius_) + bytes_of(body_radius_) +
               bytes_of(active_) + bytes_of(active_molecules_) + bytes_of(newly_active_) +
               bytes_of(active_first_) + bytes_of(active_atom_) + bytes_of(act_x_) +
               bytes_of(act_y_) + bytes_of(act_z_) + bytes_of(act_body_) + bytes_of(trial_order_) +
               bytes_of(trial_hits_) + bytes_of(trial_checks_) + bytes_of(trial_stops_) +
               bytes_of(trial_type_used_);
    for (const CellGrid* g : {&grid_, &active_grid_})
        b += bytes_of(g->input_cell) + bytes_of(g->cell_start) + bytes_of(g->blocks) + bytes_of(g->sorted_atom) +
             bytes_of(g->atom_slot) + bytes_of(g->x) + bytes_of(g->y) + bytes_of(g->z) +
             bytes_of(g->body) + bytes_of(g->image) + bytes_of(g->ghost_x) + bytes_of(g->ghost_y) +
             bytes_of(g->ghost_z) + bytes_of(g->ghost_body) + bytes_of(g->ghost_atom) +
             bytes_of(g->ghost_image);
    return b;
}

// What the stages of one step hand on to each other.
struct Solver::StepContext {
    bool move = true;     // integrate (false: measure only)
    StepStatus status;    // from accumulate
    bool trials = false;  // pose trials ran this step
    bool everything = true; // the contact pass evaluated every molecule
};

// The stages in the order of pipeline_order (pipeline.hpp), each timed into its StageProfile slot.
StepStatus Solver::step(bool move) {
    StageTimer timer;
    StageProfile p;
    StepContext step;
    step.move = move;
    update_radii();
    search_distance_ = max_contact_distance(contact_input(), settings_);
    for (const Stage stage : pipeline_order) {
        run_stage(stage, step);
        p[stage] += timer.lap();
    }
    step.status.iteration = iterations_;
    step.status.active_atoms = active_step_ ? active_atom_.size() : body_.size();
    last_ = p;
    total_.add(p);
    return step.status;
}

// One stage of step(). The grid stages do nothing under brute-force search; pose trials and
// integrate do nothing when the step only measures or the scene rests.
void Solver::run_stage(Stage stage, StepContext& step) {
    const bool grid = search_ == NeighbourSearch::grid;
    const bool moving = step.move && !step.status.resting;
    switch (stage) {
    case Stage::cell_assign:
        active_step_ = grid && choose_active_set();
        if (active_step_) {
            activate_moved();
            set_active_grid_box();
        } else if (grid) {
            clear_active_set();
            set_grid_box();
        }
        break;
    case Stage::transform:
        if (active_step_) {
            transform_active();
            if (active_grid_.periodic)
                grid_add_images(active_grid_, act_x_.data(), act_y_.data(), act_z_.data(),
                                act_body_.data(), nullptr, threads_);
            break;
        }
        transform(); // the grid's input: also the cell of every atom
        if (grid && grid_.periodic) // the image copies in the padding layers
            grid_add_images(grid_, in_x_.data(), in_y_.data(), in_z_.data(), in_body_.data(),
                            in_atom_.data(), threads_);
        break;
    case Stage::cell_count:
        if (grid) grid_count(active_step_ ? active_grid_ : grid_, threads_);
        break;
    case Stage::prefix_sum:
        if (grid) grid_prefix_sum(active_step_ ? active_grid_ : grid_, threads_);
        break;
    case Stage::scatter:
        if (active_step_) {
            grid_scatter(active_grid_, act_x_.data(), act_y_.data(), act_z_.data(),
                         act_body_.data(), nullptr, threads_);
        } else if (grid) {
            grid_scatter(grid_, in_x_.data(), in_y_.data(), in_z_.data(), in_body_.data(),
                         in_atom_.data(), threads_);
            have_cell_order_ = true;
        }
        break;
    case Stage::contacts:
        // Open space, active set: x_ was kept current by transform_active.
        world_stale_ = grid && !(active_step_ && !grid_.periodic);
        step.everything = !step.move || evaluate_all_next_ || always_all_;
        find_contacts(step.everything);
        evaluate_all_next_ = false;
        break;
    case Stage::accumulate:
        step.status = accumulate(step.move, step.everything);
        if (part_.join_status) part_.join_status(step.status); // before the rest decision
        break;
    case Stage::pose_trials: {
        const uint32_t interval = settings_.overlap.trial_interval;
        step.trials = moving && settings_.force_model == ForceModel::overlap && interval > 0 &&
                      grid && iterations_ % interval == interval - 1;
        // The pass's one SIMD dispatch (simd.hpp): the trials' kernel is fixed below it.
        if (step.trials) with_simd_path(simd_path(), [&](auto simd) { try_new_poses(simd); });
        break;
    }
    case Stage::integrate:
        if (moving) {
            integrate();
            if (step.trials) std::fill(new_pose_.begin(), new_pose_.end(), 0);
            ++iterations_;
        }
        break;
    }
}

void Solver::transform() {
    const int64_t molecules = int64_t(scene_.molecules.size());
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int64_t m = 0; m < molecules; ++m) {
        const Molecule& mol = scene_.molecules[size_t(m)];
        rotations_[size_t(m)] = glm::mat3_cast(mol.orientation);
        centres_[size_t(m)] = mol.position;
    }
    // World position of atom a of molecule m: the one transform of every path below.
    auto world_of = [&](uint32_t m, uint32_t a) {
        const uint32_t b = type_first_[scene_.molecules[m].type] + (a - first_atom_[m]);
        return world_point(rotations_[m], centres_[m], Vec3(body_x_[b], body_y_[b], body_z_[b]));
    };
    if (search_ == NeighbourSearch::brute_force) {
#pragma omp parallel for num_threads(threads_) schedule(static)
        for (int64_t m = 0; m < molecules; ++m)
            for (uint32_t a = first_atom_[size_t(m)]; a < first_atom_[size_t(m) + 1]; ++a) {
                const Vec3 w = world_of(uint32_t(m), a);
                x_[a] = w.x; y_[a] = w.y; z_[a] = w.z;
            }
        return;
    }
    // Grid input element i: atom a of molecule m, its world position and its cell.
    auto write_input = [&](size_t i, uint32_t m, uint32_t a) {
        const Vec3 w = world_of(m, a);
        in_x_[i] = w.x; in_y_[i] = w.y; in_z_[i] = w.z;
        in_body_[i] = m;
        in_atom_[i] = a;
        grid_.input_cell[i] = grid_.cell_of(w.x, w.y, w.z);
    };
    if (grid_.periodic) {
        // Molecule order (the grid input is then also the atom-order world position the contact
        // pass reads for the lever arms; ghost slots interleave, so the cell order of the last
        // step is not a plain list of atoms).
#pragma omp parallel for num_threads(threads_) schedule(static)
        for (int64_t m = 0; m < molecules; ++m)
            for (uint32_t a = first_atom_[size_t(m)]; a < first_atom_[size_t(m) + 1]; ++a) {
                const Vec3 w = world_of(uint32_t(m), a);
                in_x_[a] = w.x; in_y_[a] = w.y; in_z_[a] = w.z;
                in_body_[a] = uint32_t(m);
                in_atom_[a] = a;
                grid_.input_cell[a] = grid_.any_cell_of(w.x, w.y, w.z);
            }
        return;
    }
    if (have_cell_order_) {
        // In the previous step's cell order: slot s holds the atom that sat in slot s.
        const int64_t n = int64_t(in_x_.size());
#pragma omp parallel for num_threads(threads_) schedule(static)
        for (int64_t s = 0; s < n; ++s)
            write_input(size_t(s), grid_.body[size_t(s)], grid_.sorted_atom[size_t(s)]);
        return;
    }
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int64_t m = 0; m < molecules; ++m)
        for (uint32_t a = first_atom_[size_t(m)]; a < first_atom_[size_t(m) + 1]; ++a)
            write_input(a, uint32_t(m), a);
}

// The world box of the molecules' atoms from the molecules alone (no pass over the atoms): the
// box of each molecule's rotated body-frame box, which holds all its atoms, widened by a hair
// so that float rounding of the atom positions cannot leave it. `molecules` lists the molecules
// (null: all `count` of the scene). Throws on a non-finite pose.
void Solver::molecules_box(const uint32_t* list, int64_t count, float lo[3], float hi[3]) const {
    float lo0 = 0, lo1 = 0, lo2 = 0, hi0 = 0, hi1 = 0, hi2 = 0;
    if (count > 0) {
        lo0 = lo1 = lo2 = std::numeric_limits<float>::max();
        hi0 = hi1 = hi2 = -std::numeric_limits<float>::max();
    }
    bool finite = true;
#pragma omp parallel for num_threads(threads_) schedule(static) reduction(min : lo0, lo1, lo2) \
    reduction(max : hi0, hi1, hi2) reduction(&& : finite)
    for (int64_t k = 0; k < count; ++k) {
        const Molecule& mol = scene_.molecules[list ? list[k] : size_t(k)];
        const glm::mat3 r = glm::mat3_cast(mol.orientation);
        const Vec3 c = mol.position + r * type_box_centre_[mol.type];
        const Vec3 h = glm::mat3(glm::abs(r[0]), glm::abs(r[1]), glm::abs(r[2])) * type_box_half_[mol.type];
        const Vec3 margin = Vec3(0.01f) + 1e-5f * glm::abs(c);
        const Vec3 l = c - h - margin, u = c + h + margin;
        finite = finite && std::isfinite(l.x) && std::isfinite(l.y) && std::isfinite(l.z) &&
                 std::isfinite(u.x) && std::isfinite(u.y) && std::isfinite(u.z);
        lo0 = std::min(lo0, l.x); lo1 = std::min(lo1, l.y); lo2 = std::min(lo2, l.z);
        hi0 = std::max(hi0, u.x); hi1 = std::max(hi1, u.y); hi2 = std::max(hi2, u.z);
    }
    if (!finite)
        throw std::runtime_error("a molecule has a non-finite position or orientation (NaN or inf)");
    lo[0] = lo0; lo[1] = lo1; lo[2] = lo2;
    hi[0] = hi0; hi[1] = hi1; hi[2] = hi2;
}

namespace {
// A grid over `n` atoms of the scene: the periodic box's (the box, not the atoms: cells tile it;
// the search distance bounds the cells, a larger settings.cell_size is honoured where the box
// has room for it) or the open box [lo, hi].
void size_grid(CellGrid& grid, const PeriodicBox& box, const float lo[3], const float hi[3],
               size_t n, float cell_size, float search_distance) {
    if (box.enabled() && box.triclinic) {
        const float blo[3] = {box.lo.x, box.lo.y, box.lo.z};
        const float wanted = std::max(cell_size, search_distance);
        const float cell = std::max(search_distance, std::min(wanted, float(0.5 * cell_min_width(box))));
        grid_set_periodic_cell(grid, blo, box.h, n, cell, default_max_cells(n));
    } else if (box.enabled()) {
        const Vec3 length = box.length();
        const float blo[3] = {box.lo.x, box.lo.y, box.lo.z}, blen[3] = {length.x, length.y, length.z};
        const float wanted = std::max(cell_size, search_distance);
        const float cell = std::max(search_distance, std::min({wanted, 0.5f * blen[0], 0.5f * blen[1], 0.5f * blen[2]}));
        grid_set_periodic_box(grid, blo, blen, n, cell, default_max_cells(n));
    } else {
        grid_set_box(grid, lo, hi, n, std::max(cell_size, search_distance), default_max_cells(n));
    }
    grid.input_cell.resize(n);
}
} // namespace

// The grid's box, sized before the transform so that the transform can write each atom's cell
// as it writes its position.
void Solver::set_grid_box() {
    float lo[3], hi[3];
    molecules_box(nullptr, int64_t(scene_.molecules.size()), lo, hi);
    size_grid(grid_, scene_.periodic, lo, hi, in_x_.size(), settings_.cell_size, search_distance_);
}

// ---- Active sets (see the note at the top) -------------------------------------------------

// Whether this step can use the active set: grid_ holds the current atoms (built, nothing
// changed from outside), its cells still cover the search distance, and the active set with
// the molecules the last step moved stays within active_set_fraction of the atoms. Fills
// newly_active_ (ascending molecule index).
bool Solver::choose_active_set() {
    newly_active_.clear();
    if (!(settings_.active_set_fraction > 0.0f) || !have_cell_order_ || evaluate_all_next_ ||
        !(search_distance_ <= grid_.cell_size))
        return false;
    const double limit = double(settings_.active_set_fraction) * double(body_.size());
    uint64_t atoms = active_atom_.size(), moved_atoms = 0;
    for (size_t m = 0; m < scene_.molecules.size(); ++m) {
        if (!moved_[m]) continue;
        moved_atoms += first_atom_[m + 1] - first_atom_[m];
        if (!active_[m]) {
            newly_active_.push_back(uint32_t(m));
            atoms += first_atom_[m + 1] - first_atom_[m];
        }
    }
    // The surplus of this step: the atoms it would bin that a rebuilt set would not hold.
    const double surplus = active_surplus_ + double(atoms - moved_atoms);
    const double rebuild_ratio = settings_.active_set_rebuild_ratio;
    if (double(atoms) > limit || (rebuild_ratio > 0.0f && surplus > rebuild_ratio * double(body_.size()))) {
        newly_active_.clear();
        return false;
    }
    active_surplus_ = surplus;
    return true;
}

// Adds newly_active_ to the active set: their entries leave grid_ and they get input elements
// of active_grid_ after those of the molecules already active.
void Solver::activate_moved() {
    if (!grid_.periodic) sync_world(); // x_ of the resting atoms, while grid_ still has them all
    const int64_t count = int64_t(newly_active_.size());
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 64)
    for (int64_t k = 0; k < count; ++k) {
        const uint32_t m = newly_active_[size_t(k)];
        for (uint32_t a = first_atom_[m]; a < first_atom_[m + 1]; ++a) grid_remove_atom(grid_, a);
    }
    if (active_first_.empty()) active_first_.push_back(0);
    for (const uint32_t m : newly_active_) {
        active_[m] = 1;
        active_molecules_.push_back(m);
        for (uint32_t a = first_atom_[m]; a < first_atom_[m + 1]; ++a) active_atom_.push_back(a);
        active_first_.push_back(uint32_t(active_atom_.size()));
    }
    const size_t n = active_atom_.size();
    act_x_.resize(n); act_y_.resize(n); act_z_.resize(n); act_body_.resize(n);
}

// Before a full rebuild: every molecule rests again.
void Solver::clear_active_set() {
    active_surplus_ = 0.0;
    for (const uint32_t m : active_molecules_) active_[m] = 0;
    active_molecules_.clear();
    active_first_.clear();
    active_atom_.clear();
}

void Solver::set_active_grid_box() {
    float lo[3], hi[3];
    molecules_box(active_molecules_.data(), int64_t(active_molecules_.size()), lo, hi);
    size_grid(active_grid_, scene_.periodic, lo, hi, active_atom_.size(), settings_.cell_size,
              search_distance_);
}

// The transform of the active molecules only: their atoms' world positions into the atom-order
// arrays (x_ in open space, in_x_ in a periodic box) and active_grid_'s input, with their cells.
void Solver::transform_active() {
    const int64_t count = int64_t(active_molecules_.size());
    const bool periodic = active_grid_.periodic;
    float* px = periodic ? in_x_.data() : x_.data();
    float* py = periodic ? in_y_.data() : y_.data();
    float* pz = periodic ? in_z_.data() : z_.data();
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int64_t k = 0; k < count; ++k) {
        const uint32_t m = active_molecules_[size_t(k)];
        const Molecule& mol = scene_.molecules[m];
        rotations_[m] = glm::mat3_cast(mol.orientation);
        centres_[m] = mol.position;
        const uint32_t b0 = type_first_[mol.type];
        uint32_t e = active_first_[size_t(k)];
        for (uint32_t a = first_atom_[m]; a < first_atom_[m + 1]; ++a, ++e) {
            const uint32_t b = b0 + (a - first_atom_[m]);
            const Vec3 w = world_point(rotations_[m], centres_[m], Vec3(body_x_[b], body_y_[b], body_z_[b]));
            px[a] = w.x; py[a] = w.y; pz[a] = w.z;
            act_x_[e] = w.x; act_y_[e] = w.y; act_z_[e] = w.z;
            act_body_[e] = m;
            active_grid_.input_cell[e] = active_grid_.any_cell_of(w.x, w.y, w.z);
        }
    }
}

void Solver::sync_world() const {
    if (!world_stale_) return;
    const size_t n = grid_.atom_slot.size();
    x_.resize(n); y_.resize(n); z_.resize(n);
    if (grid_.periodic) { // the grid holds wrapped images; the input is in atom order
        std::copy_n(in_x_.begin(), n, x_.begin());
        std::copy_n(in_y_.begin(), n, y_.begin());
        std::copy_n(in_z_.begin(), n, z_.begin());
        world_stale_ = false;
        return;
    }
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int64_t a = 0; a < int64_t(n); ++a) {
        const uint32_t s = grid_.atom_slot[size_t(a)];
        x_[size_t(a)] = grid_.x[s]; y_[size_t(a)] = grid_.y[s]; z_[size_t(a)] = grid_.z[s];
    }
    world_stale_ = false;
}

// Per-element radii of the world atoms, from their molecules' current types (pose trials may
// change a molecule's type).
// Once, and again after invalidate(); pose trials that change a type update their molecule's
// radii and the counts themselves (try_new_poses), so a step does not copy every atom's radius.
void Solver::update_radii() {
    if (body_radius_.empty() || radii_ready_) return;
    radius_.resize(body_.size());
    type_count_.assign(scene_.types.size(), 0);
    type_max_radius_.assign(scene_.types.size(), 0.0f);
    for (size_t t = 0; t < scene_.types.size(); ++t)
        for (uint32_t b = type_first_[t]; b < type_first_[t + 1]; ++b)
            type_max_radius_[t] = std::max(type_max_radius_[t], body_radius_[b]);
    for (size_t m = 0; m < scene_.molecules.size(); ++m) {
        const uint32_t type = scene_.molecules[m].type;
        ++type_count_[type];
        std::copy_n(body_radius_.begin() + type_first_[type], first_atom_[m + 1] - first_atom_[m],
                    radius_.begin() + first_atom_[m]);
    }
    update_max_radius();
    radii_ready_ = true;
}

// The largest radius of any atom: of the types that some molecule has.
void Solver::update_max_radius() {
    max_radius_ = 0.0f;
    for (size_t t = 0; t < type_count_.size(); ++t)
        if (type_count_[t] > 0) max_radius_ = std::max(max_radius_, type_max_radius_[t]);
}

ContactInput Solver::contact_input() const {
    ContactInput in{centres_.data(), first_atom_.data(), scene_.molecules.size()};
    in.radius = radius_.empty() ? nullptr : radius_.data();
    in.max_radius = max_radius_;
    if (scene_.periodic.enabled()) {
        in.periodic = &scene_.periodic;
        if (search_ == NeighbourSearch::grid) { // the real positions, atom order (transform)
            in.x = in_x_.data(); in.y = in_y_.data(); in.z = in_z_.data(); in.body = in_body_.data();
        }
    } else if (active_step_) { // kept current by transform_active
        in.x = x_.data(); in.y = y_.data(); in.z = z_.data(); in.body = body_.data();
    }
    return in;
}

// Which atoms are evaluated: a molecule that neither moved in the last step nor collided in it
// cannot have gained a contact, except with a molecule that moved, and that one finds the
// contact from its side. So only molecules that moved or collided are evaluated, and then the
// resting molecules they touched. Exact, not an approximation: the result equals a full pass
// (tests/test_solver.cpp compares them); late in a run it skips most of the scene.
void Solver::find_contacts(bool everything) {
    ContactInput in = contact_input();
    if (record_atoms_) atom_contacts_.resize(body_.size());
    const ContactOutput out{molecule_contacts_.data(), record_atoms_ ? atom_contacts_.data() : nullptr};
    if (search_ == NeighbourSearch::brute_force) {
        in.x = x_.data(); in.y = y_.data(); in.z = z_.data(); in.body = body_.data();
        contacts_brute_force(in, settings_, out, threads_);
        return;
    }
    const size_t molecules = scene_.molecules.size();
    subset_.clear();
    if (everything) {
        for (size_t m = 0; m < molecules; ++m) subset_.push_back(uint32_t(m));
        contact_pass({subset_.data(), subset_.size()}, in, out);
        return;
    }
    for (size_t m = 0; m < molecules; ++m) {
        // A fixed molecule never collides (accumulate) but keeps its contacts exact too.
        evaluated_[m] = colliding_[m] | moved_[m] | uint8_t(molecule_contacts_[m].contacts != 0);
        touched_[m] = 0;
        if (evaluated_[m]) subset_.push_back(uint32_t(m));
    }
    contact_pass({subset_.data(), subset_.size(), evaluated_.data(), touched_.data()}, in, out);
    subset_.clear();
    for (size_t m = 0; m < molecules; ++m)
        if (touched_[m]) subset_.push_back(uint32_t(m));
    if (!subset_.empty()) contact_pass({subset_.data(), subset_.size()}, in, out);
}

// The grid contact pass of this step: the full grid, or the resting and the active grid.
void Solver::contact_pass(const MoleculeSubset& subset, const ContactInput& in,
                          const ContactOutput& out) {
    if (active_step_)
        contacts_active_set({&grid_, &active_grid_, active_atom_.data()}, in, subset, settings_,
                            out, threads_);
    else
        contacts_grid(grid_, in, subset, settings_, out, threads_);
}

// `move`: the step moves the molecules (a measure-only step leaves the jam counts alone).
// `everything`: recompute every molecule; otherwise a molecule that did not move in the last
// step and has no contacts now keeps its last result (no step, the same in-place state): its
// pose and its contacts are those that gave it, so recomputing would give the same (late in a
// run this skips the region pushes of nearly every atom).
StepStatus Solver::accumulate(bool move_step, bool everything) {
    const int64_t molecules = int64_t(scene_.molecules.size());
    const bool thesis = settings_.force_model == ForceModel::thesis;
    const OverlapForceSettings& ov = settings_.overlap;
    const uint32_t jam = ov.jam_iterations;
    uint32_t colliding = 0, out_of_place = 0, jammed = 0;
    uint64_t atom_contacts = 0, freed_push = 0, freed_trial = 0, freed_relocation = 0;
#pragma omp parallel for num_threads(threads_) schedule(static) \
    reduction(+ : colliding, out_of_place, atom_contacts, jammed, freed_push, freed_trial, freed_relocation)
    for (int64_t mi = 0; mi < molecules; ++mi) {
        const size_t m = size_t(mi);
        if (!everything && !moved_[m] && !colliding_[m] && molecule_contacts_[m].touching == 0) {
            translation_[m] = rotation_[m] = Vec3(0.0f);
            out_of_place += out_of_place_[m];
            continue;
        }
        const Molecule& mol = scene_.molecules[m];
        const MoleculeType& type = scene_.types[mol.type];
        // The segmented sum over the molecule's atoms was done by the contact pass.
        const MoleculeContact& c = molecule_contacts_[m];
        double f[3] = {c.force[0], c.force[1], c.force[2]};
        double t[3] = {c.torque[0], c.torque[1], c.torque[2]};
        double lever2 = c.lever2;
        uint32_t touching = c.touching;
        const uint64_t contacts = c.contacts;
        const LeafletError error = leaflet_error(mol, type, scene_.centre, scene_.leaflet_normal);
        bool in_place = within_leeway(mol, error, settings_);
        // Region constraints: every atom outside its region (or within the margin of its edge)
        // pushes its molecule like a contact does, by the correction that takes it inside.
        uint32_t pushed = 0;
        if (!scene_.type_constraints.empty() && !scene_.type_constraints[mol.type].entries.empty()) {
            const bool violated = add_constraint_pushes(m, f, t, lever2, pushed);
            in_place = in_place && !violated;
        }
        Vec3 move(0.0f), turn(0.0f);
        if (thesis) {
            const SpringResult spring = thesis_spring(mol, error, scene_.centre, settings_);
            move = Vec3(float(f[0]), float(f[1]), float(f[2])) + spring.force;
            turn = Vec3(float(t[0]), float(t[1]), float(t[2])) + spring.torque;
            if (!scene_.anchors.empty() && touching > 0) add_anchor_spring(m, move, turn);
        } else {
            if (touching + pushed > 0) {
                // Least-squares rigid motion for the desired atom pushes, decoupled: the mean
                // push as translation and torque / sum of squared levers as rotation.
                const double inv_n = 1.0 / (touching + pushed);
                move = Vec3(float(f[0] * inv_n), float(f[1] * inv_n), float(f[2] * inv_n)) *
                       ov.translation_gain;
                const double inv_l = 1.0 / std::max(lever2, 1e-6);
                turn = Vec3(float(t[0] * inv_l), float(t[1] * inv_l), float(t[2] * inv_l)) *
                       ov.rotation_gain;
            }
            const SpringResult spring = overlap_spring(mol, error, settings_);
            move += spring.force;
            turn += spring.torque;
            if (!scene_.anchors.empty() && touching > 0) add_anchor_spring(m, move, turn);
            // Cap the step: no atom moves more than max_step by translation or by rotation.
            const float step = glm::length(move);
            if (step > ov.max_step) move *= ov.max_step / step;
            const float sweep = glm::length(turn) * std::max(type.bounding_radius, 1e-3f);
            if (sweep > ov.max_step) turn *= ov.max_step / sweep;
        }
        if (!scene_.type_constraints.empty() && scene_.type_constraints[mol.type].fixed_orientation)
            turn = Vec3(0.0f);
        if (!scene_.fixed.empty() && scene_.fixed[m]) { // never moves, needs nothing resolved
            move = turn = Vec3(0.0f);
            touching = 0;
            in_place = true;
        }
        translation_[m] = move;
        rotation_[m] = turn;
        colliding_[m] = touching > 0;
        out_of_place_[m] = !in_place;
        if (move_step) {
            if (touching > 0) {
                ++collide_streak_[m];
            } else {
                if (jam > 0 && collide_streak_[m] >= jam) {
                    freed_push += jam_move_[m] == 0;
                    freed_trial += jam_move_[m] == 1;
                    freed_relocation += jam_move_[m] == 2;
                }
                collide_streak_[m] = 0;
                jam_move_[m] = 0;
            }
        }
        jammed += jam > 0 && collide_streak_[m] >= jam;
        colliding += touching > 0;
        out_of_place += !in_place;
        if (part_.halo.empty() || !part_.halo[m]) atom_contacts += contacts;
    }
    StepStatus s;
    s.colliding_molecules = colliding;
    s.out_of_place = out_of_place;
    s.atom_contacts = atom_contacts;
    s.resting = colliding == 0 && out_of_place == 0;
    jams_broken_.push += freed_push;
    jams_broken_.pose_trial += freed_trial;
    jams_broken_.relocation += freed_relocation;
    s.jammed = jammed;
    s.jams_broken = jams_broken_;
    return s;
}

// Adds the region pushes of molecule m's atoms to its sums (force: the corrections; torque:
// lever x correction; lever2: squared levers) and counts the pushed atoms. Returns whether some
// atom is outside its region (a correction longer than the margin).
bool Solver::add_constraint_pushes(size_t m, double* f, double* t, double& lever2,
                                   uint32_t& pushed) const {
    const Molecule& mol = scene_.molecules[m];
    const ConstraintSet& set = scene_.type_constraints[mol.type];
    const glm::mat3 r = glm::mat3_cast(mol.orientation);
    const uint32_t b0 = type_first_[mol.type], n = type_first_[mol.type + 1] - b0;
    const float margin = settings_.constraint_margin;
    bool violated = false;
    auto push = [&](const Constraint& con, uint32_t a) {
        const Vec3 lever = r * Vec3(body_x_[b0 + a], body_y_[b0 + a], body_z_[b0 + a]);
        const Vec3 d = con.correction(mol.position + lever, margin);
        if (d == Vec3(0.0f)) return;
        violated = violated || glm::length(d) > margin * 1.01f;
        const Vec3 tq = glm::cross(lever, d);
        f[0] += d.x; f[1] += d.y; f[2] += d.z;
        t[0] += tq.x; t[1] += tq.y; t[2] += tq.z;
        lever2 += glm::dot(lever, lever);
        ++pushed;
    };
    for (const ConstraintSet::Entry& e : set.entries) {
        if (e.atoms.empty())
            for (uint32_t a = 0; a < n; ++a) push(e.constraint, a);
        else
            for (uint32_t a : e.atoms) push(e.constraint, a);
    }
    return violated;
}

// Sum of squared corrections of a pose's atoms out of their regions (0 inside): the part of a
// pose trial's energy that keeps trials within the regions.
double Solver::pose_constraint_energy(uint32_t type, const glm::mat3& r, Vec3 position) const {
    if (scene_.type_constraints.empty()) return 0.0;
    const ConstraintSet& set = scene_.type_constraints[type];
    const uint32_t b0 = type_first_[type], n = type_first_[type + 1] - b0;
    double energy = 0.0;
    auto add = [&](const Constraint& con, uint32_t a) {
        const Vec3 w = world_point(r, position, Vec3(body_x_[b0 + a], body_y_[b0 + a], body_z_[b0 + a]));
        const Vec3 d = con.correction(w, 0.0f);
        energy += double(glm::dot(d, d));
    };
    for (const ConstraintSet::Entry& e : set.entries) {
        if (e.atoms.empty())
            for (uint32_t a = 0; a < n; ++a) add(e.constraint, a);
        else
            for (uint32_t a : e.atoms) add(e.constraint, a);
    }
    return energy;
}

// The anchor spring (declash resolve) of colliding molecule m, added to its contact push of
// this step (move, turn), each part at most half as long as the push, so the sum still moves
// along the push: the spring biases how a clash is resolved, it never holds it open. A molecule
// without contacts is not pulled (pulling it back would make new contacts forever).
void Solver::add_anchor_spring(size_t m, Vec3& move, Vec3& turn) const {
    const SpringResult anchor = anchor_spring(scene_.molecules[m], scene_.anchors[m], settings_);
    auto capped = [](Vec3 pull, Vec3 push) {
        const float limit = 0.5f * glm::length(push), length = glm::length(pull);
        return length > limit ? pull * (limit / length) : pull;
    };
    move += capped(anchor.force, move);
    turn += capped(anchor.torque, turn);
}

void Solver::integrate() {
    const int64_t molecules = int64_t(scene_.molecules.size());
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int64_t mi = 0; mi < molecules; ++mi) {
        Molecule& mol = scene_.molecules[size_t(mi)];
        if (!scene_.fixed.empty() && scene_.fixed[size_t(mi)]) {
            moved_[size_t(mi)] = 0;
            continue;
        }
        const Vec3 w = rotation_[size_t(mi)];
        const Vec3 t = translation_[size_t(mi)];
        moved_[size_t(mi)] = new_pose_[size_t(mi)] || t != Vec3(0.0f) || w != Vec3(0.0f);
        if (new_pose_[size_t(mi)]) continue;
        mol.position += t;
        const float angle = glm::length(w);
        if (angle > 0.0f) {
            mol.orientation = glm::normalize(glm::angleAxis(angle, w / angle) * mol.orientation);
            // Bounded orientations (constrain_rotation) go back into their bounds.
            if (!scene_.type_constraints.empty() && scene_.type_constraints[mol.type].orientation_bounds.any())
                mol.orientation = project_orientation(mol.orientation, scene_.type_constraints[mol.type].orientation_bounds);
        }
    }
}

namespace {
constexpr float trial_nudge_shift = 0.5f; // Å, the largest shift of a nearly fitting molecule's trial
// Counter-based random number in [0, 1) for (seed, molecule, iteration, draw): independent of
// the thread that asks, so trials are deterministic.
double trial_random(uint64_t seed, uint64_t molecule, uint64_t iteration, uint64_t draw) {
    uint64_t z = seed * 0x9e3779b97f4a7c15ull ^ (molecule + 1) * 0xbf58476d1ce4e5b9ull ^
                 (iteration + 1) * 0x94d049bb133111ebull ^ (draw + 1) * 0xd6e8feb86659fd93ull;
    for (int k = 0; k < 2; ++k) {
        z ^= z >> 31; z *= 0x7fb5d329728ea185ull; z ^= z >> 27; z *= 0x81dadef4bc2dd44dull; z ^= z >> 33;
    }
    return double(z >> 11) * 0x1.0p-53;
}
} // namespace

// Sum of squared overlaps of the molecule's atoms in the given pose with all other atoms of the
// current grid (the molecule's own atoms in the grid are skipped by body id). Stops early once
// the sum reaches `bound` (most trial poses are far worse than the current one), so the order
// in which it checks the atoms sets its cost. The first round checks them in a strided order
// that spreads over the whole molecule (overlaps are local: a tail end, a head group; measured
// 55 of 134 atoms per rejected trial in chain order, 27 strided, on the default vesicle). Each
// check of a sample of the trials (`count`: one in 8, as the counts are shared atomics) is
// counted, and whether the atom added overlap, so that later rounds check first the atoms most
// likely to overlap (reorder_trial_atoms: 16 per trial on the same vesicle).
template <class Simd>
double Solver::pose_overlap(Simd simd, uint32_t m, uint32_t type, const Quat& q, Vec3 position,
                            double bound, bool count) const {
    const glm::mat3 r = glm::mat3_cast(q);
    const bool radii = !body_radius_.empty();
    const float c = radii ? search_distance_ : settings_.contact_distance;
    const double constraint_energy = pose_constraint_energy(type, r, position);
    if (constraint_energy >= bound) return constraint_energy;
    if (count) std::atomic_ref<uint8_t>(trial_type_used_[type]).store(1, std::memory_order_relaxed);
    // The squared overlaps are summed in fixed point (2^-32 Å^2), as the contact pass sums its
    // terms: the sum does not depend on the order the candidates come in (full or active-set
    // grids), only on the order of the atoms, which is the same for every molecule of a type.
    int64_t overlap_fixed = 0;
    double energy = constraint_energy;
    const uint32_t first = type_first_[type], end = type_first_[type + 1];
    uint32_t i = first;
    for (; i < end; ++i) {
        const uint32_t k = trial_order_[i];
        const int64_t before = overlap_fixed;
        const Vec3 w = world_point(r, position, Vec3(body_x_[k], body_y_[k], body_z_[k]));
        if (!radii) { // one contact distance: the sum over the hits in the kernel's registers
            overlap_fixed += overlap_near(simd, grid_, w.x, w.y, w.z, c, m);
            if (active_step_) overlap_fixed += overlap_near(simd, active_grid_, w.x, w.y, w.z, c, m);
        } else { // the pair's contact distance: max(r_k + r_j - tolerance, floor)
            auto add = [&](uint32_t atom_j, float d2) {
                const float t = std::max(body_radius_[k] + radius_[atom_j] - settings_.radii.tolerance, settings_.radii.floor);
                const float gap = t - std::sqrt(d2);
                if (gap > 0.0f) overlap_fixed += int64_t(gap * gap * 0x1p32f); // gap <= 20 Å
            };
            for_each_atom_near(simd, grid_, w.x, w.y, w.z, c, m, [&](uint32_t j, float, float, float, float d2) {
                add(grid_.sorted_atom[j], d2);
            });
            if (active_step_)
                for_each_atom_near(simd, active_grid_, w.x, w.y, w.z, c, m, [&](uint32_t j, float, float, float, float d2) {
                    add(active_atom_[active_grid_.sorted_atom[j]], d2);
                });
        }
        if (count && overlap_fixed > before) std::atomic_ref<uint32_t>(trial_hits_[k]).fetch_add(1, std::memory_order_relaxed);
        energy = constraint_energy + double(overlap_fixed) * 0x1p-32;
        if (energy >= bound) break;
    }
    // The last position checked (the counts of the positions before it follow in
    // reorder_trial_atoms).
    if (count) std::atomic_ref<uint32_t>(trial_stops_[std::min(i, end - 1)]).fetch_add(1, std::memory_order_relaxed);
    return energy;
}

// After a trial round: each type it tried gets its atoms in the order of their estimated chance
// to add overlap, (hits + 1) / (checks + 2), highest first (ties keep their order). The counts
// are integer sums, the same whichever thread counted, so the order and the run stay
// deterministic. Halving both counts of a type once it has many keeps the estimate recent.
void Solver::reorder_trial_atoms() {
    for (size_t t = 0; t < trial_type_used_.size(); ++t) {
        if (!trial_type_used_[t]) continue;
        trial_type_used_[t] = 0;
        const uint32_t first = type_first_[t], end = type_first_[t + 1];
        uint32_t reached = 0; // trials of the round that checked position p: those that stopped at p or later
        bool halve = false;
        for (uint32_t p = end; p-- > first;) {
            reached += trial_stops_[p];
            trial_stops_[p] = 0;
            trial_checks_[trial_order_[p]] += reached;
            halve = halve || trial_checks_[trial_order_[p]] > (1u << 24);
        }
        if (halve)
            for (uint32_t p = first; p < end; ++p) {
                trial_checks_[p] /= 2;
                trial_hits_[p] /= 2;
            }
        auto chance = [&](uint32_t k) { return (double(trial_hits_[k]) + 1.0) / (double(trial_checks_[k]) + 2.0); };
        std::stable_sort(trial_order_.begin() + first, trial_order_.begin() + end,
                         [&](uint32_t a, uint32_t b) { return chance(a) > chance(b); });
    }
}

// The moves of try_new_poses below, at their largest.
float max_trial_displacement(const MoleculeType& type, const SolverSettings& settings) {
    return std::max({2.0f * type.extent_below + settings.overlap.jam_shift,
                     2.0f * settings.contact_distance, trial_nudge_shift});
}

template <class Simd>
void Solver::try_new_poses(Simd simd) {
    const int64_t molecules = int64_t(scene_.molecules.size());
    const uint32_t trials = std::max<uint32_t>(1, settings_.overlap.trials);
    const float max_tilt = glm::radians(settings_.leeway_angle) * 0.5f;
    bool retyped = false; // some molecule changed its type (radii to update)
    const double stall_ratio = settings_.overlap.trial_stall_ratio;
    const double small_stall_ratio = settings_.overlap.small_trial_stall_ratio;
    const uint32_t small_atoms = settings_.overlap.small_molecule_atoms;
    const uint32_t jam = settings_.overlap.jam_iterations;
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 16) reduction(|| : retyped)
    for (int64_t mi = 0; mi < molecules; ++mi) {
        const size_t m = size_t(mi);
        if (!colliding_[m]) {
            trial_overlap_[m] = std::numeric_limits<double>::infinity();
            continue;
        }
        // Pushes still working (the overlap fell enough since the last round): no trials yet.
        // Small molecules have a ratio of their own (OverlapForceSettings::small_molecule_atoms).
        const double overlap_now = molecule_contacts_[m].overlap2;
        const double ratio = first_atom_[m + 1] - first_atom_[m] <= small_atoms ? small_stall_ratio : stall_ratio;
        const bool stalled = ratio <= 0.0 || overlap_now >= ratio * trial_overlap_[m];
        trial_overlap_[m] = overlap_now;
        if (!stalled) continue;
        Molecule& mol = scene_.molecules[m];
        if (!scene_.type_constraints.empty() && scene_.type_constraints[mol.type].fixed_orientation) continue;
        const MoleculeType& old_type = scene_.types[mol.type];
        const auto& twins = twins_[mol.type];
        // The current pose, from the contact pass, plus its region violations.
        double best = molecule_contacts_[m].overlap2 +
                      pose_constraint_energy(mol.type, glm::mat3_cast(mol.orientation), mol.position);
        uint32_t best_type = mol.type;
        Quat best_q = mol.orientation;
        Vec3 best_position = mol.position;
        bool improved = false;
        // The target direction of the up axis: radial for leaflet molecules, the rules' axis for
        // molecules with head and tail rules (pack's lipids), else the current one.
        const Vec3 up_now = glm::normalize(mol.orientation * old_type.up);
        const RuleAxis* rule_axis = !scene_.type_constraints.empty() &&
                                            scene_.type_constraints[mol.type].axis.kind != RuleAxis::Kind::none
                                        ? &scene_.type_constraints[mol.type].axis : nullptr;
        Vec3 up_target = up_now;
        if (mol.leaflet != Leaflet::none)
            up_target = leaflet_error(mol, old_type, scene_.centre, scene_.leaflet_normal).radial_dir * leaflet_sign(mol.leaflet);
        else if (rule_axis)
            up_target = rule_axis->world_up(mol.position);
        const float tilt_limit = rule_axis ? glm::radians(settings_.overlap.rule_tilt) : max_tilt;
        const Vec3 tail_end = mol.position - up_now * old_type.extent_below;
        // A molecule that nearly fits (summed squared overlap below 1 Å^2) also tries small
        // moves of its current pose; random poses rarely beat a near fit.
        const bool nearly_fits = best < 1.0;
        const bool constrained = !scene_.type_constraints.empty() && !scene_.type_constraints[mol.type].entries.empty();
        // constrain_rotation: random orientations are drawn inside the bounds, the others are
        // projected into them.
        const OrientationBounds* bounds =
            !scene_.type_constraints.empty() && scene_.type_constraints[mol.type].orientation_bounds.any()
                ? &scene_.type_constraints[mol.type].orientation_bounds : nullptr;
        const bool jammed = jam > 0 && collide_streak_[m] >= jam;
        bool relocated = false; // the best pose so far is a relocation
        // The molecule's random stream: its index in the whole scene.
        const uint64_t stream = part_.scene_index.empty() ? m : part_.scene_index[m];
        for (uint32_t t = 0; t < trials; ++t) {
            auto draw = [&](uint64_t k) { return trial_random(settings_.seed, stream, iterations_, 8 * t + k); };
            // The relocations' own draws (another stream, so the other trials keep theirs).
            auto jam_draw = [&](uint64_t k) { return trial_random(~settings_.seed, stream, iterations_, 8 * t + k); };
            uint32_t type = mol.type;
            Quat q;
            Vec3 position;
            // Jam moves for molecules with conformers (lipids): small molecules already get
            // jumps (packings) and have nothing to swap.
            const bool relocation = jammed && settings_.overlap.jam_shift > 0.0f && twins.size() > 1 && t % 2 == 1;
            if (relocation) {
                // A jam move: the conformer trial below around a tail end moved by up to
                // jam_shift across the target axis (uniform over that disc), so the molecule can
                // leave the spot it is stuck in.
                const float phi = float(2.0 * pi * jam_draw(1));
                const Vec3 e1 = any_perpendicular(up_target), e2 = glm::cross(up_target, e1);
                const Vec3 shift = (e1 * std::cos(phi) + e2 * std::sin(phi)) *
                                   (settings_.overlap.jam_shift * float(std::sqrt(jam_draw(0))));
                type = twins[std::min<size_t>(twins.size() - 1, size_t(draw(0) * double(twins.size())))];
                const MoleculeType& new_type = scene_.types[type];
                const float spin = float(2.0 * pi * draw(1));
                const Vec3 tilt_axis = glm::angleAxis(float(2.0 * pi * draw(2)), up_target) * any_perpendicular(up_target);
                const Vec3 up = glm::angleAxis(max_tilt * float(draw(3)), tilt_axis) * up_target;
                q = glm::normalize(glm::angleAxis(spin, up) * rotation_between(glm::normalize(new_type.up), up));
                position = tail_end + shift + up * new_type.extent_below;
            } else if (constrained && !rule_axis && t % 4 == 3) {
                // Packings (region constraints): a jump of up to two contact distances in any
                // direction with any orientation (Shoemake's uniform quaternion), which frees a
                // molecule caught between its region's wall and its neighbours. Not for molecules
                // held along their rules' axis (lipids): measured, their jumps doubled the
                // molecules left colliding (docs/benchmarks.md, "Lipids with head and tail rules").
                if (bounds) {
                    q = random_bounded_orientation(*bounds, draw(0), draw(1), draw(2));
                } else {
                    const double u1 = draw(0), u2 = 2 * pi * draw(1), u3 = 2 * pi * draw(2);
                    const double qa = std::sqrt(1 - u1), qb = std::sqrt(u1);
                    q = glm::normalize(Quat(float(qb * std::cos(u3)), float(qa * std::sin(u2)),
                                            float(qa * std::cos(u2)), float(qb * std::sin(u3))));
                }
                const Vec3 dir = glm::normalize(Vec3(float(draw(3)) - 0.5f, float(draw(4)) - 0.5f,
                                                     float(draw(5)) - 0.5f) + Vec3(1e-6f));
                position = mol.position + dir * (2.0f * settings_.contact_distance * float(draw(6)));
            } else if (!nearly_fits || t % 2 == 0) {
                // Another conformer, any spin about the target axis, a tilt of up to half the
                // angular leeway; the tail end stays where it is.
                type = twins[std::min<size_t>(twins.size() - 1, size_t(draw(0) * double(twins.size())))];
                const MoleculeType& new_type = scene_.types[type];
                const float spin = float(2.0 * pi * draw(1));
                const Vec3 tilt_axis = glm::angleAxis(float(2.0 * pi * draw(2)), up_target) * any_perpendicular(up_target);
                const Vec3 up = glm::angleAxis(tilt_limit * float(draw(3)), tilt_axis) * up_target;
                q = glm::normalize(glm::angleAxis(spin, up) * rotation_between(glm::normalize(new_type.up), up));
                position = tail_end + up * new_type.extent_below;
            } else {
                // A turn of up to 10 degrees and a shift of up to 0.5 Å of the current pose.
                auto direction = [&](uint64_t k) { // from draws k, k+1, k+2
                    return glm::normalize(Vec3(float(draw(k)) - 0.5f, float(draw(k + 1)) - 0.5f,
                                               float(draw(k + 2)) - 0.5f) + Vec3(1e-6f));
                };
                q = glm::normalize(glm::angleAxis(glm::radians(10.0f) * float(draw(3)), direction(0)) *
                                   mol.orientation);
                position = mol.position + direction(4) * (trial_nudge_shift * float(draw(7)));
            }
            if (bounds) q = project_orientation(q, *bounds);
            const double energy = pose_overlap(simd, uint32_t(m), type, q, position, best, t % 8 == 0);
            if (energy < best) {
                improved = true;
                relocated = relocation;
                best = energy;
                best_type = type;
                best_q = q;
                best_position = position;
            }
        }
        if (improved) {
            mol.target_radius += leaflet_sign(mol.leaflet) * (scene_.types[best_type].extent_below - old_type.extent_below);
            if (best_type != mol.type && !type_count_.empty()) {
                std::atomic_ref<uint32_t>(type_count_[mol.type]).fetch_sub(1, std::memory_order_relaxed);
                std::atomic_ref<uint32_t>(type_count_[best_type]).fetch_add(1, std::memory_order_relaxed);
                retyped = true;
            }
            mol.type = best_type;
            mol.orientation = best_q;
            mol.position = best_position;
            new_pose_[m] = 1;
            if (jammed) jam_move_[m] = relocated ? 2 : 1;
        }
    }
    reorder_trial_atoms();
    if (!retyped) return;
    // The new types' radii, once every trial has read the old ones.
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int64_t mi = 0; mi < molecules; ++mi) {
        const size_t m = size_t(mi);
        if (!new_pose_[m]) continue;
        std::copy_n(body_radius_.begin() + type_first_[scene_.molecules[m].type],
                    first_atom_[m + 1] - first_atom_[m], radius_.begin() + first_atom_[m]);
    }
    update_max_radius();
}

void Solver::set_part(ScenePart part) {
    const size_t n = scene_.molecules.size();
    if ((!part.scene_index.empty() && part.scene_index.size() != n) || (!part.halo.empty() && part.halo.size() != n))
        throw std::invalid_argument("a scene part's indices and halo flags must be one per molecule");
    for (size_t m = 0; m < part.halo.size(); ++m)
        if (part.halo[m] && (scene_.fixed.empty() || !scene_.fixed[m]))
            throw std::invalid_argument("a scene part's halo copies must be fixed");
    part_ = std::move(part);
    iterations_ = part_.iteration;
}

void Solver::changed_from_outside(size_t m, bool halo) {
    if (part_.halo.empty()) throw std::logic_error("changed_from_outside: the solver does not run a scene part");
    if (halo && (scene_.fixed.empty() || !scene_.fixed[m]))
        throw std::invalid_argument("a scene part's halo copies must be fixed");
    part_.halo[m] = halo;
    moved_[m] = 1; // evaluated and, on an active-set step, binned again: as if this solver moved it
    if (halo) set_molecule_state(m, MoleculeRunState{});
    if (!body_radius_.empty()) radii_ready_ = false; // its type may have changed
}

MoleculeRunState Solver::molecule_state(size_t m) const {
    return {trial_overlap_[m], collide_streak_[m], jam_move_[m]};
}

void Solver::set_molecule_state(size_t m, const MoleculeRunState& state) {
    trial_overlap_[m] = state.trial_overlap;
    collide_streak_[m] = state.collide_streak;
    jam_move_[m] = state.jam_move;
}

RunResult run_until_rest(StepSolver& solver,
                         const std::function<void(const StepStatus&, double)>& progress,
                         const std::function<bool()>& stop) {
    const auto start = std::chrono::steady_clock::now();
    auto seconds = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    RunResult result;
    StepStatus status;
    const uint32_t cap = solver.settings().max_iterations;
    while (solver.iterations() < cap) {
        if (stop && stop()) break;
        status = solver.step();
        if (progress) progress(status, seconds());
        if (status.resting) break;
    }
    // The last step moved molecules after measuring them: measure the final coordinates.
    if (!status.resting) status = solver.step(/*move=*/false);
    solver.sync_scene();
    result.iterations = solver.iterations();
    result.converged = status.resting;
    result.final_status = status;
    result.seconds = seconds();
    result.total = solver.total_profile();
    return result;
}

} // namespace declash
