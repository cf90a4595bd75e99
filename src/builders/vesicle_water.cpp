// Water and ions for a resolved vesicle (vesicle_water.hpp says what and why).
#include "declash/builders/vesicle_water.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "declash/builders/pack.hpp"
#include "declash/builders/water_box.hpp"
#include "declash/engine/random.hpp"

namespace declash {

namespace {

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::nth_element(v.begin(), v.begin() + int64_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}

// A type of one atom at its centroid (an ion).
MoleculeType ion_type(const std::string& name, const std::string& element, float radius) {
    MoleculeType t;
    t.name = name;
    t.source = "<" + name + ">";
    BodyAtom a;
    a.name = name;
    a.element = element;
    a.radius = radius;
    t.atoms.push_back(a);
    measure_pack_type(t);
    return t;
}

} // namespace

namespace {

WaterSource read_water_box(const std::string& path) {
    WaterSource water = read_water_source(path.empty() ? default_water_box : path);
    if (water.box.empty())
        throw std::runtime_error(fmt::format("{}: not an equilibrated water box (a CRYST1 cell and more than one water): "
                                             "the vesicle's water is tiled from one", water.molecule.path));
    return water;
}

void check_numbers(const VesicleWaterRequest& rq) {
    if (!(rq.thickness >= 3 && rq.thickness <= 1000))
        throw std::invalid_argument(fmt::format("water {:g}: must be between 3 and 1000 Å", rq.thickness));
    if (!(rq.salt >= 0 && rq.salt <= 5)) throw std::invalid_argument(fmt::format("salt {:g}: must be between 0 and 5 mol/L", rq.salt));
}

} // namespace

void check_vesicle_water_request(const VesicleWaterRequest& rq) {
    check_numbers(rq);
    (void)read_water_box(rq.water_file);
}

VesicleWater add_vesicle_water(Scene& scene, const VesicleWaterRequest& rq, float atom_radius, double tolerance,
                               bool builtin_lipids, uint64_t seed) {
    check_numbers(rq);
    if (scene.periodic.enabled()) throw std::invalid_argument("the vesicle already has a periodic box");
    VesicleWater out;
    const Vec3 centre = scene.centre;
    // The lipids: their atoms (to keep clear of), the farthest one, and each leaflet's head sphere.
    std::vector<double> lipid_xyz;
    std::vector<double> head_radius[2]; // outer, inner
    double farthest = 0;
    for (const Molecule& m : scene.molecules) {
        const MoleculeType& t = scene.types[m.type];
        const glm::mat3 r = glm::mat3_cast(m.orientation);
        for (const BodyAtom& a : t.atoms) {
            const Vec3 p = world_point(r, m.position, a.position);
            lipid_xyz.insert(lipid_xyz.end(), {double(p.x), double(p.y), double(p.z)});
            farthest = std::max(farthest, double(glm::length(p - centre)));
        }
        const Vec3 head = world_point(r, m.position, t.up * (t.head_height - t.extent_below));
        if (m.leaflet != Leaflet::none) head_radius[m.leaflet == Leaflet::outer ? 0 : 1].push_back(glm::length(head - centre));
    }
    if (head_radius[0].empty()) throw std::invalid_argument("the vesicle has no outer leaflet to put water around");
    out.shell_radius = median(head_radius[0]) + rq.gap;
    out.lumen_radius = std::max(0.0, median(head_radius[1]) - rq.gap);
    out.box = 2 * (farthest + rq.thickness);
    const double half = out.box / 2;

    // The water, tiled.
    const WaterSource water = read_water_box(rq.water_file);
    out.box_density = water.density;
    WaterTiling tiling;
    for (int d = 0; d < 3; ++d) {
        tiling.corner[d] = double(centre[d]) - half;
        tiling.size[d] = out.box;
        tiling.periodic[d] = out.box;
    }
    const double lumen2 = out.lumen_radius * out.lumen_radius, shell2 = out.shell_radius * out.shell_radius;
    tiling.atom_in_region = [centre, lumen2, shell2](const Vec3& a) {
        const Vec3 d = a - centre;
        const double r2 = double(glm::dot(d, d));
        return r2 <= lumen2 || r2 >= shell2;
    };
    tiling.solute_xyz = &lipid_xyz;
    tiling.tolerance = tolerance;
    Random rng(seed);
    const TiledWater tiled = tile_water(water, tiling, rng);
    lipid_xyz = {};
    out.near_lipids = tiled.near_solute;
    out.near_copies = tiled.near_copies;
    if (tiled.poses.empty()) throw std::runtime_error("no water fits around the vesicle");

    // Ions in place of random waters, at their oxygens.
    const size_t n = tiled.poses.size();
    const IonCounts ions = salt_and_counter_ions(rq.salt, double(n), rq.net_charge, out.notes);
    out.sodium = ions.sodium;
    out.chloride = ions.chloride;
    if (out.sodium + out.chloride >= n)
        throw std::invalid_argument(fmt::format("--salt {:g}: {} Na+ and {} Cl- ({} pairs, counter-ions for {:+d} e) do not fit in {} waters",
                                                rq.salt, out.sodium, out.chloride, ions.pairs, ions.charge, n));
    if (ions.charge != 0)
        out.notes.push_back(fmt::format("{} Na+ and {} Cl-: {} pairs for {:g} mol/L and counter-ions for the proteins' {:+d} e",
                                        out.sodium, out.chloride, ions.pairs, rq.salt, ions.charge));
    const std::vector<TiledKind> kind = choose_ion_places(n, out.sodium, out.chloride, rng);
    if (!builtin_lipids)
        out.notes.push_back("the lipids' charge is not counted: no counter-ions are added (the built-in lipids are zwitterions)");

    // The types: water, Na+, Cl-, each for the lumen and the outer shell.
    MoleculeType water_type;
    water_type.name = water.molecule.residue_name.empty() ? "HOH" : water.molecule.residue_name;
    water_type.source = water.molecule.path;
    const std::vector<Vec3> body = body_frame(water.molecule);
    for (size_t a = 0; a < body.size(); ++a) {
        BodyAtom b;
        b.position = body[a];
        b.name = water.molecule.names[a];
        b.element = water.molecule.elements[a];
        b.radius = atom_radius;
        water_type.atoms.push_back(b);
    }
    measure_pack_type(water_type);
    const MoleculeType kinds[3] = {water_type, ion_type("SOD", "NA", atom_radius), ion_type("CLA", "CL", atom_radius)};
    if (scene.type_constraints.size() < scene.types.size()) scene.type_constraints.resize(scene.types.size());
    const size_t lipids = scene.molecules.size();
    if (scene.fixed.size() < lipids) scene.fixed.resize(lipids, 0);
    std::fill(scene.fixed.begin(), scene.fixed.end(), uint8_t(1));
    const double threshold2 = 0.25 * (out.lumen_radius + out.shell_radius) * (out.lumen_radius + out.shell_radius);
    for (int region = 0; region < 2; ++region) { // lumen, then the outer shell
        for (const TiledKind k : {TiledKind::water, TiledKind::sodium, TiledKind::chloride}) {
            uint32_t type = UINT32_MAX;
            for (size_t i = 0; i < n; ++i) {
                if (kind[i] != k) continue;
                const Vec3 d = tiled.first_atoms[i] - centre;
                if ((double(glm::dot(d, d)) < threshold2) != (region == 0)) continue;
                if (type == UINT32_MAX) {
                    type = uint32_t(scene.types.size());
                    scene.types.push_back(kinds[size_t(k)]);
                    ConstraintSet set;
                    Constraint sphere;
                    sphere.shape = ConstraintShape::sphere;
                    sphere.p[0] = centre.x;
                    sphere.p[1] = centre.y;
                    sphere.p[2] = centre.z;
                    sphere.p[3] = region == 0 ? out.lumen_radius : out.shell_radius;
                    sphere.outside = region == 1;
                    set.entries.push_back({sphere, {}});
                    scene.type_constraints.push_back(set);
                }
                Molecule m;
                m.type = type;
                m.leaflet = Leaflet::none;
                m.position = k == TiledKind::water ? tiled.poses[i].first : tiled.first_atoms[i];
                m.orientation = k == TiledKind::water ? tiled.poses[i].second : Quat(1, 0, 0, 0);
                scene.molecules.push_back(m);
                scene.fixed.push_back(0);
                if (k == TiledKind::water) ++(region == 0 ? out.lumen_waters : out.outer_waters);
            }
        }
    }
    for (int d = 0; d < 3; ++d) {
        scene.periodic.lo[d] = float(double(centre[d]) - half);
        scene.periodic.hi[d] = float(double(centre[d]) + half);
    }
    return out;
}

} // namespace declash
