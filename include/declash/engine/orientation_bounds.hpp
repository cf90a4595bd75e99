// Bounds on a molecule's orientation, per rotation axis, in the Euler angles Packmol gives its
// free molecules (its eulerrmat, src/polartocart.f90; the `constrain_rotation` keyword):
//
//   R(beta, gama, teta), columns v1, v2, v3 (world = position + R * body):
//     v1 = (-sb sg ct + cb cg, -sb cg ct - cb sg,  sb st)
//     v2 = ( cb sg ct + sb cg,  cb cg ct - sb sg, -cb st)
//     v3 = ( sg st,             cg st,             ct   )
//   beta is the rotation about y, gama about z, teta about x.
//
// A rotation has two angle triples (beta, gama, teta) and (beta + pi, gama + pi, -teta), each up
// to whole turns; it is within the bounds when one of them (shifted by whole turns) has every
// bounded angle in [centre - half_width, centre + half_width]. The solver keeps bounded types
// there: after each step and for each pose trial it projects the orientation back
// (project_orientation), and random poses draw their angles inside the bounds.
#pragma once

#include <glm/gtc/quaternion.hpp>

namespace declash {

// Packmol's free-molecule Euler angles, radians.
struct EulerAngles {
    double beta = 0.0; // about y
    double gama = 0.0; // about z
    double teta = 0.0; // about x
};

struct OrientationBounds {
    // Indexed by axis x, y, z (teta, beta, gama). Radians.
    bool bounded[3] = {false, false, false};
    double centre[3] = {0.0, 0.0, 0.0};
    double half_width[3] = {0.0, 0.0, 0.0}; // >= 0
    bool any() const { return bounded[0] || bounded[1] || bounded[2]; }
};

// eulerrmat's rotation (body -> world), as a unit quaternion.
glm::quat euler_rotation(const EulerAngles& angles);

// The angles of rotation q, of its two triples (and their whole-turn shifts) the one nearest to
// the bounds; `excess` (if given) is the largest distance (radians) of a bounded angle outside
// its interval (0 when q is within the bounds). Without bounds: the triple with teta in [0, pi].
EulerAngles euler_angles(const glm::quat& q, const OrientationBounds& bounds, double* excess = nullptr);

// How far (radians) a bounded angle of a rotation may lie outside its interval and still count
// as inside (float quaternions carry about 1e-7 of rounding).
constexpr double orientation_bounds_slack = 1e-6;

// The angles with each bounded one clamped into its interval, as they are (no whole turns):
// what Packmol's optimiser does to a starting point's angles (its variables' bounds).
EulerAngles clamp_to_bounds(const EulerAngles& angles, const OrientationBounds& bounds);

// q when it is within the bounds (up to the slack); else the rotation whose nearest angle
// triple has its bounded angles clamped into their intervals.
glm::quat project_orientation(const glm::quat& q, const OrientationBounds& bounds);

// A random orientation from three uniform numbers in [0, 1): each bounded angle uniform in its
// interval, each free one uniform in [0, 2 pi) (as Packmol draws its initial angles).
glm::quat random_bounded_orientation(const OrientationBounds& bounds, double u_beta, double u_gama,
                                     double u_teta);

} // namespace declash
