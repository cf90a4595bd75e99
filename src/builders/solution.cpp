// Charges and concentrations of solutions (see solution.hpp).
#include "declash/builders/solution.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

namespace declash {

namespace {

std::string trim(const std::string& s) {
    const size_t b = s.find_first_not_of(' '), e = s.find_last_not_of(' ');
    return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

} // namespace

bool formal_charge(const PackStructureFile& f, double& charge) {
    bool any = false;
    charge = 0;
    for (signed char q : f.charges) {
        if (q == 0) continue;
        charge += q;
        any = true;
    }
    return any;
}

double residue_charge(const PackStructureFile& f) {
    double q = 0;
    std::string last;
    for (const std::string& r : f.records) {
        const std::string key = r.substr(17, 10);
        if (key == last) continue;
        last = key;
        const std::string name = trim(r.substr(17, 3));
        if (name == "ASP" || name == "GLU") q -= 1;
        else if (name == "LYS" || name == "ARG") q += 1;
    }
    return q;
}

double protein_net_charge(const PackStructureFile& f, const std::string& path, std::string& note) {
    double charge = 0;
    if (formal_charge(f, charge)) {
        note = fmt::format("{}: net charge {:+g} e from the formal charges in its columns 79-80", path, charge);
    } else {
        charge = residue_charge(f);
        note = fmt::format("{}: net charge {:+g} e from its residue names at pH 7 (ASP, GLU -1; LYS, ARG +1; histidines neutral)", path, charge);
    }
    return charge;
}

int monatomic_ion_charge(const std::string& name) {
    std::string e = trim(name);
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::toupper(c)); });
    static const std::set<std::string> plus1{"LI", "NA", "K", "RB", "CS", "LIT", "SOD", "POT", "CES", "NA+", "K+", "LI+", "RB+", "CS+"};
    static const std::set<std::string> plus2{"MG", "CA", "SR", "BA", "ZN", "MN", "FE", "CO", "NI", "CU", "CD",
                                             "CAL", "MG2", "ZN2", "CA2", "MG2+", "CA2+", "ZN2+"};
    static const std::set<std::string> minus1{"F", "CL", "BR", "I", "CLA", "CL-", "BR-", "IOD", "F-", "I-"};
    if (plus1.count(e)) return 1;
    if (plus2.count(e)) return 2;
    if (minus1.count(e)) return -1;
    return 0;
}

MoleculeCharge molecule_charge(const PackStructureFile& f) {
    MoleculeCharge c;
    if (formal_charge(f, c.charge)) {
        c.source = "formal charges";
    } else if (f.x.size() == 1 && (monatomic_ion_charge(f.elements[0]) != 0 || monatomic_ion_charge(f.names[0]) != 0 ||
                                   monatomic_ion_charge(f.residue_name) != 0)) {
        for (const std::string* n : {&f.elements[0], &f.names[0], &f.residue_name})
            if (c.charge == 0) c.charge = monatomic_ion_charge(*n);
        c.source = "the ion's element or name";
    } else {
        c.charge = residue_charge(f);
        c.source = "residue names at pH 7";
    }
    return c;
}

uint64_t molecules_at_molarity(double molarity, double volume) {
    if (!(molarity >= 0) || !(volume >= 0)) return 0;
    return uint64_t(std::llround(molarity * avogadro * volume / cubic_angstrom_per_litre));
}

} // namespace declash
