// Lipid mixes: parsing the --lipid list and reading each species' conformers.
#include "declash/builders/lipid_mix.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace declash {

const char* const builtin_lipid_directory = "/usr/lib/python3/dist-packages/openmm/app/data";

const std::vector<std::string>& builtin_lipid_names() {
    static const std::vector<std::string> names = {"POPC", "DPPC", "DOPC", "POPE",
                                                   "DMPC", "DLPC", "DLPE"};
    return names;
}

namespace {

std::string upper(std::string s) {
    for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

std::string joined_builtin_names() {
    std::string all;
    for (const std::string& n : builtin_lipid_names()) all += (all.empty() ? "" : ", ") + n;
    return all;
}

// The whole of `text` as a number, or false.
bool parse_number(const std::string& text, double& value) {
    if (text.empty()) return false;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, value);
    return ec == std::errc() && ptr == end;
}

// File name without directories and extensions, in capitals: "dir/pope.pdb.gz" -> "POPE".
std::string file_label(const std::string& path) {
    std::string stem = std::filesystem::path(path).filename().string();
    const size_t dot = stem.find('.');
    if (dot != std::string::npos && dot > 0) stem.resize(dot);
    return upper(stem);
}

} // namespace

std::vector<LipidSpeciesSpec> parse_lipid_mix(const std::string& spec,
                                              std::vector<std::string>* notes,
                                              const LipidMixSettings& settings) {
    std::vector<LipidSpeciesSpec> specs;
    std::vector<std::string> items;
    for (size_t start = 0;;) {
        const size_t comma = spec.find(',', start);
        items.push_back(spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    bool all_fractions = true;
    for (const std::string& item : items) {
        if (item.empty()) throw std::invalid_argument("--lipid '" + spec + "': an empty item");
        LipidSpeciesSpec s;
        std::string source = item;
        const size_t colon = item.rfind(':');
        double fraction = 0;
        if (colon != std::string::npos && parse_number(item.substr(colon + 1), fraction)) {
            if (!(fraction > 0.0) || !std::isfinite(fraction))
                throw std::invalid_argument("--lipid '" + item + "': the fraction must be positive");
            s.fraction = fraction;
            source = item.substr(0, colon);
        } else {
            all_fractions = false;
        }
        if (source.empty()) throw std::invalid_argument("--lipid '" + item + "': no lipid named");
        const auto& names = builtin_lipid_names();
        if (std::find(names.begin(), names.end(), upper(source)) != names.end()) {
            s.builtin = true;
            s.label = upper(source);
            s.selection.path = std::string(builtin_lipid_directory) + "/" + s.label + ".pdb";
        } else {
            s.selection = parse_molecule_spec(source);
            std::error_code ec;
            if (!std::filesystem::exists(s.selection.path, ec) &&
                s.selection.path.find('/') == std::string::npos &&
                s.selection.path.find('.') == std::string::npos)
                throw std::invalid_argument("--lipid '" + item + "': '" + s.selection.path +
                                            "' is neither a known lipid (" + joined_builtin_names() +
                                            ") nor a file");
            s.label = s.selection.residue_name; // may be empty: decided when read
        }
        specs.push_back(s);
    }
    if (specs.size() > 1 && !all_fractions)
        throw std::invalid_argument("--lipid '" + spec +
                                    "': give every species a fraction (NAME:FRACTION,...)");
    double sum = 0;
    for (const LipidSpeciesSpec& s : specs) sum += s.fraction;
    if (std::fabs(sum - 1.0) > settings.fraction_sum_tolerance)
        throw std::invalid_argument("--lipid '" + spec + "': the fractions sum to " +
                                    std::to_string(sum) + "; they must sum to 1");
    if (sum != 1.0) {
        for (LipidSpeciesSpec& s : specs) s.fraction /= sum;
        if (notes && std::fabs(sum - 1.0) > 1e-9)
            notes->push_back("the lipid fractions sum to " + std::to_string(sum) +
                             "; normalised to 1");
    }
    return specs;
}

std::vector<LipidSpecies> read_lipid_mix(const std::vector<LipidSpeciesSpec>& specs,
                                         const std::string& head_atom, float atom_radius,
                                         std::vector<std::string>* notes) {
    std::vector<LipidSpecies> species;
    for (size_t k = 0; k < specs.size(); ++k) {
        const LipidSpeciesSpec& spec = specs[k];
        for (size_t j = 0; j < k; ++j) {
            std::error_code ec;
            if (std::filesystem::weakly_canonical(specs[j].selection.path, ec) ==
                    std::filesystem::weakly_canonical(spec.selection.path, ec) &&
                specs[j].selection.residue_name == spec.selection.residue_name)
                throw std::invalid_argument("--lipid: " + spec.selection.path +
                                            (spec.selection.residue_name.empty()
                                                 ? std::string()
                                                 : ":" + spec.selection.residue_name) +
                                            " is listed twice");
        }
        MoleculeSelection sel = spec.selection;
        sel.head_atom = head_atom;
        sel.atom_radius = atom_radius;
        LipidSpecies s;
        s.conformers = read_molecule_types(sel, notes);
        s.fraction = spec.fraction;
        s.name = spec.label.empty() ? s.conformers.front().name : spec.label;
        auto taken = [&](const std::string& name) {
            return std::any_of(species.begin(), species.end(),
                               [&](const LipidSpecies& o) { return o.name == name; });
        };
        if (taken(s.name) && !spec.builtin) {
            const std::string renamed = file_label(sel.path);
            if (notes && !taken(renamed))
                notes->push_back(sel.path + ": residue " + s.name +
                                 " is already written for another species; writing " + renamed);
            s.name = renamed;
        }
        if (taken(s.name))
            throw std::invalid_argument("--lipid: two species would both be written as residue " +
                                        s.name + " (is one listed twice?)");
        species.push_back(std::move(s));
    }
    return species;
}

} // namespace declash
