// Torsion conformers (see the header): sides of each rotatable bond from the bond graph, random
// torsion sets turned in bond order, internal contacts rejected.
#include "declash/builders/torsion_conformers.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "declash/engine/elements.hpp"
#include "declash/engine/neighbours.hpp"
#include "declash/engine/random.hpp"
#include "declash/engine/superpose.hpp"

namespace declash {

namespace {

constexpr double pi = 3.14159265358979323846;

using Adjacency = std::vector<std::vector<uint32_t>>;

Adjacency adjacency(size_t n, const std::vector<AtomBond>& bonds) {
    Adjacency adj(n);
    for (const AtomBond& b : bonds) {
        adj[b.a].push_back(b.b);
        adj[b.b].push_back(b.a);
    }
    for (auto& v : adj) {
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    return adj;
}

// The atoms reached from `start` without crossing the bond start-`cut` (start included);
// `reached_cut` tells whether `cut` was reached another way (the bond is in a ring).
std::vector<uint32_t> side_of(const Adjacency& adj, uint32_t start, uint32_t cut, bool& reached_cut) {
    std::vector<uint8_t> seen(adj.size(), 0);
    std::vector<uint32_t> side{start}, stack{start};
    seen[start] = 1;
    reached_cut = false;
    while (!stack.empty()) {
        const uint32_t a = stack.back();
        stack.pop_back();
        for (uint32_t b : adj[a]) {
            if (a == start && b == cut) continue;
            if (b == cut) reached_cut = true;
            if (seen[b]) continue;
            seen[b] = 1;
            side.push_back(b);
            stack.push_back(b);
        }
    }
    return side;
}

// p turned by `angle` (radians) about the line through `origin` along the unit `axis` (Rodrigues).
glm::dvec3 turned(const glm::dvec3& p, const glm::dvec3& origin, const glm::dvec3& axis, double angle) {
    const glm::dvec3 v = p - origin;
    const double c = std::cos(angle), s = std::sin(angle);
    return origin + v * c + glm::cross(axis, v) * s + axis * (glm::dot(axis, v) * (1 - c));
}

// One rotatable bond: the fixed atom, the atom on the turning side, and that side's atoms.
struct Hinge {
    uint32_t fixed_atom, turning_atom;
    std::vector<uint32_t> side;
};

} // namespace

std::vector<AtomBond> bonds_from_lists(const std::vector<std::vector<uint32_t>>& bonded) {
    std::set<std::pair<uint32_t, uint32_t>> seen;
    std::vector<AtomBond> bonds;
    for (size_t a = 0; a < bonded.size(); ++a)
        for (uint32_t b : bonded[a]) {
            if (b == a || b >= bonded.size()) continue;
            const std::pair<uint32_t, uint32_t> key = std::minmax(uint32_t(a), b); // copied: minmax returns references
            if (seen.insert(key).second) bonds.push_back({key.first, key.second});
        }
    return bonds;
}

std::vector<AtomBond> bonds_from_distances(const std::vector<glm::dvec3>& atoms,
                                           const std::vector<std::string>& elements, double bond_distance) {
    const size_t n = atoms.size();
    std::vector<double> r(n, 0.77);
    for (size_t a = 0; a < n && a < elements.size(); ++a)
        if (const float c = covalent_radius(elements[a]); c > 0) r[a] = c;
    std::vector<AtomBond> bonds;
    if (n < 2) return bonds;
    // Candidates from the cell grid within the largest limit (pairs sorted by a, then b), each
    // then held to its own.
    const double largest = bond_distance > 0 ? bond_distance : 2 * *std::max_element(r.begin(), r.end()) + 0.4;
    std::vector<double> xyz;
    xyz.reserve(3 * n);
    for (const glm::dvec3& p : atoms) xyz.insert(xyz.end(), {p.x, p.y, p.z});
    NeighbourQuery query;
    query.radius = largest;
    query.distances = true;
    const NeighbourPairs near = find_neighbour_pairs(xyz.data(), n, query);
    for (size_t p = 0; p < near.count(); ++p) {
        const size_t a = size_t(near.pairs[2 * p]), b = size_t(near.pairs[2 * p + 1]);
        const double limit = bond_distance > 0 ? bond_distance : r[a] + r[b] + 0.4;
        if (near.distance[p] > 0.1 && near.distance[p] < limit) bonds.push_back({uint32_t(a), uint32_t(b)});
    }
    return bonds;
}

TorsionLibrary build_torsion_library(const std::vector<glm::dvec3>& atoms, const std::vector<std::string>& elements,
                                     const std::vector<AtomBond>& bonds,
                                     const std::vector<AtomBond>& rotatable, const TorsionLibrarySettings& settings) {
    const size_t n = atoms.size();
    if (n == 0) throw std::invalid_argument("the molecule has no atoms");
    if (!(settings.contact_scale >= 0 && settings.contact_scale <= 2))
        throw std::invalid_argument(fmt::format("the internal contact scale must be in [0, 2] (got {:g})", settings.contact_scale));
    if (!(settings.step_degrees > 0 && settings.step_degrees <= 360))
        throw std::invalid_argument(fmt::format("the torsion step must be in (0, 360] degrees (got {:g})", settings.step_degrees));
    for (const AtomBond& b : bonds)
        if (b.a >= n || b.b >= n) throw std::invalid_argument("a bond names an atom beyond the molecule");
    const Adjacency adj = adjacency(n, bonds);
    // ---- the hinges: each rotatable bond and the smaller of its two sides ----
    std::vector<Hinge> hinges;
    std::set<std::pair<uint32_t, uint32_t>> named;
    for (const AtomBond& rb : rotatable) {
        if (rb.a >= n || rb.b >= n)
            throw std::invalid_argument(fmt::format("rotatable bond {}-{}: the molecule has {} atoms", rb.a + 1, rb.b + 1, n));
        if (!std::binary_search(adj[rb.a].begin(), adj[rb.a].end(), rb.b))
            throw std::invalid_argument(fmt::format("rotatable bond {}-{}: these atoms are not bonded ({:.2f} Å apart; "
                                                    "bonds come from CONECT records, else from distances)",
                                                    rb.a + 1, rb.b + 1, glm::length(atoms[rb.a] - atoms[rb.b])));
        if (!named.insert(std::minmax(rb.a, rb.b)).second)
            throw std::invalid_argument(fmt::format("rotatable bond {}-{} is named twice", rb.a + 1, rb.b + 1));
        bool ring = false;
        std::vector<uint32_t> side_b = side_of(adj, rb.b, rb.a, ring);
        if (ring)
            throw std::invalid_argument(fmt::format("rotatable bond {}-{} is in a ring: turning about it would break the ring", rb.a + 1, rb.b + 1));
        if (side_b.size() * 2 <= n) {
            hinges.push_back({rb.a, rb.b, std::move(side_b)});
        } else {
            bool unused = false;
            hinges.push_back({rb.b, rb.a, side_of(adj, rb.a, rb.b, unused)});
        }
    }
    // ---- which pairs can come closer: different rigid fragments, three or more bonds apart ----
    std::vector<uint32_t> fragment(n, ~0u);
    {
        std::set<std::pair<uint32_t, uint32_t>> cut;
        for (const Hinge& h : hinges) cut.insert(std::minmax(h.fixed_atom, h.turning_atom));
        uint32_t next = 0;
        for (size_t s = 0; s < n; ++s) {
            if (fragment[s] != ~0u) continue;
            std::vector<uint32_t> stack{uint32_t(s)};
            fragment[s] = next;
            while (!stack.empty()) {
                const uint32_t a = stack.back();
                stack.pop_back();
                for (uint32_t b : adj[a])
                    if (fragment[b] == ~0u && !cut.count(std::minmax(a, b))) {
                        fragment[b] = next;
                        stack.push_back(b);
                    }
            }
            ++next;
        }
    }
    std::vector<std::vector<uint32_t>> near(n); // atoms within two bonds, sorted
    for (size_t a = 0; a < n; ++a) {
        std::vector<uint32_t>& v = near[a];
        for (uint32_t b : adj[a]) {
            v.push_back(b);
            for (uint32_t c : adj[b]) v.push_back(c);
        }
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    std::vector<double> vdw(n, double(vdw_radius("C")));
    for (size_t a = 0; a < n && a < elements.size(); ++a)
        if (const float r = vdw_radius(elements[a]); r != 1.0f) vdw[a] = r; // 1.0: gemmi's unknown
    // A pair is an internal contact when it may move (different fragments, three or more bonds
    // apart) and is closer than min(contact_scale (r_a + r_b), its distance in the input). Pairs
    // are found through a hash of cells as wide as the largest contact distance, so a draw costs
    // O(n), not O(n^2), for large molecules.
    const double widest = std::max(1e-3, 2 * settings.contact_scale * *std::max_element(vdw.begin(), vdw.end()));
    auto pair_clashes = [&](const std::vector<glm::dvec3>& x, size_t a, size_t b) {
        if (fragment[a] == fragment[b] || std::binary_search(near[a].begin(), near[a].end(), uint32_t(b))) return false;
        const glm::dvec3 d = x[a] - x[b], d0 = atoms[a] - atoms[b];
        const double contact = settings.contact_scale * (vdw[a] + vdw[b]);
        const double limit = std::min(contact * contact, glm::dot(d0, d0)) - 1e-9;
        return glm::dot(d, d) < limit;
    };
    auto clashes = [&](const std::vector<glm::dvec3>& x) {
        using Key = std::tuple<int64_t, int64_t, int64_t>;
        std::map<Key, std::vector<uint32_t>> cells;
        auto key = [&](const glm::dvec3& p) {
            return Key{int64_t(std::floor(p.x / widest)), int64_t(std::floor(p.y / widest)), int64_t(std::floor(p.z / widest))};
        };
        for (size_t a = 0; a < n; ++a) cells[key(x[a])].push_back(uint32_t(a));
        for (size_t a = 0; a < n; ++a) {
            const auto [cx, cy, cz] = key(x[a]);
            for (int64_t dx = -1; dx <= 1; ++dx)
                for (int64_t dy = -1; dy <= 1; ++dy)
                    for (int64_t dz = -1; dz <= 1; ++dz) {
                        const auto it = cells.find(Key{cx + dx, cy + dy, cz + dz});
                        if (it == cells.end()) continue;
                        for (uint32_t b : it->second)
                            if (b > a && pair_clashes(x, a, b)) return true;
                    }
        }
        return false;
    };
    // ---- the library ----
    TorsionLibrary lib;
    lib.conformers.push_back(atoms);
    lib.turns.emplace_back(hinges.size(), 0);
    const int steps = std::max(1, int(std::lround(360.0 / settings.step_degrees)));
    lib.possible = 1;
    for (size_t h = 0; h < hinges.size() && lib.possible < (uint64_t(1) << 62) / uint64_t(steps); ++h) lib.possible *= uint64_t(steps);
    if (hinges.empty()) lib.possible = 1;
    const uint64_t wanted = std::min<uint64_t>(std::max<uint32_t>(1, settings.conformers), lib.possible);
    const uint64_t budget = uint64_t(std::max<uint32_t>(1, settings.draws_per_conformer)) * wanted;
    std::set<std::vector<int>> seen{lib.turns[0]};
    Random rng(settings.seed);
    const double step = settings.step_degrees * pi / 180;
    // A conformer is a walk over the bonds in a random order: each bond takes a random turn,
    // undone when it makes an internal contact. The file's conformer has none, so every step
    // keeps a valid molecule, and long chains (whose random torsion sets nearly always fold into
    // themselves) still get conformers with many turned bonds.
    std::vector<size_t> order(hinges.size());
    for (size_t h = 0; h < order.size(); ++h) order[h] = h;
    while (lib.conformers.size() < wanted && lib.draws < budget) {
        ++lib.draws;
        for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[size_t(rng.below(i))]);
        std::vector<int> k(hinges.size(), 0);
        std::vector<glm::dvec3> x = atoms, before;
        for (size_t h : order) {
            const int turn = int(rng.below(uint64_t(steps)));
            if (turn == 0) continue;
            before = x;
            const glm::dvec3 origin = x[hinges[h].fixed_atom];
            const glm::dvec3 axis = glm::normalize(x[hinges[h].turning_atom] - origin);
            for (uint32_t a : hinges[h].side) x[a] = turned(x[a], origin, axis, step * turn);
            if (clashes(x)) {
                ++lib.rejected;
                x.swap(before);
            } else {
                k[h] = turn;
            }
        }
        if (!seen.insert(k).second) continue;
        superpose_onto(atoms, x);
        lib.conformers.push_back(std::move(x));
        lib.turns.push_back(std::move(k));
    }
    return lib;
}

} // namespace declash
