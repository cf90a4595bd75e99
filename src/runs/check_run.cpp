// declash check as a library call (runs.hpp): the clashes by the user's rule, the clashscore,
// and the report. Printing stays in apps/declash/cmd_check.cpp.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "declash/engine/simd.hpp"
#include "declash/engine/unit_cell.hpp"
#include "declash/runs/runs.hpp"

namespace declash {

CheckRun run_check_job(const AtomTable& table, const CheckJob& job) {
    const std::string& input = job.input;
    const ClashRuleOptions& o = job.rule;
    const size_t top = job.top;
    const int threads = job.threads;
    CheckRun c;
    c.rule = make_clash_rule(o, table.element, 100.0);
    const std::vector<uint32_t> body = atom_bodies(table, c.rule.unit);
    // --periodic: the file's cell (the coordinates are relative to table.origin; the cell's
    // origin does not matter to a minimum image).
    PeriodicBox box;
    if (job.periodic) {
        if (!table.has_cell)
            throw std::invalid_argument(input + ": --periodic needs a unit cell in the file (CRYST1 or _cell), and it has none");
        const double* p = table.cell;
        if (p[3] == 90.0 && p[4] == 90.0 && p[5] == 90.0) {
            box.lo = Vec3(0.0f);
            box.hi = Vec3(float(p[0]), float(p[1]), float(p[2]));
        } else {
            const double lo[3] = {0, 0, 0};
            box = triclinic_cell(lo, p[0], p[1], p[2], p[3], p[4], p[5]);
        }
    }
    ClashCriterion rule = c.rule.criterion();
    if (job.periodic) rule.periodic = &box;
    c.clashes = find_clashes(table.x.data(), table.y.data(), table.z.data(), body.data(),
                             table.x.size(), rule, std::max<size_t>(top, 100), threads);
    // Clashscore: its own pass with Bondi radii (unscaled) and an inclusive 0.4 Å cutoff (one
    // float step below 0.4, as find_clashes counts overlaps strictly greater than its allowance).
    c.bondi = vdw_radii(table.element, 1.0f);
    ClashCriterion serious;
    serious.radius = c.bondi.data();
    serious.overlap_tolerance = std::nextafter(serious_overlap, 0.0f);
    if (job.periodic) serious.periodic = &box;
    c.serious = find_clashes(table.x.data(), table.y.data(), table.z.data(), body.data(),
                             table.x.size(), serious, top, threads);
    const ClashReport& r = c.clashes;
    const ClashReport& cs = c.serious;
    c.clashscore = 1000.0 * double(cs.clash_pairs) / double(std::max<uint64_t>(cs.atoms, 1));

    // The van der Waals overlap r1 + r2 - d of a pair (find_clashes' overlap is beyond its allowance).
    auto vdw_overlap = [&](const ClashPair& p) { return c.bondi[p.atom_a] + c.bondi[p.atom_b] - p.distance; };
    auto pairs_json = [&](const std::vector<ClashPair>& list, bool serious_list) {
        nlohmann::json pairs = nlohmann::json::array();
        for (const ClashPair& p : list) {
            nlohmann::json pair = {{"distance", p.distance},
                                   {"overlap", serious_list ? vdw_overlap(p) : p.overlap}};
            for (const auto& [key, atom] : {std::pair{"a", p.atom_a}, std::pair{"b", p.atom_b}}) {
                const ResidueLabel& res = table.residues[table.residue[atom]];
                pair[key] = {{"chain", res.chain}, {"residue", res.name}, {"seq", res.seqid},
                             {"atom", table.atom_name[atom]}, {"element", table.element[atom]}};
            }
            pairs.push_back(pair);
        }
        return pairs;
    };
    nlohmann::json& j = c.report;
    j["file"] = input;
    j["atoms"] = r.atoms;
    j["molecules"] = r.bodies;
    j["tolerance"] = c.rule.tolerance;
    j["radii"] = o.radii;
    j["radius_scale"] = o.radius_scale;
    j["rigid"] = o.rigid;
    if (job.periodic)
        j["periodic_cell"] = {table.cell[0], table.cell[1], table.cell[2], table.cell[3], table.cell[4], table.cell[5]};
    j["clash_pairs"] = r.clash_pairs;
    j["molecules_in_clash"] = r.bodies_in_clash;
    j["min_distance"] = r.has_min_distance ? nlohmann::json(r.min_distance) : nlohmann::json(nullptr);
    j["min_distance_search_radius"] = r.search_radius;
    j["simd"] = to_string(simd_path());
    j["closest_pairs"] = pairs_json(r.closest, false);
    // The worst `top` serious overlaps (every one is counted in serious_overlaps); their
    // "overlap" is the van der Waals overlap r1 + r2 - d.
    j["clashscore"] = {{"value", c.clashscore},
                       {"serious_overlaps", cs.clash_pairs},
                       {"atoms", cs.atoms},
                       {"overlap_cutoff", double(serious_overlap)},
                       {"radii", "Bondi van der Waals (gemmi), unscaled, hydrogens as in the file"},
                       {"bodies", o.rigid},
                       {"worst_pairs", pairs_json(cs.closest, true)}};
    j["notes"] = table.notes;
    return c;
}

} // namespace declash
