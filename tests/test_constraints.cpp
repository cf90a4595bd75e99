// Region constraints: Packmol's penalties against hand-computed values, the corrections against
// their definition (after the move the point is inside, at least the margin deep; a point deep
// inside is not moved), the solver pulling rigid molecules into their regions, and Packmol's
// Euler convention for fixed molecules against rotations composed by hand.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <tuple>

#include <glm/gtc/quaternion.hpp>
#include <glm/gtx/rotate_vector.hpp>
#include <gtest/gtest.h>

#include "declash/engine/constraints.hpp"
#include "declash/builders/pack.hpp"
#include "declash/builders/pack_check.hpp"
#include "declash/engine/random.hpp"
#include "declash/engine/solver.hpp"

using namespace declash;

namespace {
Constraint make(ConstraintShape shape, bool outside, std::initializer_list<double> p) {
    Constraint c;
    c.shape = shape;
    c.outside = outside;
    int k = 0;
    for (double v : p) c.p[k++] = v;
    return c;
}
double penalty(const Constraint& c, Vec3 x) {
    const double p[3] = {x.x, x.y, x.z};
    return c.penalty(p);
}
} // namespace

TEST(Constraints, PenaltiesMatchPackmolsFormulas) {
    const Constraint box = make(ConstraintShape::box, false, {0, 0, 0, 10, 10, 10});
    EXPECT_DOUBLE_EQ(penalty(box, {5, 5, 5}), 0.0);
    EXPECT_NEAR(penalty(box, {-1, 12, 5}), 1.0 + 4.0, 1e-6); // squared distances outside
    const Constraint sphere = make(ConstraintShape::sphere, false, {0, 0, 0, 5});
    EXPECT_NEAR(penalty(sphere, {6, 0, 0}), 0.01 * std::pow(36.0 - 25.0, 2), 1e-6);
    EXPECT_DOUBLE_EQ(penalty(sphere, {4, 0, 0}), 0.0);
    const Constraint out_sphere = make(ConstraintShape::sphere, true, {0, 0, 0, 5});
    EXPECT_NEAR(penalty(out_sphere, {3, 0, 0}), 0.01 * std::pow(9.0 - 25.0, 2), 1e-6);
    const Constraint above = make(ConstraintShape::plane, false, {0, 0, 2, 4}); // 2z >= 4
    EXPECT_NEAR(penalty(above, {0, 0, 1}), std::pow(2.0 - 4.0, 2), 1e-6);
    EXPECT_DOUBLE_EQ(penalty(above, {0, 0, 3}), 0.0);
    const Constraint below = make(ConstraintShape::plane, true, {0, 0, 1, 4}); // z <= 4
    EXPECT_NEAR(penalty(below, {0, 0, 5}), 1.0, 1e-6);
    const Constraint cyl = make(ConstraintShape::cylinder, false, {0, 0, 0, 0, 0, 1, 2, 10});
    EXPECT_NEAR(penalty(cyl, {3, 0, 5}), 0.01 * std::pow(9.0 - 4.0, 2), 1e-6);
    EXPECT_NEAR(penalty(cyl, {0, 0, 12}), 0.01 * 4.0, 1e-6);
    const Constraint ell = make(ConstraintShape::ellipsoid, false, {0, 0, 0, 2, 1, 1, 1});
    EXPECT_NEAR(penalty(ell, {4, 0, 0}), 0.01 * std::pow(4.0 - 1.0, 2), 1e-6);
}

TEST(Constraints, CorrectionsMoveIntoTheRegionAndLeaveDeepPointsAlone) {
    const Constraint shapes[] = {
        make(ConstraintShape::box, false, {-3, -2, -1, 4, 5, 6}),
        make(ConstraintShape::box, true, {-3, -2, -1, 4, 5, 6}),
        make(ConstraintShape::cube, false, {1, 1, 1, 5}),
        make(ConstraintShape::sphere, false, {1, 2, 3, 6}),
        make(ConstraintShape::sphere, true, {1, 2, 3, 6}),
        make(ConstraintShape::ellipsoid, false, {0, 0, 0, 3, 2, 1, 2}),
        make(ConstraintShape::ellipsoid, true, {0, 0, 0, 3, 2, 1, 2}),
        make(ConstraintShape::cylinder, false, {0, 0, -4, 0, 0, 1, 3, 8}),
        make(ConstraintShape::cylinder, true, {0, 0, -4, 0, 0, 1, 3, 8}),
        make(ConstraintShape::plane, false, {1, 1, 0, 2}),
        make(ConstraintShape::plane, true, {1, 1, 0, 2}),
    };
    Random rng(7);
    const float margin = 0.05f;
    for (const Constraint& c : shapes) {
        for (int i = 0; i < 2000; ++i) {
            const Vec3 x(float(rng.uniform() * 24 - 12), float(rng.uniform() * 24 - 12), float(rng.uniform() * 24 - 12));
            const Vec3 d = c.correction(x, margin);
            const Vec3 moved = x + d;
            EXPECT_LT(penalty(c, moved), 1e-9) << c.describe() << " at " << x.x << " " << x.y << " " << x.z;
            // At the moved point, no further correction beyond rounding: it is margin deep.
            EXPECT_LT(glm::length(c.correction(moved, margin * 0.9f)), 1e-3f) << c.describe();
            // A point with no penalty needs no more than the margin.
            if (penalty(c, x) == 0.0 && c.shape != ConstraintShape::ellipsoid) {
                EXPECT_LE(glm::length(d), margin * 1.01f + 1e-5f) << c.describe();
            }
        }
    }
}

TEST(Constraints, SolverPullsRigidMoleculesIntoTheirRegions) {
    // Ten 4-atom rods start outside a sphere; the solver brings every atom inside and keeps the
    // atoms with the tail constraint (atom 0) below a plane, which needs rotation (torque).
    Scene scene;
    MoleculeType t;
    t.name = "ROD";
    for (int a = 0; a < 4; ++a) {
        BodyAtom b;
        b.position = Vec3(0, 0, 1.5f * float(a) - 2.25f);
        b.element = "C";
        t.atoms.push_back(b);
    }
    t.bounding_radius = 2.25f;
    scene.types.push_back(t);
    ConstraintSet set;
    set.entries.push_back({make(ConstraintShape::sphere, false, {0, 0, 0, 12}), {}});
    set.entries.push_back({make(ConstraintShape::plane, true, {0, 0, 1, 0}), {0}}); // atom 0: z <= 0
    set.entries.push_back({make(ConstraintShape::plane, false, {0, 0, 1, 1}), {3}}); // atom 3: z >= 1
    scene.type_constraints.push_back(set);
    Random rng(3);
    for (int i = 0; i < 10; ++i) {
        Molecule m;
        m.position = Vec3(float(rng.uniform() * 40 - 20), float(rng.uniform() * 40 - 20), 25.0f);
        m.orientation = glm::angleAxis(float(rng.uniform() * 6.28), glm::normalize(Vec3(1, float(rng.uniform()), 0)));
        scene.molecules.push_back(m);
    }
    SolverSettings s;
    s.threads = 1;
    s.contact_distance = 2.0f;
    s.leeway_angle = 180.0f;
    Solver solver(scene, s);
    const RunResult r = run_until_rest(solver, nullptr);
    ASSERT_TRUE(r.converged) << r.iterations;
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    for (size_t i = 0; i < x.size(); ++i) {
        for (const ConstraintSet::Entry& e : set.entries) {
            const uint32_t a = uint32_t(i % 4);
            if (!e.atoms.empty() && e.atoms[0] != a) continue;
            EXPECT_LT(penalty(e.constraint, Vec3(x[i], y[i], z[i])), 1e-9) << e.constraint.describe() << " atom " << i;
        }
    }
}

TEST(Constraints, PackmolFixedEulerConventionIsRxRyRz) {
    // Packmol's eulerfixed: counter-clockwise about x by a, then the matrix Rx(a) Ry(b) Rz(g).
    const double a = 0.3, b = -1.1, g = 2.2;
    const Quat q = packmol_fixed_rotation(a, b, g);
    const Vec3 v(0.3f, -0.7f, 1.9f);
    const Vec3 by_hand = glm::rotateX(glm::rotateY(glm::rotateZ(v, float(g)), float(b)), float(a));
    const Vec3 got = q * v;
    EXPECT_NEAR(got.x, by_hand.x, 1e-5);
    EXPECT_NEAR(got.y, by_hand.y, 1e-5);
    EXPECT_NEAR(got.z, by_hand.z, 1e-5);
    // A rotation about x alone by 90 degrees takes y to z.
    const Vec3 yz = packmol_fixed_rotation(pi / 2, 0, 0) * Vec3(0, 1, 0);
    EXPECT_NEAR(yz.z, 1.0, 1e-6);
}

TEST(PackInput, ParsesPackmolsKeywordsAndRefusesUnknownOnes) {
    const PackInput in = parse_pack_input(
        "tolerance 2.5\nseed 42\nprecision 0.02\npbc -10 -10 -10 10 10 10\noutput o.pdb\nnloop 3\n"
        "structure w.pdb # comment\n  number 7\n  inside cylinder 0 0 0 0 0 2 3 8\n"
        "  atoms 1 3\n    below plane 0 0 1 2.\n  end atoms\n  resnumbers 2\n  chain B\nend structure\n");
    EXPECT_DOUBLE_EQ(in.tolerance, 2.5);
    EXPECT_EQ(in.seed, 42u);
    EXPECT_TRUE(in.periodic);
    EXPECT_DOUBLE_EQ(in.pbc_lo[0], -10);
    EXPECT_EQ(in.nloop, 3);
    ASSERT_EQ(in.structures.size(), 1u);
    const PackStructure& s = in.structures[0];
    EXPECT_EQ(s.number, 7u);
    ASSERT_EQ(s.constraints.size(), 2u);
    EXPECT_EQ(s.constraints[0].constraint.shape, ConstraintShape::cylinder);
    EXPECT_DOUBLE_EQ(s.constraints[0].constraint.p[5], 1.0); // direction normalised
    EXPECT_EQ(s.constraints[1].atoms, (std::vector<uint32_t>{0, 2}));
    EXPECT_TRUE(s.constraints[1].constraint.outside);
    EXPECT_EQ(s.resnumbers, 2);
    EXPECT_EQ(s.chain, 'B');
    try {
        parse_pack_input("output o.pdb\nstructure w.pdb\n  numbr 3\nend structure\n");
        FAIL() << "an unknown keyword was accepted";
    } catch (const PackInputError& e) {
        EXPECT_EQ(e.line, 3);
    }
    EXPECT_THROW(parse_pack_input("output o.pdb\nstructure w.pdb\n inside box 0 0 0 1 1\nend structure\n"), PackInputError);
}

namespace {
// A straight 10-atom rod along x (13.5 Å from its first to its last atom), as a structure file.
PackStructureFile rod_file() {
    PackStructureFile f;
    f.path = "rod.xyz";
    f.pdb = false;
    for (int a = 0; a < 10; ++a) {
        f.names.push_back("C");
        f.elements.push_back("C");
        f.x.push_back(1.5 * a);
        f.y.push_back(0.0);
        f.z.push_back(0.0);
    }
    f.conect.resize(10);
    f.ter_after.resize(10);
    return f;
}

// The rods of a pack scene whose first atom is at most 4 Å high and whose last is at least 16 Å
// high, from the world coordinates (the test's own rule, not the Constraint code).
size_t rods_upright(const PackScene& pack) {
    std::vector<float> x, y, z;
    world_coordinates(pack.scene, x, y, z);
    size_t upright = 0;
    for (size_t m = 0; m < pack.scene.molecules.size(); ++m) upright += z[10 * m] <= 4.0f && z[10 * m + 9] >= 16.0f;
    return upright;
}
} // namespace

TEST(PackPlacement, MoleculesWithAtomRulesStartInPosesThatSatisfyThem) {
    // 200 rods in a 20 Å slab, their first atom below z = 4 and their last above z = 16: only
    // rods within 27 degrees of the vertical, centred near z = 10, satisfy both. Uniform random
    // orientations at the lattice points satisfy few; the placement's search nearly all.
    const PackInput input = parse_pack_input(
        "tolerance 2.0\noutput rods.xyz\nstructure rod.xyz\n  number 200\n  inside box 0. 0. 0. 80. 80. 20.\n"
        "  atoms 1\n    below plane 0. 0. 1. 4.\n  end atoms\n  atoms 10\n    over plane 0. 0. 1. 16.\n  end atoms\n"
        "end structure\n");
    const std::vector<PackStructureFile> files{rod_file()};
    const PackScene searched = build_pack_scene(input, files, 7);
    PackPlacementSettings uniform;
    uniform.orientation_draws = uniform.orientation_turns = 0;
    uniform.layers = false; // a layer would stand them upright by itself (the next tests)
    const PackScene random = build_pack_scene(input, files, 7, {}, uniform);
    const size_t with_search = rods_upright(searched), without = rods_upright(random);
    std::printf("upright rods: %zu with the search, %zu without, of 200\n", with_search, without);
    EXPECT_GE(with_search, 190u) << "of 200";
    EXPECT_LE(without, 60u) << "of 200";
    // The same seed gives the same scene.
    const PackScene again = build_pack_scene(input, files, 7);
    for (size_t m = 0; m < searched.scene.molecules.size(); ++m) {
        EXPECT_EQ(searched.scene.molecules[m].position, again.scene.molecules[m].position);
        EXPECT_EQ(searched.scene.molecules[m].orientation, again.scene.molecules[m].orientation);
    }
}

TEST(RuleAxis, HeadAndTailRulesGiveTheAxis) {
    // The rod's body (rod_file, centred): atom 0 at x = -6.75, atom 9 at x = +6.75.
    std::vector<Vec3> body;
    for (int a = 0; a < 10; ++a) body.push_back(Vec3(1.5f * float(a) - 6.75f, 0.0f, 0.0f));
    auto set_of = [](const std::string& rules) {
        const PackInput in = parse_pack_input("tolerance 2.0\noutput o.xyz\nstructure rod.xyz\n  number 1\n" + rules + "end structure\n");
        ConstraintSet set;
        for (const auto& e : in.structures[0].constraints) set.entries.push_back(e);
        return set;
    };
    Vec3 up(0.0f);
    // A vesicle's inner leaflet: the head (atom 10) inside 20, the tail (atom 1) outside 30; the
    // tail lies outward, so up points from atom 10 to atom 1.
    RuleAxis axis = find_rule_axis(set_of("  atoms 10\n    inside sphere 1. 2. 3. 20.\n  end atoms\n"
                                          "  atoms 1\n    outside sphere 1. 2. 3. 30.\n  end atoms\n"
                                          "  inside box -100. -100. -100. 100. 100. 100.\n"), body, up);
    ASSERT_EQ(axis.kind, RuleAxis::Kind::radial);
    EXPECT_NEAR(glm::distance(up, Vec3(-1, 0, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(axis.centre, Vec3(1, 2, 3)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(axis.world_up(Vec3(1, 2, 13)), Vec3(0, 0, 1)), 0.0f, 1e-6f);
    // A bilayer's lower leaflet: atom 1 below z = 4, atom 10 over z = 16, the second rule
    // written with the opposite normal (below the plane -z = -16 is over z = 16).
    axis = find_rule_axis(set_of("  atoms 1\n    below plane 0. 0. 2. 8.\n  end atoms\n"
                                 "  atoms 10\n    below plane 0. 0. -1. -16.\n  end atoms\n"), body, up);
    ASSERT_EQ(axis.kind, RuleAxis::Kind::normal);
    EXPECT_NEAR(glm::distance(up, Vec3(1, 0, 0)), 0.0f, 1e-6f);
    EXPECT_NEAR(glm::distance(axis.normal, Vec3(0, 0, 1)), 0.0f, 1e-6f);
    EXPECT_EQ(axis.world_up(Vec3(5, 5, 5)), axis.normal);
    // No axis: rules of two shapes, spheres of two centres, both groups inward, a cylinder,
    // atoms whose means nearly coincide (atoms 5 and 6 are 1.5 Å apart, 5 and 5 are 0 apart).
    for (const char* rules : {
             "  atoms 1\n    below plane 0. 0. 1. 4.\n  end atoms\n  atoms 10\n    outside sphere 0. 0. 0. 30.\n  end atoms\n",
             "  atoms 1\n    inside sphere 0. 0. 0. 20.\n  end atoms\n  atoms 10\n    outside sphere 0. 0. 1. 30.\n  end atoms\n",
             "  atoms 1\n    inside sphere 0. 0. 0. 20.\n  end atoms\n  atoms 10\n    inside sphere 0. 0. 0. 30.\n  end atoms\n",
             "  atoms 1\n    inside cylinder 0. 0. 0. 0. 0. 1. 5. 10.\n  end atoms\n  atoms 10\n    over plane 0. 0. 1. 16.\n  end atoms\n",
             "  atoms 5\n    below plane 0. 0. 1. 4.\n  end atoms\n  atoms 5\n    over plane 0. 0. 1. 16.\n  end atoms\n"})
        EXPECT_EQ(find_rule_axis(set_of(rules), body, up).kind, RuleAxis::Kind::none) << rules;
    EXPECT_EQ(find_rule_axis(set_of("  atoms 5\n    below plane 0. 0. 1. 4.\n  end atoms\n  atoms 6\n    over plane 0. 0. 1. 16.\n  end atoms\n"),
                             body, up).kind, RuleAxis::Kind::normal);
}

namespace {
// The smallest distance between two of the points (brute force), with the minimum image along x
// and y when `period` > 0.
float closest_pair(const std::vector<Vec3>& p, float period = 0.0f) {
    float best = std::numeric_limits<float>::max();
    for (size_t i = 0; i < p.size(); ++i)
        for (size_t j = i + 1; j < p.size(); ++j) {
            Vec3 d = p[i] - p[j];
            if (period > 0.0f) {
                d.x -= period * std::round(d.x / period);
                d.y -= period * std::round(d.y / period);
            }
            best = std::min(best, glm::length(d));
        }
    return best;
}
} // namespace

TEST(PackPlacement, LeafletsStartAsEvenLayersAlongTheirRules) {
    // A vesicle of rods (13.5 Å long). Outer leaflet: head (atom 10) outside 44, tail (atom 1)
    // inside 32; inner leaflet: head inside 18, tail outside 30. The tail rules overlap in the
    // band 30-32 Å.
    const PackInput input = parse_pack_input(
        "tolerance 2.0\noutput v.xyz\n"
        "structure rod.xyz\n  number 300\n  atoms 10\n    outside sphere 0. 0. 0. 44.\n  end atoms\n"
        "  atoms 1\n    inside sphere 0. 0. 0. 32.\n  end atoms\nend structure\n"
        "structure rod.xyz\n  number 120\n  atoms 10\n    inside sphere 0. 0. 0. 18.\n  end atoms\n"
        "  atoms 1\n    outside sphere 0. 0. 0. 30.\n  end atoms\nend structure\n");
    const std::vector<PackStructureFile> files{rod_file(), rod_file()};
    PackPlacementSettings lattice;
    lattice.layers = false;
    for (const bool layers : {true, false}) {
        const PackScene pack = build_pack_scene(input, files, 3, {}, layers ? PackPlacementSettings{} : lattice);
        std::vector<float> x, y, z;
        world_coordinates(pack.scene, x, y, z);
        std::vector<Vec3> outer_centres;
        size_t satisfied = 0, radial = 0;
        float lowest_outer_tail = 1e9f, highest_inner_tail = 0.0f;
        for (size_t m = 0; m < 420; ++m) {
            const Vec3 tail(x[10 * m], y[10 * m], z[10 * m]), head(x[10 * m + 9], y[10 * m + 9], z[10 * m + 9]);
            const Vec3 centre = 0.5f * (tail + head);
            const bool outer = m < 300;
            // The rules, by the test's own reading; the axis from the inner atom to the outer one.
            satisfied += outer ? glm::length(head) >= 44.0f && glm::length(tail) <= 32.0f
                               : glm::length(head) <= 18.0f && glm::length(tail) >= 30.0f;
            const Vec3 axis = glm::normalize(outer ? head - tail : tail - head);
            radial += glm::dot(axis, glm::normalize(centre)) > std::cos(glm::radians(1.0f));
            if (outer) {
                outer_centres.push_back(glm::normalize(centre) * 38.0f);
                lowest_outer_tail = std::min(lowest_outer_tail, glm::length(tail));
            } else {
                highest_inner_tail = std::max(highest_inner_tail, glm::length(tail));
            }
        }
        // The outer leaflet's 300 centres on a sphere of 38 Å: 60.5 Å^2 each, a hexagonal
        // spacing of 8.4 Å.
        const float closest = closest_pair(outer_centres);
        std::printf("layers %d: %zu of 420 satisfy their rules, %zu radial within 1 degree, closest outer centres %.2f Å, "
                    "outer tails from %.2f Å, inner tails up to %.2f Å\n",
                    int(layers), satisfied, radial, closest, lowest_outer_tail, highest_inner_tail);
        if (layers) {
            EXPECT_EQ(satisfied, 420u);
            EXPECT_EQ(radial, 420u);
            EXPECT_GT(closest, 0.75f * 8.4f);
            // The leaflets start apart: each at the end of its span away from the other, so the
            // tails meet in the band instead of interleaving.
            EXPECT_GT(lowest_outer_tail, highest_inner_tail);
            EXPECT_GT(lowest_outer_tail, 31.0f);
            EXPECT_LT(highest_inner_tail, 31.0f);
        } else {
            EXPECT_LT(radial, 420u);
            EXPECT_LT(closest, 0.5f * 8.4f); // the cubic lattice cut by a thin shell
        }
    }
}

TEST(PackPlacement, ABilayerLeafletStartsAsAHexagonalLatticeAcrossThePeriodicBox) {
    // 150 rods in a periodic 90 x 90 Å box (54 Å^2 each: a hexagonal spacing of 7.9 Å), atom 1
    // below z = 4 and atom 10 over z = 16.
    const PackInput input = parse_pack_input(
        "tolerance 2.0\noutput b.xyz\npbc 0. 0. -20. 90. 90. 40.\nstructure rod.xyz\n  number 150\n"
        "  atoms 1\n    below plane 0. 0. 1. 4.\n  end atoms\n  atoms 10\n    over plane 0. 0. 1. 16.\n  end atoms\n"
        "end structure\n");
    const PackScene pack = build_pack_scene(input, {rod_file()}, 5);
    std::vector<float> x, y, z;
    world_coordinates(pack.scene, x, y, z);
    std::vector<Vec3> centres;
    for (size_t m = 0; m < 150; ++m) {
        EXPECT_LE(z[10 * m], 4.0f);
        EXPECT_GE(z[10 * m + 9], 16.0f);
        EXPECT_NEAR(x[10 * m + 9] - x[10 * m], 0.0f, 1e-3f); // upright
        EXPECT_NEAR(y[10 * m + 9] - y[10 * m], 0.0f, 1e-3f);
        centres.push_back(Vec3(0.5f * (x[10 * m] + x[10 * m + 9]), 0.5f * (y[10 * m] + y[10 * m + 9]), 0.0f));
    }
    // Across the box's faces too (the minimum image): no seam.
    const float closest = closest_pair(centres, 90.0f);
    std::printf("closest rods %.2f Å (hexagonal spacing 7.9 Å)\n", closest);
    EXPECT_GT(closest, 0.8f * 7.9f);
}

// ---- constrain_rotation: Packmol's free-molecule Euler angles and bounds on them ----

namespace {
// eulerrmat's matrix composed by hand: R = Rz(-gama) Rx(-teta) Rz(-beta) (z-x-z, checked
// against polartocart.f90's columns written out).
Quat eulerrmat_by_hand(double beta, double gama, double teta) {
    return glm::angleAxis(float(-gama), Vec3(0, 0, 1)) * glm::angleAxis(float(-teta), Vec3(1, 0, 0)) *
           glm::angleAxis(float(-beta), Vec3(0, 0, 1));
}
float rotation_gap(Quat a, Quat b) { // largest difference of the rotated axes
    float g = 0;
    for (Vec3 e : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}) g = std::max(g, glm::length(a * e - b * e));
    return g;
}
OrientationBounds bounds_of(std::initializer_list<std::tuple<int, double, double>> axes) { // degrees
    OrientationBounds b;
    for (auto [k, c, w] : axes) {
        b.bounded[k] = true;
        b.centre[k] = c * pi / 180;
        b.half_width[k] = w * pi / 180;
    }
    return b;
}
} // namespace

TEST(OrientationBounds, EulerRotationIsPackmolsZXZComposition) {
    Random rng(5);
    for (int i = 0; i < 200; ++i) {
        const double b = 7 * rng.uniform() - 3.5, g = 7 * rng.uniform() - 3.5, t = 7 * rng.uniform() - 3.5;
        EXPECT_LT(rotation_gap(euler_rotation({b, g, t}), eulerrmat_by_hand(b, g, t)), 2e-6f);
        // The matrix's third column is (sin g sin t, cos g sin t, cos t) (polartocart.f90's v3).
        const Vec3 v3 = euler_rotation({b, g, t}) * Vec3(0, 0, 1);
        EXPECT_NEAR(v3.x, std::sin(g) * std::sin(t), 2e-6);
        EXPECT_NEAR(v3.y, std::cos(g) * std::sin(t), 2e-6);
        EXPECT_NEAR(v3.z, std::cos(t), 2e-6);
    }
}

TEST(OrientationBounds, AnglesOfARotationGiveItBackAndInsideIsKept) {
    Random rng(6);
    const OrientationBounds none;
    const OrientationBounds b = bounds_of({{0, 90, 25}, {1, 30, 20}, {2, -40, 15}});
    for (int i = 0; i < 500; ++i) {
        // Any rotation: its angles rebuild it.
        const Quat q = euler_rotation({7 * rng.uniform(), 7 * rng.uniform(), 7 * rng.uniform()});
        const EulerAngles a = euler_angles(q, none);
        EXPECT_LT(rotation_gap(euler_rotation(a), q), 4e-6f);
        EXPECT_GE(a.teta, 0.0);
        // A rotation drawn inside the bounds is inside (excess ~0) and projection keeps it as is.
        const Quat inside = random_bounded_orientation(b, rng.uniform(), rng.uniform(), rng.uniform());
        double excess = 1;
        euler_angles(inside, b, &excess);
        EXPECT_LT(excess, orientation_bounds_slack);
        const Quat kept = project_orientation(inside, b);
        EXPECT_EQ(kept.w, inside.w);
        EXPECT_EQ(kept.x, inside.x);
        // The other triple of the same rotation (beta + pi, gama + pi, -teta) counts too: a
        // rotation written with teta in [-115, -65] degrees is inside x 90 +- 25 only that way.
        const EulerAngles ia = euler_angles(inside, b);
        const Quat same = euler_rotation({ia.beta + pi, ia.gama + pi, -ia.teta});
        euler_angles(same, b, &excess);
        EXPECT_LT(excess, 1e-5);
        // Projection of any rotation lands inside the bounds.
        const Quat projected = project_orientation(q, b);
        euler_angles(projected, b, &excess);
        EXPECT_LT(excess, 1e-5) << i;
    }
}

TEST(OrientationBounds, ProjectionClampsTheAngleOutside) {
    // teta = 100 degrees, bounds x 0 +- 30, beta and gama free: the projection turns teta to 30
    // degrees and leaves the rest, so the body z axis ends 30 degrees from world z.
    const OrientationBounds b = bounds_of({{0, 0, 30}});
    const Quat q = euler_rotation({0.4, 1.2, 100 * pi / 180});
    const Quat p = project_orientation(q, b);
    const Vec3 z = p * Vec3(0, 0, 1);
    EXPECT_NEAR(std::acos(z.z) * 180 / pi, 30.0, 1e-3);
    // gama (the azimuth of body z) is kept.
    EXPECT_NEAR(std::atan2(z.x, z.y), 1.2, 1e-5);
    // At teta = 0 only beta + gama is defined: bounds on both are met by splitting it.
    const OrientationBounds both = bounds_of({{1, 50, 10}, {2, 50, 10}});
    double excess = 1;
    euler_angles(euler_rotation({1.0, 0.0, 0.0}), both, &excess); // beta + gama = 57 degrees: not reachable
    EXPECT_GT(excess, 0.1);
    euler_angles(euler_rotation({0.0, 100 * pi / 180, 0.0}), both, &excess); // 100 = 50 + 50
    EXPECT_LT(excess, 1e-5);
}
