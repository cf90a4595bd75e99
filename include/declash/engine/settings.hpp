// Solver settings: every parameter of one resolution run, with its unit and default.
// The same struct is what a preset JSON file holds (see preset.hpp).
#pragma once

#include <cstdint>
#include <string>

namespace declash {

// How a pair of atoms in contact pushes its molecules.
enum class ForceModel {
    // Thesis Alg. 4.4/4.5 as published: per contact a unit-direction force scaled by
    // 1/(d^2 + |local|^2) and k_force, a torque cross(local, dir) * k_torque; bang-bang springs.
    thesis,
    // declash's default: per contact a push proportional to the overlap depth, averaged over the
    // molecule's contacting atoms as the least-squares rigid motion, with a capped step; springs
    // proportional to the distance out of the leeway. See docs/force_models.md.
    overlap,
};

const char* to_string(ForceModel model);
bool parse_force_model(const std::string& text, ForceModel& out);

// Step sizes of the thesis model (the thesis's slider ranges in brackets).
struct ThesisForceSettings {
    float k_force = 2.0f;           // [0, 10]   scale of the reaction force (Å per unit strength)
    float k_torque = 0.0005f;       // [0, 0.01] scale of the reaction torque (rad per Å of lever)
    float k_spring = 0.0005f;       // [0, 0.1]  scale of the position spring (fraction of |p|)
    float k_spring_torque = 0.05f;  // [0, 1]    scale of the orientation spring (fraction of angle)
};

// Gains of the overlap model.
struct OverlapForceSettings {
    float translation_gain = 0.5f; // [0, 1] fraction of the mean contact push applied per step
    float rotation_gain = 0.5f;    // [0, 1] fraction of the least-squares rotation applied per step
    float max_step = 0.5f;         // Å, largest displacement of any atom of a molecule per step
    float skin = 0.3f;             // Å, pushes aim this far beyond the contact distance
    float centre_push = 0.5f;      // [0, 1] share of each push along the centre-centre direction
    float spring_rate = 0.2f;      // [0, 1] fraction of the radial error corrected per step
    float spring_angle_rate = 0.2f;// [0, 1] fraction of the tilt error corrected per step
    // Every `trial_interval` iterations each colliding molecule tries `trials` new poses: a
    // random spin about its target axis, a tilt within half the angular leeway and, when its
    // type has interchangeable conformers (same residue name and atom count), a random
    // conformer; molecules that nearly fit also try small moves. The best trial is kept when it
    // overlaps its neighbours less. Pushes alone leave rigid lipids jammed at membrane
    // densities (docs/force_models.md). 0 = never.
    uint32_t trial_interval = 2;   // iterations
    uint32_t trials = 32;          // candidate poses per molecule and round; the best is kept
    // Trials only where pushes stall: a colliding molecule tries poses in a round when its summed
    // squared overlap is at least this fraction of what it was at its previous round (a molecule
    // that just started to collide first gets a round of pushes). [0, 1]; 0 = every colliding
    // molecule in every round.
    float trial_stall_ratio = 0.0f;
    // Small molecules (at most small_molecule_atoms atoms: water, ions, urea) are freed by pushes,
    // and most of them collide only in the first few iterations, where their trials had cost
    // 60 % of a water box's solve. So they try poses only where pushes stall, by
    // small_trial_stall_ratio in the sense of trial_stall_ratio (a small molecule that just
    // started to collide first gets a round of pushes); a stalled one, such as an ion caught
    // between two fixed ones, still gets its trials and jumps. Measured (docs/benchmarks.md,
    // "Pose trials for small molecules"): the 1M-water box's solve 4.8 -> 3.7 s, the 1M-atom
    // solvated protein's 2.2 -> 1.3 s. Lipids never count as small: their trials cannot wait.
    uint32_t small_molecule_atoms = 16;  // atoms; 0 = no molecule is small
    float small_trial_stall_ratio = 0.5f; // [0, 1]; 0 = small molecules try poses like the others
    // Jams: a molecule that has collided for jam_iterations steps in a row is jammed (counted in
    // StepStatus and the reports; 0 = no jams). With jam_shift > 0, half of a jammed molecule's
    // pose trials are relocations when its type has conformers: the conformer trial around a
    // tail end moved by up to jam_shift across its axis. Off by default: measured, it lengthened
    // runs (the 1M vesicle: 387 -> 537 iterations; a 400 Å bilayer with water jammed more,
    // docs/benchmarks.md "Jams").
    uint32_t jam_iterations = 16;  // iterations
    float jam_shift = 0.0f;        // Å, 0 = no relocations
    // Molecules whose atom rules hold them along an axis (pack's lipids with head and tail rules,
    // ConstraintSet::axis) try poses spun about that axis at their position and tilted from it
    // by up to this angle (half the vesicle's angular leeway), instead of within half the
    // angular leeway of their current up. Measured on the exosome's membrane: 6, 12.5 and 20
    // degrees left 6,823, 6,706 and 7,928 lipids unresolved after 300 iterations.
    float rule_tilt = 12.5f;       // degrees, [0, 90]
};

// Which contact distance a pair of atoms has.
enum class RadiusMode {
    uniform, // the thesis: one contact distance for every pair (SolverSettings::contact_distance)
    vdw,     // per element: contact when d < r_i + r_j - tolerance, r = van der Waals radius * scale
    atom,    // per atom: the same rule with r = BodyAtom::radius * scale (Packmol's `radius`)
};

const char* to_string(RadiusMode mode);
bool parse_radius_mode(const std::string& text, RadiusMode& out);

// Per-element radii (used when mode == vdw; contact_distance is then unused by the contact pass).
struct RadiiSettings {
    RadiusMode mode = RadiusMode::uniform; // the vesicle default stays the thesis's uniform one
    float scale = 1.0f;      // [0.1, 3] factor on the tabulated van der Waals radii (Bondi)
    float tolerance = 0.4f;  // Å, [-1, 2] overlap allowed before two atoms count as in contact
                             // (negative: a clearance required beyond the radii)
    // Å, [0, 10] the least contact distance of any pair: contact when
    // d < max(r_i + r_j - tolerance, floor). 0 = the radii alone. With hydrogens at radius 0 it
    // gives `declash bilayer --radii vdw` its rule: pairs with a hydrogen keep the floor, pairs of
    // heavy atoms their radii. (Not in preset files.)
    float floor = 0.0f;
};

// Anchor springs (declash resolve): a colliding body is pulled back toward its input pose, for
// the part of its displacement beyond the leeways (leeway_position Å, leeway_angle degrees),
// capped at half its contact push so that springs never hold a clash open; a body without
// contacts is not pulled.
struct AnchorSettings {
    float rate = 0.01f;       // [0, 1] fraction of the distance beyond the leeway corrected per step
    float angle_rate = 0.01f; // [0, 1] fraction of the angle beyond the leeway corrected per step
};

struct SolverSettings {
    ForceModel force_model = ForceModel::overlap;
    float contact_distance = 2.0f; // Å, atoms of different molecules closer than this collide
    float cell_size = 0.0f;        // Å, grid cell edge; 0 = the contact distance (never smaller)
    float leeway_position = 3.0f;  // Å, epsilon1: allowed radial distance from the target radius
    float leeway_angle = 25.0f;    // degrees, epsilon2: allowed tilt from the target orientation
    uint32_t max_iterations = 10000;// iteration cap of a run
    float constraint_margin = 0.02f;// Å, region pushes aim this deep inside a region's edge
    uint64_t seed = 1;             // random seed of the scene builder and of the pose trials
    int threads = 0;               // OpenMP threads; 0 = all available
    // Active-set iterations (solver.cpp): while the atoms of the molecules that moved since the
    // grid was last built are at most this fraction of all atoms, a step bins only those atoms,
    // into a small grid of their own, and searches it beside the kept grid of the resting
    // atoms; past it the whole grid is rebuilt. [0, 1]; 0 = rebuild every step (the full
    // pipeline). The contacts found are the same either way (tests/test_active_set.cpp).
    float active_set_fraction = 0.1f;
    // An active set only grows (a molecule that moved once stays in it), so late in a run it
    // holds mostly molecules that rest again, and every step bins them all. So the grid is also
    // rebuilt once the surplus, the atoms each step binned beyond those that had moved in the
    // step before (all a rebuilt set would hold), summed over the steps since the last rebuild,
    // passes this many times all the atoms: that binning has then cost about what a rebuild
    // does (ski rental). Chosen by measuring 0, 0.5, 1 and 2 on the default vesicle
    // (docs/benchmarks.md, "The rebuild rule"). [0, 1e6]; 0 = only active_set_fraction rebuilds.
    float active_set_rebuild_ratio = 0.5f;
    // The grid keeps its cell starts sparse (only blocks of cells that hold atoms; cell_grid.hpp)
    // when it has more than this many cells per atom: a hollow scene, such as a vesicle's shell,
    // whose bounding box is mostly empty. Results are the same either way, only memory and
    // speed differ. [0, 1e9]; 0 = always sparse.
    float sparse_cells_per_atom = 4.0f;
    ThesisForceSettings thesis;
    OverlapForceSettings overlap;
    RadiiSettings radii;
    AnchorSettings anchor;
};

// Throws std::invalid_argument naming the first parameter that is out of range.
void validate(const SolverSettings& settings);

} // namespace declash
