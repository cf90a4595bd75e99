// Membrane proteins: the --protein spec, the file and the footprint rule (membrane_protein.hpp),
// shared by the bilayer (bilayer.cpp) and the vesicle (vesicle_protein.cpp).
#include "declash/builders/membrane_protein.hpp"

#include <algorithm>
#include <cctype>
#include <stdexcept>

#include <fmt/format.h>

#include "declash/io/structure_io.hpp"

namespace declash {

MembraneProtein parse_membrane_protein(const std::string& spec) {
    MembraneProtein p;
    std::string rest = spec;
    const size_t colon = rest.rfind(':');
    if (colon != std::string::npos && colon + 1 < rest.size() &&
        rest.find_first_not_of("0123456789", colon + 1) == std::string::npos) {
        const std::string digits = rest.substr(colon + 1);
        // (more digits than any allowed count: refused before stoul could overflow)
        const uint64_t count = digits.size() > 9 ? uint64_t(max_protein_copies) + 1 : std::stoull(digits);
        rest.resize(colon);
        if (count == 0) throw std::invalid_argument("--protein " + spec + ": the count must be at least 1");
        if (count > max_protein_copies)
            throw std::invalid_argument(fmt::format("--protein {}: the count must be at most {}", spec, max_protein_copies));
        p.count = uint32_t(count);
    }
    const size_t at = rest.rfind('@');
    if (at != std::string::npos) {
        std::vector<double> v;
        std::string list = rest.substr(at + 1);
        size_t pos = 0;
        while (pos <= list.size()) {
            const size_t comma = std::min(list.find(',', pos), list.size());
            const std::string item = list.substr(pos, comma - pos);
            size_t used = 0;
            double d = 0;
            try { d = std::stod(item, &used); } catch (...) { used = 0; }
            if (item.empty() || used != item.size() || !std::isfinite(d))
                throw std::invalid_argument("--protein " + spec + ": '@" + list + "' is not X,Y or X,Y,Z in Å");
            v.push_back(d);
            pos = comma + 1;
        }
        if (v.size() < 2 || v.size() > 3)
            throw std::invalid_argument("--protein " + spec + ": '@" + list + "' is not X,Y or X,Y,Z in Å");
        p.positioned = true;
        p.x = v[0];
        p.y = v[1];
        p.z = v.size() == 3 ? v[2] : 0.0;
        rest.resize(at);
        if (p.count > 1) throw std::invalid_argument("--protein " + spec + ": a position and a count > 1 do not go together");
    }
    if (rest.empty()) throw std::invalid_argument("--protein " + spec + ": no file");
    p.path = rest;
    return p;
}

MembraneProteinFile read_membrane_protein(const std::string& path) {
    std::string lower = path;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (lower.find(".cif") != std::string::npos)
        throw std::runtime_error("--protein " + path + ": mmCIF proteins are not read yet; give a PDB file (e.g. gemmi convert in.cif out.pdb)");
    check_input_file(path);
    MembraneProteinFile out;
    out.file = read_pack_structure(path, "pdb", 0, true, false);
    const PackStructureFile& f = out.file;
    if (f.x.empty()) throw std::runtime_error("--protein " + path + ": no atoms");
    for (size_t a = 0; a < f.x.size(); ++a) out.centroid += glm::dvec3(f.x[a], f.y[a], f.z[a]);
    out.centroid /= double(f.x.size());
    for (size_t a = 0; a < f.x.size(); ++a)
        out.lateral_radius = std::max(out.lateral_radius, std::hypot(f.x[a] - out.centroid.x, f.y[a] - out.centroid.y));
    return out;
}

Footprint::Footprint(double lx, double ly) {
    nx = std::max(1, int(std::ceil(lx)));
    ny = std::max(1, int(std::ceil(ly)));
    hx = lx / nx;
    hy = ly / ny;
    cell.assign(size_t(nx) * ny, 0);
}

void Footprint::paint_disc(double x, double y, double r) {
    const int i0 = int(std::floor((x - r) / hx)), i1 = int(std::floor((x + r) / hx));
    const int j0 = int(std::floor((y - r) / hy)), j1 = int(std::floor((y + r) / hy));
    for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
            const double cx = (i + 0.5) * hx - x, cy = (j + 0.5) * hy - y;
            if (cx * cx + cy * cy <= r * r) at(i, j) = 1;
        }
}

void Footprint::fill_enclosed() {
    std::vector<int> label(cell.size(), -1);
    std::vector<size_t> sizes, stack;
    for (size_t start = 0; start < cell.size(); ++start) {
        if (cell[start] || label[start] >= 0) continue;
        const int id = int(sizes.size());
        size_t count = 0;
        stack.push_back(start);
        label[start] = id;
        while (!stack.empty()) {
            const size_t c = stack.back();
            stack.pop_back();
            ++count;
            const int i = int(c % nx), j = int(c / nx);
            const int ni[4] = {i + 1, i - 1, i, i}, nj[4] = {j, j, j + 1, j - 1};
            for (int k = 0; k < 4; ++k) {
                const size_t d = size_t(wrap(nj[k], ny)) * nx + size_t(wrap(ni[k], nx));
                if (!cell[d] && label[d] < 0) {
                    label[d] = id;
                    stack.push_back(d);
                }
            }
        }
        sizes.push_back(count);
    }
    if (sizes.empty()) return;
    const int outside = int(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
    for (size_t c = 0; c < cell.size(); ++c)
        if (!cell[c] && label[c] != outside) cell[c] = 1;
}

double Footprint::area() const {
    return double(std::count(cell.begin(), cell.end(), uint8_t(1))) * hx * hy;
}

Footprint Footprint::grown(double r) const {
    Footprint g = *this;
    const int ri = int(std::ceil(r / hx)), rj = int(std::ceil(r / hy));
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            if (!at(i, j)) continue;
            for (int b = -rj; b <= rj; ++b)
                for (int a = -ri; a <= ri; ++a)
                    if (a * a * hx * hx + b * b * hy * hy <= r * r) g.at(i + a, j + b) = 1;
        }
    return g;
}

void paint_protein_footprints(const PackStructureFile& f, const glm::dvec3& centroid, double x, double y, double dz,
                              double upper_top, double lower_bottom, double r, Footprint& upper, Footprint& lower) {
    for (size_t a = 0; a < f.x.size(); ++a) {
        const double wx = f.x[a] - centroid.x + x, wy = f.y[a] - centroid.y + y, wz = f.z[a] + dz;
        if (wz >= 0 && wz <= upper_top) upper.paint_disc(wx, wy, r);
        if (wz <= 0 && wz >= -lower_bottom) lower.paint_disc(wx, wy, r);
    }
    upper.fill_enclosed();
    lower.fill_enclosed();
}

} // namespace declash
