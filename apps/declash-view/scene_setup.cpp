// declash-view: building the vesicle of the editor panel (see scene_setup.hpp).
#include "scene_setup.hpp"

#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>

#include "declash/io/structure_io.hpp"

namespace declash::view {

BuiltScene build_scene(const SceneSetup& setup, const SolverSettings& settings) {
    const MoleculeSelection selection =
        lipid_selection(setup.lipid, setup.head_atom, settings.contact_distance / 2.0f);
    std::vector<std::string> notes;
    std::vector<MoleculeType> lipids = read_molecule_types(selection, &notes);

    VesicleRequest request;
    request.radius = setup.radius;
    request.lipids = setup.lipids;
    request.atoms = setup.atoms;
    if (setup.radius == 0 && setup.lipids == 0 && setup.atoms == 0)
        request.atoms = default_view_atoms;
    request.area_per_lipid = setup.area_per_lipid;
    request.leaflet_gap = settings.contact_distance;

    BuiltScene built;
    built.plan = plan_vesicle(lipids, request);
    if (!built.plan.fits && !setup.force)
        throw std::invalid_argument(built.plan.problem + " (tick 'force' / --force to build it anyway)");
    built.lipid_path = selection.path;
    for (const std::string& n : notes) built.notes += n + "\n";
    const int threads = settings.threads > 0 ? settings.threads : omp_get_max_threads();
    built.scene = build_vesicle(std::move(lipids), built.plan, settings.seed, threads);
    return built;
}

} // namespace declash::view
