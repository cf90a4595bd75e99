// Non-orthogonal periodic cells (unit_cell.hpp). Everything here is double precision and off
// the hot path: the grid (cell_grid.cpp) and the contact passes use the cell's rows directly.
#include "declash/engine/unit_cell.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace declash {

namespace {
constexpr double degree = pi / 180.0;

double dot(const double* u, const double* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }
void cross(const double* u, const double* v, double* out) {
    out[0] = u[1] * v[2] - u[2] * v[1];
    out[1] = u[2] * v[0] - u[0] * v[2];
    out[2] = u[0] * v[1] - u[1] * v[0];
}
} // namespace

PeriodicBox cell_from_vectors(const double lo[3], const double h_in[3][3]) {
    double h[3][3];
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) h[i][k] = h_in[i][k];
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(h[i][k]) || !std::isfinite(lo[k]))
                throw std::invalid_argument("the periodic cell has a non-finite vector or origin");
    if (h[0][1] != 0.0 || h[0][2] != 0.0 || h[1][2] != 0.0)
        throw std::invalid_argument("the periodic cell's vectors must be lower-triangular (a along x, b in the xy plane)");
    if (!(h[0][0] > 0.0 && h[1][1] > 0.0 && h[2][2] > 0.0))
        throw std::invalid_argument("the periodic cell must be right-handed with a positive volume (a_x, b_y, c_z > 0)");
    // Reduction (the same lattice): c against b, then c and b against a, only where a component
    // exceeds half the edge by more than rounding (a cell already reduced, such as the
    // dodecahedron with c_y = b_y / 2, also from the angles 60 60 90, is kept as given).
    auto steps = [](double v, double edge) {
        return std::abs(v) > 0.5 * edge * (1.0 + 1e-9) ? std::round(v / edge) : 0.0;
    };
    const double kc = steps(h[2][1], h[1][1]);
    for (int k = 0; k < 3; ++k) h[2][k] -= kc * h[1][k];
    const double kca = steps(h[2][0], h[0][0]);
    h[2][0] -= kca * h[0][0];
    const double kb = steps(h[1][0], h[0][0]);
    h[1][0] -= kb * h[0][0];
    PeriodicBox box;
    box.triclinic = true;
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) box.h[i][k] = h[i][k];
    box.lo = Vec3(float(lo[0]), float(lo[1]), float(lo[2]));
    box.hi = Vec3(float(lo[0] + h[0][0]), float(lo[1] + h[1][1]), float(lo[2] + h[2][2]));
    return box;
}

PeriodicBox triclinic_cell(const double lo[3], double a, double b, double c, double alpha,
                           double beta, double gamma) {
    const double len[3] = {a, b, c}, ang[3] = {alpha, beta, gamma};
    static const char* len_name[3] = {"a", "b", "c"};
    static const char* ang_name[3] = {"alpha", "beta", "gamma"};
    for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(len[k]) || !(len[k] > 0.0))
            throw std::invalid_argument(fmt::format("the cell length {} ({}) must be a positive number of Å", len_name[k], len[k]));
        if (!std::isfinite(ang[k]) || !(ang[k] > 0.0 && ang[k] < 180.0))
            throw std::invalid_argument(fmt::format("the cell angle {} ({}) must be between 0 and 180 degrees", ang_name[k], ang[k]));
    }
    const double ca = std::cos(alpha * degree), cb = std::cos(beta * degree);
    const double cg = std::cos(gamma * degree), sg = std::sin(gamma * degree);
    const double factor = 1.0 - ca * ca - cb * cb - cg * cg + 2.0 * ca * cb * cg;
    if (!(factor > 1e-9))
        throw std::invalid_argument(fmt::format(
            "no cell has the angles alpha {} beta {} gamma {} (each must be less than the sum of the other two, and the three less than 360)",
            alpha, beta, gamma));
    double h[3][3] = {{a, 0, 0}, {b * cg, b * sg, 0}, {c * cb, c * (ca - cb * cg) / sg, 0}};
    h[2][2] = c * std::sqrt(factor) / sg;
    // Exact right angles stay exactly orthogonal (cos(90°) is not 0 in double).
    if (gamma == 90.0) h[1][0] = 0.0, h[1][1] = b;
    if (beta == 90.0) h[2][0] = 0.0;
    if (alpha == 90.0 && (beta == 90.0 || gamma == 90.0)) h[2][1] = 0.0;
    return cell_from_vectors(lo, h);
}

PeriodicBox dodecahedron_cell(const double lo[3], double d) {
    if (!std::isfinite(d) || !(d > 0.0))
        throw std::invalid_argument(fmt::format("the dodecahedron's image distance ({}) must be a positive number of Å", d));
    const double h[3][3] = {{d, 0, 0}, {0, d, 0}, {0.5 * d, 0.5 * d, 0.5 * std::sqrt(2.0) * d}};
    return cell_from_vectors(lo, h);
}

PeriodicBox octahedron_cell(const double lo[3], double d) {
    if (!std::isfinite(d) || !(d > 0.0))
        throw std::invalid_argument(fmt::format("the octahedron's image distance ({}) must be a positive number of Å", d));
    const double h[3][3] = {{d, 0, 0},
                            {d / 3.0, 2.0 * std::sqrt(2.0) * d / 3.0, 0},
                            {-d / 3.0, std::sqrt(2.0) * d / 3.0, std::sqrt(6.0) * d / 3.0}};
    return cell_from_vectors(lo, h);
}

void cell_vectors(const PeriodicBox& box, double h[3][3]) {
    if (box.triclinic) {
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) h[i][k] = box.h[i][k];
        return;
    }
    const Vec3 l = box.length();
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) h[i][k] = i == k ? double(l[k]) : 0.0;
}

CellParameters cell_parameters(const PeriodicBox& box) {
    CellParameters p;
    if (!box.triclinic) {
        const Vec3 l = box.length();
        p.a = l.x; p.b = l.y; p.c = l.z;
        return p;
    }
    const double* a = box.h[0];
    const double* b = box.h[1];
    const double* c = box.h[2];
    p.a = std::sqrt(dot(a, a)); p.b = std::sqrt(dot(b, b)); p.c = std::sqrt(dot(c, c));
    p.alpha = std::acos(dot(b, c) / (p.b * p.c)) / degree;
    p.beta = std::acos(dot(a, c) / (p.a * p.c)) / degree;
    p.gamma = std::acos(dot(a, b) / (p.a * p.b)) / degree;
    return p;
}

double cell_volume(const PeriodicBox& box) {
    double h[3][3];
    cell_vectors(box, h);
    return h[0][0] * h[1][1] * h[2][2];
}

double cell_min_width(const PeriodicBox& box) {
    double h[3][3];
    cell_vectors(box, h);
    const double v = cell_volume(box);
    double w = 1e300, x[3];
    for (int k = 0; k < 3; ++k) {
        cross(h[(k + 1) % 3], h[(k + 2) % 3], x);
        w = std::min(w, v / std::sqrt(dot(x, x)));
    }
    return w;
}

void to_fractional(const PeriodicBox& box, const double p[3], double s[3]) {
    double h[3][3];
    cell_vectors(box, h);
    const double d[3] = {p[0] - box.lo.x, p[1] - box.lo.y, p[2] - box.lo.z};
    s[2] = d[2] / h[2][2];
    s[1] = (d[1] - s[2] * h[2][1]) / h[1][1];
    s[0] = (d[0] - s[1] * h[1][0] - s[2] * h[2][0]) / h[0][0];
}

void minimum_image(const PeriodicBox& box, double d[3], int n[3]) {
    double h[3][3];
    cell_vectors(box, h);
    double s[3];
    s[2] = d[2] / h[2][2];
    s[1] = (d[1] - s[2] * h[2][1]) / h[1][1];
    s[0] = (d[0] - s[1] * h[1][0] - s[2] * h[2][0]) / h[0][0];
    int r[3];
    for (int k = 0; k < 3; ++k) r[k] = std::isfinite(s[k]) ? int(std::round(s[k])) : 0;
    double best[3] = {d[0], d[1], d[2]}, best2 = 1e300;
    int best_n[3] = {0, 0, 0};
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
            for (int k = -1; k <= 1; ++k) {
                const int m[3] = {r[0] + i, r[1] + j, r[2] + k};
                double e[3];
                for (int a = 0; a < 3; ++a) e[a] = d[a] - (m[0] * h[0][a] + m[1] * h[1][a] + m[2] * h[2][a]);
                const double e2 = dot(e, e);
                if (e2 < best2) {
                    best2 = e2;
                    for (int a = 0; a < 3; ++a) best[a] = e[a], best_n[a] = m[a];
                }
            }
    for (int a = 0; a < 3; ++a) d[a] = best[a], n[a] = best_n[a];
}

} // namespace declash
