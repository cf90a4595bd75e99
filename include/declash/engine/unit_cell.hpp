// Non-orthogonal periodic cells: building a PeriodicBox from a b c alpha beta gamma (or from
// GROMACS's rhombic dodecahedron and truncated octahedron), its measures (perpendicular widths,
// volume, the parameters back), fractional coordinates and the double-precision minimum image
// that the brute-force passes and the checkers use. The convention is GROMACS's: a along x, b in
// the xy plane, the vectors reduced so that |b_x|, |c_x| <= a_x / 2 and |c_y| <= b_y / 2 (the same
// lattice; the grid needs the reduced form to bound the images it must add).
#pragma once

#include "declash/engine/scene.hpp"

namespace declash {

// a, b, c (Å) and alpha (b, c), beta (a, c), gamma (a, b) in degrees; the cell's origin is `lo`.
// Throws std::invalid_argument with a message naming the fault: a length that is not a positive
// finite number, an angle outside (0, 180), or angles that no cell has (the volume factor
// 1 - cos²α - cos²β - cos²γ + 2 cosα cosβ cosγ not positive).
PeriodicBox triclinic_cell(const double lo[3], double a, double b, double c, double alpha,
                           double beta, double gamma);
// The cell whose rows are h (lower-triangular: h[0][1] = h[0][2] = h[1][2] = 0), reduced.
PeriodicBox cell_from_vectors(const double lo[3], const double h[3][3]);
// GROMACS's rhombic dodecahedron (xy-square) and truncated octahedron with image distance d (Å):
// volumes sqrt(2)/2 d³ and 4 sqrt(3)/9 d³ (0.7071 and 0.7698 of the cube d³).
PeriodicBox dodecahedron_cell(const double lo[3], double d);
PeriodicBox octahedron_cell(const double lo[3], double d);

// The cell's lattice rows (orthorhombic boxes: the diagonal of their edges).
void cell_vectors(const PeriodicBox& box, double h[3][3]);
// a, b, c (Å), alpha, beta, gamma (degrees) of the box (orthorhombic: the edges and 90s).
struct CellParameters {
    double a = 0, b = 0, c = 0, alpha = 90, beta = 90, gamma = 90;
};
CellParameters cell_parameters(const PeriodicBox& box);
// The distances between opposite faces (Å): the smallest is the largest diameter of a sphere
// that no two images of a point can both be inside.
double cell_min_width(const PeriodicBox& box);
double cell_volume(const PeriodicBox& box);
// Fractional coordinates of p (Å) relative to the cell's origin.
void to_fractional(const PeriodicBox& box, const double p[3], double s[3]);
// Replaces d (Å, a difference of two points) by its shortest image d - h^T n, n integer, and
// returns n. Exact for any |d_min| < half the smallest width: rounding the fractional
// coordinates leaves them in [-1/2, 1/2], the shortest image's are in (-1/2, 1/2), so it is among
// the 27 neighbours of the rounded one, which are all tried.
void minimum_image(const PeriodicBox& box, double d[3], int n[3]);

} // namespace declash
