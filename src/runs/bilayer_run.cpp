// The work of `declash bilayer` as a library call (see runs.hpp): build_bilayer, then the pack
// run (solver, written coordinates, Packmol's test), then the model's quality on the written
// coordinates.
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <filesystem>
#include <map>

#include <fmt/format.h>

#include "declash/io/pack_output.hpp"
#include "declash/runs/runs.hpp"

namespace declash {

namespace {

void parse_size(const std::string& text, double& x, double& y) {
    const size_t sep = text.find_first_of("xX");
    auto number = [&](const std::string& s) {
        size_t used = 0;
        double v = 0;
        try { v = std::stod(s, &used); } catch (...) { used = 0; }
        if (s.empty() || used != s.size() || !std::isfinite(v) || v <= 0)
            throw std::runtime_error("--size " + text + ": expected X or XxY in Å, e.g. 100 or 120x80");
        return v;
    };
    x = number(text.substr(0, sep));
    y = sep == std::string::npos ? x : number(text.substr(sep + 1));
}

} // namespace

void apply_bilayer_layout(const BilayerLayout& o, BilayerRequest& rq) {
    if (!o.lipid.empty() && (!o.upper.empty() || !o.lower.empty()))
        throw std::runtime_error("give --lipid for both leaflets, or --upper and --lower, not both");
    if (!o.lower.empty() && o.upper.empty()) throw std::runtime_error("--lower needs --upper");
    if (!o.lipid.empty()) rq.upper = o.lipid;
    if (!o.upper.empty()) rq.upper = o.upper;
    rq.lower = o.lower; // empty: the same as the upper leaflet
    if (!o.size.empty()) parse_size(o.size, rq.size_x, rq.size_y);
    if (o.size.empty() && rq.lipids == 0) throw std::runtime_error("give --size X[xY] (Å) or --lipids N");
    for (const std::string& p : o.proteins) {
        try {
            rq.proteins.push_back(parse_bilayer_protein(p));
        } catch (const std::invalid_argument& e) {
            throw std::runtime_error(e.what());
        }
    }
}

void run_bilayer_job(BilayerRun& br, const BilayerJob& job, const std::function<void(const std::string&)>& say,
                     const ProgressCallback& progress) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    auto tell = [&](const std::string& line) { if (say) say(line); };
    std::string ext = job.output;
    if (ext.size() > 3 && ext.compare(ext.size() - 3, 3, ".gz") == 0) ext.resize(ext.size() - 3);
    ext = std::filesystem::path(ext).extension().string();
    if (ext != ".pdb" && ext != ".cif" && ext != ".mmcif")
        throw std::runtime_error("-o " + job.output + ": the output must end in .pdb or .cif (optionally .gz)");
    br.build = build_bilayer(job.request);
    BilayerBuild& b = br.build;
    for (const std::string& n : b.notes) tell("note: " + n);
    PackRun& r = br.run;
    r.input = std::move(b.input);
    r.files = std::move(b.files);
    r.pack = std::move(b.pack);
    r.output = job.output;
    r.format = ext == ".pdb" ? "pdb" : "mmcif";
    r.target = r.output;
    r.seed = job.request.seed;
    r.molecules_requested = r.pack.scene.molecules.size();
    r.atoms_requested = r.pack.scene.atom_count();
    br.build_seconds = elapsed();
    r.phase[1] = br.build_seconds;
    tell(fmt::format("declash bilayer: {:g} x {:g} x {:.1f} Å periodic box; {} + {} lipids, {} waters, {} Na+, {} Cl-, {} proteins; {} molecules, {} atoms",
                     b.box[0], b.box[1], b.box[2], b.lipids[0], b.lipids[1], b.waters, b.sodium, b.chloride,
                     b.protein_names.size(), r.molecules_requested, r.atoms_requested));
    solve_pack_run(r, job.solve, say, progress, [&](SolverSettings& s) {
        s.leeway_position = float(job.request.leeway);
        s.leeway_angle = float(job.request.leeway_angle);
    }, [&](Scene& scene) {
        // Water and ions were packed in one slab through the periodic boundary: molecules whose
        // centroid lies beyond the box's top go back by a box height (the same periodic model),
        // and their region becomes the same slab in the box's frame: |z| >= water_from, inside
        // the box along z (with 1.5 Å for the atoms of a molecule whose centroid is inside).
        const float lo = float(r.input.pbc_lo[2]), hi = float(r.input.pbc_hi[2]), height = hi - lo;
        for (Molecule& m : scene.molecules) {
            if (m.position.z >= hi) m.position.z -= height;
            else if (m.position.z < lo) m.position.z += height;
        }
        for (size_t t = 0; t < scene.type_constraints.size(); ++t) {
            const BilayerRole role = b.role[t];
            if (role != BilayerRole::water && role != BilayerRole::sodium && role != BilayerRole::chloride) continue;
            Constraint inside, core;
            inside.shape = core.shape = ConstraintShape::box;
            const double in_box[6] = {-1e6, -1e6, lo - 1.5, 1e6, 1e6, hi + 1.5}; // periodic in x and y: no wall
            const double core_box[6] = {-1e6, -1e6, -b.water_from, 1e6, 1e6, b.water_from};
            for (int k = 0; k < 6; ++k) {
                inside.p[k] = in_box[k];
                core.p[k] = core_box[k];
            }
            core.outside = true;
            scene.type_constraints[t].entries = {{inside, {}}, {core, {}}};
        }
    });
    br.quality = measure_bilayer(b, r.pack, r.fx.data(), r.fy.data(), r.fz.data());
    // (lipid_atoms_in_protein is reported, not a condition: its raster also counts atoms in
    // grooves of the protein's surface; contacts with the protein are in Packmol's test.)
    br.passed = r.check.passed && br.quality.water_atoms_in_core == 0;
    r.target = br.passed ? r.output : r.output + "_FORCED";
    r.title = fmt::format("Built with declash bilayer ({:g} x {:g} A, {} lipids)", b.box[0], b.box[1], b.lipids[0] + b.lipids[1]);
}

void BilayerRun::write_pdb(std::FILE* out, const WriteSettings& settings) const {
    std::vector<uint32_t> segment;
    for (BilayerRole r : build.role) segment.push_back(uint32_t(r));
    write_md_pdb(out, run.input, run.pack, run.files, segment, run.x.data(), run.y.data(), run.z.data(), run.title, settings);
}

nlohmann::json BilayerRun::report(double format_seconds, double seconds) const {
    nlohmann::json j = run.report("declash bilayer", format_seconds, seconds);
    j["success"] = passed;
    const BilayerBuild& b = build;
    const BilayerQuality& q = quality;
    nlohmann::json m;
    m["box"] = {b.box[0], b.box[1], b.box[2]};
    m["phosphate_planes"] = {b.z_upper, b.z_lower};
    m["water_from"] = b.water_from;
    m["lipids"] = {{"upper", b.lipids[0]}, {"lower", b.lipids[1]}};
    std::map<std::string, uint64_t> per_species[2];
    for (size_t mi = 0; mi < run.pack.scene.molecules.size(); ++mi) {
        const size_t s = run.pack.structure_of[mi];
        if (b.role[s] == BilayerRole::upper_lipid) ++per_species[0][b.species[s]];
        if (b.role[s] == BilayerRole::lower_lipid) ++per_species[1][b.species[s]];
    }
    m["species"] = {{"upper", per_species[0]}, {"lower", per_species[1]}};
    m["leaflet_area"] = {b.lipid_area[0], b.lipid_area[1]};
    m["area_per_lipid"] = {q.area_per_lipid[0], q.area_per_lipid[1]};
    m["thickness_pp"] = q.thickness;
    m["orientation_cos"] = {{"upper", {{"median", q.cos_median[0]}, {"min", q.cos_min[0]}}},
                            {"lower", {{"median", q.cos_median[1]}, {"min", q.cos_min[1]}}}};
    m["head_offset_max"] = q.head_offset_max;
    m["waters"] = b.waters;
    m["sodium"] = b.sodium;
    m["chloride"] = b.chloride;
    m["net_charge_before_ions"] = b.net_charge;
    m["water_density"] = {{"upper", q.water_density[0]}, {"lower", q.water_density[1]}};
    m["bulk_water_density"] = {{"upper", q.bulk_density[0]}, {"lower", q.bulk_density[1]}};
    m["bulk_slabs"] = {{q.bulk[0][0], q.bulk[0][1]}, {q.bulk[1][0], q.bulk[1][1]}};
    m["water_atoms_in_core"] = q.water_atoms_in_core;
    m["lipid_atoms_in_protein"] = q.lipid_atoms_in_protein;
    nlohmann::json proteins = nlohmann::json::array();
    for (size_t i = 0; i < b.protein_names.size(); ++i)
        proteins.push_back({{"protein", b.protein_names[i]}, {"lipids_displaced", b.displaced[i]}});
    m["proteins"] = proteins;
    nlohmann::json notes = nlohmann::json::array();
    for (const std::string& n : b.notes) notes.push_back(n);
    m["notes"] = notes;
    j["bilayer"] = m;
    j["build_seconds"] = build_seconds;
    return j;
}

} // namespace declash
