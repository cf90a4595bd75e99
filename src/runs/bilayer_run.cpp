// The work of `declash bilayer` as a library call (see runs.hpp): build_bilayer, then the pack
// run (solver, written coordinates, Packmol's test), then the model's quality on the written
// coordinates.
#include <algorithm>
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

std::string upper_text(std::string s) {
    for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

// GROMACS output: per molecule type its species in charmm27's terms (lipids matched to the
// lipids.rtp residue of their species by the bond graph; TIP3P water as SOL OW HW1 HW2; Na+ and
// Cl- as ions.itp's NA and CL), each lipid residue's generated [ moleculetype ] once. Throws
// std::runtime_error for what charmm27 cannot describe.
void plan_gromacs(BilayerRun& br, const std::string& output, const std::string& gromacs_dir) {
    const BilayerBuild& b = br.build;
    const std::vector<PackStructureFile>& files = b.files;
    const std::string ff_dir = gromacs_top_dir(gromacs_dir) + "/" + gromacs_forcefield + ".ff";
    if (!std::filesystem::is_directory(ff_dir))
        throw std::runtime_error(fmt::format("-o {}: GROMACS output needs the force field {}.ff of a GROMACS installation, not found at {} "
                                             "(install GROMACS, e.g. Debian's gromacs-data, or give --gromacs-top DIR, or set GMXLIB / GMXDATA)",
                                             output, gromacs_forcefield, ff_dir));
    RtpFile rtp;
    bool rtp_read = false;
    std::map<std::string, uint32_t> species_index; // by moleculetype for water and ions, by residue for lipids
    auto add = [&](GromacsSpecies sp, const std::string& key) {
        auto [it, added] = species_index.emplace(key, uint32_t(br.gro_species.size()));
        if (added) br.gro_species.push_back(std::move(sp));
        return it->second;
    };
    br.gro_species_of_type.assign(files.size(), 0);
    bool water = false, ions = false;
    for (size_t t = 0; t < files.size(); ++t) {
        const PackStructureFile& f = files[t];
        const BilayerRole role = b.role.at(t);
        const std::string what = fmt::format("'{}'", f.path);
        if (role == BilayerRole::protein)
            throw std::runtime_error(fmt::format("-o {}: proteins are not written to GROMACS topologies (write .pdb and prepare the protein with gmx pdb2gmx)", output));
        if (role == BilayerRole::water) {
            std::vector<uint32_t> o, h;
            for (uint32_t a = 0; a < f.elements.size(); ++a) {
                const std::string e = upper_text(f.elements[a]);
                if (e == "O") o.push_back(a);
                else if (e == "H") h.push_back(a);
            }
            if (o.size() != 1 || h.size() != 2 || f.elements.size() != 3)
                throw std::runtime_error(fmt::format("-o {}: the water {} is not a 3-site water (O, H, H): charmm27's TIP3P (tip3p.itp) needs one", output, what));
            br.gro_species_of_type[t] = add({"SOL", "SOL", {"OW", "HW1", "HW2"}, {o[0], h[0], h[1]}}, "SOL");
            water = true;
        } else if (role == BilayerRole::sodium || role == BilayerRole::chloride) {
            const std::string name = role == BilayerRole::sodium ? "NA" : "CL";
            if (f.elements.size() != 1 || upper_text(f.elements[0]) != name)
                throw std::runtime_error(fmt::format("-o {}: the ion {} is not one {} atom", output, what, name));
            br.gro_species_of_type[t] = add({name, name, {name}, {0}}, name);
            ions = true;
        } else {
            if (!rtp_read) {
                rtp = read_rtp(ff_dir + "/lipids.rtp", read_atomtype_masses(ff_dir + "/atomtypes.atp"));
                rtp_read = true;
            }
            const std::string species = upper_text(b.species.at(t));
            auto it = rtp.residues.find(species);
            if (it == rtp.residues.end()) {
                std::string known;
                for (const auto& [name, r] : rtp.residues) known += (known.empty() ? "" : " ") + name;
                throw std::runtime_error(fmt::format("-o {}: the lipid species {} has no entry in {}/lipids.rtp, so GROMACS cannot type it (its lipids: {})",
                                                     output, b.species.at(t), ff_dir, known));
            }
            const RtpResidue& r = it->second;
            GromacsSpecies sp{r.name, r.name, {}, match_to_rtp(r, f.elements, f.conect, fmt::format("-o {}: the {} lipid {}", output, b.species.at(t), what))};
            for (const RtpAtom& a : r.atoms) sp.names.push_back(a.name);
            if (!species_index.count(r.name)) br.gro_moleculetypes.push_back(format_moleculetype(r, rtp.types));
            // Conformers of one species share the moleculetype, each with its own atom order.
            const uint32_t k = uint32_t(br.gro_species.size());
            species_index.emplace(r.name, k);
            br.gro_species.push_back(std::move(sp));
            br.gro_species_of_type[t] = k;
        }
    }
    if (water) br.gro_includes.push_back("tip3p.itp");
    if (ions) br.gro_includes.push_back("ions.itp");
}

} // namespace

std::string bilayer_top_path(const std::string& output, const std::string& top) {
    if (!top.empty()) return top;
    std::filesystem::path p(output);
    p.replace_extension(".top");
    return p.string();
}

void apply_bilayer_layout(const BilayerLayout& o, BilayerRequest& rq) {
    if (!o.lipid.empty() && (!o.upper.empty() || !o.lower.empty()))
        throw std::runtime_error("give --lipid for both leaflets, or --upper and --lower, not both");
    if (!o.lower.empty() && o.upper.empty()) throw std::runtime_error("--lower needs --upper");
    if (!o.lipid.empty()) rq.upper = o.lipid;
    if (!o.upper.empty()) rq.upper = o.upper;
    rq.lower = o.lower; // empty: the same as the upper leaflet
    if (!o.size.empty()) parse_size(o.size, rq.size_x, rq.size_y);
    if (o.size.empty() && rq.lipids == 0 && rq.lipids_upper == 0 && rq.lipids_lower == 0)
        throw std::runtime_error("give --size X[xY] (Å) or --lipids N (or --lipids-upper N and --lipids-lower M)");
    for (const std::string& p : o.proteins) {
        try {
            rq.proteins.push_back(parse_membrane_protein(p));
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
    if (ext != ".pdb" && ext != ".cif" && ext != ".mmcif" && ext != ".gro")
        throw std::runtime_error("-o " + job.output + ": the output must end in .pdb, .cif (optionally .gz) or .gro");
    const bool gro = ext == ".gro";
    if (gro && job.output.size() > 3 && job.output.compare(job.output.size() - 3, 3, ".gz") == 0)
        throw std::runtime_error("-o " + job.output + ": GROMACS reads .gro uncompressed: write OUT.gro");
    if (!gro && !job.top_output.empty()) throw std::runtime_error("--top goes with -o OUT.gro");
    if (gro && !job.request.proteins.empty())
        throw std::runtime_error(fmt::format("-o {}: proteins are not written to GROMACS topologies (write .pdb and prepare the protein with gmx pdb2gmx)", job.output));
    br.build = build_bilayer(job.request);
    if (gro) {
        plan_gromacs(br, job.output, job.gromacs_dir);
        br.top_output = bilayer_top_path(job.output, job.top_output);
    }
    BilayerBuild& b = br.build;
    for (const std::string& n : b.notes) tell("note: " + n);
    PackRun& r = br.run;
    r.input = std::move(b.input);
    r.files = std::move(b.files);
    r.pack = std::move(b.pack);
    r.output = job.output;
    r.format = ext == ".pdb" ? "pdb" : gro ? "gro" : "mmcif";
    r.target = r.output;
    r.seed = job.request.seed;
    r.molecules_requested = r.pack.scene.molecules.size();
    r.atoms_requested = r.pack.scene.atom_count();
    br.build_seconds = elapsed();
    r.phase[1] = br.build_seconds;
    const bool as_asked = b.box_asked[0] <= 0 || (std::abs(b.box_asked[0] - b.box[0]) <= 1e-3 && std::abs(b.box_asked[1] - b.box[1]) <= 1e-3);
    tell(fmt::format("declash bilayer: {:g} x {:g} x {:.1f} Å periodic box{}; {} + {} lipids, {} waters, {} Na+, {} Cl-, {} proteins; {} molecules, {} atoms",
                     b.box[0], b.box[1], b.box[2], as_asked ? "" : fmt::format(" (asked {:g} x {:g} Å)", b.box_asked[0], b.box_asked[1]),
                     b.lipids[0], b.lipids[1], b.waters, b.sodium, b.chloride, b.protein_names.size(), r.molecules_requested, r.atoms_requested));
    solve_pack_run(r, job.solve, say, progress, [&](SolverSettings& s) {
        s.leeway_position = float(job.request.leeway);
        s.leeway_angle = float(job.request.leeway_angle);
        // A .gro holds 0.01 Å: the clearance for that rounding instead of the PDB's 0.001 Å
        // (each coordinate moves at most 0.005 Å, a distance at most 2 * sqrt(3) * 0.005).
        // (Per-atom radii, --radii vdw: the clearance is the radii's negative overlap tolerance.)
        if (gro) {
            s.contact_distance += float(gro_rounding_clearance - pack_rounding_clearance);
            if (s.radii.mode == RadiusMode::atom) {
                s.radii.tolerance -= float(gro_rounding_clearance - pack_rounding_clearance);
                if (s.radii.floor > 0) s.radii.floor += float(gro_rounding_clearance - pack_rounding_clearance);
            }
        }
    }, [&](Scene& scene) {
        // Water and ions were packed in one slab through the periodic boundary: molecules whose
        // centroid lies beyond the box's top go back by a box height (the same periodic model),
        // and their region becomes the same slab in the box's frame: |z| >= water_from, inside
        // the box (with 1.5 Å for the atoms of a molecule whose centroid is inside).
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
            // (Tiled water has no wall at the lateral periodic boundary: bounded in z only.)
            const double wall = b.water_tiled ? 1e6 : 0.0;
            const double in_box[6] = {-wall, -wall, lo - 1.5, r.input.pbc_hi[0] + wall, r.input.pbc_hi[1] + wall, hi + 1.5};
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
    if (gro) br.top_target = br.passed ? br.top_output : br.top_output + "_FORCED";
    r.title = fmt::format("Built with declash bilayer ({:g} x {:g} A, {} lipids)", b.box[0], b.box[1], b.lipids[0] + b.lipids[1]);
}

void BilayerRun::write_pdb(TextSink& out, const WriteSettings& settings) const {
    std::vector<uint32_t> segment;
    for (BilayerRole r : build.role) segment.push_back(uint32_t(r));
    write_md_pdb(out, run.input, run.pack, run.files, segment, run.x.data(), run.y.data(), run.z.data(), run.title, settings);
}

void BilayerRun::write_gro(TextSink& out, const WriteSettings& settings) const {
    const Scene& scene = run.pack.scene;
    std::vector<uint32_t> species_of(scene.molecules.size()), offset(scene.molecules.size());
    uint32_t atoms = 0;
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        species_of[m] = gro_species_of_type.at(scene.molecules[m].type);
        offset[m] = atoms;
        atoms += uint32_t(scene.types[scene.molecules[m].type].atoms.size());
    }
    const double box[3] = {run.input.pbc_hi[0] - run.input.pbc_lo[0], run.input.pbc_hi[1] - run.input.pbc_lo[1],
                           run.input.pbc_hi[2] - run.input.pbc_lo[2]};
    ::declash::write_gro(out, gro_species, species_of, offset, run.x.data(), run.y.data(), run.z.data(), box, run.title, settings);
}

std::vector<std::vector<std::pair<uint32_t, uint32_t>>> BilayerRun::bonds_per_type() const {
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> bonds(run.files.size());
    for (size_t t = 0; t < run.files.size(); ++t) {
        const PackStructureFile& f = run.files[t];
        for (uint32_t a = 0; a < f.conect.size(); ++a)
            for (uint32_t b : f.conect[a])
                if (a < b) bonds[t].emplace_back(a, b);
        std::sort(bonds[t].begin(), bonds[t].end());
        bonds[t].erase(std::unique(bonds[t].begin(), bonds[t].end()), bonds[t].end());
    }
    return bonds;
}

std::string BilayerRun::top_text() const {
    std::vector<uint32_t> species_of;
    for (const Molecule& m : run.pack.scene.molecules) species_of.push_back(gro_species_of_type.at(m.type));
    return format_top(gromacs_forcefield, gro_moleculetypes, gro_includes, gro_species, species_of, run.title);
}

nlohmann::json BilayerRun::report(double format_seconds, double seconds) const {
    nlohmann::json j = run.report("declash bilayer", format_seconds, seconds);
    j["success"] = passed;
    const BilayerBuild& b = build;
    const BilayerQuality& q = quality;
    nlohmann::json m;
    m["box"] = {b.box[0], b.box[1], b.box[2]};
    // The box in the plane asked for (--size, or the counts' square) beside the one made, and
    // how the tiled leaflets fill it (docs/bilayer.md, "The box").
    m["box_asked"] = b.box_asked[0] > 0 ? nlohmann::json{b.box_asked[0], b.box_asked[1]} : nlohmann::json(nullptr); // null: counts asked
    m["tiling"] = b.tiling.empty() ? nlohmann::json(nullptr) : nlohmann::json(b.tiling);
    // The patch each leaflet is tiled from (null: a lattice); the other species are grafted onto
    // its lipids where they can be (docs/bilayer.md, "Mixed leaflets").
    auto tiled = [](const std::string& s) { return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s); };
    m["tiled_from"] = {{"upper", tiled(b.tiled_from[0])}, {"lower", tiled(b.tiled_from[1])}};
    if (b.tiling == "cut")
        m["cut"] = {{"offset", {b.cut_offset[0], b.cut_offset[1]}},
                    {"trimmed", {{"upper", b.cut_trimmed[0]}, {"lower", b.cut_trimmed[1]}}},
                    {"added", {{"upper", b.cut_added[0]}, {"lower", b.cut_added[1]}}},
                    {"seam_pairs", b.cut_seam_pairs}};
    m["phosphate_planes"] = {b.z_upper, b.z_lower};
    m["water_from"] = b.water_from;
    // The pair rule: uniform, every pair keeps the tolerance; vdw, max(r_i + r_j, tolerance) with
    // hydrogens at hydrogen_radius and other atoms at scale x Bondi radius.
    const bool vdw = b.radii == "vdw";
    m["radii"] = b.radii;
    m["radius_scale"] = vdw ? nlohmann::json(b.radius_scale) : nlohmann::json(nullptr);
    m["hydrogen_radius"] = vdw ? nlohmann::json(b.hydrogen_radius) : nlohmann::json(nullptr);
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
    const auto patch_cos = [&b](int l) {
        return b.patch_cos[l] ? nlohmann::json{{"median", b.patch_cos_median[l]}, {"min", b.patch_cos_min[l]}} : nlohmann::json();
    };
    m["orientation_cos_patch"] = {{"upper", patch_cos(0)}, {"lower", patch_cos(1)}};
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
