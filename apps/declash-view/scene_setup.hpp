// declash-view: what the viewer builds (the vesicle setup of the editor panel) and how it builds
// it, with the same defaults and the same calls as `declash vesicle`, so a preset saved here and
// the same counts given to the CLI give the same molecules.
#pragma once

#include <cstdint>
#include <string>

#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"
#include "declash/builders/vesicle.hpp"

namespace declash::view {

// The viewer starts smaller than the CLI (1M atoms) so that software rendering stays usable.
constexpr uint64_t default_view_atoms = 100'000;

struct SceneSetup {
    std::string lipid;      // FILE[:RESNAME]; empty = the Debian POPC conformers (as the CLI)
    std::string head_atom;  // empty = P if present
    double radius = 0;      // Å, mid-plane radius; 0 = derive from the counts
    uint64_t lipids = 0;    // total lipids; 0 = derive
    uint64_t atoms = 0;     // approximate total atoms; 0 (with lipids and radius 0) = default_view_atoms
    double area_per_lipid = 65; // Å^2
    bool force = false;     // build even when the lipids do not fit the shells
};

struct BuiltScene {
    Scene scene;
    VesiclePlan plan;
    std::string lipid_path; // the file the conformers came from
    std::string notes;      // choices made while reading the file, one per line
};

// Reads the conformers and builds the vesicle (atom radius and leaflet gap from the contact
// distance, build threads from settings.threads, seed from settings.seed), exactly as
// `declash vesicle` does. Throws std::invalid_argument / std::runtime_error with a message on a
// bad request or file, and when the lipids do not fit unless setup.force.
BuiltScene build_scene(const SceneSetup& setup, const SolverSettings& settings);

} // namespace declash::view
