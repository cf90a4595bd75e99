// The work of `declash vesicle`, `declash resolve` and `declash check` as library calls, shared
// by the command line (apps/declash/cmd_*.cpp, which adds option parsing, printing and files)
// and the Python module (python/declash_module.cpp), so both give the same results and reports.
// Reports are nlohmann::json objects with the keys of the CLI's --report files.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "declash/builders/assembly.hpp"
#include "declash/builders/bilayer.hpp"
#include "declash/builders/vesicle_protein.hpp"
#include "declash/builders/vesicle_water.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/builders/lipid_mix.hpp"
#include "declash/builders/pack.hpp"
#include "declash/builders/pack_check.hpp"
#include "declash/runs/iteration_log.hpp"
#include "declash/runs/pack_solve.hpp"
#include "declash/engine/solver.hpp"
#include "declash/io/gromacs.hpp"
#include "declash/io/structure_edit.hpp"
#include "declash/builders/vesicle.hpp"

namespace declash {

using ProgressCallback = std::function<void(const StepStatus&, double seconds)>;

// Stage profile as {"transform": ms, ..., "total": ms} divided by `divisor` (e.g. iterations).
nlohmann::json profile_json(const StageProfile& profile, double divisor);

// The jams of a run's final status: {"jammed": molecules jammed at the end, "broken": {"push",
// "pose_trial", "relocation", "total"}} (StepStatus::jams_broken).
nlohmann::json jams_json(const StepStatus& status);

// Refuses output paths before any work: check_output_path(path, overwrite) for each non-empty
// path, and std::invalid_argument("PATH is named for two outputs") when two name the same file
// (compared as std::filesystem::weakly_canonical absolute paths).
void check_distinct_outputs(const std::vector<std::string>& paths, bool overwrite);

// ---- clash rule of check and resolve (--radii, --radius-scale, --tolerance, --rigid) ----------
struct ClashRuleOptions {
    std::string radii;            // "uniform" or "vdw"
    double radius_scale = 1.0;    // factor on the van der Waals radii
    double tolerance = 0.0;       // Å; uniform: the clash distance, vdw: the overlap allowed
    bool tolerance_given = false; // false: 2.0 Å (uniform) or 0.4 Å (vdw)
    std::string rigid = "residue";// "residue" or "chain"
};

// The parsed rule with the per-atom radii of `elements` (vdw). criterion() points into radius.
struct ClashRule {
    RadiusMode mode = RadiusMode::uniform;
    RigidUnit unit = RigidUnit::residue;
    double tolerance = 2.0; // Å, as described above
    std::vector<float> radius;
    ClashCriterion criterion() const;
    const char* bodies() const { return unit == RigidUnit::chain ? "chains" : "residues"; }
};
// Throws std::runtime_error for a tolerance out of range (vdw: 0 to 2 Å; uniform: more than 0,
// at most uniform_max Å) or an unknown radii/rigid name.
ClashRule make_clash_rule(const ClashRuleOptions& options, const std::vector<std::string>& elements,
                          double uniform_max);

// ---- vesicle ---------------------------------------------------------------------------------
constexpr uint64_t default_vesicle_atoms = 1'000'000; // when no radius, lipids or atoms are given

// Solver settings as `declash vesicle` takes them: the defaults, then the preset file's, then
// each value given.
struct SolverChoices {
    std::string preset;                     // --preset: a preset JSON file; empty: none
    std::optional<uint64_t> seed;           // --seed
    std::optional<int> threads;             // --threads
    std::optional<uint32_t> max_iterations; // --max-iterations
    std::string model;                      // --model: overlap or thesis; empty: the preset's
    std::optional<double> contact_distance; // --contact-distance (Å)
};
// Throws std::invalid_argument for an unknown model or settings validate() refuses, and
// load_preset's errors for an unreadable preset.
SolverSettings settle_solver_settings(const SolverChoices& choices);

struct VesicleJob {
    std::string lipid;     // --lipid: species list; empty = Debian's POPC patch, residue POP
    std::string head_atom; // --head; empty = P
    double radius = 0;     // Å, mid-plane; 0 = from the count
    uint64_t lipids = 0;   // 0 = from radius or atoms
    uint64_t atoms = 0;    // 0 = from radius or lipids (all three 0: default_vesicle_atoms)
    double apl = 65.0;     // Å² per lipid
    SpherePoints placement = SpherePoints::spiral; // --placement: how each leaflet's lipids are laid out
    double conformer_share = 0.25; // --conformer-share: VesicleRequest::conformer_share
    SolverChoices solver;  // the options the settings come from
    SolverSettings settings; // what runs: settle_solver_settings(solver) (and the CLI's --backend)
    // The solver backend (--backend): empty = the CPU Solver; otherwise called once with the
    // built scene, e.g. to make a GpuSolver (declash/gpu_backend.hpp), which the library itself
    // does not link. The report's "backend" says which ran.
    std::function<std::unique_ptr<StepSolver>(Scene&, const SolverSettings&)> make_solver;
    // --water (thickness 0: none): once the lipids rest, water and ions are added around and
    // inside them (builders/vesicle_water.hpp) and resolved with the lipids fixed.
    VesicleWaterRequest water;
    // --protein FILE[:COUNT] (builders/vesicle_protein.hpp): membrane proteins across the
    // bilayer, inserted once the lipids are placed; the lipids they displace are removed.
    std::vector<std::string> proteins;
    // --bonds: each lipid's bonds in the mmCIF's _struct_conn (builders/vesicle.hpp,
    // lipid_type_bonds), for OpenMM. Off by default: gemmi's reader then takes minutes on a
    // solvated vesicle (docs/cli.md).
    bool lipid_bonds = false;
};

// Species read and the vesicle sized, nothing built yet (the CLI prints this, --plan-only stops).
struct VesicleSetup {
    std::vector<LipidSpeciesSpec> specs;
    std::vector<LipidSpecies> species;
    VesiclePlan plan;
    VesicleProteinPlan proteins;    // the files read and the copies placed (none: no --protein)
    std::vector<std::string> notes; // choices made while reading the species
};
VesicleSetup plan_vesicle_job(const VesicleJob& job);

struct VesicleRun {
    Scene scene;
    RunResult result;
    ClashReport check;               // the final coordinates counted again (find_clashes)
    int threads = 0;                 // the solver's
    std::vector<float> x, y, z;      // final world coordinates, per atom in molecule order
    std::string title;               // the mmCIF title
    IterationLog iteration_log;      // per step (the report's "iteration_log")
    IterationLog::QuietSteps quiet_steps; // the lipids' run's quiet steps (the report's "quiet_steps")
    nlohmann::json report;           // the --report keys except "total_seconds" and "output"
    // With water: what was added, and the second solve (the lipids fixed); `result` is the
    // lipids' own, `converged` both.
    bool has_water = false;
    VesicleWater water;
    RunResult water_result;
    bool converged = false;
    // With proteins: the copies (each with its displaced lipids), and per type the residues and
    // bonds the writer gives it (write_scene_mmcif's `residues` and `bonds`; empty without).
    VesicleProteinPlan proteins;
    SceneResidues residues;
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> bonds;
};
// The vesicle's mmCIF title: its lipids (molecules on a leaflet), protein copies, and the water
// and ions (every other molecule) when there are any, and the mid-plane radius (Å).
std::string vesicle_title(const Scene& scene, double radius, size_t protein_copies);

// Builds the planned vesicle and resolves it. `started` (may be empty) is called once the solver
// exists, before the first step; `progress` (may be empty) after every step (each step is also
// recorded in iteration_log).
VesicleRun run_vesicle_job(VesicleSetup setup, const VesicleJob& job,
                           const std::function<void(const Scene&, const StepSolver&)>& started,
                           const ProgressCallback& progress);

// ---- resolve ---------------------------------------------------------------------------------
struct ResolveJob {
    std::string input, output;  // recorded in the report
    std::string fixed;          // --fixed selection; empty = none
    double leeway = 1.0;        // Å
    double leeway_angle = 10.0; // degrees
    ClashRuleOptions rule{"vdw"};
    uint32_t max_iterations = 20000;
    uint64_t seed = 1;
    int threads = 0;
    size_t top = 10;            // bodies listed as the largest moves (and pairs kept after)
    // If clashes remain: remove bodies (never fixed ones) until none is left but between fixed
    // bodies, the most clashing first (greedy_removal), and write the rest
    bool remove_unresolved = false;
};

struct ResolveRun {
    AssemblyScene assembly;
    ClashRule rule;
    std::vector<std::string> notes;
    ClashReport before, after;    // by the user's criterion, on the input and on the written coordinates
    RunResult run;
    IterationLog iteration_log;   // per step (the report's "iteration_log")
    int threads = 0;
    size_t fixed_bodies = 0, moved_bodies = 0;
    uint64_t clash_pairs_between_fixed_bodies = 0;
    bool clean = false;           // after.clash_pairs == 0
    std::vector<size_t> removed;  // bodies removed by remove_unresolved (ascending)
    size_t removed_atoms = 0;     // their atoms in the table
    std::vector<double> shift, displacement, rotation; // per body: Å, Å, degrees
    std::vector<size_t> order;    // bodies by descending largest atom shift
    SolverSettings settings;
    nlohmann::json report;        // the --report of declash resolve
};
// Resolves the structure in place (structure.apply_motions: its text() is the output).
// `prepared` (may be empty) is called before the solver runs, with the bodies, notes and the
// clash count before filled in.
ResolveRun run_resolve_job(EditableStructure& structure, const ResolveJob& job,
                           const std::function<void(const ResolveRun&)>& prepared,
                           const ProgressCallback& progress);

// ---- check -----------------------------------------------------------------------------------
// Clashscore as MolProbity defines it: overlaps r1 + r2 - d of at least this many Å between
// atoms of different bodies, with unscaled van der Waals radii, per 1000 atoms.
constexpr float serious_overlap = 0.4f;

struct CheckRun {
    ClashRule rule;
    ClashReport clashes;      // by the rule, the worst max(top, 100) kept
    ClashReport serious;      // the clashscore's pass, the worst `top` kept
    std::vector<float> bondi; // per atom, unscaled van der Waals radii
    double clashscore = 0;
    nlohmann::json report;    // the --report of declash check
};
struct CheckJob {
    std::string input;                // the file name the report records
    ClashRuleOptions rule{"uniform"};
    size_t top = 10;                  // worst pairs kept (and printed by the CLI)
    int threads = 0;                  // 0: all cores
    // Distances at the minimum image of the file's cell (CRYST1 / _cell), any angles: 90s give
    // an orthorhombic box, others a triclinic cell (unit_cell.hpp). A file without a cell, or a
    // cell too small for the clash distance, is refused (std::invalid_argument).
    bool periodic = false;
};
CheckRun run_check_job(const AtomTable& table, const CheckJob& job);

// ---- pack (Packmol's input files) ------------------------------------------------------------
struct PackRun;

struct PackJob {
    std::string text;                    // the Packmol input
    std::string input_name = "<input>";  // in messages and the output's title
    std::string input_dir;               // structure paths not found as given are looked for here
    std::string output;                  // overrides the input's `output` (empty: the input's)
    int threads = 0;                     // 0: 1 below 50,000 atoms, else all
    uint32_t max_iterations = 0;         // 0: nloop x maxit of the input, else 20,000
    uint32_t stall = 2000;               // iterations without a new low of unresolved molecules
    int trial_interval = -1, trials = -1;// pose trials (-1: the solver's defaults)
    bool remove_unresolved = false;      // remove molecules until the rest passes
    // The input's `writeout N` (and `writebad`): called every N iterations with the try so far
    // in run.x, y, z (as written: rounded), when its count of unresolved molecules is a new low
    // since the last call (writebad: every time). Unchecked: the caller writes it as a failed
    // try (OUTPUT_FORCED). Empty: nothing is called.
    std::function<void(const PackRun& run, uint32_t iteration)> write_try;
    // The solver of each run (empty: a Solver; under mpirun: runs/distributed_solver.hpp's).
    std::function<std::unique_ptr<StepSolver>(Scene&, const SolverSettings&)> make_solver;
};

struct PackRun {
    PackInput input;
    std::vector<PackStructureFile> files;
    PackScene pack;                      // as written (after any removals)
    std::string output, format, target;  // format: pdb, xyz or mmcif; target: output or OUTPUT_FORCED
    std::string title;
    uint64_t seed = 0;
    int threads = 0, solver_threads = 0;
    size_t solver_bytes = 0;             // Solver::memory_bytes() of the last run
    nlohmann::json processes = nlohmann::json::object(); // exchange_report of the last run (mpirun)
    SolverSettings settings;
    PackRunResult run;                   // iterations summed over the runs of --remove-unresolved
    IterationLog iteration_log;          // per step of every run (the report's "iteration_log")
    std::vector<double> x, y, z;         // per atom as written (rounded for pdb and mmcif)
    std::vector<float> fx, fy, fz;       // the same in float (what the check measured)
    PackCheck check;                     // Packmol's test on the written coordinates
    std::vector<uint64_t> unresolved_per_structure; // when it failed (before any removal)
    std::vector<std::string> removed;    // "file copy N" of molecules removed
    size_t molecules_requested = 0, atoms_requested = 0;
    double phase[4] = {0, 0, 0, 0};      // seconds: read, place, solve, check
    // Writes the output in `format`: PDB, xyz or mmCIF (write_pack_mmcif, from fx, fy, fz), to a
    // FileSink or a file the processes share (add_stream_together).
    void write(TextSink& out, const WriteSettings& settings = {}) const;
    // x, y, z and fx, fy, fz from pack.scene's poses, rounded as the format holds them.
    void take_coordinates();
    nlohmann::json report(const std::string& input_name, double format_seconds, double seconds) const;
    // The restart_to files of the input (global and per structure): (path, text) of the poses
    // written, in Packmol's restart format (written with the output, success or not).
    std::vector<std::pair<std::string, std::string>> restart_files() const;
};

// Parses the input and settles the output path and format (cheap: call it before any work to
// check the output path). Throws std::runtime_error naming the input's line on bad input.
PackRun prepare_pack_job(const PackJob& job);
// Reads the structure files, places, solves, and checks; `say` gets notes and the summary line.
void run_pack_job(PackRun& run, const PackJob& job, const std::function<void(const std::string&)>& say,
                  const ProgressCallback& progress);
// The part of run_pack_job after the scene is built (run.input, files and pack filled): the
// solver run, the written coordinates (rounded as the format holds them), Packmol's test on
// them, --remove-unresolved, the target path. Sets phase[2] (solve) and phase[3] (check).
// `adjust` (may be empty) may change the solver settings before the run; `solved` (may be empty)
// may move molecules by whole periodic boxes after each solver run, before the coordinates are
// taken (declash bilayer wraps its water back into the box). `progress` sees one run: the
// iterations and seconds of the runs of --remove-unresolved continue from those before.
void solve_pack_run(PackRun& run, const PackJob& job, const std::function<void(const std::string&)>& say,
                    const ProgressCallback& progress,
                    const std::function<void(SolverSettings&)>& adjust = {},
                    const std::function<void(Scene&)>& solved = {});

// ---- bilayer (planar periodic membranes) -----------------------------------------------------
struct BilayerJob {
    BilayerRequest request;
    std::string output = "bilayer.pdb"; // .pdb (CRYST1, CONECT), .cif (_cell) or .gro (with a .top)
    std::string top_output;             // .gro: the topology's path (empty: the output's, .top)
    std::string gromacs_dir;            // .gro: GROMACS's top directory (empty: gromacs_top_dir)
    // The solver run's options, as pack's (threads, iteration cap, stall, pose trials,
    // remove_unresolved); its text, input and output fields are unused.
    PackJob solve;
};
// declash bilayer's spelling of the leaflets, the box and the proteins, parsed into a request.
struct BilayerLayout {
    std::string lipid;                 // --lipid: both leaflets (not with upper/lower)
    std::string upper, lower;          // --upper, --lower (lower needs upper; empty: as upper)
    std::string size;                  // --size X or XxY (Å); empty: from request.lipids
    std::vector<std::string> proteins; // --protein FILE[@X,Y[,Z]][:COUNT], each
};
// Sets request.upper, lower, size_x, size_y and proteins. Throws std::runtime_error on bad
// input (the message names the CLI option).
void apply_bilayer_layout(const BilayerLayout& layout, BilayerRequest& request);
struct BilayerRun {
    BilayerBuild build;   // the generated input's roles, planes, counts (its pack moved to run)
    PackRun run;          // input, files, scene, solver run, Packmol's test, written coordinates
    BilayerQuality quality; // measured on the written coordinates
    bool passed = false;  // Packmol's test passed, no water in the core, no lipid in a protein
    double build_seconds = 0;
    nlohmann::json report(double format_seconds, double seconds) const;
    // The PDB (write_md_pdb: chains per part, CONECT); mmCIF: OutputBatch::add_scene_mmcif.
    void write_pdb(TextSink& out, const WriteSettings& settings = {}) const;
    // GROMACS (-o .gro): per molecule type its species (gro_species_of_type), the lipids'
    // [ moleculetype ]s generated from charmm27.ff's lipids.rtp, the includes (water, ions).
    std::string top_output, top_target;  // the .top path, and where it goes (+ _FORCED)
    std::vector<GromacsSpecies> gro_species;
    std::vector<uint32_t> gro_species_of_type;
    std::vector<std::string> gro_moleculetypes, gro_includes;
    void write_gro(TextSink& out, const WriteSettings& settings = {}) const;
    // The bonds of each molecule type (its structure file's CONECT, a < b) for the mmCIF's
    // _struct_conn.
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> bonds_per_type() const;
    std::string top_text() const;
};
// The force field of GROMACS output.
inline constexpr const char* gromacs_forcefield = "charmm27";
// The .top path of -o OUT.gro: `top` if given, else OUT with .top for .gro.
std::string bilayer_top_path(const std::string& output, const std::string& top);
// Builds, solves, rounds and checks. Throws std::runtime_error on bad input (nothing written).
void run_bilayer_job(BilayerRun& run, const BilayerJob& job, const std::function<void(const std::string&)>& say,
                     const ProgressCallback& progress);

} // namespace declash
