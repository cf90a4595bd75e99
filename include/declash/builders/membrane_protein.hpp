// Membrane proteins as `declash bilayer --protein` and `declash vesicle --protein` take them
// (src/builders/membrane_protein.cpp): the FILE[@X,Y[,Z]][:COUNT] spec, the PDB file in the
// OPM/PPM convention (z along the membrane normal, the file's z = 0 at the mid-plane), and the
// footprint rule that decides which lipids a protein displaces: its atoms in each leaflet's slab
// painted as discs of footprint_radius on a 1 Å raster of the membrane plane, the holes they
// enclose filled; a lipid whose centroid falls in the footprint grown by half a lipid's width
// goes. The bilayer's plane is the box's x-y plane (periodic); a vesicle's is the tangent plane
// of the mid-plane sphere at a copy's centre (the raster a box around the protein).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "declash/io/pack_input.hpp"

namespace declash {

// One --protein FILE[@X,Y[,Z]][:COUNT].
struct MembraneProtein {
    std::string path;
    bool positioned = false; // @X,Y given: the protein's centroid goes to x, y of the box
    double x = 0, y = 0;     // Å, box coordinates (the box spans [0, Lx] x [0, Ly])
    double z = 0;            // Å, added to the file's z (its z = 0 is the mid-plane)
    uint32_t count = 1;      // copies (without a position: spread over the membrane)
};
constexpr uint32_t max_protein_copies = 10000; // per --protein: more is refused as a typo

// Parses FILE[@X,Y[,Z]][:COUNT] (COUNT 1 to max_protein_copies). Throws std::invalid_argument
// naming the item.
MembraneProtein parse_membrane_protein(const std::string& spec);

// A protein's file as read for a membrane: the PDB's atoms, their centroid and the largest
// distance of an atom from the centroid's z axis (Å).
struct MembraneProteinFile {
    PackStructureFile file;
    glm::dvec3 centroid{0.0};
    double lateral_radius = 0;
};
// Reads the PDB (the path checked first). Throws std::runtime_error naming the file: an mmCIF
// (not read yet), a missing, empty or malformed file.
MembraneProteinFile read_membrane_protein(const std::string& path);

// A 1 Å raster of a plane (periodic over its lx x ly).
struct Footprint {
    int nx = 0, ny = 0;
    double hx = 1, hy = 1;
    std::vector<uint8_t> cell; // 1 = protein
    Footprint(double lx, double ly);
    int wrap(int i, int n) const { return ((i % n) + n) % n; }
    uint8_t& at(int i, int j) { return cell[size_t(wrap(j, ny)) * nx + size_t(wrap(i, nx))]; }
    uint8_t at(int i, int j) const { return cell[size_t(wrap(j, ny)) * nx + size_t(wrap(i, nx))]; }
    void paint_disc(double x, double y, double r);
    // Cells not reachable from the largest empty region (holes the protein encloses) become
    // protein too.
    void fill_enclosed();
    double area() const;
    bool covers(double x, double y) const { return at(int(std::floor(x / hx)), int(std::floor(y / hy))) != 0; }
    // This raster grown by r (cells within r of a protein cell).
    Footprint grown(double r) const;
};

// The radius of the discs a protein's atoms paint into its footprint: half the tolerance plus
// 1 Å (a lipid atom's own share of the gap between them).
inline double footprint_radius(double tolerance) { return tolerance / 2 + 1.0; }

// Paints a protein's atoms, their centroid's x, y moved to (x, y) and z moved by dz, as discs of
// radius r: those with z in [0, upper_top] into `upper`, those with z in [-lower_bottom, 0] into
// `lower`; then fills the holes of each.
void paint_protein_footprints(const PackStructureFile& f, const glm::dvec3& centroid, double x, double y, double dz,
                              double upper_top, double lower_bottom, double r, Footprint& upper, Footprint& lower);

} // namespace declash
