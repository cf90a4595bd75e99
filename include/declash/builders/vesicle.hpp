// Vesicle builder (thesis 3.2 and 4.1): two concentric leaflets of lipids, tails facing.
//
// Each lipid's centre sits on its leaflet's sphere: outer leaflet at R + gap/2 + t, inner at
// R - gap/2 - t, where R is the mid-plane radius and t the conformer's distance from its centre
// to its tail end along its up axis (so tail ends of both leaflets lie gap/2 from the mid-plane).
// Lipids per leaflet = area of the leaflet's narrowest sphere / area per lipid: the outer
// leaflet at its tail ends, the inner leaflet at its head ends (rigid lipids cannot splay, so
// the narrow end limits how many fit). The inner leaflet of a small vesicle holds far fewer
// lipids than the outer one, as in real vesicles.
// Positions are sampled by the inversion method (Alg. 4.2), then spread by a few rounds of
// short-range repulsion on the sphere: uniform random points are Poisson-distributed, so many
// lipids would start nearly on top of a neighbour (interpenetrating by most of their width),
// which no rigid-body push untangles quickly. Every lipid gets a random conformer and a random
// spin about its radial axis.
//
// Mixed membranes: each species (LipidSpecies) keeps its own conformers, lengths and up axes.
// Every leaflet holds its species in the requested fractions, rounded by largest remainder (the
// counts add up exactly and each is within 1 of fraction * leaflet count), in positions shuffled
// by the seed. The inner leaflet is counted at every depth where one species' head ends lie: at
// the head-end sphere of species k, that species and every longer one pass through, so
// (sum of their fractions) * inner * area per lipid <= that sphere's area; the tightest depth
// decides. One area per lipid serves all species (see README, "Mixed membranes").
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "declash/engine/enum_names.hpp"
#include "declash/engine/scene.hpp"

namespace declash {

// Unit-sphere samples from two uniform numbers in [0, 1).
Vec3 sample_sphere_inversion(double r1, double r2); // Alg. 4.2: uniform over the sphere
Vec3 sample_sphere_naive(double r1, double r2);     // Alg. 4.1: clusters at the poles

// How each leaflet's lipid directions are laid on its sphere.
enum class SpherePoints {
    spiral, // a golden-angle spiral, turned at random per leaflet: the same density at every scale
    random, // Alg. 4.2's independent samples, then spread_on_sphere: the spreading evens the density
            // only over a few neighbours' distance, so patches of a leaflet start denser than the
            // area per lipid and the solver must carry the surplus across the sphere
};

// n unit vectors on a golden-angle (Fibonacci) spiral turned by `turn`: point i lies at
// z = 1 - (2i + 1) / n before the turn, a golden angle round from point i - 1, so every point
// holds 4 pi / n of the sphere and any cap of area A holds A n / (4 pi) points to within a few.
std::vector<Vec3> spiral_on_sphere(uint64_t n, Quat turn);

inline constexpr EnumNames<SpherePoints, 2> sphere_points_names = {
    {SpherePoints::spiral, "spiral"}, {SpherePoints::random, "random"}};

struct VesicleRequest {
    double radius = 0;          // Å, mid-plane radius; 0 = derive from the count
    uint64_t lipids = 0;        // total lipids; 0 = derive
    uint64_t atoms = 0;         // total atoms wanted (converted to lipids); 0 = derive
    double area_per_lipid = 65; // Å^2 per lipid, both leaflets
    double leaflet_gap = 2.0;   // Å between the tail ends of the two leaflets
    int spread_iterations = 30; // rounds of repulsion after sampling; 0 = raw samples
    SpherePoints points = SpherePoints::spiral;
    // (0, 1]: the share of each species' conformers a leaflet's lipids start as, by their shape
    // (conformer_cone): the outer leaflet the widest-headed, the inner the narrowest, as a
    // curved bilayer sorts them. 1 = any conformer. Pose trials may later turn a lipid into any.
    double conformer_share = 0.25;
};

// One lipid species of a membrane: its conformers (types) and its share of every leaflet.
struct LipidSpecies {
    std::string name;                     // residue name written for every lipid of the species
    std::vector<MoleculeType> conformers; // each with its own up axis and extents
    double fraction = 1.0;                // share of each leaflet, (0, 1]; shares sum to 1
};

struct VesiclePlan {
    double radius = 0;             // Å, mid-plane
    uint64_t outer = 0, inner = 0; // lipids per leaflet
    double outer_capacity = 0;     // lipids that fit the outer leaflet at the area per lipid
    double inner_capacity = 0;
    double outer_surface_radius = 0, inner_surface_radius = 0; // Å, where they are counted
    double leaflet_gap = 2.0;
    int spread_iterations = 30;
    SpherePoints points = SpherePoints::spiral;
    double conformer_share = 0.25;
    uint64_t expected_atoms = 0;
    std::vector<uint64_t> outer_by_species, inner_by_species; // lipids per species and leaflet
    bool fits = true;              // false: more lipids requested than the shells hold
    std::string problem;           // why it does not fit (empty when it fits)
};

// Sizes the vesicle. Throws std::invalid_argument when no vesicle can be built at all (radius too
// small for any lipid, too few lipids for two leaflets, nonsense numbers); reports an over-full
// request through fits/problem, which the caller may override (--force).
// Fractions must be positive and sum to 1 (within 1e-6).
VesiclePlan plan_vesicle(const std::vector<LipidSpecies>& species, const VesicleRequest& request);
// The bonds of each of the scene's first `types` molecule types (atom pairs a < b), from their
// atoms' covalent distances (closer than the two covalent radii + 0.4 Å): the lipids' bonds the
// vesicle's mmCIF writes in _struct_conn with --bonds.
std::vector<std::vector<std::pair<uint32_t, uint32_t>>> lipid_type_bonds(const Scene& scene, size_t types);

// One species made of these conformers.
VesiclePlan plan_vesicle(const std::vector<MoleculeType>& lipids, const VesicleRequest& request);

// Places the planned lipids. scene.types = the conformers of every species, species by species;
// each lipid gets its planned species and a random conformer of it.
Scene build_vesicle(std::vector<LipidSpecies> species, const VesiclePlan& plan, uint64_t seed,
                    int threads = 1);
Scene build_vesicle(std::vector<MoleculeType> lipids, const VesiclePlan& plan, uint64_t seed,
                    int threads = 1);

// Splits `total` into integer counts in proportion to `fractions` (which sum to 1) by the
// largest-remainder method: counts sum to total, each within 1 of fraction * total; ties go to
// the earlier entry.
std::vector<uint64_t> largest_remainder(uint64_t total, const std::vector<double>& fractions);

// How much wider a lipid conformer is at its head than at its tails: the mean squared distance
// from its up axis (through the centroid) of the atoms in the top 40 % of its length, over that
// of the atoms in the bottom 40 %. Above 1 a cone (fits the outside of a curve), below 1 an
// inverted cone (the inside).
double conformer_cone(const MoleculeType& type);

// Moves unit vectors apart on the unit sphere toward hexagonal spacing (deterministic).
void spread_on_sphere(std::vector<Vec3>& points, int iterations, int threads);

} // namespace declash
