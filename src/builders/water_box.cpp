// Water from an equilibrated box, tiled over a region (water_box.hpp says what, in order).
// Hot for large models: the 1000 x 1000 Å bilayer tiles 1.16M candidate waters and searches
// them against 4.1M lipid atoms (about 3 s of its 9 s of placement on 2 cores).
#include "declash/builders/water_box.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "declash/builders/solution.hpp"
#include "declash/engine/elements.hpp"
#include "declash/engine/neighbours.hpp"
#include "declash/io/structure_io.hpp"

namespace declash {

namespace {

void need(bool ok, const std::string& what) {
    if (!ok) throw std::runtime_error(what);
}

} // namespace

std::vector<glm::mat3> cell_symmetries(const double edge[3]) {
    std::vector<glm::mat3> out;
    const int perms[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    for (int p = 0; p < 6; ++p) {
        if (std::abs(edge[perms[p][0]] - edge[0]) > 1e-6 || std::abs(edge[perms[p][1]] - edge[1]) > 1e-6) continue;
        for (int signs = 0; signs < 8; ++signs) {
            glm::mat3 m(0.0f);
            for (int k = 0; k < 3; ++k) m[perms[p][k]][k] = (signs >> k & 1) ? -1.0f : 1.0f; // column perms[p][k], row k
            if (glm::determinant(m) > 0) out.push_back(m);
        }
    }
    return out;
}

WaterSource read_water_source(const std::string& path) {
    check_input_file(path);
    const PackStructureFile whole = read_pack_structure(path, "pdb", 0, true, false);
    const std::vector<PackStructureFile> residues = split_residues(whole);
    WaterSource water;
    water.molecule = residues.at(0);
    water.molecule.path = path;
    const PackStructureFile& m = water.molecule;
    double wm = 0;
    for (const std::string& e : m.elements) wm += element_mass(e);
    need(m.x.size() == 3 && std::abs(wm - water_molar_mass) < 0.1,
         fmt::format("{}: the first residue is not a water molecule (3 atoms, 18.015 g/mol)", path));
    const bool box = residues.size() > 1 && whole.cell_orthogonal && whole.cell[0] > 0 && whole.cell[1] > 0 && whole.cell[2] > 0;
    if (!box) return water;
    for (int k = 0; k < 3; ++k) water.edge[k] = whole.cell[k];
    // Each water's pose: the rotation taking the first water's frame (its O-H1 bond and the
    // plane of its three atoms) onto this one's, about their centroids.
    const auto frame = [](const PackStructureFile& r) {
        const glm::dvec3 o(r.x[0], r.y[0], r.z[0]), h1(r.x[1], r.y[1], r.z[1]), h2(r.x[2], r.y[2], r.z[2]);
        const glm::dvec3 e1 = glm::normalize(h1 - o), e3 = glm::normalize(glm::cross(h1 - o, h2 - o));
        return glm::dmat3(e1, glm::cross(e3, e1), e3);
    };
    const glm::dmat3 reference = frame(m);
    for (size_t i = 0; i < residues.size(); ++i) {
        const PackStructureFile& r = residues[i];
        need(r.elements == m.elements,
             fmt::format("{}: residue {} is not a water like the first one ({} atoms, elements in the same order): "
                         "give a box of one kind of water", path, i + 1, m.x.size()));
        glm::dvec3 c(0.0);
        for (size_t a = 0; a < r.x.size(); ++a) c += glm::dvec3(r.x[a], r.y[a], r.z[a]);
        c /= double(r.x.size());
        for (int k = 0; k < 3; ++k) c[k] -= water.edge[k] * std::floor(c[k] / water.edge[k]);
        const Quat q = glm::normalize(Quat(glm::mat3(frame(r) * glm::transpose(reference))));
        water.box.push_back({Vec3(c), q});
    }
    water.density = double(residues.size()) * wm * cubic_angstrom_per_dalton / (water.edge[0] * water.edge[1] * water.edge[2]);
    need(water.density > 0.5 && water.density < 1.5,
         fmt::format("{}: {} waters in its {:g} x {:g} x {:g} Å cell are {:.3f} g/cm³, not an equilibrated water box", path,
                     residues.size(), water.edge[0], water.edge[1], water.edge[2], water.density));
    return water;
}

std::vector<Vec3> body_frame(const PackStructureFile& f) {
    glm::dvec3 c(0.0);
    for (size_t a = 0; a < f.x.size(); ++a) c += glm::dvec3(f.x[a], f.y[a], f.z[a]);
    c /= double(f.x.size());
    std::vector<Vec3> body(f.x.size());
    for (size_t a = 0; a < f.x.size(); ++a) body[a] = Vec3(glm::dvec3(f.x[a], f.y[a], f.z[a]) - c);
    return body;
}

IonCounts salt_and_counter_ions(double salt, double waters, double net_charge, std::vector<std::string>& notes) {
    IonCounts ions;
    ions.pairs = uint64_t(std::llround(salt * waters / water_molarity));
    ions.charge = std::llround(net_charge);
    if (std::abs(net_charge - double(ions.charge)) > 1e-6)
        notes.push_back(fmt::format("net charge {:g} e is not whole; neutralised as {:+d} e", net_charge, ions.charge));
    ions.sodium = ions.pairs + uint64_t(std::max<int64_t>(0, -ions.charge));
    ions.chloride = ions.pairs + uint64_t(std::max<int64_t>(0, ions.charge));
    return ions;
}

std::vector<TiledKind> choose_ion_places(size_t waters, uint64_t sodium, uint64_t chloride, Random& rng) {
    if (sodium + chloride >= waters)
        throw std::invalid_argument(fmt::format("{} ions do not fit in {} waters", sodium + chloride, waters));
    std::vector<TiledKind> kind(waters, TiledKind::water);
    std::vector<size_t> order(waters);
    std::iota(order.begin(), order.end(), size_t(0));
    for (size_t i = 0; i < sodium + chloride; ++i) {
        std::swap(order[i], order[i + rng.below(waters - i)]);
        kind[order[i]] = i < sodium ? TiledKind::sodium : TiledKind::chloride;
    }
    return kind;
}

TiledWater tile_water(const WaterSource& water, const WaterTiling& rq, Random& rng) {
    const size_t atoms_per_water = water.molecule.x.size();
    const std::vector<Vec3> body = body_frame(water.molecule);
    const double end[3] = {rq.corner[0] + rq.size[0], rq.corner[1] + rq.size[1], rq.corner[2] + rq.size[2]};
    int64_t tiles[3];
    for (int d = 0; d < 3; ++d) tiles[d] = int64_t(std::ceil(rq.size[d] / water.edge[d]));
    need(double(tiles[0]) * double(tiles[1]) * double(tiles[2]) * double(water.box.size()) < 4e9,
         "the water region is too large (more than 4e9 waters)");
    // The tiles' turns and shifts, one per column along z.
    const std::vector<glm::mat3> symmetries = cell_symmetries(water.edge);
    const Vec3 half(float(water.edge[0] / 2), float(water.edge[1] / 2), float(water.edge[2] / 2));
    const size_t columns = size_t(tiles[0] * tiles[1]);
    std::vector<uint32_t> part(columns);
    std::iota(part.begin(), part.end(), 0u);
    for (size_t t = 0; t + 1 < columns; ++t) std::swap(part[t], part[t + rng.below(columns - t)]);
    struct Column { glm::mat3 turn; Quat turn_q; double shift[3]; };
    std::vector<Column> column(columns);
    for (size_t t = 0; t < columns; ++t) {
        column[t].turn = symmetries[rng.below(symmetries.size())];
        column[t].turn_q = glm::normalize(glm::quat_cast(column[t].turn));
        column[t].shift[0] = rng.uniform() * water.edge[0];
        column[t].shift[1] = rng.uniform() * water.edge[1];
        column[t].shift[2] = (double(part[t]) + rng.uniform()) / double(columns) * water.edge[2];
    }
    // The candidates.
    std::vector<std::pair<Vec3, Quat>> pose;
    std::vector<double> atom_xyz; // the candidates' atoms, 3 per atom
    for (int64_t k = 0; k < tiles[2]; ++k)
        for (int64_t j = 0; j < tiles[1]; ++j)
            for (int64_t i = 0; i < tiles[0]; ++i) {
                const Column& col = column[size_t(j * tiles[0] + i)];
                const double corner[3] = {rq.corner[0] + double(i) * water.edge[0], rq.corner[1] + double(j) * water.edge[1],
                                          rq.corner[2] + double(k) * water.edge[2]};
                for (const std::pair<Vec3, Quat>& w : water.box) {
                    const Vec3 turned = col.turn * (w.first - half) + half;
                    Vec3 c;
                    for (int d = 0; d < 3; ++d) {
                        double x = double(turned[d]) + col.shift[d];
                        x -= water.edge[d] * std::floor(x / water.edge[d]);
                        c[d] = float(corner[d] + x);
                    }
                    if (c.x >= end[0] || c.y >= end[1] || c.z >= end[2]) continue;
                    const Quat q = glm::normalize(col.turn_q * w.second);
                    const glm::mat3 r = glm::mat3_cast(q);
                    bool inside = true;
                    if (rq.atom_in_region)
                        for (const Vec3& a : body) inside = inside && rq.atom_in_region(world_point(r, c, a));
                    if (!inside) continue;
                    for (const Vec3& a : body) {
                        const Vec3 p = world_point(r, c, a);
                        atom_xyz.insert(atom_xyz.end(), {double(p.x), double(p.y), double(p.z)});
                    }
                    pose.push_back({c, q});
                }
            }
    const size_t candidates = pose.size();
    std::vector<uint8_t> keep(candidates, 1);
    TiledWater out;
    // Near a solute atom.
    if (rq.solute_xyz && !rq.solute_xyz->empty() && candidates > 0) {
        const std::vector<double>& solute = *rq.solute_xyz;
        const size_t ns = solute.size() / 3;
        std::vector<double> points = solute;
        points.insert(points.end(), atom_xyz.begin(), atom_xyz.end());
        std::vector<int64_t> group(points.size() / 3, 1);
        std::fill(group.begin(), group.begin() + int64_t(ns), 0);
        const bool radii = rq.solute_radius != nullptr;
        need(!radii || (rq.solute_radius->size() == ns && rq.water_radius.size() == atoms_per_water),
             "tile_water: the radii do not match the atoms");
        double radius = rq.tolerance + rq.margin;
        if (radii) {
            const float largest = *std::max_element(rq.water_radius.begin(), rq.water_radius.end());
            for (float r : *rq.solute_radius) radius = std::max(radius, double(r) + double(largest) + rq.margin);
        }
        NeighbourQuery query;
        query.radius = radius;
        query.groups = group.data();
        query.box = rq.periodic;
        query.distances = radii;
        const NeighbourPairs near = find_neighbour_pairs(points.data(), points.size() / 3, query);
        for (size_t p = 0; p < near.count(); ++p) {
            const size_t i = size_t(near.pairs[2 * p]), j = size_t(near.pairs[2 * p + 1]) - ns; // i solute, j water atom
            if (radii) {
                const double contact =
                    std::max(rq.tolerance, double((*rq.solute_radius)[i]) + double(rq.water_radius[j % atoms_per_water])) + rq.margin;
                if (near.distance[p] >= contact) continue;
            }
            out.near_solute += keep[j / atoms_per_water];
            keep[j / atoms_per_water] = 0;
        }
    }
    // Nearly on another water, where tiles meet.
    const double near_copy = 1.0; // Å between the first atoms
    {
        std::vector<double> first;
        std::vector<size_t> which;
        for (size_t w = 0; w < candidates; ++w)
            if (keep[w]) {
                first.insert(first.end(), atom_xyz.begin() + int64_t(3 * atoms_per_water * w),
                             atom_xyz.begin() + int64_t(3 * atoms_per_water * w + 3));
                which.push_back(w);
            }
        if (!which.empty()) {
            NeighbourQuery query;
            query.radius = near_copy;
            query.box = rq.periodic;
            const NeighbourPairs close = find_neighbour_pairs(first.data(), which.size(), query);
            for (size_t p = 0; p < close.count(); ++p) {
                const size_t i = which[size_t(close.pairs[2 * p])], j = which[size_t(close.pairs[2 * p + 1])];
                if (keep[i] && keep[j]) {
                    keep[j] = 0;
                    ++out.near_copies;
                }
            }
        }
    }
    release_neighbour_workspace(); // one search over millions of atoms: not kept for the run
    for (size_t w = 0; w < candidates; ++w)
        if (keep[w]) {
            out.poses.push_back(pose[w]);
            out.first_atoms.push_back(Vec3(float(atom_xyz[3 * atoms_per_water * w]), float(atom_xyz[3 * atoms_per_water * w + 1]),
                                           float(atom_xyz[3 * atoms_per_water * w + 2])));
        }
    return out;
}

} // namespace declash
