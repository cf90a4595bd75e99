// Element radii and masses from gemmi's element table (a header-only table: the engine's one
// use of gemmi; structure files are read and written in src/io only).
#include "declash/engine/elements.hpp"

#include <gemmi/elem.hpp>

namespace declash {

float vdw_radius(const std::string& element) {
    return gemmi::Element(element.c_str()).vdw_r();
}

double element_mass(const std::string& element) {
    return gemmi::Element(element.c_str()).weight();
}

} // namespace declash
