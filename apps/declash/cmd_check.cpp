// declash check: count pairs of atoms of different residues closer than a tolerance.
// Exit 0 when clash-free, 1 when not, 2 on error.
#include <memory>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "declash/clash_check.hpp"
#include "declash/structure_io.hpp"

namespace declash::cli {

namespace {

struct CheckOptions {
    std::string input;
    double tolerance = 2.0;
    std::string report;
    size_t top = 10;
    int threads = 0;
    bool overwrite = false;
};

int run_check(const CheckOptions& o) {
    if (!o.report.empty()) check_output_path(o.report, o.overwrite);
    const AtomTable table = read_atom_table(o.input);
    for (const std::string& n : table.notes) fmt::print(stderr, "note: {}\n", n);
    const ClashReport r = find_clashes(table.x.data(), table.y.data(), table.z.data(),
                                       table.residue.data(), table.x.size(), float(o.tolerance),
                                       std::max<size_t>(o.top, 100), o.threads);
    auto describe = [&](uint32_t atom) {
        const ResidueLabel& res = table.residues[table.residue[atom]];
        return fmt::format("{}/{} {} {}", res.chain, res.seqid, res.name, table.atom_name[atom]);
    };
    fmt::print("{}: {} atoms in {} residues\n", o.input, r.atoms, r.bodies);
    fmt::print("{} clashing pairs (atoms of different residues closer than {:.2f} Å) in {} residues\n",
               r.clash_pairs, o.tolerance, r.bodies_in_clash);
    if (r.has_min_distance)
        fmt::print("minimum distance between residues: {:.3f} Å\n", r.min_distance);
    else
        fmt::print("minimum distance between residues: more than {:.1f} Å\n", r.search_radius);
    const size_t shown = std::min(o.top, r.closest.size());
    if (shown > 0) fmt::print("closest pairs:\n");
    for (size_t k = 0; k < shown; ++k)
        fmt::print("  {:>8.3f} Å  {:<24} {}\n", r.closest[k].distance,
                   describe(r.closest[k].atom_a), describe(r.closest[k].atom_b));

    if (!o.report.empty()) {
        nlohmann::json j;
        j["file"] = o.input;
        j["atoms"] = r.atoms;
        j["molecules"] = r.bodies;
        j["tolerance"] = o.tolerance;
        j["clash_pairs"] = r.clash_pairs;
        j["molecules_in_clash"] = r.bodies_in_clash;
        j["min_distance"] = r.has_min_distance ? nlohmann::json(r.min_distance)
                                               : nlohmann::json(nullptr);
        j["min_distance_search_radius"] = r.search_radius;
        nlohmann::json pairs = nlohmann::json::array();
        for (const ClashPair& p : r.closest) {
            const ResidueLabel& a = table.residues[table.residue[p.atom_a]];
            const ResidueLabel& b = table.residues[table.residue[p.atom_b]];
            pairs.push_back({{"distance", p.distance},
                             {"a", {{"chain", a.chain}, {"residue", a.name}, {"seq", a.seqid},
                                    {"atom", table.atom_name[p.atom_a]}}},
                             {"b", {{"chain", b.chain}, {"residue", b.name}, {"seq", b.seqid},
                                    {"atom", table.atom_name[p.atom_b]}}}});
        }
        j["closest_pairs"] = pairs;
        j["notes"] = table.notes;
        write_file_atomically(o.report, j.dump(2) + "\n");
    }
    return r.clash_pairs == 0 ? exit_ok : exit_not_clean;
}

} // namespace

Subcommand add_check_command(CLI::App& parent) {
    CLI::App* app = parent.add_subcommand(
        "check", "Count clashes between residues of a PDB/mmCIF file (exit 0 clean, 1 clashes, 2 error)");
    auto o = std::make_shared<CheckOptions>();
    app->add_option("file", o->input, "PDB or mmCIF file (.gz ok)")->required();
    app->add_option("--tolerance", o->tolerance, "Clash distance (Å)")->capture_default_str()
        ->check(CLI::Range(0.01, 100.0));
    app->add_option("--report", o->report, "Write a JSON report");
    app->add_option("--top", o->top, "Closest pairs to print")->capture_default_str();
    app->add_option("--threads", o->threads, "Threads [default: all cores]")
        ->check(CLI::Range(1, 1024));
    app->add_flag("--overwrite", o->overwrite, "Replace an existing report");
    return {app, [o] { return run_check(*o); }};
}

} // namespace declash::cli
