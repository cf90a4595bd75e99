// Packmol's free-molecule Euler angles and bounds on them (see engine/orientation_bounds.hpp).
#include "declash/engine/orientation_bounds.hpp"

#include <algorithm>
#include <cmath>

#include <glm/mat3x3.hpp>

namespace declash {

namespace {

constexpr double half_turn = 3.14159265358979323846;
constexpr double two_pi = 2.0 * half_turn;

// The angle of axis k (x, y, z) of a triple.
double& angle_of(EulerAngles& a, int axis) { return axis == 0 ? a.teta : axis == 1 ? a.beta : a.gama; }

// Shifts each bounded angle by whole turns to the nearest point of its interval's centre and
// returns the largest distance of a bounded angle outside its interval.
double wrap_and_measure(EulerAngles& a, const OrientationBounds& b) {
    double excess = 0.0;
    for (int k = 0; k < 3; ++k) {
        if (!b.bounded[k]) continue;
        double& v = angle_of(a, k);
        v = b.centre[k] + std::remainder(v - b.centre[k], two_pi);
        excess = std::max(excess, std::abs(v - b.centre[k]) - b.half_width[k]);
    }
    return std::max(excess, 0.0);
}

double clamp_to(double v, const OrientationBounds& b, int k) {
    return std::clamp(v, b.centre[k] - b.half_width[k], b.centre[k] + b.half_width[k]);
}

} // namespace

glm::quat euler_rotation(const EulerAngles& e) {
    const double cb = std::cos(e.beta), sb = std::sin(e.beta), cg = std::cos(e.gama), sg = std::sin(e.gama),
                 ct = std::cos(e.teta), st = std::sin(e.teta);
    const glm::dmat3 m(glm::dvec3(-sb * sg * ct + cb * cg, -sb * cg * ct - cb * sg, sb * st),
                       glm::dvec3(cb * sg * ct + sb * cg, cb * cg * ct - sb * sg, -cb * st),
                       glm::dvec3(sg * st, cg * st, ct));
    return glm::quat(glm::normalize(glm::quat_cast(m)));
}

EulerAngles euler_angles(const glm::quat& q, const OrientationBounds& b, double* excess) {
    const glm::dmat3 m = glm::mat3_cast(glm::dquat(q.w, q.x, q.y, q.z));
    // m[column][row]: v3 = m[2] = (sg st, cg st, ct); row 3 = (sb st, -cb st, ct).
    const double ct = std::clamp(m[2][2], -1.0, 1.0);
    const double st = std::sqrt(m[2][0] * m[2][0] + m[2][1] * m[2][1]);
    EulerAngles best;
    double best_excess = 0.0;
    if (st > 1e-9) {
        EulerAngles first;
        first.teta = std::atan2(st, ct);
        first.gama = std::atan2(m[2][0], m[2][1]);
        first.beta = std::atan2(m[0][2], -m[1][2]);
        EulerAngles second{first.beta + half_turn, first.gama + half_turn, -first.teta};
        const double e1 = wrap_and_measure(first, b), e2 = wrap_and_measure(second, b);
        best = e2 < e1 ? second : first;
        best_excess = std::min(e1, e2);
    } else {
        // teta = 0 (v1 = (cos(beta + gama), -sin(beta + gama), 0)) or pi (v1 = (cos(beta - gama),
        // sin(beta - gama), 0)): only the sum or the difference is known; split it so that the
        // bounded angles fit where they can.
        const bool up = ct > 0;
        best.teta = up ? 0.0 : half_turn;
        const double phi = up ? std::atan2(-m[0][1], m[0][0]) : std::atan2(m[0][1], m[0][0]);
        auto gama_from = [&](double beta) { return up ? phi - beta : beta - phi; };
        auto beta_from = [&](double gama) { return up ? phi - gama : phi + gama; };
        if (b.bounded[2]) {
            best.gama = b.centre[2];
            best.beta = beta_from(best.gama);
            if (b.bounded[1]) {
                wrap_and_measure(best, b);
                best.beta = clamp_to(best.beta, b, 1);
                best.gama = gama_from(best.beta);
            }
        } else {
            best.beta = b.bounded[1] ? b.centre[1] : 0.0;
            best.gama = gama_from(best.beta);
        }
        best_excess = wrap_and_measure(best, b);
    }
    if (excess) *excess = best_excess;
    return best;
}

EulerAngles clamp_to_bounds(const EulerAngles& angles, const OrientationBounds& b) {
    EulerAngles a = angles;
    for (int k = 0; k < 3; ++k)
        if (b.bounded[k]) angle_of(a, k) = clamp_to(angle_of(a, k), b, k);
    return a;
}

glm::quat project_orientation(const glm::quat& q, const OrientationBounds& b) {
    if (!b.any()) return q;
    double excess = 0.0;
    const EulerAngles a = euler_angles(q, b, &excess);
    if (excess <= orientation_bounds_slack) return q;
    return euler_rotation(clamp_to_bounds(a, b));
}

glm::quat random_bounded_orientation(const OrientationBounds& b, double u_beta, double u_gama,
                                     double u_teta) {
    auto draw = [&](int k, double u) {
        return b.bounded[k] ? b.centre[k] - b.half_width[k] + 2.0 * u * b.half_width[k] : two_pi * u;
    };
    return euler_rotation({draw(1, u_beta), draw(2, u_gama), draw(0, u_teta)});
}

} // namespace declash
