#include "declash/vesicle.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "declash/cell_grid.hpp"
#include "declash/random.hpp"

namespace declash {

namespace {

struct LipidStats {
    double mean_below = 0; // Å, centre to tail end
    double mean_head = 0;  // Å, tail end to head atom
    double mean_length = 0;// Å, tail end to head end
    double mean_atoms = 0;
};

LipidStats lipid_stats(const std::vector<MoleculeType>& lipids) {
    if (lipids.empty()) throw std::invalid_argument("no lipid conformers to build a vesicle from");
    LipidStats s;
    for (const MoleculeType& t : lipids) {
        if (t.atoms.empty()) throw std::invalid_argument("lipid '" + t.name + "' has no atoms");
        s.mean_below += t.extent_below;
        s.mean_head += t.head_height;
        s.mean_length += double(t.extent_below + t.extent_above);
        s.mean_atoms += double(t.atoms.size());
    }
    s.mean_below /= double(lipids.size());
    s.mean_head /= double(lipids.size());
    s.mean_length /= double(lipids.size());
    s.mean_atoms /= double(lipids.size());
    return s;
}

} // namespace

void spread_on_sphere(std::vector<Vec3>& points, int iterations, int threads) {
    const size_t n = points.size();
    if (n < 2 || iterations <= 0) return;
    // Hexagonal spacing of n points on the unit sphere: each holds 4 pi / n of area.
    const float spacing = float(std::sqrt(2.0 * (4.0 * pi / double(n)) / std::sqrt(3.0)));
    std::vector<float> x(n), y(n), z(n);
    std::vector<uint32_t> id(n);
    std::vector<Vec3> push(n);
    CellGrid grid;
    for (int it = 0; it < iterations; ++it) {
        for (size_t i = 0; i < n; ++i) {
            x[i] = points[i].x; y[i] = points[i].y; z[i] = points[i].z;
            id[i] = uint32_t(i);
        }
        build_cell_grid(grid, x.data(), y.data(), z.data(), id.data(), n, spacing, threads);
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int64_t s = 0; s < int64_t(n); ++s) {
            Vec3 p(0.0f);
            for_each_neighbour(grid, uint32_t(s), spacing,
                               [&](uint32_t, float dx, float dy, float dz, float d2) {
                                   const float d = std::sqrt(d2);
                                   if (d < 1e-7f) return;
                                   p += Vec3(dx, dy, dz) * (0.25f * (spacing - d) / d);
                               });
            push[grid.sorted_atom[size_t(s)]] = p;
        }
        for (size_t i = 0; i < n; ++i) points[i] = glm::normalize(points[i] + push[i]);
    }
}

Vec3 sample_sphere_inversion(double r1, double r2) {
    const double theta = 2.0 * pi * r1;
    const double phi = std::acos(2.0 * r2 - 1.0);
    return Vec3(float(std::sin(phi) * std::cos(theta)), float(std::sin(phi) * std::sin(theta)),
                float(std::cos(phi)));
}

Vec3 sample_sphere_naive(double r1, double r2) {
    const double theta = 2.0 * pi * r1;
    const double phi = pi * r2;
    return Vec3(float(std::sin(phi) * std::cos(theta)), float(std::sin(phi) * std::sin(theta)),
                float(std::cos(phi)));
}

VesiclePlan plan_vesicle(const std::vector<MoleculeType>& lipids, const VesicleRequest& req) {
    const LipidStats stats = lipid_stats(lipids);
    if (!(req.area_per_lipid >= 10.0 && req.area_per_lipid <= 1000.0))
        throw std::invalid_argument("area per lipid must be between 10 and 1000 Å^2, got " +
                                    std::to_string(req.area_per_lipid));
    if (!(req.radius >= 0.0) || !std::isfinite(req.radius) || req.radius > 1e5)
        throw std::invalid_argument("radius must be a finite number of Å between 0 and 100000");
    if (!(req.leaflet_gap >= 0.0 && req.leaflet_gap < 50.0))
        throw std::invalid_argument("leaflet gap must be between 0 and 50 Å");

    VesiclePlan plan;
    plan.leaflet_gap = req.leaflet_gap;
    plan.spread_iterations = std::clamp(req.spread_iterations, 0, 10000);
    // Each leaflet is counted at its narrowest surface, so no depth of the membrane is denser
    // than the area per lipid: the outer leaflet at its tail ends (mid-plane + a), the inner
    // leaflet at its head ends (mid-plane - b).
    const double a = req.leaflet_gap / 2.0;
    const double b = req.leaflet_gap / 2.0 + stats.mean_length;
    uint64_t lipids_wanted = req.lipids;
    if (req.atoms > 0) {
        if (req.lipids > 0) throw std::invalid_argument("give either a lipid or an atom count");
        lipids_wanted = uint64_t(std::llround(double(req.atoms) / stats.mean_atoms));
        if (lipids_wanted == 0) lipids_wanted = 1;
    }
    double radius = req.radius;
    if (radius == 0.0) {
        if (lipids_wanted == 0) throw std::invalid_argument("give a radius, a lipid count or an atom count");
        // 4 pi / apl * ((R + a)^2 + (R - b)^2) = N, the larger root.
        const double k = double(lipids_wanted) * req.area_per_lipid / (4.0 * pi);
        const double disc = (b - a) * (b - a) - 2.0 * (a * a + b * b - k);
        radius = disc > 0 ? ((b - a) + std::sqrt(disc)) / 2.0 : 0.0;
    }
    // The inner leaflet's head ends must stay clear of the centre.
    const double min_radius = req.leaflet_gap / 2.0 + stats.mean_length + 5.0;
    if (radius < min_radius) {
        throw std::invalid_argument(
            "a vesicle of mid-plane radius " + std::to_string(radius) +
            " Å cannot hold these lipids: their inner leaflet needs a radius of at least " +
            std::to_string(min_radius) + " Å (mean lipid length " + std::to_string(stats.mean_length) +
            " Å)" + (req.radius == 0.0 ? "; ask for more lipids or atoms" : ""));
    }
    plan.radius = radius;
    plan.outer_surface_radius = radius + a;
    plan.inner_surface_radius = std::max(0.0, radius - b);
    plan.outer_capacity = 4.0 * pi * plan.outer_surface_radius * plan.outer_surface_radius /
                          req.area_per_lipid;
    plan.inner_capacity = 4.0 * pi * plan.inner_surface_radius * plan.inner_surface_radius /
                          req.area_per_lipid;
    const double capacity = plan.outer_capacity + plan.inner_capacity;
    if (lipids_wanted == 0) {
        plan.outer = uint64_t(std::llround(plan.outer_capacity));
        plan.inner = uint64_t(std::llround(plan.inner_capacity));
    } else {
        // Split in proportion to the leaflet areas.
        plan.outer = uint64_t(std::llround(double(lipids_wanted) * plan.outer_capacity / capacity));
        plan.inner = lipids_wanted - plan.outer;
        if (double(lipids_wanted) > std::floor(capacity + 0.5)) {
            plan.fits = false;
            plan.problem = std::to_string(lipids_wanted) + " lipids do not fit a vesicle of radius " +
                           std::to_string(radius) + " Å at " + std::to_string(req.area_per_lipid) +
                           " Å^2 per lipid: the two leaflets hold " +
                           std::to_string(uint64_t(std::floor(capacity + 0.5))) + " lipids";
        }
    }
    if (plan.outer == 0 || plan.inner == 0)
        throw std::invalid_argument("too few lipids to fill two leaflets");
    if (plan.outer + plan.inner > 50'000'000)
        throw std::invalid_argument("more than 50 million lipids requested");
    plan.expected_atoms = uint64_t(std::llround(double(plan.outer + plan.inner) * stats.mean_atoms));
    // Atom indices are 32-bit, and a run needs roughly 1 kB of memory per atom.
    constexpr uint64_t max_atoms = 100'000'000;
    if (plan.expected_atoms > max_atoms)
        throw std::invalid_argument("the vesicle would have " + std::to_string(plan.expected_atoms) +
                                    " atoms; declash builds at most " + std::to_string(max_atoms));
    return plan;
}

Scene build_vesicle(std::vector<MoleculeType> lipids, const VesiclePlan& plan, uint64_t seed,
                    int threads) {
    lipid_stats(lipids); // validates
    Scene scene;
    scene.types = std::move(lipids);
    scene.molecules.reserve(plan.outer + plan.inner);
    Random rng(seed);
    const float half_gap = float(plan.leaflet_gap / 2.0);
    auto place = [&](uint64_t count, Leaflet leaflet) {
        std::vector<Vec3> radials(count);
        for (Vec3& r : radials) {
            const double r1 = rng.uniform(), r2 = rng.uniform();
            r = sample_sphere_inversion(r1, r2);
        }
        spread_on_sphere(radials, plan.spread_iterations, threads);
        for (uint64_t i = 0; i < count; ++i) {
            Molecule m;
            m.type = uint32_t(rng.below(scene.types.size()));
            m.leaflet = leaflet;
            const MoleculeType& type = scene.types[m.type];
            const double spin = rng.uniform();
            const Vec3 radial = radials[i];
            const float offset = half_gap + type.extent_below;
            m.target_radius = float(plan.radius) + offset * leaflet_sign(leaflet);
            m.position = radial * m.target_radius;
            const Vec3 head_dir = radial * leaflet_sign(leaflet);
            const Quat align = rotation_between(glm::normalize(type.up), head_dir);
            const Quat twist = glm::angleAxis(float(2.0 * pi * spin), head_dir);
            m.orientation = glm::normalize(twist * align);
            scene.molecules.push_back(m);
        }
    };
    place(plan.outer, Leaflet::outer);
    place(plan.inner, Leaflet::inner);
    sort_molecules_spatially(scene);
    return scene;
}

} // namespace declash
