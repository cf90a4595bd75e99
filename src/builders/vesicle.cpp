#include "declash/builders/vesicle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "declash/builders/torsion_conformers.hpp"
#include "declash/engine/cell_grid.hpp"
#include "declash/engine/neighbours.hpp"
#include "declash/engine/random.hpp"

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

// Validates the species (conformers, fractions) and returns the stats of each.
std::vector<LipidStats> species_stats(const std::vector<LipidSpecies>& species) {
    if (species.empty()) throw std::invalid_argument("no lipid species to build a vesicle from");
    std::vector<LipidStats> stats;
    double sum = 0;
    for (const LipidSpecies& s : species) {
        if (!(s.fraction > 0.0 && s.fraction <= 1.0))
            throw std::invalid_argument("lipid species '" + s.name +
                                        "' needs a fraction in (0, 1], got " +
                                        std::to_string(s.fraction));
        sum += s.fraction;
        stats.push_back(lipid_stats(s.conformers));
    }
    if (std::fabs(sum - 1.0) > 1e-6)
        throw std::invalid_argument("the lipid fractions sum to " + std::to_string(sum) +
                                    ", not 1");
    return stats;
}

std::vector<LipidSpecies> one_species(std::vector<MoleculeType> lipids) {
    std::vector<LipidSpecies> species(1);
    species[0].name = lipids.empty() ? std::string() : lipids.front().name;
    species[0].conformers = std::move(lipids);
    return species;
}

// A depth of the inner leaflet where one species' head ends lie: at radius R - depth, a share
// `fraction` of the inner lipids (that species and every longer one) passes through.
struct InnerConstraint {
    double depth = 0;    // Å below the mid-plane: gap/2 + species length
    double fraction = 0; // sum of the fractions of the species at least that long
};

std::vector<InnerConstraint> inner_constraints(const std::vector<LipidSpecies>& species,
                                               const std::vector<LipidStats>& stats,
                                               double leaflet_gap) {
    std::vector<InnerConstraint> constraints;
    for (size_t k = 0; k < species.size(); ++k) {
        InnerConstraint c;
        c.depth = leaflet_gap / 2.0 + stats[k].mean_length;
        for (size_t s = 0; s < species.size(); ++s)
            if (stats[s].mean_length >= stats[k].mean_length) c.fraction += species[s].fraction;
        constraints.push_back(c);
    }
    return constraints;
}

// Lipids the inner leaflet holds at mid-plane radius R: the tightest of its constraints.
// Sets `surface_radius` to the radius of that constraint's sphere.
double inner_capacity(const std::vector<InnerConstraint>& constraints, double radius, double apl,
                      double& surface_radius) {
    double capacity = std::numeric_limits<double>::infinity();
    for (const InnerConstraint& c : constraints) {
        const double r = std::max(0.0, radius - c.depth);
        const double holds = 4.0 * pi * r * r / (apl * c.fraction);
        if (holds < capacity) {
            capacity = holds;
            surface_radius = r;
        }
    }
    return capacity;
}

} // namespace

std::vector<uint64_t> largest_remainder(uint64_t total, const std::vector<double>& fractions) {
    std::vector<uint64_t> counts(fractions.size(), 0);
    if (fractions.empty()) return counts;
    std::vector<std::pair<double, size_t>> remainders;
    uint64_t assigned = 0;
    for (size_t s = 0; s < fractions.size(); ++s) {
        const double exact = fractions[s] * double(total);
        counts[s] = uint64_t(std::floor(exact));
        assigned += counts[s];
        remainders.push_back({exact - std::floor(exact), s});
    }
    // Largest remainder first; equal remainders in list order.
    std::stable_sort(remainders.begin(), remainders.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    for (size_t k = 0; assigned < total; k = (k + 1) % remainders.size(), ++assigned)
        ++counts[remainders[k].second];
    while (assigned > total) { // fractions summing to a hair above 1
        for (size_t s = counts.size(); s-- > 0 && assigned > total;)
            if (counts[s] > 0) { --counts[s]; --assigned; }
    }
    return counts;
}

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

std::vector<Vec3> spiral_on_sphere(uint64_t n, Quat turn) {
    std::vector<Vec3> points(n);
    const double golden_angle = pi * (3.0 - std::sqrt(5.0));
    for (uint64_t i = 0; i < n; ++i) {
        const double z = 1.0 - (2.0 * double(i) + 1.0) / double(n);
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        // The angle modulo 2 pi before the sine, so that i * golden_angle keeps its digits.
        const double phi = std::fmod(double(i) * golden_angle, 2.0 * pi);
        points[i] = glm::normalize(turn * Vec3(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z)));
    }
    return points;
}

double conformer_cone(const MoleculeType& type) {
    const Vec3 up = glm::normalize(type.up);
    const double span = double(type.extent_below) + double(type.extent_above);
    double head = 0, tail = 0;
    size_t heads = 0, tails = 0;
    for (const BodyAtom& a : type.atoms) {
        const float h = glm::dot(a.position, up);
        const Vec3 lateral = a.position - h * up;
        const double along = span > 0 ? (double(h) + type.extent_below) / span : 0.5;
        if (along > 0.6) { head += glm::dot(lateral, lateral); ++heads; }
        else if (along < 0.4) { tail += glm::dot(lateral, lateral); ++tails; }
    }
    if (heads == 0 || tails == 0) return 1.0;
    return (head / double(heads)) / std::max(tail / double(tails), 1e-6);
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
    return plan_vesicle(one_species(lipids), req);
}

VesiclePlan plan_vesicle(const std::vector<LipidSpecies>& species, const VesicleRequest& req) {
    const std::vector<LipidStats> per_species = species_stats(species);
    // Fraction-weighted means over the species.
    LipidStats stats;
    double max_length = 0;
    for (size_t s = 0; s < species.size(); ++s) {
        stats.mean_length += species[s].fraction * per_species[s].mean_length;
        stats.mean_atoms += species[s].fraction * per_species[s].mean_atoms;
        max_length = std::max(max_length, per_species[s].mean_length);
    }
    if (species.size() == 1) stats = per_species[0];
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
    plan.points = req.points;
    if (!(req.conformer_share > 0.0 && req.conformer_share <= 1.0))
        throw std::invalid_argument("the conformer share must be in (0, 1], got " +
                                    std::to_string(req.conformer_share));
    plan.conformer_share = req.conformer_share;
    // Each leaflet is counted at its narrowest surface, so no depth of the membrane is denser
    // than the area per lipid: the outer leaflet at its tail ends (mid-plane + a), the inner
    // leaflet at the head ends of each species (mid-plane - depth, see inner_constraints).
    const double a = req.leaflet_gap / 2.0;
    const std::vector<InnerConstraint> constraints =
        inner_constraints(species, per_species, req.leaflet_gap);
    uint64_t lipids_wanted = req.lipids;
    if (req.atoms > 0) {
        if (req.lipids > 0) throw std::invalid_argument("give either a lipid or an atom count");
        lipids_wanted = uint64_t(std::llround(double(req.atoms) / stats.mean_atoms));
        if (lipids_wanted == 0) lipids_wanted = 1;
    }
    double radius = req.radius;
    if (radius == 0.0) {
        if (lipids_wanted == 0) throw std::invalid_argument("give a radius, a lipid count or an atom count");
        // Per constraint (depth b, share f, c = 1/f): 4 pi / apl * ((R + a)^2 + c (R - b)^2) = N,
        // the larger root; the capacity is the smallest over the constraints, so the radius
        // that holds N is the largest root.
        const double k = double(lipids_wanted) * req.area_per_lipid / (4.0 * pi);
        radius = 0.0;
        for (const InnerConstraint& con : constraints) {
            const double b = con.depth, c = 1.0 / con.fraction;
            const double disc = (c * b - a) * (c * b - a) - (1.0 + c) * (a * a + c * b * b - k);
            if (disc > 0) radius = std::max(radius, ((c * b - a) + std::sqrt(disc)) / (1.0 + c));
        }
    }
    // The inner leaflet's head ends must stay clear of the centre.
    const double min_radius = req.leaflet_gap / 2.0 + max_length + 5.0;
    if (radius < min_radius) {
        throw std::invalid_argument(
            "a vesicle of mid-plane radius " + std::to_string(radius) +
            " Å cannot hold these lipids: their inner leaflet needs a radius of at least " +
            std::to_string(min_radius) + " Å (mean lipid length " + std::to_string(stats.mean_length) +
            " Å)" + (req.radius == 0.0 ? "; ask for more lipids or atoms" : ""));
    }
    plan.radius = radius;
    plan.outer_surface_radius = radius + a;
    plan.outer_capacity = 4.0 * pi * plan.outer_surface_radius * plan.outer_surface_radius /
                          req.area_per_lipid;
    plan.inner_capacity =
        inner_capacity(constraints, radius, req.area_per_lipid, plan.inner_surface_radius);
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
    std::vector<double> fractions;
    for (const LipidSpecies& s : species) fractions.push_back(s.fraction);
    plan.outer_by_species = largest_remainder(plan.outer, fractions);
    plan.inner_by_species = largest_remainder(plan.inner, fractions);
    double atoms = 0;
    for (size_t s = 0; s < species.size(); ++s)
        atoms += double(plan.outer_by_species[s] + plan.inner_by_species[s]) *
                 per_species[s].mean_atoms;
    plan.expected_atoms = uint64_t(std::llround(atoms));
    // Atom indices are 32-bit. (Memory is the caller's to check: the plan does not know the
    // machine; `declash vesicle` compares run_memory_estimate with the machine's memory.)
    constexpr uint64_t max_atoms = std::numeric_limits<uint32_t>::max();
    if (plan.expected_atoms > max_atoms)
        throw std::invalid_argument("the vesicle would have " + std::to_string(plan.expected_atoms) +
                                    " atoms; atom indices are 32-bit, so declash builds at most " +
                                    std::to_string(max_atoms));
    return plan;
}

Scene build_vesicle(std::vector<MoleculeType> lipids, const VesiclePlan& plan, uint64_t seed,
                    int threads) {
    return build_vesicle(one_species(std::move(lipids)), plan, seed, threads);
}

Scene build_vesicle(std::vector<LipidSpecies> species, const VesiclePlan& plan, uint64_t seed,
                    int threads) {
    species_stats(species); // validates
    if (plan.outer_by_species.size() != species.size() ||
        plan.inner_by_species.size() != species.size())
        throw std::invalid_argument("the vesicle plan was made for another list of species");
    Scene scene;
    std::vector<uint32_t> first_type;       // per species: its first conformer in scene.types
    std::vector<uint64_t> conformer_count;  // per species
    for (LipidSpecies& s : species) {
        first_type.push_back(uint32_t(scene.types.size()));
        conformer_count.push_back(s.conformers.size());
        for (MoleculeType& t : s.conformers) {
            t.name = s.name;
            scene.types.push_back(std::move(t));
        }
    }
    // Per species its conformers, narrowest heads first (conformer_cone; ties by index). A leaflet
    // draws from `pool` of them: the outer from the end of the list, the inner from its start.
    std::vector<std::vector<uint32_t>> by_cone(species.size());
    std::vector<uint64_t> pool(species.size());
    for (size_t s = 0; s < species.size(); ++s) {
        std::vector<std::pair<double, uint32_t>> cones;
        for (uint32_t t = first_type[s]; t < first_type[s] + conformer_count[s]; ++t)
            cones.push_back({conformer_cone(scene.types[t]), t});
        std::sort(cones.begin(), cones.end());
        for (const auto& c : cones) by_cone[s].push_back(c.second);
        pool[s] = std::clamp<uint64_t>(uint64_t(std::ceil(plan.conformer_share * double(conformer_count[s]))), 1,
                                       conformer_count[s]);
    }
    scene.molecules.reserve(plan.outer + plan.inner);
    Random rng(seed);
    // The species order of each leaflet comes from a stream of its own, so a one-species
    // vesicle draws exactly what it drew before species existed.
    Random shuffle_rng(seed ^ 0x6d69786564ull);
    const float half_gap = float(plan.leaflet_gap / 2.0);
    auto place = [&](uint64_t count, const std::vector<uint64_t>& by_species, Leaflet leaflet) {
        std::vector<uint32_t> species_of(count);
        size_t next = 0;
        for (size_t s = 0; s < by_species.size(); ++s)
            for (uint64_t k = 0; k < by_species[s] && next < count; ++k) species_of[next++] = uint32_t(s);
        if (next != count) throw std::invalid_argument("the vesicle plan's species counts do not add up");
        if (species.size() > 1)
            for (size_t i = count; i > 1; --i) std::swap(species_of[i - 1], species_of[shuffle_rng.below(i)]);
        std::vector<Vec3> radials;
        if (plan.points == SpherePoints::spiral) {
            radials = spiral_on_sphere(count, uniform_rotation(rng));
        } else {
            radials.resize(count);
            for (Vec3& r : radials) {
                const double r1 = rng.uniform(), r2 = rng.uniform();
                r = sample_sphere_inversion(r1, r2);
            }
        }
        spread_on_sphere(radials, plan.spread_iterations, threads);
        for (uint64_t i = 0; i < count; ++i) {
            Molecule m;
            const uint32_t s = species_of[i];
            if (pool[s] == conformer_count[s]) { // any conformer: the draw of every earlier version
                m.type = first_type[s] + uint32_t(rng.below(conformer_count[s]));
            } else {
                const uint64_t k = rng.below(pool[s]);
                m.type = leaflet == Leaflet::outer ? by_cone[s][conformer_count[s] - 1 - k] : by_cone[s][k];
            }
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
    place(plan.outer, plan.outer_by_species, Leaflet::outer);
    place(plan.inner, plan.inner_by_species, Leaflet::inner);
    sort_molecules_spatially(scene);
    return scene;
}

std::vector<std::vector<std::pair<uint32_t, uint32_t>>> lipid_type_bonds(const Scene& scene, size_t types) {
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> bonds(std::min(types, scene.types.size()));
    for (size_t t = 0; t < bonds.size(); ++t) {
        std::vector<glm::dvec3> atoms;
        std::vector<std::string> elements;
        for (const BodyAtom& a : scene.types[t].atoms) {
            atoms.emplace_back(a.position);
            elements.push_back(a.element);
        }
        for (const AtomBond& b : bonds_from_distances(atoms, elements, 0.0))
            bonds[t].emplace_back(std::min(b.a, b.b), std::max(b.a, b.b));
    }
    release_neighbour_workspace(); // a few small searches: nothing kept for the run
    return bonds;
}

} // namespace declash
