// Planar periodic bilayers as generated Packmol-style inputs (see bilayer.hpp).
//
// Order of work: lipid species, water and protein files are read; the box is the one asked for
// (--size, or the lipid counts at the area per lipid); each protein's footprint in each
// leaflet (a 1 Å raster) is taken out of the leaflet's area; lipids are tiled from their patch
// (each as it sat there; cut at the box's edges where the box is not whole tiles, see
// cut_leaflets) or laid on a staggered lattice (a random conformer of its species and a
// random spin about the normal), outside the grown footprints; the solute volume that
// reaches into the water slabs is subtracted before the waters are counted; then the input is
// assembled (one structure per conformer and leaflet, water and ion slabs, proteins) and
// build_pack_scene places water and ions on its lattice while the lipids take the poses laid out
// here. Everything is driven by one seeded Random.
#include <algorithm>
#include <cmath>
#include <map>
#include <fstream>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "declash/builders/bilayer.hpp"
#include "declash/builders/lipid_mix.hpp"
#include "declash/builders/membrane_protein.hpp"
#include "declash/engine/elements.hpp"
#include "declash/engine/neighbours.hpp"
#include "declash/engine/random.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/builders/vesicle.hpp"
#include "declash/builders/water_box.hpp"

namespace declash {

namespace {

std::string trim(const std::string& s) {
    const size_t b = s.find_first_not_of(' '), e = s.find_last_not_of(' ');
    return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}


// A one-atom ion as a structure file (CHARMM36's residue and atom names, which OpenMM's
// charmm36/water.xml matches).
PackStructureFile ion_file(const std::string& name, const std::string& element) {
    PackStructureFile f;
    f.path = "<" + name + ">";
    f.pdb = true;
    f.residue_name = name;
    std::string line = fmt::format("HETATM    1 {:<4} {:<3} I   1       0.000   0.000   0.000  1.00  0.00          {:>2}", name, name, element);
    line.resize(80, ' ');
    f.records.push_back(line);
    f.elements.push_back(element);
    f.names.push_back(name);
    f.x.push_back(0);
    f.y.push_back(0);
    f.z.push_back(0);
    f.conect.emplace_back();
    f.ter_after.push_back("");
    return f;
}

// One lipid conformer as the bilayer uses it.
struct Conformer {
    PackStructureFile file;
    Vec3 up{0, 0, 1};              // body frame (file coordinates about the centroid), unit
    Vec3 centroid{0.0f};           // file frame
    uint32_t head = 0;             // atom index
    uint32_t tail[2] = {0, 0};     // the chain-end carbons (C2n, C3n); the head when absent
    float head_height = 0;         // Å, deepest atom to the head atom along up
    float tail_depth = 0;          // Å, head atom to the tail point (mid-point of the terminal
                                   // carbons C2n, C3n; else the deepest atom) along up
    // From a bilayer patch (its file's z the normal): `up` is the file's +z or -z (toward the
    // head side) and the conformer keeps the orientation and the height it had in the patch.
    bool patch = false;
    float height = 0;              // patch: Å, centroid above the patch's mid-plane, head side up
    float head_above = 0;          // patch: Å, head atom above the mid-plane, head side up
};

struct LeafletSpecies {
    std::string label;
    double period[2] = {0, 0}; // Å, a patch's periodic cell in x and y (its CRYST1), else 0
    double fraction = 1;
    double charge = 0; // e per lipid
    std::vector<Conformer> conformers;
};

// A conformer's centroid, head atom, head height and tail point from its file and `up`; false
// when it has no atom named `head`.
bool measure_conformer(Conformer& c, const std::string& head) {
    const PackStructureFile& r = c.file;
    glm::dvec3 centroid(0.0);
    for (size_t a = 0; a < r.x.size(); ++a) centroid += glm::dvec3(r.x[a], r.y[a], r.z[a]);
    centroid /= double(r.x.size());
    c.centroid = Vec3(centroid);
    bool found = false;
    for (size_t a = 0; a < r.names.size(); ++a)
        if (trim(r.names[a]) == head) { c.head = uint32_t(a); found = true; break; }
    if (!found) return false;
    const Vec3 h = Vec3(glm::dvec3(r.x[c.head], r.y[c.head], r.z[c.head]) - centroid);
    c.head_height = 0;
    for (size_t a = 0; a < r.x.size(); ++a) {
        const Vec3 p = Vec3(glm::dvec3(r.x[a], r.y[a], r.z[a]) - centroid);
        c.head_height = std::max(c.head_height, glm::dot(h - p, c.up));
    }
    int best[2] = {-1, -1};
    size_t at[2] = {0, 0};
    for (size_t a = 0; a < r.names.size(); ++a)
        for (int k = 0; k < 2; ++k)
            if (int n = tail_carbon_index(trim(r.names[a]), k == 0 ? '2' : '3'); n > best[k]) { best[k] = n; at[k] = a; }
    c.tail_depth = c.head_height;
    c.tail[0] = c.tail[1] = c.head;
    if (best[0] >= 0 && best[1] >= 0) {
        c.tail[0] = uint32_t(at[0]);
        c.tail[1] = uint32_t(at[1]);
        const glm::dvec3 mid = 0.5 * (glm::dvec3(r.x[at[0]], r.y[at[0]], r.z[at[0]]) + glm::dvec3(r.x[at[1]], r.y[at[1]], r.z[at[1]]));
        c.tail_depth = glm::dot(h - Vec3(mid - centroid), c.up);
    }
    return true;
}

bool is_hydrogen(const std::string& element) { return element == "H" || element == "D"; }

// The first of a species' conformers with its head toward leaflet l (0 upper, 1 lower), or null.
const Conformer* first_on_side(const LeafletSpecies& species, int l) {
    for (const Conformer& c : species.conformers)
        if ((c.up.z > 0) == (l == 0)) return &c;
    return nullptr;
}

// An atom's name as graft_conformer matches it: trimmed, and a four-character name that starts
// with a digit turned to end with it (the old PDB habit of OpenMM's DOPC.pdb, whose "0C21" is
// POPC.pdb's "C210").
std::string graft_name(const std::string& name) {
    std::string n = trim(name);
    if (n.size() == 4 && n[0] >= '0' && n[0] <= '9') std::rotate(n.begin(), n.begin() + 1, n.end());
    return n;
}

// A conformer of species `like` (its atoms, names, records and bonds: `templ`, one of its
// conformers on the same side) made from `sat`, a conformer of another species that has every
// heavy atom `like` has, by name (PE from PC): each atom that `sat` has by name sits where it
// is in `sat`; the others (PE's amine hydrogens) sit as in `templ` about their heavy atom,
// turned by the frame of that atom and its two nearest heavy atoms. So the lipid fills the
// space `sat` fills in its patch. Names are matched by graft_name; a heavy atom that carries
// another number of hydrogens in `sat` (DOPC's C39 one, POPC's two) takes all of its hydrogens
// from the template's frame. Patch heights are measured from sat's patch mid-plane. False when
// `like` has a heavy atom that `sat` lacks, or a missing atom has no frame.
bool graft_conformer(const Conformer& sat, const Conformer& templ, const std::string& head, Conformer& out) {
    const PackStructureFile& fs = sat.file;
    const PackStructureFile& ft = templ.file;
    std::map<std::string, uint32_t> in_sat;
    for (uint32_t a = 0; a < fs.names.size(); ++a) in_sat.emplace(graft_name(fs.names[a]), a);
    out = templ;
    PackStructureFile& f = out.file;
    std::vector<int64_t> from_sat(ft.names.size(), -1);
    for (uint32_t a = 0; a < ft.names.size(); ++a) {
        const auto it = in_sat.find(graft_name(ft.names[a]));
        if (it != in_sat.end()) from_sat[a] = it->second;
        else if (!is_hydrogen(ft.elements[a])) return false;
    }
    auto at = [](const PackStructureFile& g, size_t a) { return glm::dvec3(g.x[a], g.y[a], g.z[a]); };
    // Each hydrogen's heavy atom (the nearest, within 1.3 Å), or -1.
    auto carriers = [&](const PackStructureFile& g) {
        std::vector<int64_t> on(g.names.size(), -1);
        for (uint32_t h = 0; h < g.names.size(); ++h) {
            if (!is_hydrogen(g.elements[h])) continue;
            double d2 = 1.3 * 1.3;
            for (uint32_t b = 0; b < g.names.size(); ++b) {
                if (is_hydrogen(g.elements[b])) continue;
                const glm::dvec3 d = at(g, b) - at(g, h);
                if (glm::dot(d, d) < d2) { d2 = glm::dot(d, d); on[h] = b; }
            }
        }
        return on;
    };
    // A heavy atom with another number of hydrogens in `sat` (POPC's C39 with two, DOPC's with
    // one, in the plane of its double bond) gets all its hydrogens from the template's frame
    // below: sat's would crowd the template's extra one (0.6-1.1 Å from it, measured).
    {
        const std::vector<int64_t> on_t = carriers(ft), on_s = carriers(fs);
        std::vector<int> count_t(ft.names.size(), 0), count_s(fs.names.size(), 0);
        for (uint32_t h = 0; h < ft.names.size(); ++h) if (on_t[h] >= 0) ++count_t[size_t(on_t[h])];
        for (uint32_t h = 0; h < fs.names.size(); ++h) if (on_s[h] >= 0) ++count_s[size_t(on_s[h])];
        for (uint32_t h = 0; h < ft.names.size(); ++h) {
            const int64_t c = on_t[h];
            if (c >= 0 && from_sat[h] >= 0 && from_sat[size_t(c)] >= 0 && count_t[size_t(c)] != count_s[size_t(from_sat[size_t(c)])])
                from_sat[h] = -1;
        }
    }
    // The right-handed frame of points p0, p1, p2 (columns), or false when nearly collinear.
    auto frame = [](glm::dvec3 p0, glm::dvec3 p1, glm::dvec3 p2, glm::dmat3& m) {
        const glm::dvec3 u = glm::normalize(p1 - p0);
        glm::dvec3 v = p2 - p0 - glm::dot(p2 - p0, u) * u;
        if (glm::length(v) < 0.1) return false;
        v = glm::normalize(v);
        m = glm::dmat3(u, v, glm::cross(u, v));
        return true;
    };
    for (uint32_t a = 0; a < ft.names.size(); ++a) {
        if (from_sat[a] >= 0) {
            const glm::dvec3 p = at(fs, size_t(from_sat[a]));
            f.x[a] = p.x; f.y[a] = p.y; f.z[a] = p.z;
            continue;
        }
        // The nearest heavy atom of the template that `sat` has, and that atom's two nearest.
        auto nearest = [&](glm::dvec3 p, int64_t skip1, int64_t skip2) {
            int64_t best = -1;
            double d2 = std::numeric_limits<double>::infinity();
            for (uint32_t b = 0; b < ft.names.size(); ++b) {
                if (int64_t(b) == skip1 || int64_t(b) == skip2 || from_sat[b] < 0 || is_hydrogen(ft.elements[b])) continue;
                const glm::dvec3 d = at(ft, b) - p;
                if (glm::dot(d, d) < d2) { d2 = glm::dot(d, d); best = b; }
            }
            return best;
        };
        const int64_t h0 = nearest(at(ft, a), -1, -1);
        const int64_t h1 = h0 < 0 ? -1 : nearest(at(ft, size_t(h0)), h0, -1);
        const int64_t h2 = h1 < 0 ? -1 : nearest(at(ft, size_t(h0)), h0, h1);
        glm::dmat3 mt, ms;
        if (h2 < 0 || !frame(at(ft, size_t(h0)), at(ft, size_t(h1)), at(ft, size_t(h2)), mt) ||
            !frame(at(fs, size_t(from_sat[h0])), at(fs, size_t(from_sat[h1])), at(fs, size_t(from_sat[h2])), ms))
            return false;
        const glm::dvec3 p = at(fs, size_t(from_sat[h0])) + ms * (glm::transpose(mt) * (at(ft, a) - at(ft, size_t(h0))));
        f.x[a] = p.x; f.y[a] = p.y; f.z[a] = p.z;
    }
    // The same chemistry, not only the same names: every pair of heavy atoms bonded in the
    // template (closer than 1.9 Å) is as far apart in the graft within 0.35 Å (PS's C13 is not
    // PC's). A single bond may take a double bond's place (POPC's palmitoyl on DOPC's oleoyl:
    // C39-C310 about 0.2 Å shorter, up to 0.26 Å in OpenMM's patches).
    for (uint32_t a = 0; a < ft.names.size(); ++a) {
        if (is_hydrogen(ft.elements[a])) continue;
        for (uint32_t b = a + 1; b < ft.names.size(); ++b) {
            if (is_hydrogen(ft.elements[b])) continue;
            const double dt = glm::length(at(ft, a) - at(ft, b));
            if (dt < 1.9 && std::abs(glm::length(at(f, a) - at(f, b)) - dt) > 0.35) return false;
        }
    }
    out.up = sat.up;
    if (!measure_conformer(out, head)) return false;
    const double side = sat.up.z > 0 ? 1.0 : -1.0;
    const double mid = double(sat.centroid.z) - side * double(sat.height);
    out.patch = true;
    out.height = float(side * (out.centroid.z - mid));
    out.head_above = float(side * (f.z[out.head] - mid));
    return true;
}

std::vector<LeafletSpecies> read_species(const std::string& mix, const std::string& head_atom,
                                         float radius, std::vector<std::string>& notes) {
    std::vector<std::string> mix_notes;
    const std::vector<LipidSpeciesSpec> specs = parse_lipid_mix(mix, &mix_notes);
    std::vector<LipidSpecies> species = read_lipid_mix(specs, head_atom, radius, &mix_notes);
    for (const std::string& n : mix_notes) notes.push_back(n);
    const std::string head = head_atom.empty() ? "P" : head_atom;
    std::vector<LeafletSpecies> out;
    for (size_t i = 0; i < species.size(); ++i) {
        const LipidSpecies& sp = species[i];
        LeafletSpecies ls;
        ls.label = sp.name;
        ls.fraction = sp.fraction;
        const PackStructureFile whole = read_pack_structure(specs[i].selection.path, "pdb", 0, true, false);
        std::vector<PackStructureFile> residues = split_residues(whole);
        size_t k = 0;
        for (PackStructureFile& r : residues) {
            if (k >= sp.conformers.size()) break;
            const MoleculeType& t = sp.conformers[k];
            if (r.names.size() != t.atoms.size()) continue;
            bool same = true;
            for (size_t a = 0; a < r.names.size() && same; ++a) same = trim(r.names[a]) == trim(t.atoms[a].name);
            if (!same) continue;
            Conformer c;
            c.file = std::move(r);
            c.up = glm::normalize(t.up);
            if (!measure_conformer(c, head))
                throw std::runtime_error(fmt::format("{}: lipid {} has no head atom named {} (use --head)",
                                                     specs[i].selection.path, sp.name, head));
            ls.conformers.push_back(std::move(c));
            ++k;
        }
        if (ls.conformers.size() != sp.conformers.size())
            throw std::runtime_error(fmt::format("{}: could not match the residues of species {} to its PDB records",
                                                 specs[i].selection.path, sp.name));
        // A bilayer patch (an equilibrated membrane, such as OpenMM's): at least 4 conformers,
        // at least a quarter of them with their head atom above their centroid and a quarter
        // below, the two head layers more than 20 Å apart along z. Its conformers then keep the
        // orientation and height they had there (rigid lipids set upright pack far worse: at
        // 65 Å² per lipid, upright POPC conformers did not resolve at 2 Å).
        {
            double sum[2] = {0, 0};
            size_t count[2] = {0, 0};
            for (const Conformer& c : ls.conformers) {
                const double hz = c.file.z[c.head];
                const int side = hz > c.centroid.z ? 0 : 1;
                sum[side] += hz;
                ++count[side];
            }
            const size_t n = ls.conformers.size();
            if (n >= 4 && count[0] * 4 >= n && count[1] * 4 >= n && sum[0] / count[0] - sum[1] / count[1] > 20) {
                const double mid = 0.5 * (sum[0] / count[0] + sum[1] / count[1]);
                for (Conformer& c : ls.conformers) {
                    const double hz = c.file.z[c.head];
                    const double side = hz > c.centroid.z ? 1.0 : -1.0;
                    c.patch = true;
                    c.up = Vec3(0.0f, 0.0f, float(side));
                    c.height = float(side * (c.centroid.z - mid));
                    c.head_above = float(side * (hz - mid));
                }
                // The patch's periodic cell: its CRYST1's a and b, when plausible.
                if (whole.cell[0] > 1 && whole.cell[1] > 1 && whole.cell[0] < 1e5 && whole.cell[1] < 1e5) {
                    ls.period[0] = whole.cell[0];
                    ls.period[1] = whole.cell[1];
                }
                notes.push_back(fmt::format("{}: a bilayer patch ({} lipids, mid-plane at z = {:.2f} Å{}): each conformer keeps its orientation and height from it{}",
                                            sp.name, n, mid, ls.period[0] > 0 ? fmt::format(", cell {:.2f} x {:.2f} Å", ls.period[0], ls.period[1]) : "",
                                            ls.period[0] > 0 ? ", and the leaflets are tiled from it" : ""));
            }
        }
        if (specs[i].builtin) {
            ls.charge = 0;
        } else if (!formal_charge(ls.conformers[0].file, ls.charge)) {
            ls.charge = 0;
            notes.push_back(fmt::format("{}: no formal charges in columns 79-80; taken as neutral", sp.name));
        }
        out.push_back(std::move(ls));
    }
    return out;
}

// The rotation taking the body's up axis onto `normal`, then a spin about `normal`.
Quat upright(Vec3 up, Vec3 normal, float spin) {
    return glm::normalize(glm::angleAxis(spin, normal) * rotation_between(up, normal));
}


void need(bool ok, const std::string& what) {
    if (!ok) throw std::runtime_error(what);
}

// Refuses a request whose numbers are out of range (before any file is read).
void check_request(const BilayerRequest& rq) {
    need(std::isfinite(rq.area_per_lipid) && rq.area_per_lipid >= 20 && rq.area_per_lipid <= 500,
         fmt::format("--apl {:g}: the area per lipid must be between 20 and 500 Å²", rq.area_per_lipid));
    need(std::isfinite(rq.tolerance) && rq.tolerance > 0 && rq.tolerance <= 5,
         fmt::format("--tolerance {:g}: must be more than 0 and at most 5 Å", rq.tolerance));
    need(std::isfinite(rq.water) && rq.water >= 0 && rq.water <= 1000,
         fmt::format("--water {:g}: must be between 0 and 1000 Å", rq.water));
    need(std::isfinite(rq.salt) && rq.salt >= 0 && rq.salt <= 5, fmt::format("--salt {:g}: must be between 0 and 5 mol/L", rq.salt));
    need(std::isfinite(rq.leeway) && rq.leeway > 0 && rq.leeway <= 20, fmt::format("--leeway {:g}: must be more than 0 and at most 20 Å", rq.leeway));
    need(std::isfinite(rq.leeway_angle) && rq.leeway_angle > 0 && rq.leeway_angle < 90,
         fmt::format("--leeway-angle {:g}: must be more than 0 and less than 90 degrees", rq.leeway_angle));
    need(std::isfinite(rq.leaflet_gap) && rq.leaflet_gap >= -10 && rq.leaflet_gap <= 20, "--gap: must be between -10 and 20 Å");
    need(rq.radii == "uniform" || rq.radii == "vdw", "--radii " + rq.radii + ": must be uniform or vdw");
    need(rq.box == "tiles" || rq.box == "asked", "--box " + rq.box + ": must be tiles or asked");
    need(std::isfinite(rq.radius_scale) && rq.radius_scale >= 0.1 && rq.radius_scale <= 3,
         fmt::format("--radius-scale {:g}: must be between 0.1 and 3", rq.radius_scale));
    need(std::isfinite(rq.hydrogen_radius) && rq.hydrogen_radius >= 0 && rq.hydrogen_radius <= 2,
         fmt::format("--hydrogen-radius {:g}: must be between 0 and 2 Å", rq.hydrogen_radius));
}

// One copy of a protein, shifted to its place in the membrane.
struct PlacedProtein {
    PackStructureFile file;
    double shift[3] = {0, 0, 0};
    std::string name;
};

// Where a lipid goes and which of its species' conformers it is.
struct LipidPose {
    uint32_t species, conformer;
    Vec3 centre_xy; // the centroid's x, y (z: from the leaflet)
    float spin;
};

// A place for a lipid in a leaflet.
struct Slot {
    Vec3 p;                // the centroid's x, y
    int32_t conformer = -1;// the tiling species' conformer that sits there, or -1
};

// The state build_bilayer's steps share, filled in the order they run (see build_bilayer).
// Every random draw comes from `rng`, in the order the steps are called.
class BilayerBuilder {
public:
    BilayerBuilder(const BilayerRequest& request, BilayerBuild& build)
        : rq(request), b(build), notes(build.notes), in(build.input), rng(request.seed),
          all_upper(0, 0), all_lower(0, 0) {}

    // ---- box in the plane ----
    // The box asked for: --size, or a square of the counts' area (lipids per leaflet x the area
    // per lipid); the counts of each leaflet when given.
    void size_plane() {
        lx = rq.size_x;
        ly = rq.size_y;
        const bool per_leaflet = rq.lipids_upper > 0 || rq.lipids_lower > 0;
        need(!(per_leaflet && rq.lipids > 0), "give --lipids or --lipids-upper and --lipids-lower, not both");
        need(!per_leaflet || (rq.lipids_upper > 0 && rq.lipids_lower > 0), "give both --lipids-upper and --lipids-lower (at least 1 each)");
        const bool counted = per_leaflet || rq.lipids > 0;
        if (lx <= 0 && ly <= 0) {
            need(counted, "give --size X[xY], --lipids N, or --lipids-upper N and --lipids-lower M");
            if (per_leaflet) {
                asked_count[0] = rq.lipids_upper;
                asked_count[1] = rq.lipids_lower;
                lx = ly = std::sqrt(0.5 * double(asked_count[0] + asked_count[1]) * rq.area_per_lipid);
            } else {
                // (With --box tiles the box is then rounded to whole tiles and the count is the
                // tiles'; with --box asked the counts are exact.)
                need(rq.lipids >= 2, "--lipids: at least 2 (one per leaflet)");
                lx = ly = std::sqrt(double(rq.lipids) / 2 * rq.area_per_lipid);
                if (rq.box == "asked") {
                    asked_count[0] = (rq.lipids + 1) / 2;
                    asked_count[1] = rq.lipids / 2;
                }
            }
            need(asked_count[0] <= 200'000'000ull && asked_count[1] <= 200'000'000ull, "more than 2e8 lipids per leaflet");
            for (int l = 0; l < 2; ++l) {
                if (asked_count[l] == 0) continue;
                const double apl = lx * ly / double(asked_count[l]);
                need(std::abs(apl / rq.area_per_lipid - 1) <= max_area_per_lipid_error,
                     fmt::format("{} upper and {} lower lipids cannot share one box at {:g} Å² per lipid: the {} leaflet would have {:.2f} Å² per lipid, "
                                 "more than {:g} % from it (give counts closer together{})",
                                 asked_count[0], asked_count[1], rq.area_per_lipid, l == 0 ? "upper" : "lower", apl,
                                 100 * max_area_per_lipid_error, per_leaflet ? "" : ", or an even --lipids"));
            }
        } else {
            need(!counted, "give --size or the lipid counts (--lipids, --lipids-upper/--lipids-lower), not both");
            if (ly <= 0) ly = lx;
        }
        need(std::isfinite(lx) && std::isfinite(ly) && lx >= 4 * rq.tolerance && ly >= 4 * rq.tolerance && lx <= 1e5 && ly <= 1e5,
             fmt::format("the box {:g} x {:g} Å is out of range (each edge from {:g} to 100000 Å)", lx, ly, 4 * rq.tolerance));
        if (!counted) {
            b.box_asked[0] = lx;
            b.box_asked[1] = ly;
        }
    }

    // ---- lipids ----
    void read_lipids() {
        const float radius = float(rq.tolerance / 2);
        leaflet_species[0] = read_species(rq.upper, rq.head_atom, radius, notes);
        leaflet_species[1] = rq.lower.empty() ? leaflet_species[0] : read_species(rq.lower, rq.head_atom, radius, notes);
    }

    // The spread of the lipid axes in the patches the leaflets come from (their lipids of that
    // side, file frame): the tail point (mid-point of the chain-end carbons) to the head atom
    // against the normal. The report gives it beside the model's own.
    void measure_patch_axes() {
        for (int l = 0; l < 2; ++l) {
            std::vector<double> c;
            for (const LeafletSpecies& s : leaflet_species[l])
                for (const Conformer& conf : s.conformers) {
                    if (!conf.patch || (conf.up.z > 0) != (l == 0)) continue;
                    const PackStructureFile& f = conf.file;
                    const auto at = [&f](uint32_t a) { return glm::dvec3(f.x[a], f.y[a], f.z[a]); };
                    glm::dvec3 axis = at(conf.head) - 0.5 * (at(conf.tail[0]) + at(conf.tail[1]));
                    if (conf.tail[0] == conf.head || glm::length(axis) < 1e-3) axis = glm::dvec3(conf.up);
                    c.push_back((l == 0 ? 1.0 : -1.0) * glm::normalize(axis).z);
                }
            if (c.empty()) continue;
            std::sort(c.begin(), c.end());
            b.patch_cos[l] = true;
            b.patch_cos_min[l] = c.front();
            b.patch_cos_median[l] = c[c.size() / 2];
        }
    }

    // The request's head atom name (P unless --head).
    std::string head_name() const { return rq.head_atom.empty() ? "P" : rq.head_atom; }

    // The factor on a patch's x and y that gives its lipids of leaflet l the area per lipid.
    double tiling_scale(const LeafletSpecies& t, int l) const {
        size_t mine = 0;
        for (const Conformer& c : t.conformers) mine += (c.up.z > 0) == (l == 0);
        return std::sqrt(rq.area_per_lipid / (t.period[0] * t.period[1] / double(std::max<size_t>(mine, 1))));
    }

    // Whether lipids of `like` can take the place of `tiled`'s lipids of leaflet l, grafted onto
    // them (graft_conformer on the first conformer of each on that side).
    bool grafts_onto(const LeafletSpecies& like, const LeafletSpecies& tiled, int l) const {
        if (like.label == tiled.label) return true;
        const Conformer* sat = first_on_side(tiled, l);
        const Conformer* templ = first_on_side(like, l);
        Conformer probe;
        return sat && templ && like.conformers[0].patch && graft_conformer(*sat, *templ, head_name(), probe);
    }

    // Leaflets tiled from two different patches (POPC over POPE) meet seams: the box is whole
    // tiles of one patch only, and the other is cut at its edges (POPC over POPE with water
    // jammed, docs/bilayer.md). When the second leaflet's tiling species can be grafted onto the
    // first's (graft_conformer: PE onto PC), the second leaflet is tiled from the first's patch
    // instead (its species added with fraction 0, so it gets no lipids of its own) and
    // graft_species turns its lipids into the second species, lipid for lipid.
    void borrow_tiling() {
        if (tile_species[0] < 0 || tile_species[1] < 0) return;
        for (int o : {1, 0}) {
            const int k = 1 - o;
            const LeafletSpecies& from = leaflet_species[k][size_t(tile_species[k])];
            const LeafletSpecies& mine = leaflet_species[o][size_t(tile_species[o])];
            if (from.label == mine.label) return;
            if (!grafts_onto(mine, from, o)) continue;
            const std::string mine_label = mine.label; // (push_back below moves leaflet o's species)
            LeafletSpecies borrowed = from;
            borrowed.fraction = 0;
            leaflet_species[o].push_back(std::move(borrowed));
            tile_species[o] = int32_t(leaflet_species[o].size() - 1);
            tile_scale[o] = tiling_scale(from, o);
            notes.push_back(fmt::format("{} leaflet: tiled from the {} patch, as the {} leaflet, its {} lipids grafted onto the tiled ones",
                                        o == 0 ? "upper" : "lower", from.label, k == 0 ? "upper" : "lower", mine_label));
            return;
        }
    }

    // In a tiled leaflet, every other patch species whose heavy atoms the tiling species has
    // too (PE in a PC patch) gets one conformer grafted onto each of the tiling species' lipids
    // of that leaflet (graft_conformer), so that it can take a tiling lipid's place exactly, as a
    // mixed leaflet needs (random conformers of its own patch jammed: docs/bilayer.md, "Mixed
    // leaflets"). The grafts join the species' conformers, so pose trials may swap them.
    void graft_species() {
        for (int l = 0; l < 2; ++l) {
            if (tile_species[l] < 0) continue;
            std::vector<LeafletSpecies>& species = leaflet_species[l];
            const uint32_t tile = uint32_t(tile_species[l]);
            for (uint32_t s = 0; s < species.size(); ++s) {
                if (s == tile || species[s].conformers.empty() || !species[s].conformers[0].patch) continue;
                const Conformer* templ = first_on_side(species[s], l); // (the grafts join its list after the loop)
                if (!templ) continue;
                std::vector<int32_t> graft(species[tile].conformers.size(), -1);
                std::vector<Conformer> made;
                const uint32_t first = uint32_t(species[s].conformers.size());
                bool all = true;
                for (size_t k = 0; k < species[tile].conformers.size() && all; ++k) {
                    const Conformer& sat = species[tile].conformers[k];
                    if ((sat.up.z > 0) != (l == 0)) continue;
                    Conformer g;
                    all = graft_conformer(sat, *templ, head_name(), g);
                    graft[k] = int32_t(first + made.size());
                    made.push_back(std::move(g));
                }
                if (!all || made.empty()) continue;
                for (Conformer& g : made) species[s].conformers.push_back(std::move(g));
                grafts[{l, s}] = std::move(graft);
                notes.push_back(fmt::format("{} leaflet: {} lipids take the place of {} lipids of the patch, grafted onto them ({} conformers)",
                                            l == 0 ? "upper" : "lower", species[s].label, species[tile].label, made.size()));
            }
        }
    }

    // A leaflet whose main species is a periodic patch is tiled from it, scaled to the area per
    // lipid. When the box asked for is a whole number of tiles of the first tiled leaflet's patch
    // (within 1e-3 Å on each edge), the tiles fill it as they are (every lipid kept: the patch's
    // own packing, no seam). Otherwise, with --box asked (or per-leaflet counts), the box stays
    // as asked and the tiled leaflets are cut from the tiling (plan_cut, cut_leaflets), refused
    // where the box is too small for its seams; with --box tiles (the default) the box is
    // rounded to whole tiles as OpenMM's addMembrane rounds it, with a note, because the cut
    // jammed in some boxes that whole tiles resolve (docs/bilayer.md, "The box").
    void choose_tiles() {
        for (int l = 0; l < 2; ++l) {
            const std::vector<LeafletSpecies>& species = leaflet_species[l];
            // The tiling species: of the periodic patches, one onto which every other patch
            // species of the leaflet can be grafted (POPC and POPE onto DOPC, which has all their
            // heavy atoms), else the one with the largest fraction. Random conformers of their
            // own patch in the tiled slots jam (docs/bilayer.md, "Mixed leaflets").
            int32_t all_graft = -1;
            for (size_t s = 0; s < species.size(); ++s) {
                if (species[s].period[0] <= 0) continue;
                if (tile_species[l] < 0 || species[s].fraction > species[size_t(tile_species[l])].fraction) tile_species[l] = int32_t(s);
                if (all_graft < 0 || species[s].fraction > species[size_t(all_graft)].fraction) {
                    bool all = true;
                    for (size_t o = 0; o < species.size() && all; ++o)
                        if (o != s && species[o].fraction > 0 && !grafts_onto(species[o], species[s], l)) all = false;
                    if (all) all_graft = int32_t(s);
                }
            }
            if (all_graft >= 0 && all_graft != tile_species[l]) {
                notes.push_back(fmt::format("{} leaflet: tiled from the {} patch, not {}'s, so that every species can be grafted onto the tiled lipids",
                                            l == 0 ? "upper" : "lower", species[size_t(all_graft)].label, species[size_t(tile_species[l])].label));
                tile_species[l] = all_graft;
            }
            if (tile_species[l] >= 0) tile_scale[l] = tiling_scale(species[size_t(tile_species[l])], l);
        }
        borrow_tiling();
        for (int k = 0; k < 2; ++k)
            if (tile_species[k] >= 0) b.tiled_from[k] = leaflet_species[k][size_t(tile_species[k])].label;
        const int l = tile_species[0] >= 0 ? 0 : tile_species[1] >= 0 ? 1 : -1;
        if (l >= 0) {
            const LeafletSpecies& t = leaflet_species[l][size_t(tile_species[l])];
            const double px = t.period[0] * tile_scale[l], py = t.period[1] * tile_scale[l];
            const double nx = std::max(1.0, std::round(lx / px)), ny = std::max(1.0, std::round(ly / py));
            const bool whole = std::abs(nx * px - lx) <= 1e-3 && std::abs(ny * py - ly) <= 1e-3;
            // The cut: asked for (--box asked), or needed for the asked counts of each leaflet.
            const bool want_cut = !whole && (rq.box == "asked" || rq.lipids_upper > 0);
            std::string why; // why the box cannot be cut
            if (want_cut && asked_count[0] > 0) {
                // Counts: the square whose tiling at the area per lipid leaves the seams (the
                // mean count's), at most max_seam_slack above the area per lipid of the leaflet
                // with fewer lipids.
                const double mean = 0.5 * double(asked_count[0] + asked_count[1]), fewest = double(std::min(asked_count[0], asked_count[1]));
                lx = ly = std::min(seam_width + std::sqrt(seam_width * seam_width + mean * rq.area_per_lipid),
                                   std::sqrt(fewest * rq.area_per_lipid * (1 + max_seam_slack)));
            }
            if (want_cut)
                for (int k = 0; k < 2 && why.empty(); ++k)
                    if (tile_species[k] >= 0) why = plan_cut(k);
            need(!want_cut || why.empty(),
                 rq.lipids_upper > 0 ? fmt::format("--lipids-upper {} --lipids-lower {}: exact counts need the box cut from the tiling, and {}", rq.lipids_upper, rq.lipids_lower, why)
                                     : fmt::format("--box asked: the box {:g} x {:g} Å cannot be cut from the tiling: {} (--box tiles rounds it to whole tiles)", lx, ly, why));
            if (want_cut) {
                for (int k = 0; k < 2; ++k) {
                    if (tile_species[k] < 0) continue;
                    const LeafletSpecies& tk = leaflet_species[k][size_t(tile_species[k])];
                    cut[k] = true;
                    notes.push_back(fmt::format("{} leaflet: the box {:g} x {:g} Å{}, cut from the tiling of the {} patch ({:.4f} x {:.4f} Å per tile at {:g} Å² per lipid); "
                                                "{} lipids, {:.2f} Å² per lipid, the tiling's lipids {:.2f} Å² apart to leave {:g} Å at the seams",
                                                k == 0 ? "upper" : "lower", lx, ly, asked_count[0] > 0 ? " (for the counts and the seams)" : " as asked", tk.label, tk.period[0] * tile_scale[k], tk.period[1] * tile_scale[k],
                                                rq.area_per_lipid, cut_count[k], area_of_box() / double(cut_count[k]), cut_tile_apl[k], seam_width));
                }
                b.tiling = "cut";
            } else {
                whole_tiles[l] = true;
                const int o = 1 - l;
                if (tile_species[o] >= 0) {
                    const LeafletSpecies& c = leaflet_species[o][size_t(tile_species[o])];
                    whole_tiles[o] = t.period[0] == c.period[0] && t.period[1] == c.period[1] && tile_scale[l] == tile_scale[o];
                }
                if (!whole)
                    notes.push_back(fmt::format("box {:.2f} x {:.2f} Å: {:g} x {:g} whole tiles of the {} patch at {:g} Å² per lipid (asked {:g} x {:g} Å; "
                                                "give a multiple of {:.4f} x {:.4f} Å to get it exactly)",
                                                nx * px, ny * py, nx, ny, t.label, rq.area_per_lipid, lx, ly, px, py));
                lx = nx * px;
                ly = ny * py;
                b.tiling = "whole tiles";
            }
        }
        area = lx * ly;
    }

    double area_of_box() const { return lx * ly; }

    // The seams of a cut leaflet need room: rigid lipids of unrelated parts of the patch, cut
    // and put side by side, overlap where the patch's own lipids would leave a gap. So the cut
    // leaves seam_width Å along each seam: the leaflet takes up to max_seam_slack fewer lipids
    // than the area's count (its area per lipid that much above the asked; with asked counts the
    // box is that much larger instead), and where that is not enough, the tiling's lipids lie
    // up to max_bulk_squeeze closer (in area) than the asked area per lipid; the lipids over the
    // count are then taken out at the seams (cut_leaflets). Measured (docs/bilayer.md, "The
    // box"): the cut at the area per lipid jammed at every size tried (100 to 400 Å); 200,
    // 260 x 240 and 400 Å rested with 1.9 % (1.5 % at 400) fewer lipids and the tiling 1.1 %,
    // 0.5 % and 0 % denser; 160 Å (1.85 % denser) and the tiling 2.4-5 % denser with the exact
    // count (260 x 240) jammed. A box that needs more cannot be cut.
    static constexpr double seam_width = 3.0;         // Å left along each seam
    static constexpr double max_seam_slack = 0.019;   // fraction: the area per lipid at most this above the asked
    static constexpr double max_bulk_squeeze = 0.012; // fraction: the tiling's area per lipid at most this below it

    // Sets cut_count[l] and cut_tile_apl[l]; returns why the box cannot be cut ("" if it can).
    std::string plan_cut(int l) {
        const double a = lx * ly, seams = seam_width * (lx + ly), apl = rq.area_per_lipid;
        if (a <= seams) return fmt::format("the box is too small for its seams ({:g} Å each)", seam_width);
        const uint64_t n = asked_count[l] > 0 ? asked_count[l]
                                              : std::max(uint64_t(std::ceil(a / (apl * (1 + max_seam_slack)))), uint64_t(std::llround((a - seams) / apl)));
        if (n == 0) return "the box is too small for one lipid";
        const double tile_apl = (a - seams) / double(n);
        if (tile_apl < apl * (1 - max_bulk_squeeze))
            return fmt::format("to leave {:g} Å at the seams of this box, the {} leaflet's {} lipids would lie {:.2f} Å² apart in the tiling, "
                               "more than {:g} % below {:g} Å² (rigid lipids jammed there; measured)",
                               seam_width, l == 0 ? "upper" : "lower", n, tile_apl, 100 * max_bulk_squeeze, apl);
        cut_count[l] = n;
        cut_tile_apl[l] = tile_apl;
        return "";
    }

    // Phosphate planes: half the gap beyond the mean head-to-tail-point depth of the leaflet's
    // conformers (weighted by their species' fractions). The tail points (ends of the two
    // chains) then meet near the mid-plane, as in OpenMM's equilibrated POPC patch, whose
    // chain ends lie 1.6 Å from it on average (its P-P distance is 36.6 Å).
    void place_phosphate_planes() {
        for (int l = 0; l < 2; ++l) {
            double h = 0;
            for (const LeafletSpecies& s : leaflet_species[l]) {
                double mean = 0;
                for (const Conformer& c : s.conformers) mean += c.patch ? c.head_above : rq.leaflet_gap / 2 + c.tail_depth;
                h += s.fraction * mean / double(s.conformers.size());
            }
            z_plane[l] = h;
        }
        b.z_upper = z_plane[0];
        b.z_lower = -z_plane[1];
    }

    // How far a lipid's atoms reach beyond its head atom along the normal (for the box).
    double reach_beyond_head() const {
        double beyond_head = 0;
        for (int l = 0; l < 2; ++l)
            for (const LeafletSpecies& s : leaflet_species[l])
                for (const Conformer& c : s.conformers) {
                    const PackStructureFile& f = c.file;
                    const Vec3 h = Vec3(float(f.x[c.head]), float(f.y[c.head]), float(f.z[c.head]));
                    for (size_t a = 0; a < f.x.size(); ++a)
                        beyond_head = std::max<double>(beyond_head, glm::length(Vec3(float(f.x[a]), float(f.y[a]), float(f.z[a])) - h));
                }
        return beyond_head;
    }

    // ---- box along z ----
    void size_box_along_z() {
        const double beyond_head = reach_beyond_head();
        if (rq.water > 0) {
            z_hi = z_plane[0] + rq.water;
            z_lo = -z_plane[1] - rq.water;
            b.water_from = std::max(hydrophobic_core + 1.0, std::min(z_plane[0], z_plane[1]) + 2.0);
            need(z_hi - b.water_from >= 3 && -b.water_from - z_lo >= 3,
                 fmt::format("--water {:g}: too thin for a water layer beyond the head groups (the water starts {:.1f} Å from the mid-plane)",
                             rq.water, b.water_from));
        } else {
            z_hi = z_plane[0] + rq.leeway + std::min(beyond_head, 12.0) + 2 * rq.tolerance;
            z_lo = -(z_plane[1] + rq.leeway + std::min(beyond_head, 12.0) + 2 * rq.tolerance);
        }
        b.box[0] = lx;
        b.box[1] = ly;
        b.box[2] = z_hi - z_lo;
        in.tolerance = rq.tolerance;
        in.seed = rq.seed;
        in.periodic = true;
        in.pbc_lo[0] = 0; in.pbc_lo[1] = 0; in.pbc_lo[2] = z_lo;
        in.pbc_hi[0] = lx; in.pbc_hi[1] = ly; in.pbc_hi[2] = z_hi;
        in.output = "bilayer.pdb";
    }

    // ---- proteins: files, poses, footprints ----
    void place_proteins() {
        all_upper = Footprint(lx, ly);
        all_lower = Footprint(lx, ly);
        for (const MembraneProtein& p : rq.proteins) place_protein(p);
        if (!proteins.empty()) {
            all_upper.fill_enclosed();
            all_lower.fill_enclosed();
        }
    }

    // ---- lipids per leaflet and their positions ----
    void lay_out_leaflets() {
        std::vector<Footprint> blocked;
        uint64_t n[2] = {0, 0};
        for (int l = 0; l < 2; ++l) {
            n[l] = count_leaflet(l);
            // Never inside the proteins' footprints grown by half a lipid's width.
            blocked.push_back(proteins.empty() ? footprint(l) : footprint(l).grown(0.5 * std::sqrt(rq.area_per_lipid)));
        }
        if (cut[0] || cut[1]) cut_leaflets(blocked, n);
        for (int l = 0; l < 2; ++l) lay_out_leaflet(l, blocked[size_t(l)], n[l]);
        share_displaced();
    }

    // ---- the structures: one per conformer and leaflet (with lipids), in leaflet order ----
    void add_lipid_structures() {
        for (int l = 0; l < 2; ++l) {
            const std::vector<LeafletSpecies>& species = leaflet_species[l];
            for (uint32_t s = 0; s < species.size(); ++s)
                for (uint32_t c = 0; c < species[s].conformers.size(); ++c) add_conformer_structure(l, s, c);
        }
    }

    // ---- proteins (fixed while water is placed around them) ----
    void add_protein_structures() {
        for (const PlacedProtein& p : proteins) {
            PackStructure st;
            st.path = p.name;
            st.number = 1;
            st.fixed = true;
            st.fixed_pose[0] = p.shift[0];
            st.fixed_pose[1] = p.shift[1];
            st.fixed_pose[2] = p.shift[2];
            st.resnumbers = 1;
            add_structure(st, p.file, BilayerRole::protein, nullptr, "", {});
            for (size_t a = 0; a < p.file.x.size(); ++a)
                add_solute(Vec3(float(p.file.x[a] + p.shift[0]), float(p.file.y[a] + p.shift[1]), float(p.file.z[a] + p.shift[2])),
                           element_mass(p.file.elements[a]), p.file.elements[a]);
        }
    }

    // ---- water and ions ----
    void add_water_and_ions() {
        if (rq.water <= 0) {
            if (std::abs(b.net_charge) > 1e-6)
                notes.push_back(fmt::format("net charge {:+g} e is not neutralised: there is no water (--water)", b.net_charge));
            return;
        }
        const WaterSource water = read_water();
        if (!water.box.empty()) {
            add_tiled_water_and_ions(water);
            return;
        }
        const double slab[2] = {(z_hi - b.water_from) * area, (-b.water_from - z_lo) * area};
        double count[2];
        for (int k = 0; k < 2; ++k) {
            const double free_volume = slab[k] - solute_volume[k];
            need(free_volume > 0, "the water slabs are filled by the proteins: give more --water");
            count[k] = water_density * free_volume / (water_molar_mass * cubic_angstrom_per_dalton);
        }
        const double total_water = count[0] + count[1];
        const auto [pairs, q] = count_ions(total_water);
        const uint64_t waters = uint64_t(std::max<int64_t>(0, std::llround(total_water) - int64_t(b.sodium + b.chloride)));
        b.waters = waters;
        const PackStructureFile sodium = ion_file("SOD", "NA"), chloride = ion_file("CLA", "CL");
        add_slab_structure(water.molecule, waters, BilayerRole::water, 'W');
        add_slab_structure(sodium, b.sodium, BilayerRole::sodium, 'I');
        add_slab_structure(chloride, b.chloride, BilayerRole::chloride, 'I');
        notes.push_back(fmt::format("water: {} molecules at {:g} g/cm³ in |z| >= {:.1f} Å, less the volume of the lipid and protein atoms there at {:g} g/cm³; "
                                    "{} Na+ and {} Cl- ({} pairs for {:g} mol/L, counter-ions for {:+d} e), each in place of a water",
                                    waters, water_density, b.water_from, solute_density, b.sodium, b.chloride, pairs, rq.salt, q));
    }

    // Na+ and Cl- for `waters` molecules of water: salt x waters / 55.51 pairs, plus counter-ions
    // for the net charge (into b.sodium and b.chloride); returns the pairs and the charge.
    std::pair<int64_t, int64_t> count_ions(double waters) {
        const IonCounts ions = salt_and_counter_ions(rq.salt, waters, b.net_charge, notes);
        b.sodium = ions.sodium;
        b.chloride = ions.chloride;
        return {int64_t(ions.pairs), ions.charge};
    }

    // Water from an equilibrated box (OpenMM's tip3p.pdb by default) tiled over the slab from
    // |z| = water_from through the periodic boundary (builders/water_box.hpp), clear of the lipid
    // and protein atoms; then Na+ and Cl- take the places of random waters, at their oxygens:
    // `--salt` mol/L as pairs = salt x waters / 55.51, plus counter-ions.
    void add_tiled_water_and_ions(const WaterSource& water) {
        const double lz = z_hi - z_lo, bottom = b.water_from, top = lz - b.water_from;
        b.water_tiled = true;
        WaterTiling tiling;
        tiling.corner[2] = bottom;
        tiling.size[0] = lx;
        tiling.size[1] = ly;
        tiling.size[2] = top - bottom;
        tiling.periodic[0] = lx;
        tiling.periodic[1] = ly;
        tiling.periodic[2] = lz;
        tiling.atom_in_region = [bottom, top](const Vec3& a) { return a.z >= bottom && a.z <= top; };
        tiling.solute_xyz = &solute_xyz;
        tiling.tolerance = rq.tolerance;
        if (rq.radii == "vdw") {
            tiling.solute_radius = &solute_radius;
            for (const std::string& e : water.molecule.elements)
                tiling.water_radius.push_back(bilayer_atom_radius(e, rq.radius_scale, rq.hydrogen_radius));
        }
        const TiledWater tiled = tile_water(water, tiling, rng);
        const size_t candidates = tiled.poses.size();
        need(candidates > 0, "the water slabs are filled by the proteins: give more --water");
        // Ions in place of random waters, at their oxygens.
        const auto [pairs, q] = count_ions(double(candidates));
        need(b.sodium + b.chloride < candidates, fmt::format("{} ions do not fit in {} waters: give more --water or less --salt",
                                                             b.sodium + b.chloride, candidates));
        const std::vector<TiledKind> kind = choose_ion_places(candidates, b.sodium, b.chloride, rng);
        // In the tiling's order (neighbours stay close in the molecule list).
        std::vector<std::pair<Vec3, Quat>> water_at, sodium_at, chloride_at;
        water_at.reserve(candidates - size_t(b.sodium + b.chloride));
        for (size_t w = 0; w < candidates; ++w) {
            const std::pair<Vec3, Quat> oxygen{tiled.first_atoms[w], Quat(1, 0, 0, 0)};
            if (kind[w] == TiledKind::water) water_at.push_back(tiled.poses[w]);
            else if (kind[w] == TiledKind::sodium) sodium_at.push_back(oxygen);
            else chloride_at.push_back(oxygen);
        }
        b.waters = water_at.size();
        const PackStructureFile sodium = ion_file("SOD", "NA"), chloride = ion_file("CLA", "CL");
        add_posed_slab_structure(water.molecule, std::move(water_at), BilayerRole::water, 'W');
        add_posed_slab_structure(sodium, std::move(sodium_at), BilayerRole::sodium, 'I');
        add_posed_slab_structure(chloride, std::move(chloride_at), BilayerRole::chloride, 'I');
        notes.push_back(fmt::format("water: {} molecules from {} ({} waters in {:g} x {:g} x {:g} Å, {:.3f} g/cm³) tiled over |z| >= {:.1f} Å; "
                                    "left out: {} within the contact distance of a lipid or protein atom, {} at the tiles' seams; "
                                    "{} Na+ and {} Cl- ({} pairs for {:g} mol/L, counter-ions for {:+d} e), each in place of a water",
                                    b.waters, water.molecule.path, water.box.size(), water.edge[0], water.edge[1], water.edge[2], water.density,
                                    b.water_from, tiled.near_solute, tiled.near_copies, b.sodium, b.chloride, pairs, rq.salt, q));
    }

    // ---- the scene: water and ions placed by the packer, lipids posed here ----
    void make_scene() {
        try {
            b.pack = build_pack_scene(in, b.files, rq.seed);
        } catch (const PackInputError& e) {
            throw std::runtime_error(std::string("bilayer: ") + e.what());
        }
        Scene& scene = b.pack.scene;
        scene.leaflet_normal = Vec3(0, 0, 1);
        scene.centre = Vec3(0.0f);
        std::map<std::string, int32_t> species_group; // conformers of a species may swap
        for (const std::string& label : b.species)
            if (!label.empty() && !species_group.count(label)) species_group.emplace(label, int32_t(species_group.size()));
        size_t m = 0;
        for (size_t s = 0; s < in.structures.size(); ++s) {
            const auto& mine = structure_poses[s];
            for (uint64_t c = 0; c < in.structures[s].number; ++c, ++m) {
                if (!mine.empty()) {
                    scene.molecules[m].position = mine[c].first;
                    scene.molecules[m].orientation = mine[c].second;
                }
                if (b.role[s] == BilayerRole::upper_lipid || b.role[s] == BilayerRole::lower_lipid) {
                    // A leaflet spring holds its centroid's height and its axis (planar leaflets).
                    Molecule& mol = scene.molecules[m];
                    mol.leaflet = b.role[s] == BilayerRole::upper_lipid ? Leaflet::outer : Leaflet::inner;
                    mol.target_radius = mol.position.z;
                } else if (b.role[s] == BilayerRole::protein && !rq.fixed_proteins) {
                    // A free rigid body that keeps the orientation of its file.
                    scene.fixed[m] = 0;
                    scene.type_constraints[s].fixed_orientation = true;
                }
            }
            if (!b.species[s].empty()) {
                // The lipid's own axis and extents along it (build_pack_scene gives every type z).
                MoleculeType& t = scene.types[s];
                t.name = b.species[s];
                t.up = structure_up[s];
                t.extent_below = t.extent_above = 0;
                for (const BodyAtom& a : t.atoms) {
                    t.extent_below = std::max(t.extent_below, -glm::dot(a.position, t.up));
                    t.extent_above = std::max(t.extent_above, glm::dot(a.position, t.up));
                }
                t.head_height = t.extent_below + glm::dot(t.atoms[b.head_atom[s]].position, t.up);
            }
            if (!b.species[s].empty()) scene.type_constraints[s].conformer_group = species_group.at(b.species[s]);
        }
        b.radii = rq.radii;
        b.radius_scale = rq.radius_scale;
        b.hydrogen_radius = rq.hydrogen_radius;
        if (rq.radii == "vdw") {
            // Per-atom radii with the tolerance as the least distance of any pair, for the
            // solver (RadiusMode::atom) and Packmol's test alike; set after build_pack_scene,
            // whose lattice and feasibility bound use tolerance / 2 (no pair may come closer
            // than the tolerance either way).
            for (MoleculeType& t : scene.types)
                for (BodyAtom& a : t.atoms) a.radius = bilayer_atom_radius(a.element, rq.radius_scale, rq.hydrogen_radius);
            b.pack.atom_radius = atom_radii_in_molecule_order(scene);
            b.pack.uniform_radius = false;
            b.pack.radius_floor = float(rq.tolerance);
        }
        for (const std::string& n : b.pack.notes) notes.push_back(n);
    }

private:
    // One --protein: its file read and its charge noted, then each copy placed and its
    // footprints painted.
    void place_protein(const MembraneProtein& p) {
        const MembraneProteinFile read = read_membrane_protein(p.path);
        const PackStructureFile& f = read.file;
        const glm::dvec3 c = read.centroid;
        const double rxy = read.lateral_radius;
        std::string note;
        const double charge = protein_net_charge(f, p.path, note);
        notes.push_back(note);
        for (uint32_t k = 0; k < p.count; ++k) {
            PlacedProtein pp;
            pp.file = f;
            pp.name = fmt::format("{} copy {}", p.path, k + 1);
            double x = lx / 2, y = ly / 2;
            if (p.positioned) {
                x = p.x;
                y = p.y;
            } else if (p.count > 1 || rq.proteins.size() > 1) {
                spread_centre(p, rxy, x, y);
            }
            centres.push_back({x, y});
            pp.shift[0] = x - c.x;
            pp.shift[1] = y - c.y;
            pp.shift[2] = p.z;
            b.net_charge += charge;
            proteins.push_back(std::move(pp));
            paint_footprints(f, c, x, y, p.z);
        }
    }

    // Spread: random centres at least the two footprint radii apart (periodic).
    void spread_centre(const MembraneProtein& p, double rxy, double& x, double& y) {
        bool ok = false;
        for (int attempt = 0; attempt < 2000 && !ok; ++attempt) {
            x = rng.uniform() * lx;
            y = rng.uniform() * ly;
            ok = true;
            for (const glm::dvec2& o : centres) {
                double dx = x - o.x, dy = y - o.y;
                dx -= lx * std::round(dx / lx);
                dy -= ly * std::round(dy / ly);
                if (std::hypot(dx, dy) < 2 * rxy + rq.tolerance) ok = false;
            }
        }
        need(ok, fmt::format("--protein {}: {} copies do not fit side by side in the {:g} x {:g} Å membrane", p.path, p.count, lx, ly));
    }

    // A copy's footprints in each leaflet, with the shift applied (the centroid `c` to x, y;
    // z moved by `dz`), added to the leaflets' footprints.
    void paint_footprints(const PackStructureFile& f, const glm::dvec3& c, double x, double y, double dz) {
        Footprint up(lx, ly), low(lx, ly);
        // (--radii vdw: a carbon's scaled radius for the protein atom's share instead of half the
        // tolerance, since the heavy atoms of lipid and protein keep their scaled vdW sums.)
        const double share = rq.radii == "vdw" ? std::max(rq.tolerance / 2, rq.radius_scale * double(vdw_radius("C"))) : rq.tolerance / 2;
        const double r = footprint_radius(2 * share);
        paint_protein_footprints(f, c, x, y, dz, z_plane[0] + 4, z_plane[1] + 4, r, up, low);
        protein_area.push_back(up.area() + low.area());
        for (size_t i = 0; i < up.cell.size(); ++i) {
            all_upper.cell[i] |= up.cell[i];
            all_lower.cell[i] |= low.cell[i];
        }
    }

    const Footprint& footprint(int l) const { return l == 0 ? all_upper : all_lower; }

    // The lipids of leaflet l: the asked count, else the area's at the area per lipid; less
    // those the proteins' footprints displace (sets the leaflet's area outside them).
    uint64_t count_leaflet(int l) {
        b.lipid_area[l] = area - (proteins.empty() ? 0.0 : footprint(l).area());
        need(b.lipid_area[l] > rq.area_per_lipid, "the proteins leave no room for lipids in the membrane");
        full[l] = cut[l] ? cut_count[l] : asked_count[l] > 0 ? asked_count[l] : uint64_t(std::llround(area / rq.area_per_lipid));
        const uint64_t n = proteins.empty() ? full[l] : uint64_t(std::llround(b.lipid_area[l] / (area / double(std::max<uint64_t>(full[l], 1)))));
        need(n >= 1, fmt::format("the membrane ({:g} x {:g} Å) is too small for one lipid per leaflet at {:g} Å² per lipid", lx, ly, rq.area_per_lipid));
        need(n <= 200'000'000ull, "more than 2e8 lipids per leaflet");
        b.lipids[l] = n;
        return n;
    }

    void lay_out_leaflet(int l, const Footprint& blocked, uint64_t n) {
        // Where lipids go: cut from the tiling (cut_leaflets), the patch's own positions tiled
        // over the box (scaled to the area per lipid) when the leaflet's main species is a
        // periodic patch and the box is whole tiles of it, else a staggered lattice.
        std::vector<Slot> slots = cut[l] ? std::move(cut_slots[l]) : tile_species[l] >= 0 ? tile_slots(l, blocked, n) : lattice_slots(blocked, n);
        // Too few slots (proteins): random points outside the footprints make up the count.
        for (uint64_t tries = 0; slots.size() < n && tries < 1000 * n; ++tries) {
            const double x = rng.uniform() * lx, y = rng.uniform() * ly;
            if (!proteins.empty() && blocked.covers(x, y)) continue;
            slots.push_back({Vec3(float(x), float(y), 0.0f), -1});
        }
        need(slots.size() >= n, "could not lay out the lipids around the proteins (too little room)");
        pose_lipids(l, slots, n);
    }

    // ---- cutting the tiling at the box's edges ----
    // A box that is not whole tiles is cut from the tiling: the tiling's lipids whose centroid
    // (x, y) falls inside [0, lx) x [0, ly) once the tiling is shifted by an offset (fractions
    // of the tile, on a cut_offsets x cut_offsets grid). Where the box's edges meet through the
    // periodic boundary, lipids of unrelated parts of the patch face each other (the seam), and
    // the count is the area's only up to the lipids the cut halves. So, for every offset: the
    // atom pairs under the tolerance between lipids near the seams are counted (both leaflets
    // together: their tails meet at the mid-plane), then the lipids over the count are taken
    // out, each time the one in the most such pairs (then the one nearest the box's edge); the
    // offset left with the fewest pairs wins (the first on a tie; one short of the count weighs
    // more than any number of pairs). A leaflet still short of its count gets lipids in its
    // largest gaps (fill_gaps). No random draws: the same box gives the same cut on every seed.
    static constexpr int cut_offsets = 8;

    void cut_leaflets(const std::vector<Footprint>& blocked, const uint64_t n[2]) {
        const double lz = z_hi - z_lo;
        // The seams' reach: two lipids whose centroids are farther apart than twice the largest
        // lateral reach of a conformer (plus the tolerance) cannot touch.
        double reach = 0;
        for (int l = 0; l < 2; ++l) {
            if (tile_species[l] < 0) continue;
            for (const Conformer& c : leaflet_species[l][size_t(tile_species[l])].conformers)
                for (size_t a = 0; a < c.file.x.size(); ++a)
                    reach = std::max(reach, std::hypot(c.file.x[a] - c.centroid.x, c.file.y[a] - c.centroid.y));
        }
        const double band = 2 * reach + rq.tolerance;
        const auto seam_distance = [&](const Vec3& p) {
            return std::min(std::min(double(p.x), lx - double(p.x)), std::min(double(p.y), ly - double(p.y)));
        };
        double best_cost = std::numeric_limits<double>::infinity();
        std::vector<Slot> best[2];
        uint64_t best_trimmed[2] = {0, 0}, best_pairs = 0;
        for (int k = 0; k < cut_offsets * cut_offsets; ++k) {
            const double fx = double(k % cut_offsets) / cut_offsets, fy = double(k / cut_offsets) / cut_offsets;
            std::vector<Slot> laid[2];
            for (int l = 0; l < 2; ++l)
                if (tile_species[l] >= 0) laid[l] = cut_tiling(l, cut[l] ? fx : 0.0, cut[l] ? fy : 0.0, blocked[size_t(l)]);
            // The atoms of the lipids near the seams, grouped by lipid.
            std::vector<double> points;
            std::vector<int64_t> group;
            std::vector<std::pair<int, uint32_t>> lipid_of; // group -> (leaflet, slot)
            for (int l = 0; l < 2; ++l)
                for (uint32_t i = 0; i < laid[l].size(); ++i) {
                    if (seam_distance(laid[l][i].p) >= band) continue;
                    const Conformer& c = leaflet_species[l][size_t(tile_species[l])].conformers[size_t(laid[l][i].conformer)];
                    const double zc = l == 0 ? c.height : -c.height;
                    for (size_t a = 0; a < c.file.x.size(); ++a) {
                        points.insert(points.end(), {c.file.x[a] - c.centroid.x + laid[l][i].p.x, c.file.y[a] - c.centroid.y + laid[l][i].p.y,
                                                     c.file.z[a] - c.centroid.z + zc});
                        group.push_back(int64_t(lipid_of.size()));
                    }
                    lipid_of.push_back({l, i});
                }
            std::vector<std::pair<uint32_t, uint32_t>> pairs; // lipid groups in contact, one entry per atom pair
            if (!points.empty()) {
                NeighbourQuery query;
                query.radius = rq.tolerance;
                query.groups = group.data();
                const double box[3] = {lx, ly, lz};
                query.box = box;
                query.threads = 1;
                const NeighbourPairs near = find_neighbour_pairs(points.data(), points.size() / 3, query);
                for (size_t p = 0; p < near.count(); ++p)
                    pairs.push_back({uint32_t(group[size_t(near.pairs[2 * p])]), uint32_t(group[size_t(near.pairs[2 * p + 1])])});
            }
            // Take out the lipids over the count, the most contacts first.
            std::vector<uint64_t> contacts(lipid_of.size(), 0);
            for (const auto& [i, j] : pairs) { ++contacts[i]; ++contacts[j]; }
            std::vector<std::vector<uint32_t>> partners(lipid_of.size());
            for (const auto& [i, j] : pairs) { partners[i].push_back(j); partners[j].push_back(i); }
            std::vector<uint8_t> out[2];
            uint64_t trimmed[2] = {0, 0};
            double cost = 0;
            for (int l = 0; l < 2; ++l) out[l].assign(laid[l].size(), 0);
            for (int l = 0; l < 2; ++l) {
                if (!cut[l]) continue;
                for (uint64_t kept = laid[l].size(); kept > n[l]; --kept) {
                    // The worst lipid of this leaflet near the seams (else the nearest the edge).
                    int64_t worst = -1;
                    for (uint32_t g = 0; g < lipid_of.size(); ++g) {
                        if (lipid_of[g].first != l || out[l][lipid_of[g].second]) continue;
                        if (worst < 0) { worst = g; continue; }
                        const uint32_t w = uint32_t(worst);
                        const double dg = seam_distance(laid[l][lipid_of[g].second].p), dw = seam_distance(laid[l][lipid_of[w].second].p);
                        if (contacts[g] > contacts[w] || (contacts[g] == contacts[w] && dg < dw)) worst = g;
                    }
                    if (worst < 0) { // none near the seams: the one nearest the box's edge
                        uint32_t at = 0;
                        double d = std::numeric_limits<double>::infinity();
                        for (uint32_t i = 0; i < laid[l].size(); ++i)
                            if (!out[l][i] && seam_distance(laid[l][i].p) < d) { d = seam_distance(laid[l][i].p); at = i; }
                        out[l][at] = 1;
                    } else {
                        out[l][lipid_of[size_t(worst)].second] = 1;
                        for (uint32_t j : partners[size_t(worst)])
                            if (!out[lipid_of[j].first][lipid_of[j].second]) --contacts[j];
                        contacts[size_t(worst)] = 0;
                    }
                    ++trimmed[l];
                }
                if (laid[l].size() < n[l]) cost += 1e12 * double(n[l] - laid[l].size());
            }
            uint64_t left = 0;
            for (const auto& [i, j] : pairs)
                left += !out[lipid_of[i].first][lipid_of[i].second] && !out[lipid_of[j].first][lipid_of[j].second];
            cost += double(left);
            if (cost < best_cost) {
                best_cost = cost;
                best_pairs = left;
                for (int l = 0; l < 2; ++l) {
                    best[l].clear();
                    for (uint32_t i = 0; i < laid[l].size(); ++i)
                        if (!out[l][i]) best[l].push_back(laid[l][i]);
                    best_trimmed[l] = trimmed[l];
                }
                b.cut_offset[0] = fx;
                b.cut_offset[1] = fy;
            }
        }
        release_neighbour_workspace();
        b.cut_seam_pairs = best_pairs;
        for (int l = 0; l < 2; ++l) {
            if (!cut[l]) continue;
            const LeafletSpecies& t = leaflet_species[l][size_t(tile_species[l])];
            b.cut_trimmed[l] = best_trimmed[l];
            cut_slots[l] = std::move(best[l]);
            b.cut_added[l] = fill_gaps(l, cut_slots[l], n[l], blocked[size_t(l)]);
            if (!proteins.empty()) b.lipid_area[l] = area - blocked[size_t(l)].area();
            notes.push_back(fmt::format("{} leaflet: {} lipids; the tiling's offset {:g}, {:g} of a tile ({:.2f}, {:.2f} Å) of {} tried, the one with the fewest contacts at the seams; "
                                        "{} taken out at the seams, {} put into the largest gaps; {} atom pairs under {:g} Å near the seams before the solver",
                                        l == 0 ? "upper" : "lower", cut_slots[l].size(), b.cut_offset[0], b.cut_offset[1],
                                        b.cut_offset[0] * t.period[0] * cut_scale(l), b.cut_offset[1] * t.period[1] * cut_scale(l),
                                        cut_offsets * cut_offsets, b.cut_trimmed[l], b.cut_added[l], b.cut_seam_pairs, rq.tolerance));
        }
    }

    // The scale from the patch to a cut leaflet's tiling (its lipids cut_tile_apl apart).
    double cut_scale(int l) const { return tile_scale[l] * std::sqrt(cut_tile_apl[l] / rq.area_per_lipid); }

    // The tiling of leaflet l's patch shifted by fx, fy of a tile: the tile species' lipids of
    // that leaflet whose centroid falls inside the box and outside `blocked` (with proteins).
    std::vector<Slot> cut_tiling(int l, double fx, double fy, const Footprint& blocked) const {
        std::vector<Slot> slots;
        const LeafletSpecies& t = leaflet_species[l][size_t(tile_species[l])];
        const double px = t.period[0], py = t.period[1], scale = cut_scale(l);
        const double dx = fx * px * scale, dy = fy * py * scale;
        const int64_t tx = int64_t(std::ceil((lx + dx) / (scale * px))), ty = int64_t(std::ceil((ly + dy) / (scale * py)));
        for (int64_t j = 0; j < ty; ++j)
            for (int64_t i = 0; i < tx; ++i)
                for (uint32_t c = 0; c < t.conformers.size(); ++c) {
                    if ((t.conformers[c].up.z > 0) != (l == 0)) continue;
                    const Vec3 o = t.conformers[c].centroid;
                    const double x = (o.x - px * std::floor(o.x / px) + double(i) * px) * scale - dx;
                    const double y = (o.y - py * std::floor(o.y / py) + double(j) * py) * scale - dy;
                    if (x < 0 || y < 0 || x >= lx || y >= ly) continue;
                    if (!proteins.empty() && blocked.covers(x, y)) continue;
                    slots.push_back({Vec3(float(x), float(y), 0.0f), int32_t(c)});
                }
        return slots;
    }

    // Adds lipids to `slots` until it holds n, each at the point of a 1 Å raster (outside
    // `blocked`) farthest from every lipid's centroid (periodic; the first such point on a tie),
    // as the patch's lipid of this leaflet nearest that point's place in the tile (shifted by the
    // cut's offset). Returns how many it added.
    uint64_t fill_gaps(int l, std::vector<Slot>& slots, uint64_t n, const Footprint& blocked) const {
        if (slots.size() >= n) return 0;
        const LeafletSpecies& t = leaflet_species[l][size_t(tile_species[l])];
        const double px = t.period[0], py = t.period[1], scale = cut_scale(l);
        const double cell = 10.0; // Å, the bucket grid's cells: gaps are measured up to this
        const int gx = std::max(1, int(lx / cell)), gy = std::max(1, int(ly / cell));
        const double hx = lx / gx, hy = ly / gy;
        std::vector<std::vector<uint32_t>> bucket(size_t(gx) * size_t(gy));
        const auto bucket_of = [&](double x, double y) {
            const int i = std::clamp(int(x / hx), 0, gx - 1), j = std::clamp(int(y / hy), 0, gy - 1);
            return size_t(j) * size_t(gx) + size_t(i);
        };
        for (uint32_t s = 0; s < slots.size(); ++s) bucket[bucket_of(slots[s].p.x, slots[s].p.y)].push_back(s);
        uint64_t added = 0;
        while (slots.size() < n) {
            double far = -1, at_x = 0, at_y = 0;
            for (double y = 0.5; y < ly; y += 1.0)
                for (double x = 0.5; x < lx; x += 1.0) {
                    if (!proteins.empty() && blocked.covers(x, y)) continue;
                    double d2 = cell * cell;
                    const int ci = std::clamp(int(x / hx), 0, gx - 1), cj = std::clamp(int(y / hy), 0, gy - 1);
                    for (int dj = -1; dj <= 1; ++dj)
                        for (int di = -1; di <= 1; ++di) {
                            const int i = ((ci + di) % gx + gx) % gx, j = ((cj + dj) % gy + gy) % gy;
                            for (uint32_t s : bucket[size_t(j) * size_t(gx) + size_t(i)]) {
                                double ddx = x - slots[s].p.x, ddy = y - slots[s].p.y;
                                ddx -= lx * std::round(ddx / lx);
                                ddy -= ly * std::round(ddy / ly);
                                d2 = std::min(d2, ddx * ddx + ddy * ddy);
                            }
                        }
                    if (d2 > far) { far = d2; at_x = x; at_y = y; }
                }
            need(far >= 0, "could not lay out the lipids around the proteins (too little room)");
            // The patch's lipid of this leaflet nearest the point's place in the tile.
            const double ux = (at_x + b.cut_offset[0] * px * scale) / scale, uy = (at_y + b.cut_offset[1] * py * scale) / scale;
            int32_t pick = -1;
            double best = std::numeric_limits<double>::infinity();
            for (uint32_t c = 0; c < t.conformers.size(); ++c) {
                if ((t.conformers[c].up.z > 0) != (l == 0)) continue;
                double ddx = ux - t.conformers[c].centroid.x, ddy = uy - t.conformers[c].centroid.y;
                ddx -= px * std::round(ddx / px);
                ddy -= py * std::round(ddy / py);
                if (ddx * ddx + ddy * ddy < best) { best = ddx * ddx + ddy * ddy; pick = int32_t(c); }
            }
            slots.push_back({Vec3(float(at_x), float(at_y), 0.0f), pick});
            bucket[bucket_of(at_x, at_y)].push_back(uint32_t(slots.size() - 1));
            ++added;
        }
        return added;
    }

    // The tiling species' own lipids of leaflet l, tiled over the box (scaled to the area per
    // lipid) from its corner; may set the leaflet's count `n` (whole tiles) and its area outside
    // the proteins.
    std::vector<Slot> tile_slots(int l, const Footprint& blocked, uint64_t& n) {
        std::vector<Slot> slots;
        const LeafletSpecies& t = leaflet_species[l][size_t(tile_species[l])];
        const float side = l == 0 ? 1.0f : -1.0f; // the patch's conformers of this leaflet
        std::vector<uint32_t> mine;
        for (uint32_t c = 0; c < t.conformers.size(); ++c)
            if (t.conformers[c].up.z * side > 0) mine.push_back(c);
        const double px = t.period[0], py = t.period[1];
        const double scale = tile_scale[l];
        const int64_t tx = int64_t(std::ceil(lx / (scale * px))), ty = int64_t(std::ceil(ly / (scale * py)));
        for (int64_t j = 0; j < ty; ++j)
            for (int64_t i = 0; i < tx; ++i)
                for (uint32_t c : mine) {
                    const Vec3 o = t.conformers[c].centroid;
                    const double x = (o.x - px * std::floor(o.x / px) + double(i) * px) * scale;
                    const double y = (o.y - py * std::floor(o.y / py) + double(j) * py) * scale;
                    if (x >= lx || y >= ly) continue;
                    // The patch's own lipids go where their centroid is outside the proteins'
                    // footprints grown by half a lipid's width.
                    if (!proteins.empty() && blocked.covers(x, y)) continue;
                    slots.push_back({Vec3(float(x), float(y), 0.0f), int32_t(c)});
                }
        // Whole tiles: every slot is a lipid, so the count is the tiles' (the area per lipid
        // exactly as asked outside the proteins, up to the footprint's raster). Else (another
        // patch decided the box) the count is the area's and the slots cut at the box's edges
        // are made up by lay_out_leaflet.
        if (whole_tiles[l]) n = slots.size();
        need(n >= 1, "the proteins leave no room for lipids in the membrane");
        b.lipids[l] = n;
        // The leaflet's area outside the proteins is then that outside the grown footprints
        // (the tiles' lipids were removed from those): the area per lipid stays as asked.
        if (!proteins.empty()) b.lipid_area[l] = area - blocked.area();
        return slots;
    }

    // A staggered lattice of at least n points outside `blocked` (denser until it holds them).
    std::vector<Slot> lattice_slots(const Footprint& blocked, uint64_t n) const {
        std::vector<Slot> slots;
        double density = double(n) / area;
        for (int attempt = 0; attempt < 60; ++attempt) {
            slots.clear();
            const int64_t ny = std::max<int64_t>(1, int64_t(std::ceil(std::sqrt(density * area * ly / lx))));
            const int64_t nx = std::max<int64_t>(1, int64_t(std::ceil(density * area / double(ny))));
            const double sx = lx / double(nx), sy = ly / double(ny);
            for (int64_t j = 0; j < ny; ++j)
                for (int64_t i = 0; i < nx; ++i) {
                    const double x = (double(i) + 0.25 + 0.5 * double(j % 2)) * sx, y = (double(j) + 0.5) * sy;
                    if (!proteins.empty() && blocked.covers(x, y)) continue;
                    slots.push_back({Vec3(float(x), float(y), 0.0f), -1});
                }
            if (slots.size() >= n) break;
            density *= 1.05;
        }
        return slots;
    }

    // n of the slots, at random, each given a species (exact counts), a conformer and a pose.
    void pose_lipids(int l, const std::vector<Slot>& slots, uint64_t n) {
        const std::vector<LeafletSpecies>& species = leaflet_species[l];
        const int32_t tile = tile_species[l];
        // A random subset of n slots, kept in their order (neighbours stay close in the molecule
        // list).
        std::vector<uint8_t> take(slots.size(), 0);
        {
            std::vector<uint32_t> idx(slots.size());
            std::iota(idx.begin(), idx.end(), 0u);
            for (size_t i = 0; i < n; ++i) std::swap(idx[i], idx[i + rng.below(idx.size() - i)]);
            for (size_t i = 0; i < n; ++i) take[idx[i]] = 1;
        }
        const double jitter = 0.1 * std::sqrt(rq.area_per_lipid);
        // Species per lipid: exact counts by largest remainder, in shuffled positions.
        std::vector<double> fractions;
        for (const LeafletSpecies& s : species) fractions.push_back(s.fraction);
        const std::vector<uint64_t> per_species = largest_remainder(n, fractions);
        std::vector<uint32_t> which;
        for (size_t s = 0; s < species.size(); ++s) which.insert(which.end(), per_species[s], uint32_t(s));
        for (size_t i = 0; i + 1 < which.size(); ++i) std::swap(which[i], which[i + rng.below(which.size() - i)]);
        size_t k = 0;
        for (size_t p = 0; p < slots.size(); ++p) {
            if (!take[p]) continue;
            LipidPose pose;
            pose.species = which[k++];
            if (int32_t(pose.species) == tile && slots[p].conformer >= 0) {
                // The patch's own lipid, as it sat there.
                pose.conformer = uint32_t(slots[p].conformer);
                pose.centre_xy = slots[p].p;
                pose.spin = 0;
            } else if (const auto g = grafts.find({l, pose.species}); g != grafts.end() && slots[p].conformer >= 0 &&
                                                                     g->second[size_t(slots[p].conformer)] >= 0) {
                // Another species grafted onto the tiling lipid of the slot (graft_species), as
                // that lipid sat there.
                pose.conformer = uint32_t(g->second[size_t(slots[p].conformer)]);
                pose.centre_xy = slots[p].p;
                pose.spin = 0;
            } else if (tile >= 0 && species[pose.species].conformers[0].patch && slots[p].conformer >= 0) {
                // Another patch species in a tiled leaflet: one of its conformers of this
                // leaflet, in the orientation it had in its own patch, over the slot. (Measured
                // and lost: the conformer whose shared atoms best overlay the tiling lipid's
                // left 1.6-1.8x more pairs, docs/bilayer.md "Mixed leaflets".)
                const LeafletSpecies& sp = species[pose.species];
                std::vector<uint32_t> mine;
                for (uint32_t c = 0; c < sp.conformers.size(); ++c)
                    if ((sp.conformers[c].up.z > 0) == (l == 0)) mine.push_back(c);
                pose.conformer = mine.empty() ? uint32_t(rng.below(sp.conformers.size())) : mine[rng.below(mine.size())];
                pose.centre_xy = slots[p].p;
                pose.spin = 0;
            } else {
                pose.conformer = uint32_t(rng.below(species[pose.species].conformers.size()));
                const double jx = (rng.uniform() - 0.5) * 2 * jitter, jy = (rng.uniform() - 0.5) * 2 * jitter;
                pose.centre_xy = Vec3(float(slots[p].p.x + jx), float(slots[p].p.y + jy), 0.0f);
                pose.spin = float(2 * pi * rng.uniform());
            }
            poses[l].push_back(pose);
        }
    }

    // Lipids each protein displaced: the full leaflets' counts less the counts laid out, shared
    // among the copies by their footprint areas.
    void share_displaced() {
        const uint64_t displaced = (full[0] - std::min(full[0], b.lipids[0])) + (full[1] - std::min(full[1], b.lipids[1]));
        if (!proteins.empty()) {
            const double total = std::accumulate(protein_area.begin(), protein_area.end(), 0.0);
            std::vector<double> share;
            for (double a : protein_area) share.push_back(total > 0 ? a / total : 1.0 / double(protein_area.size()));
            b.displaced = largest_remainder(displaced, share);
            for (const PlacedProtein& p : proteins) b.protein_names.push_back(p.name);
        }
    }

    // The structure of conformer c of species s in leaflet l, with the poses of its lipids
    // (none: no structure).
    void add_conformer_structure(int l, uint32_t s, uint32_t c) {
        const std::vector<LeafletSpecies>& species = leaflet_species[l];
        const Vec3 normal(0.0f, 0.0f, l == 0 ? 1.0f : -1.0f);
        std::vector<std::pair<Vec3, Quat>> mine;
        const Conformer& conf = species[s].conformers[c];
        const PackStructureFile& f = conf.file;
        const Vec3 head_body = Vec3(float(f.x[conf.head]), float(f.y[conf.head]), float(f.z[conf.head])) - conf.centroid;
        std::vector<double> mass(f.x.size());
        for (size_t a = 0; a < f.x.size(); ++a) mass[a] = element_mass(f.elements[a]);
        for (const LipidPose& p : poses[l]) {
            if (p.species != s || p.conformer != c) continue;
            const Quat q = upright(conf.up, normal, p.spin);
            // The centroid over the lattice point, at its patch height, or so that the
            // head atom lies on the leaflet's plane.
            const float height = conf.patch ? conf.height : float(z_plane[l]) - glm::dot(head_body, conf.up);
            const Vec3 centre(p.centre_xy.x, p.centre_xy.y, l == 0 ? height : -height);
            mine.push_back({centre, q});
            if (rq.water > 0) {
                const glm::mat3 r = glm::mat3_cast(q);
                for (size_t a = 0; a < f.x.size(); ++a) {
                    const Vec3 w = world_point(r, centre, Vec3(float(f.x[a]), float(f.y[a]), float(f.z[a])) - conf.centroid);
                    add_solute(w, mass[a], f.elements[a]);
                }
            }
        }
        if (mine.empty()) return;
        const PackStructure st = posed_structure(f, mine.size(), l == 0 ? 'U' : 'L');
        add_structure(st, f, l == 0 ? BilayerRole::upper_lipid : BilayerRole::lower_lipid, &conf,
                      species[s].label, std::move(mine));
        b.net_charge += species[s].charge * double(st.number);
    }

    // A structure of `number` molecules of f that the builder poses (the packer places none of
    // them), free to straddle the box's x/y edges, written in chain `chain`.
    static PackStructure posed_structure(const PackStructureFile& f, size_t number, char chain) {
        PackStructure st;
        st.path = f.path;
        st.number = number;
        st.place = false;
        st.inside_periodic_box = false;
        st.resnumbers = 3;
        st.chain = chain;
        return st;
    }

    // Appends a structure with what the bilayer keeps of it (a lipid: its species, head and
    // chain-end atoms, poses and axis; anything else: none of those).
    void add_structure(const PackStructure& st, const PackStructureFile& f, BilayerRole role,
                       const Conformer* lipid, const std::string& species_label,
                       std::vector<std::pair<Vec3, Quat>> poses_of_molecules) {
        in.structures.push_back(st);
        b.files.push_back(f);
        b.role.push_back(role);
        b.species.push_back(species_label);
        b.head_atom.push_back(lipid ? lipid->head : 0);
        b.tail_atom[0].push_back(lipid ? lipid->tail[0] : 0);
        b.tail_atom[1].push_back(lipid ? lipid->tail[1] : 0);
        structure_poses.push_back(std::move(poses_of_molecules));
        structure_up.push_back(lipid ? lipid->up : Vec3(0.0f));
    }

    // A solute atom at w: kept for the water tiling (with its radius for --radii vdw) and
    // counted into the volume of the water slab it lies in (the counted water model).
    void add_solute(const Vec3& w, double mass, const std::string& element) {
        if (rq.water <= 0) return;
        solute_xyz.insert(solute_xyz.end(), {double(w.x), double(w.y), double(w.z)});
        if (rq.radii == "vdw") solute_radius.push_back(bilayer_atom_radius(element, rq.radius_scale, rq.hydrogen_radius));
        const double wz = w.z;
        const double v = mass / solute_density * cubic_angstrom_per_dalton;
        if (wz >= b.water_from) solute_volume[0] += v;
        else if (wz <= -b.water_from) solute_volume[1] += v;
    }

    WaterSource read_water() const { return read_water_source(rq.water_file.empty() ? default_water_box : rq.water_file); }

    // Water or ions posed by the tiling, held in the slab by its two planes only (no wall at
    // the lateral periodic boundary).
    void add_posed_slab_structure(const PackStructureFile& f, std::vector<std::pair<Vec3, Quat>> at, BilayerRole role, char chain) {
        if (at.empty()) return;
        PackStructure st = posed_structure(f, at.size(), chain);
        Constraint over, below;
        over.shape = below.shape = ConstraintShape::plane;
        over.p[2] = below.p[2] = 1; // the normal z
        over.p[3] = b.water_from;
        below.p[3] = (z_hi - z_lo) - b.water_from;
        below.outside = true;
        st.constraints.push_back({over, {}});
        st.constraints.push_back({below, {}});
        add_structure(st, f, role, nullptr, "", std::move(at));
    }

    // One slab of water and ions from the upper surface through the periodic boundary to the
    // lower one (z in [water_from, box - water_from] before they are wrapped back): no wall
    // where the two sides meet, so no layer missing there.
    void add_slab_structure(const PackStructureFile& f, uint64_t number, BilayerRole role, char chain) {
        if (number == 0) return;
        PackStructure st;
        st.path = f.path;
        st.number = number;
        st.inside_periodic_box = false;
        st.resnumbers = 3;
        st.chain = chain;
        st.jitter = 0.5; // a liquid, not the lattice's layers
        Constraint box;
        box.shape = ConstraintShape::box;
        box.p[0] = 0; box.p[1] = 0;
        box.p[3] = lx; box.p[4] = ly;
        box.p[2] = b.water_from;
        box.p[5] = (z_hi - z_lo) - b.water_from;
        st.constraints.push_back({box, {}});
        add_structure(st, f, role, nullptr, "", {});
    }

    const BilayerRequest& rq;
    BilayerBuild& b;
    std::vector<std::string>& notes;
    PackInput& in;
    Random rng;
    double lx = 0, ly = 0, area = 0;               // Å, Å^2: the box in the plane
    double z_hi = 0, z_lo = 0;                     // Å, the box along z
    std::vector<LeafletSpecies> leaflet_species[2];
    int32_t tile_species[2] = {-1, -1};            // the species a leaflet is tiled from, or -1
    double tile_scale[2] = {1, 1};
    bool whole_tiles[2] = {false, false};          // the box is whole tiles of this leaflet's patch
    bool cut[2] = {false, false};                  // the leaflet is cut from its patch's tiling (cut_leaflets)
    std::vector<Slot> cut_slots[2];                // a cut leaflet's lipids, from cut_leaflets
    uint64_t asked_count[2] = {0, 0};              // the lipids asked per leaflet (counts given), else 0
    uint64_t cut_count[2] = {0, 0};                // a cut leaflet's lipids without proteins (plan_cut)
    double cut_tile_apl[2] = {0, 0};               // Å², a cut leaflet's tiling's area per lipid (plan_cut)
    double z_plane[2] = {0, 0};                    // Å, the phosphate planes' distances from z = 0
    std::vector<PlacedProtein> proteins;
    std::vector<glm::dvec2> centres;               // per copy: where its centroid goes
    Footprint all_upper, all_lower;                // the proteins' footprints per leaflet
    std::vector<double> protein_area;              // per copy, both leaflets
    std::vector<LipidPose> poses[2];
    // graft_species: per (leaflet, species), per conformer of the tiling species, the species'
    // conformer grafted onto it (-1: none)
    std::map<std::pair<int, uint32_t>, std::vector<int32_t>> grafts;
    uint64_t full[2] = {0, 0};                     // lipids of a leaflet without proteins
    // Per structure: the poses of its molecules (position of the centroid, orientation).
    std::vector<std::vector<std::pair<Vec3, Quat>>> structure_poses;
    std::vector<Vec3> structure_up;                // per structure: the lipid's up axis (body frame), else zero
    double solute_volume[2] = {0, 0};              // Å^3 of lipid and protein atoms inside each water slab
    std::vector<double> solute_xyz;                // with water: the lipid and protein atoms, 3 per atom (Å)
    std::vector<float> solute_radius;              // with water and --radii vdw: their radii (Å)
};

} // namespace

float bilayer_atom_radius(const std::string& element, double scale, double hydrogen_radius) {
    if (element == "H" || element == "h" || element == "D" || element == "d") return float(hydrogen_radius);
    return float(scale * double(vdw_radius(element)));
}

const char* bilayer_role_name(BilayerRole role) {
    switch (role) {
    case BilayerRole::upper_lipid: return "upper leaflet";
    case BilayerRole::lower_lipid: return "lower leaflet";
    case BilayerRole::water: return "water";
    case BilayerRole::sodium: return "Na+";
    case BilayerRole::chloride: return "Cl-";
    case BilayerRole::protein: return "protein";
    }
    return "?";
}

// The steps in order: the box in the plane, the lipid species and the tiles they set, the
// phosphate planes, the box along z, the proteins and their footprints, the lipids of each
// leaflet, then the input's structures (lipids, proteins, water and ions) and the scene.
BilayerBuild build_bilayer(const BilayerRequest& rq) {
    check_request(rq);
    BilayerBuild b;
    BilayerBuilder builder(rq, b);
    builder.size_plane();
    builder.read_lipids();
    builder.measure_patch_axes();
    builder.choose_tiles();
    builder.graft_species();
    builder.place_phosphate_planes();
    builder.size_box_along_z();
    builder.place_proteins();
    builder.lay_out_leaflets();
    builder.add_lipid_structures();
    builder.add_protein_structures();
    builder.add_water_and_ions();
    builder.make_scene();
    return b;
}

BilayerQuality measure_bilayer(const BilayerBuild& b, const PackScene& pack, const float* x,
                               const float* y, const float* z) {
    BilayerQuality q;
    const Scene& scene = pack.scene;
    const std::vector<uint32_t> first = atom_offsets(scene);
    std::vector<double> cosines[2];
    double head_sum[2] = {0, 0};
    uint64_t heads[2] = {0, 0};
    double solute_top = -1e300, solute_bottom = 1e300; // farthest lipid/protein atoms per side
    uint64_t waters[2] = {0, 0};
    // Protein footprints in the measured coordinates, per 4 Å slice of z.
    const double lx = b.box[0], ly = b.box[1], zlo = b.input.pbc_lo[2];
    const int slices = std::max(1, int(std::ceil(b.box[2] / 4.0)));
    const double height = b.box[2];
    auto wrap = [&](double v) { return v - height * std::floor((v - zlo) / height); }; // into [lo, hi)
    std::vector<Footprint> protein_slice;
    bool any_protein = false;
    for (BilayerRole r : b.role) any_protein |= r == BilayerRole::protein;
    if (any_protein) protein_slice.assign(size_t(slices), Footprint(lx, ly));
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const size_t s = pack.structure_of[m];
        const BilayerRole role = b.role[s];
        if (role == BilayerRole::protein) {
            for (uint32_t a = first[m]; a < first[m + 1]; ++a) {
                const double wx = x[a] - lx * std::floor(x[a] / lx), wy = y[a] - ly * std::floor(y[a] / ly);
                const int k = std::clamp(int((z[a] - zlo) / 4.0), 0, slices - 1);
                protein_slice[size_t(k)].paint_disc(wx, wy, footprint_radius(b.input.tolerance) - 1.0);
            }
        }
    }
    for (Footprint& f : protein_slice) f.fill_enclosed();
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const size_t s = pack.structure_of[m];
        const BilayerRole role = b.role[s];
        const Molecule& mol = scene.molecules[m];
        if (role == BilayerRole::upper_lipid || role == BilayerRole::lower_lipid) {
            const int l = role == BilayerRole::upper_lipid ? 0 : 1;
            const uint32_t h = first[m] + b.head_atom[s];
            const uint32_t ta = first[m] + b.tail_atom[0][s], tb = first[m] + b.tail_atom[1][s];
            Vec3 axis = Vec3(x[h], y[h], z[h]) - 0.5f * (Vec3(x[ta], y[ta], z[ta]) + Vec3(x[tb], y[tb], z[tb]));
            if (ta == h || glm::length(axis) < 1e-3f) axis = mol.orientation * scene.types[mol.type].up;
            axis = glm::normalize(axis);
            cosines[l].push_back(l == 0 ? axis.z : -axis.z);
            head_sum[l] += z[h];
            ++heads[l];
            const double plane = l == 0 ? b.z_upper : b.z_lower;
            q.head_offset_max = std::max(q.head_offset_max, std::abs(double(z[h]) - plane));
        }
        if (role == BilayerRole::upper_lipid || role == BilayerRole::lower_lipid || role == BilayerRole::protein) {
            for (uint32_t a = first[m]; a < first[m + 1]; ++a) {
                solute_top = std::max(solute_top, double(z[a]));
                solute_bottom = std::min(solute_bottom, double(z[a]));
                if (any_protein && role != BilayerRole::protein) {
                    const double wx = x[a] - lx * std::floor(x[a] / lx), wy = y[a] - ly * std::floor(y[a] / ly);
                    const int k = std::clamp(int((z[a] - zlo) / 4.0), 0, slices - 1);
                    if (protein_slice[size_t(k)].covers(wx, wy)) ++q.lipid_atoms_in_protein;
                }
            }
        }
        if (role == BilayerRole::water || role == BilayerRole::sodium || role == BilayerRole::chloride)
            for (uint32_t a = first[m]; a < first[m + 1]; ++a)
                if (std::abs(z[a] - height * std::round(z[a] / height)) < hydrophobic_core) ++q.water_atoms_in_core;
    }
    // Water slabs, with the volume of the solute atoms in them; bulk slabs beyond the solutes.
    const double slab[2][2] = {{b.water_from, b.input.pbc_hi[2]}, {b.input.pbc_lo[2], -b.water_from}};
    double solute_volume[2] = {0, 0};
    std::vector<double> solute_z[2];
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const BilayerRole role = b.role[pack.structure_of[m]];
        if (role != BilayerRole::upper_lipid && role != BilayerRole::lower_lipid && role != BilayerRole::protein) continue;
        const MoleculeType& t = scene.types[scene.molecules[m].type];
        for (uint32_t a = first[m]; a < first[m + 1]; ++a) {
            const double za = wrap(z[a]);
            solute_z[za >= 0 ? 0 : 1].push_back(za);
            for (int k = 0; k < 2; ++k)
                if (za >= slab[k][0] && za < slab[k][1])
                    solute_volume[k] += element_mass(t.atoms[a - first[m]].element) / solute_density * cubic_angstrom_per_dalton;
        }
    }
    for (int k = 0; k < 2; ++k) {
        std::vector<double>& v = solute_z[k];
        double edge = 0;
        if (!v.empty()) {
            const size_t at = k == 0 ? size_t(0.999 * double(v.size() - 1)) : size_t(0.001 * double(v.size() - 1));
            std::nth_element(v.begin(), v.begin() + ptrdiff_t(at), v.end());
            edge = v[at];
        }
        q.bulk[k][0] = k == 0 ? std::max(edge, 0.0) : b.input.pbc_lo[2];
        q.bulk[k][1] = k == 0 ? b.input.pbc_hi[2] : std::min(edge, 0.0);
    }
    uint64_t bulk_waters[2] = {0, 0};
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const size_t s = pack.structure_of[m];
        if (b.role[s] != BilayerRole::water) continue;
        const double oz = wrap(z[first[m]]); // the oxygen (first atom of the water's residue)
        for (int k = 0; k < 2; ++k) {
            if (oz >= slab[k][0] && oz < slab[k][1]) ++waters[k];
            if (oz >= q.bulk[k][0] && oz < q.bulk[k][1]) ++bulk_waters[k];
        }
    }
    const double water_volume = water_molar_mass * cubic_angstrom_per_dalton; // Å^3 at 1 g/cm^3
    for (int k = 0; k < 2; ++k) {
        const double free = (slab[k][1] - slab[k][0]) * lx * ly - solute_volume[k];
        q.water_density[k] = free > 0 ? double(waters[k]) * water_volume / free : 0.0;
        const double bulk = (q.bulk[k][1] - q.bulk[k][0]) * lx * ly;
        q.bulk_density[k] = bulk > 0 ? double(bulk_waters[k]) * water_volume / bulk : 0.0;
    }
    for (int l = 0; l < 2; ++l) {
        q.area_per_lipid[l] = heads[l] ? b.lipid_area[l] / double(heads[l]) : 0.0;
        std::vector<double>& c = cosines[l];
        if (!c.empty()) {
            std::sort(c.begin(), c.end());
            q.cos_min[l] = c.front();
            q.cos_median[l] = c[c.size() / 2];
        }
    }
    q.thickness = heads[0] && heads[1] ? head_sum[0] / double(heads[0]) - head_sum[1] / double(heads[1]) : 0.0;
    return q;
}

} // namespace declash
