// The clash-resolution solver: one call of step() is one iteration of the thesis's pipeline
// (Figure 4.1), every stage timed into a StageProfile.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include <glm/mat3x3.hpp>

#include "declash/engine/cell_grid.hpp"
#include "declash/engine/contacts.hpp"
#include "declash/engine/pipeline.hpp"
#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"

namespace declash {

enum class NeighbourSearch { grid, brute_force };

// Milliseconds spent in each stage of one step (or summed over many), indexed by Stage; the
// stages' names and order are pipeline.hpp's table.
struct StageProfile {
    double ms[pipeline_stage_count] = {};
    double& operator[](Stage s) { return ms[int(s)]; }
    double operator[](Stage s) const { return ms[int(s)]; }
    double total() const;
    void add(const StageProfile& other);
};

// Jams freed since a run began, by the kind of move that freed each last: push (no trial pose
// accepted since the jam began: the contact pushes did it), pose_trial (a spin, tilt or
// conformer trial), relocation (a jam move: a trial around a shifted point).
struct JamCounts {
    uint64_t push = 0, pose_trial = 0, relocation = 0;
    uint64_t total() const { return push + pose_trial + relocation; }
};

// State of the scene as measured by one step (before that step's move).
struct StepStatus {
    uint32_t iteration = 0;           // 1-based index of the step that measured this
    uint32_t colliding_molecules = 0; // molecules with at least one atom in contact
    uint32_t out_of_place = 0;        // molecules outside a leeway
    uint64_t atom_contacts = 0;       // directed atom-atom contacts (each pair counted twice)
    // Atoms whose positions this step recomputed and binned: every atom on a full pass, only
    // those of the molecules moved since the last full rebuild on an active-set step.
    uint64_t active_atoms = 0;
    // Molecules that have collided for settings.overlap.jam_iterations steps in a row, and the
    // jams broken so far (a jammed molecule that stopped colliding).
    uint32_t jammed = 0;
    JamCounts jams_broken;
    bool resting = false;             // nothing collides and everything is in place
};

// What run_until_rest, the CLI and the viewer need of a solver, whichever backend runs it: the
// CPU Solver below or the OpenGL compute GpuSolver (declash/gpu_backend.hpp). Both take the same
// SolverSettings and time the same stages (pipeline.hpp).
class StepSolver {
public:
    virtual ~StepSolver() = default;
    // One iteration (see Solver::step).
    virtual StepStatus step(bool move = true) = 0;
    virtual uint32_t iterations() const = 0;
    virtual const StageProfile& last_profile() const = 0;
    virtual const StageProfile& total_profile() const = 0;
    virtual const SolverSettings& settings() const = 0;
    virtual int threads() const = 0;
    // Per atom in molecule order, from the last step (positions before its move).
    virtual const std::vector<float>& world_x() const = 0;
    virtual const std::vector<float>& world_y() const = 0;
    virtual const std::vector<float>& world_z() const = 0;
    virtual const std::vector<uint32_t>& atom_body() const = 0;
    // Writes the solver's poses into the scene it was given (a no-op on the CPU, which moves
    // the scene's molecules in place; the GPU backend keeps them in its buffers).
    virtual void sync_scene() {}
    virtual const char* backend() const = 0; // "cpu" or "gpu"
};

// A solver that runs one part of a scene that several processes share (runs/
// distributed_solver.hpp): its scene holds the molecules this process owns and halo copies of
// the others' molecules near them, which are fixed (Scene::fixed) so they are searched against
// but never moved. What the part adds to a solver of its own:
struct ScenePart {
    std::vector<uint32_t> scene_index; // per molecule: its index in the whole scene (trial draws)
    std::vector<uint8_t> halo;         // per molecule: 1 = another process's (not in the status)
    uint32_t iteration = 0;            // iterations the whole run has made so far
    // Joins this process's status (halo copies left out) with the other processes' after the
    // contact pass and before the step decides whether the scene rests; every process calls it
    // once per step. colliding_molecules, out_of_place, atom_contacts and jammed are summed;
    // jams_broken holds this solver's own counts (the joined totals are the caller's).
    std::function<void(StepStatus&)> join_status;
};

// What a molecule carries from one step to the next besides its pose: the state that pose
// trials and jam moves read (ScenePart's processes hand it over with the molecule).
struct MoleculeRunState {
    double trial_overlap = std::numeric_limits<double>::infinity(); // overlap2 at its last trial round
    uint32_t collide_streak = 0; // steps in a row it has collided
    uint8_t jam_move = 0;        // the kind of trial accepted since it jammed (0, 1, 2)
};

class Solver : public StepSolver {
public:
    Solver(Scene& scene, const SolverSettings& settings,
           NeighbourSearch search = NeighbourSearch::grid);

    // One iteration: the stages of pipeline_order (pipeline.hpp), each timed into its slot.
    // A resting scene is not moved. With move = false nothing is integrated (measure only) and
    // the iteration counter does not advance.
    StepStatus step(bool move = true) override;

    uint32_t iterations() const override { return iterations_; }
    // Call after changing the scene's molecules from outside: the next step evaluates everything.
    void invalidate() { evaluate_all_next_ = true; have_cell_order_ = false; radii_ready_ = false; }
    // Evaluate every atom each step (off by default: only molecules that moved or collided and
    // those they touch, which gives the same contacts; tests compare the two).
    void set_evaluate_all(bool all) { always_all_ = all; }
    const StageProfile& last_profile() const override { return last_; }
    const StageProfile& total_profile() const override { return total_; }
    const SolverSettings& settings() const override { return settings_; }
    int threads() const override { return threads_; }
    const char* backend() const override { return "cpu"; }
    // Bytes held by the solver's own buffers (grid included), not counting the scene.
    size_t memory_bytes() const;

    // Per molecule, from the last step.
    const std::vector<uint8_t>& colliding() const { return colliding_; }
    const std::vector<uint8_t>& out_of_place() const { return out_of_place_; }
    const std::vector<MoleculeContact>& molecule_contacts() const { return molecule_contacts_; }
    // Per atom in molecule order, from the last step (positions before its move). Gathered from
    // the grid on first use after a step (the solver itself keeps atoms in cell order). In a
    // periodic box these are the real positions, never wrapped (the grid holds wrapped images).
    const std::vector<float>& world_x() const override { sync_world(); return x_; }
    const std::vector<float>& world_y() const override { sync_world(); return y_; }
    const std::vector<float>& world_z() const override { sync_world(); return z_; }
    const std::vector<uint32_t>& atom_body() const override { return body_; }
    // Per-atom contact results in molecule order, filled by steps after
    // record_atom_contacts(true) only (tests and debugging views; the solver needs only the
    // per-molecule sums).
    void record_atom_contacts(bool on) { record_atoms_ = on; }
    const std::vector<AtomContact>& atom_contacts() const { return atom_contacts_; }
    const CellGrid& grid() const { return grid_; }
    // Whether the last step was an active-set step (see solver.cpp), and its active atoms.
    bool last_step_active_set() const { return active_step_; }
    // One part of a scene shared by several processes (ScenePart). Call before the first step.
    void set_part(ScenePart part);
    MoleculeRunState molecule_state(size_t molecule) const;
    void set_molecule_state(size_t molecule, const MoleculeRunState& state);
    // Between steps of a part: the caller changed molecule m's pose or type in the scene (its
    // owner moved it), or made it a halo copy or its own (Scene::fixed set to match). The next
    // step treats m as a molecule that moved; a new halo copy's run state is cleared.
    void changed_from_outside(size_t molecule, bool halo);

private:
    struct StepContext; // what one step's stages hand on to each other (solver.cpp)
    void run_stage(Stage stage, StepContext& step);
    void set_grid_box();
    void molecules_box(const uint32_t* molecules, int64_t count, float lo[3], float hi[3]) const;
    bool choose_active_set();
    void activate_moved();
    void clear_active_set();
    void set_active_grid_box();
    void transform_active();
    void contact_pass(const MoleculeSubset& subset, const ContactInput& in, const ContactOutput& out);
    void transform();
    void sync_world() const;
    void update_radii();
    void update_max_radius();
    ContactInput contact_input() const;
    void build_grid();
    void find_contacts(bool everything);
    StepStatus accumulate(bool move, bool everything);
    void add_anchor_spring(size_t molecule, Vec3& move, Vec3& turn) const;
    bool add_constraint_pushes(size_t molecule, double* force, double* torque, double& lever2,
                               uint32_t& pushed) const;
    double pose_constraint_energy(uint32_t type, const glm::mat3& rotation, Vec3 position) const;
    void integrate();
    // Simd: the SimdTag of the path step() chose for the pass (simd.hpp).
    template <class Simd>
    void try_new_poses(Simd simd);
    template <class Simd>
    double pose_overlap(Simd simd, uint32_t molecule, uint32_t type, const Quat& q, Vec3 position,
                        double bound, bool count) const;
    void reorder_trial_atoms();

    Scene& scene_;
    SolverSettings settings_;
    NeighbourSearch search_;
    int threads_;
    uint32_t iterations_ = 0;
    StageProfile last_, total_;

    // Body-frame atoms of all types, structure of arrays (type t: [type_first_[t], ...+1)).
    std::vector<uint32_t> type_first_;
    std::vector<float> body_x_, body_y_, body_z_;
    std::vector<uint32_t> trial_order_; // per type: its atoms in the order pose trials check them
    // The statistics that order them (see pose_overlap), per type atom (body index) unless
    // said: trials in which the atom added overlap, trials that checked it (both since the
    // run's start, halved when large), and per order position the trials of the last round
    // that stopped there; per type: whether the last round tried it.
    mutable std::vector<uint32_t> trial_hits_, trial_stops_;
    std::vector<uint32_t> trial_checks_;
    mutable std::vector<uint8_t> trial_type_used_;
    std::vector<Vec3> type_box_centre_, type_box_half_; // per type: box of its body-frame atoms
    std::vector<uint32_t> first_atom_; // per molecule + 1
    std::vector<uint32_t> body_;       // per atom: molecule index
    // Per atom in molecule order: world positions (brute force: written by transform; grid:
    // gathered from the grid on request, see sync_world).
    mutable std::vector<float> x_, y_, z_;
    mutable bool world_stale_ = true;
    std::vector<Vec3> centres_;        // per molecule: position at transform time
    std::vector<glm::mat3> rotations_; // per molecule: rotation at transform time
    // Grid input, written by transform in the previous step's cell order (so the counting sort
    // reads and writes nearly sequentially): world position, molecule and atom index.
    std::vector<float> in_x_, in_y_, in_z_;
    std::vector<uint32_t> in_body_, in_atom_;
    bool have_cell_order_ = false;     // grid_ holds a cell order of the current atoms
    std::vector<MoleculeContact> molecule_contacts_;
    bool record_atoms_ = false;
    std::vector<AtomContact> atom_contacts_;
    // Per-element radii (settings.radii.mode == vdw; both empty otherwise): scaled van der Waals
    // radius of every body atom of every type (indexed like body_x_), and of every atom (atom order).
    std::vector<float> body_radius_, radius_;
    float max_radius_ = 0; // Å, the largest of radius_
    bool radii_ready_ = false; // radius_ and type_count_ follow the molecules' types
    std::vector<float> type_max_radius_; // per type: its largest body_radius_
    std::vector<uint32_t> type_count_;   // per type: molecules of it (radii modes only)
    float search_distance_ = 0; // Å, largest contact distance of any pair (grid cell size floor)
    CellGrid grid_;
    // Per molecule motion of this step (translation Å, rotation vector rad).
    std::vector<Vec3> translation_, rotation_;
    std::vector<uint8_t> colliding_, out_of_place_;
    // Active set of the contact pass (see find_contacts).
    bool evaluate_all_next_ = true, always_all_ = false;
    std::vector<uint8_t> moved_, evaluated_, touched_;
    std::vector<uint32_t> subset_;
    // Active-set iterations (solver.cpp "Active sets"): the molecules moved since grid_ was
    // last built, in the order they joined; their grid_ entries are removed and their atoms
    // are binned each step into active_grid_ (input element e is atom active_atom_[e]).
    bool active_step_ = false;              // this step searches grid_ + active_grid_
    double active_surplus_ = 0.0;           // atoms binned since the rebuild beyond those that moved (see settings)
    std::vector<uint8_t> active_;           // per molecule: in the active set
    std::vector<uint32_t> active_molecules_, newly_active_;
    std::vector<uint32_t> active_first_;    // per active molecule + 1: its first input element
    std::vector<uint32_t> active_atom_;     // per input element of active_grid_: atom index
    std::vector<float> act_x_, act_y_, act_z_;
    std::vector<uint32_t> act_body_;
    CellGrid active_grid_;
    std::vector<uint8_t> new_pose_;            // per molecule: a trial pose replaced this step's move
    std::vector<double> trial_overlap_;        // per molecule: overlap2 at its last trial round (inf: none)
    // Jams (accumulate, try_new_poses): steps in a row each molecule has collided, the kind of
    // the last trial accepted since it jammed (0 none, 1 pose trial, 2 relocation), the count.
    std::vector<uint32_t> collide_streak_;
    std::vector<uint8_t> jam_move_;
    JamCounts jams_broken_;
    std::vector<std::vector<uint32_t>> twins_; // per type: types with the same residue name
    ScenePart part_; // empty unless the scene is one part of a shared one
};

// The farthest one pose trial can move the centroid of a molecule of this type (Å): a conformer
// about the same tail end (plus the jam shift), a jump, a small shift (try_new_poses). A
// conformer trial may swap the type for a twin: take the largest over the twins.
float max_trial_displacement(const MoleculeType& type, const SolverSettings& settings);

struct RunResult {
    uint32_t iterations = 0; // steps that moved molecules
    bool converged = false;  // the final measured state is resting
    StepStatus final_status; // measured on the final coordinates
    double seconds = 0;
    StageProfile total;      // summed over all steps
};

// Steps until the scene rests or the iteration cap is reached; the final status is always
// measured on the final coordinates. progress (may be empty) is called after every step; stop
// (may be empty) before every step: when it returns true the run ends there (the final status is
// still measured), e.g. on Ctrl-C in the Python module.
// The scene is synchronised with the solver's poses at the end (StepSolver::sync_scene).
RunResult run_until_rest(StepSolver& solver,
                         const std::function<void(const StepStatus&, double seconds)>& progress,
                         const std::function<bool()>& stop = {});

} // namespace declash
