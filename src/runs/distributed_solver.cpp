// The solve over several processes: see the note at the top of runs/distributed_solver.hpp.
// One step of DistributedSolver:
//   part (the owned molecules and the halo copies, in scene order, into part_) -> the part's
//   Solver step (its status joined with every process's before the rest decision) -> take the
//   owned molecules' poses and run state back -> exchange (each owned molecule to every process
//   whose halo held it before the step or holds it now; the receiver owns it when its centroid
//   is in the receiver's domain).
// Invariant between steps: every process's copy of every molecule whose centroid lies in its
// domain or halo is current (a molecule that entered or left the halo was sent). sync_scene
// gathers every molecule to every process, so the whole scene is current everywhere.
#include "declash/runs/distributed_solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <type_traits>

#include <omp.h>

#include "declash/engine/elements.hpp"

#if defined(DECLASH_HAVE_MPI)
#include <fcntl.h>
#include <mpi.h>
#include <unistd.h>
#include <cerrno>
#endif

namespace declash {

namespace {

Processes& process_state() {
    static Processes p;
    return p;
}

// mpirun (Open MPI, or a PMI/PMIx launcher) sets these in every process it starts.
bool launched_by_mpirun() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

} // namespace

const Processes& processes() { return process_state(); }

bool have_mpi() {
#if defined(DECLASH_HAVE_MPI)
    return true;
#else
    return false;
#endif
}

ProcessSession::ProcessSession(int& argc, char**& argv) {
#if defined(DECLASH_HAVE_MPI)
    if (!launched_by_mpirun()) return;
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    Processes& p = process_state();
    p.mpi = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &p.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &p.count);
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local);
    MPI_Comm_size(local, &p.on_this_host);
    MPI_Comm_free(&local);
#else
    (void)argc;
    (void)argv;
#endif
}

ProcessSession::~ProcessSession() {
#if defined(DECLASH_HAVE_MPI)
    if (process_state().mpi) MPI_Finalize();
#endif
}

void abort_processes(int code) {
#if defined(DECLASH_HAVE_MPI)
    if (process_state().mpi && process_state().count > 1) MPI_Abort(MPI_COMM_WORLD, code);
#else
    (void)code;
#endif
}

void add_scene_mmcif_together(OutputBatch& batch, const std::string& path, const Scene& scene,
                              const std::string& title, const float* x, const float* y, const float* z,
                              const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds,
                              const std::vector<TypeResidues>* residues) {
    const WriteSettings settings = batch.write_settings();
    add_stream_together(batch, path, [&](TextSink& sink) {
        write_scene_mmcif(sink, scene, title, x, y, z, settings, bonds, residues);
    });
}

#if !defined(DECLASH_HAVE_MPI)

void add_stream_together(OutputBatch& batch, const std::string& path, const std::function<void(TextSink&)>& write) {
    batch.add_stream(path, [&](std::FILE* f) {
        FileSink sink(f);
        write(sink);
    });
}

std::unique_ptr<StepSolver> make_distributed_solver(Scene&, const SolverSettings&) {
    throw std::logic_error("this declash was built without MPI (configure with -DDECLASH_MPI=ON and libopenmpi-dev)");
}

nlohmann::json exchange_report(const StepSolver&) { return nlohmann::json::object(); }

#else

namespace {

// One molecule as it travels between processes: its pose and the state its trials read.
struct MoleculeRecord {
    uint32_t index;          // in the whole scene
    uint32_t type;
    float position[3];
    float orientation[4];    // w x y z
    float target_radius;
    uint32_t collide_streak;
    double trial_overlap;
    uint32_t jam_move;
    uint32_t pad = 0;
};
static_assert(std::is_trivially_copyable_v<MoleculeRecord>);

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The largest distance at which two atoms can be in contact (Å), over every type: the pair
// thresholds of contacts.cpp never exceed it.
float largest_contact_distance(const Scene& scene, const SolverSettings& settings) {
    if (settings.radii.mode == RadiusMode::uniform) return settings.contact_distance;
    float r = 0.0f;
    for (const MoleculeType& t : scene.types)
        for (const BodyAtom& a : t.atoms)
            r = std::max(r, settings.radii.mode == RadiusMode::vdw ? vdw_radius(a.element) : a.radius);
    r *= settings.radii.scale;
    return std::max({settings.contact_distance, 2.0f * r, 2.0f * r - settings.radii.tolerance,
                     settings.radii.floor});
}

} // namespace

class DistributedSolver final : public StepSolver {
public:
    DistributedSolver(Scene& scene, const SolverSettings& settings);

    StepStatus step(bool move) override;
    uint32_t iterations() const override { return iterations_; }
    const StageProfile& last_profile() const override { return last_; }
    const StageProfile& total_profile() const override { return total_; }
    const SolverSettings& settings() const override { return settings_; }
    int threads() const override { return threads_; }
    const std::vector<float>& world_x() const override { return x_; }
    const std::vector<float>& world_y() const override { return y_; }
    const std::vector<float>& world_z() const override { return z_; }
    const std::vector<uint32_t>& atom_body() const override { return body_; }
    void sync_scene() override;
    const char* backend() const override { return "cpu"; }
    const ExchangeStats& stats() const { return stats_; }

private:
    Vec3 domain_point(const Molecule& m) const; // its centroid, wrapped into a periodic box
    int owner(Vec3 p) const;
    bool near_domain(Vec3 p, int rank, float reach) const; // within reach of rank's domain (or in it)
    int bisect(std::vector<uint32_t>& order, size_t begin, size_t end, Vec3 lo, Vec3 hi, int r0,
               int r1, const std::vector<Vec3>& points, const std::vector<uint32_t>& first);
    MoleculeRecord record(uint32_t m) const;
    void take(const MoleculeRecord& r);
    void build_part();
    void join(StepStatus& status);
    void exchange();

    Scene& scene_;
    SolverSettings settings_;
    int threads_ = 1;
    int rank_ = 0, count_ = 1;
    bool periodic_ = false;         // an orthorhombic periodic box: domains tile it
    Vec3 period_lo_{0.0f}, period_{0.0f};
    // The domains: boxes from recursive bisection (a cut along the longest extent, at the
    // atom-count share of the processes on each side). A node's children are [left, right)
    // of its cut; a leaf holds its process.
    struct Cut {
        int axis = 0;
        float at = 0;
        int left = -1, right = -1, rank = -1; // rank >= 0: a leaf
    };
    std::vector<Cut> cuts_;
    std::vector<Vec3> domain_lo_, domain_hi_; // per process
    float halo_ = 0;            // Å: the reach of an owned molecule's atoms in a step
    float slack_ = 0;           // Å: the part holds copies up to halo_ + slack_, and gets updates of
                                // those up to halo_ + 2 slack_, so it is rebuilt only now and then
    std::vector<uint8_t> owned_;            // per molecule of the scene
    std::vector<MoleculeRunState> state_;   // per molecule: of the owned ones at the last rebuild or hand-over
    std::vector<int64_t> part_of_;          // per molecule of the scene: its index in part_, or -1
    std::vector<uint32_t> part_index_;      // per molecule of part_: its index in the scene
    Scene part_;                            // the owned molecules and the halo copies (types copied once)
    std::unique_ptr<Solver> solver_;        // steps part_; made again when the part must grow
    bool rebuild_ = true;
    JamCounts solver_jams_;                 // solver_'s own counts, as last joined
    std::vector<Molecule> before_;          // per molecule of part_: its pose before the step
    uint32_t iterations_ = 0;
    JamCounts jams_;
    StageProfile last_, total_;
    std::vector<float> x_, y_, z_;
    std::vector<uint32_t> body_;
    ExchangeStats stats_;
};

DistributedSolver::DistributedSolver(Scene& scene, const SolverSettings& settings)
    : scene_(scene), settings_(settings) {
    validate(settings_);
    if (scene.periodic.enabled() && scene.periodic.triclinic)
        throw std::invalid_argument("a triclinic cell runs as one process (its domains would need the cell's skewed images)");
    const Processes& p = processes();
    rank_ = p.rank;
    count_ = p.count;
    // The cores of this machine, shared among its processes (unless the user set --threads).
    const int cores = std::max(1, omp_get_max_threads());
    threads_ = settings.threads > 0 ? settings.threads : std::max(1, cores / std::max(1, p.on_this_host));
    settings_.threads = threads_;
    const size_t n = scene.molecules.size();
    periodic_ = scene.periodic.enabled() && !scene.periodic.triclinic;
    if (periodic_) {
        period_lo_ = scene.periodic.lo;
        period_ = scene.periodic.length();
    }
    // The halo: the reach of an owned molecule that moves, to any atom of a molecule whose
    // centroid is farther cannot touch it or any pose a trial gives it in this step. An owned
    // molecule's atoms reach its bounding radius from its centroid, a trial moves the centroid
    // (max_trial_displacement), another molecule's atoms are within the largest bounding radius of
    // its centroid, and a contact spans the largest contact distance. Fixed molecules never move:
    // only the types (and their twins, the same residue name) of the others count.
    std::vector<uint8_t> moves(scene.types.size(), 0);
    for (size_t m = 0; m < n; ++m)
        if (scene.fixed.empty() || !scene.fixed[m]) moves[scene.molecules[m].type] = 1;
    float bounding = 0, reach = 0;
    for (size_t t = 0; t < scene.types.size(); ++t) {
        const MoleculeType& type = scene.types[t];
        bounding = std::max(bounding, type.bounding_radius);
        bool counts = moves[t] != 0;
        for (size_t u = 0; u < scene.types.size() && !counts; ++u)
            counts = moves[u] && scene.types[u].name == type.name;
        if (counts) reach = std::max(reach, type.bounding_radius + max_trial_displacement(type, settings_));
    }
    halo_ = bounding + reach + largest_contact_distance(scene, settings_) + 1.0f;
    slack_ = 4.0f * settings_.overlap.max_step + 2.0f * settings_.contact_distance;
    stats_.processes = count_;
    stats_.halo_width = halo_;
    // The domains: boxes of equal atom counts.
    std::vector<Vec3> points(n);
    for (size_t m = 0; m < n; ++m) points[m] = domain_point(scene.molecules[m]);
    std::vector<uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    const float inf = std::numeric_limits<float>::infinity();
    domain_lo_.assign(size_t(count_), Vec3(0.0f));
    domain_hi_.assign(size_t(count_), Vec3(0.0f));
    bisect(order, 0, n, periodic_ ? period_lo_ : Vec3(-inf), periodic_ ? period_lo_ + period_ : Vec3(inf), 0,
           count_, points, atom_offsets(scene));
    owned_.resize(n);
    for (size_t m = 0; m < n; ++m) owned_[m] = owner(points[m]) == rank_;
    state_.assign(n, MoleculeRunState{});
    part_of_.assign(n, -1);
    part_.types = scene.types;
    part_.centre = scene.centre;
    part_.leaflet_normal = scene.leaflet_normal;
    part_.periodic = scene.periodic;
    part_.type_constraints = scene.type_constraints;
}

// Processes [r0, r1) share the box [lo, hi) and the molecules order[begin, end): the box is cut
// along the longest extent of those centroids (inside the box), where the atoms before the cut
// are the share of the first half of the processes. Returns the node's index in cuts_.
int DistributedSolver::bisect(std::vector<uint32_t>& order, size_t begin, size_t end, Vec3 lo, Vec3 hi,
                              int r0, int r1, const std::vector<Vec3>& points,
                              const std::vector<uint32_t>& first) {
    const int node = int(cuts_.size());
    cuts_.emplace_back();
    if (r1 - r0 == 1) {
        cuts_[size_t(node)].rank = r0;
        domain_lo_[size_t(r0)] = lo;
        domain_hi_[size_t(r0)] = hi;
        return node;
    }
    Vec3 plo(std::numeric_limits<float>::max()), phi(-std::numeric_limits<float>::max());
    for (size_t i = begin; i < end; ++i) {
        plo = glm::min(plo, points[order[i]]);
        phi = glm::max(phi, points[order[i]]);
    }
    int axis = 0;
    float longest = -1.0f;
    for (int a = 0; a < 3; ++a) {
        const float extent = end > begin ? std::min(hi[a], phi[a]) - std::max(lo[a], plo[a]) : 0.0f;
        if (extent > longest) {
            longest = extent;
            axis = a;
        }
    }
    std::stable_sort(order.begin() + std::ptrdiff_t(begin), order.begin() + std::ptrdiff_t(end),
                     [&](uint32_t a, uint32_t b) { return points[a][axis] < points[b][axis]; });
    const int left_ranks = (r1 - r0) / 2;
    double atoms = 0;
    for (size_t i = begin; i < end; ++i) atoms += double(first[order[i] + 1] - first[order[i]]);
    const double share = atoms * double(left_ranks) / double(r1 - r0);
    // The cut: at the first centroid past the share, or at the box's far edge when none is
    // (then the second half gets an empty domain, at infinity in open space: nothing reaches it).
    size_t i = begin;
    for (double sum = 0; i < end && sum < share; ++i) sum += double(first[order[i] + 1] - first[order[i]]);
    const float at = i < end ? points[order[i]][axis] : hi[axis];
    // The left part: the centroids below the cut (owner() sends a centroid at the cut right).
    size_t split = begin;
    while (split < end && points[order[split]][axis] < at) ++split;
    Vec3 left_hi = hi, right_lo = lo;
    left_hi[axis] = at;
    right_lo[axis] = at;
    cuts_[size_t(node)].axis = axis;
    cuts_[size_t(node)].at = at;
    const int left = bisect(order, begin, split, lo, left_hi, r0, r0 + left_ranks, points, first);
    const int right = bisect(order, split, end, right_lo, hi, r0 + left_ranks, r1, points, first);
    cuts_[size_t(node)].left = left;
    cuts_[size_t(node)].right = right;
    return node;
}

Vec3 DistributedSolver::domain_point(const Molecule& m) const {
    Vec3 p = m.position;
    if (!periodic_) return p;
    for (int a = 0; a < 3; ++a) {
        float w = p[a] - period_[a] * std::floor((p[a] - period_lo_[a]) / period_[a]);
        if (!(w < period_lo_[a] + period_[a])) w = period_lo_[a]; // rounding at the top edge
        p[a] = w;
    }
    return p;
}

int DistributedSolver::owner(Vec3 p) const {
    int node = 0;
    while (cuts_[size_t(node)].rank < 0) {
        const Cut& c = cuts_[size_t(node)];
        node = p[c.axis] < c.at ? c.left : c.right;
    }
    return cuts_[size_t(node)].rank;
}

bool DistributedSolver::near_domain(Vec3 p, int r, float reach) const {
    for (int a = 0; a < 3; ++a) {
        const float lo = domain_lo_[size_t(r)][a] - reach, hi = domain_hi_[size_t(r)][a] + reach;
        bool in = p[a] >= lo && p[a] < hi;
        if (periodic_ && !in)
            in = hi - lo >= period_[a] || (p[a] + period_[a] >= lo && p[a] + period_[a] < hi) ||
                 (p[a] - period_[a] >= lo && p[a] - period_[a] < hi);
        if (!in) return false;
    }
    return true;
}

MoleculeRecord DistributedSolver::record(uint32_t m) const {
    const Molecule& mol = scene_.molecules[m];
    MoleculeRecord r{};
    r.index = m;
    r.type = mol.type;
    for (int a = 0; a < 3; ++a) r.position[a] = mol.position[a];
    r.orientation[0] = mol.orientation.w;
    r.orientation[1] = mol.orientation.x;
    r.orientation[2] = mol.orientation.y;
    r.orientation[3] = mol.orientation.z;
    r.target_radius = mol.target_radius;
    const MoleculeRunState state = solver_ && part_of_[m] >= 0 && owned_[m]
                                       ? solver_->molecule_state(size_t(part_of_[m])) : state_[m];
    r.collide_streak = state.collide_streak;
    r.trial_overlap = state.trial_overlap;
    r.jam_move = state.jam_move;
    return r;
}

void DistributedSolver::take(const MoleculeRecord& r) {
    if (r.index >= scene_.molecules.size() || r.type >= scene_.types.size())
        throw std::runtime_error("a process received a molecule that is not in its scene");
    Molecule& mol = scene_.molecules[r.index];
    mol.type = r.type;
    mol.position = Vec3(r.position[0], r.position[1], r.position[2]);
    mol.orientation = Quat(r.orientation[0], r.orientation[1], r.orientation[2], r.orientation[3]);
    mol.target_radius = r.target_radius;
    state_[r.index] = MoleculeRunState{r.trial_overlap, r.collide_streak, uint8_t(r.jam_move)};
}

// A new part and its solver: the owned molecules and the copies within halo_ + slack_, in
// scene order, each owned one with its run state.
void DistributedSolver::build_part() {
    const size_t n = scene_.molecules.size();
    if (solver_) // the owned molecules' run state, before the solver goes
        for (size_t i = 0; i < part_index_.size(); ++i)
            if (owned_[part_index_[i]]) state_[part_index_[i]] = solver_->molecule_state(i);
    solver_.reset();
    part_index_.clear();
    std::fill(part_of_.begin(), part_of_.end(), -1);
    for (size_t m = 0; m < n; ++m)
        if (owned_[m] || near_domain(domain_point(scene_.molecules[m]), rank_, halo_ + slack_)) {
            part_of_[m] = int64_t(part_index_.size());
            part_index_.push_back(uint32_t(m));
        }
    const size_t k = part_index_.size();
    part_.molecules.resize(k);
    part_.fixed.assign(k, 0);
    part_.anchors.resize(scene_.anchors.empty() ? 0 : k);
    ScenePart part;
    part.scene_index = part_index_;
    part.halo.assign(k, 0);
    part.iteration = iterations_;
    for (size_t i = 0; i < k; ++i) {
        const uint32_t m = part_index_[i];
        part_.molecules[i] = scene_.molecules[m];
        if (!scene_.anchors.empty()) part_.anchors[i] = scene_.anchors[m];
        part.halo[i] = !owned_[m];
        part_.fixed[i] = !owned_[m] || (!scene_.fixed.empty() && scene_.fixed[m]);
    }
    part.join_status = [this](StepStatus& st) { join(st); };
    rebuild_ = false;
    ++stats_.part_builds;
    solver_jams_ = JamCounts{};
    if (k == 0) return; // an empty part has no solver (step joins the others alone)
    solver_ = std::make_unique<Solver>(part_, settings_);
    for (size_t i = 0; i < k; ++i)
        if (!part.halo[i]) solver_->set_molecule_state(i, state_[part_index_[i]]);
    solver_->set_part(std::move(part));
}

// Joins this process's counts with every process's (an all-reduce), once per step before the
// rest decision (ScenePart::join_status). The jams broken are this solver's own since the last
// join; the run's totals are kept here.
void DistributedSolver::join(StepStatus& s) {
    const auto tj = std::chrono::steady_clock::now();
    uint64_t v[7] = {s.colliding_molecules, s.out_of_place, s.atom_contacts, s.jammed,
                     s.jams_broken.push - solver_jams_.push,
                     s.jams_broken.pose_trial - solver_jams_.pose_trial,
                     s.jams_broken.relocation - solver_jams_.relocation};
    solver_jams_ = s.jams_broken;
    uint64_t sum[7];
    MPI_Allreduce(v, sum, 7, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    s.colliding_molecules = uint32_t(sum[0]);
    s.out_of_place = uint32_t(sum[1]);
    s.atom_contacts = sum[2];
    s.jammed = uint32_t(sum[3]);
    s.resting = sum[0] == 0 && sum[1] == 0;
    jams_.push += sum[4];
    jams_.pose_trial += sum[5];
    jams_.relocation += sum[6];
    stats_.exchange_seconds += seconds_since(tj);
}

StepStatus DistributedSolver::step(bool move) {
    const auto t0 = std::chrono::steady_clock::now();
    // Every process rebuilds together (the rest of the step does not depend on it, but the
    // builds are then counted alike).
    int rebuild = rebuild_, any = 0;
    MPI_Allreduce(&rebuild, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (any) build_part();
    before_ = part_.molecules;
    uint64_t owned_atoms = 0, halo_atoms = 0;
    for (size_t i = 0; i < part_index_.size(); ++i)
        (owned_[part_index_[i]] ? owned_atoms : halo_atoms) += scene_.types[part_.molecules[i].type].atoms.size();
    stats_.owned_atoms = owned_atoms;
    stats_.halo_atoms = halo_atoms;
    stats_.part_seconds += seconds_since(t0);
    StepStatus status;
    bool active_set = false;
    if (solver_) {
        status = solver_->step(move);
        iterations_ = solver_->iterations();
        last_ = solver_->last_profile();
        active_set = solver_->last_step_active_set();
    } else { // nothing in reach of this domain: only the join, and the count of the others
        join(status);
        if (move && !status.resting) ++iterations_;
        last_ = StageProfile{};
    }
    status.jams_broken = jams_;
    status.iteration = iterations_;
    total_.add(last_);
    const auto te = std::chrono::steady_clock::now();
    uint64_t active[2] = {status.active_atoms, active_set ? 1u : 0u}, active_sum[2];
    MPI_Allreduce(active, active_sum, 2, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    // Atoms binned by the processes (halo copies included); every atom when some process
    // rebuilt its grid.
    status.active_atoms = active_sum[1] == uint64_t(count_) ? active_sum[0] : scene_.atom_count();
    if (move && !status.resting) exchange();
    stats_.exchange_seconds += seconds_since(te);
    ++stats_.steps;
    return status;
}

// Each owned molecule that the step changed goes to every process whose update region
// (halo_ + 2 slack_ around its domain) held it before the step or holds it now; ownership
// follows the new centroid. A received molecule within halo_ that the part lacks makes the
// next step rebuild the part.
void DistributedSolver::exchange() {
    std::vector<std::vector<MoleculeRecord>> out(static_cast<size_t>(count_));
    uint64_t migrations = 0;
    const float update_reach = halo_ + 2.0f * slack_;
    for (size_t i = 0; i < part_index_.size(); ++i) {
        const uint32_t m = part_index_[i];
        if (!owned_[m]) continue;
        const Molecule& now = part_.molecules[i];
        const Molecule& was = before_[i];
        if (now.position == was.position && now.orientation == was.orientation && now.type == was.type &&
            now.target_radius == was.target_radius)
            continue; // unchanged: every copy of it is current
        scene_.molecules[m] = now;
        const Vec3 c0 = domain_point(was), c1 = domain_point(now);
        const MoleculeRecord r = record(m);
        for (int p = 0; p < count_; ++p)
            if (p != rank_ && (near_domain(c0, p, update_reach) || near_domain(c1, p, update_reach)))
                out[size_t(p)].push_back(r);
        if (owner(c1) != rank_) { // handed over: a halo copy here from now on
            owned_[m] = 0;
            part_.fixed[i] = 1;
            solver_->changed_from_outside(i, true);
            ++migrations;
        }
    }
    std::vector<int> send_counts(static_cast<size_t>(count_)), recv_counts(static_cast<size_t>(count_));
    for (int p = 0; p < count_; ++p) send_counts[size_t(p)] = int(out[size_t(p)].size() * sizeof(MoleculeRecord));
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    std::vector<int> send_offsets(static_cast<size_t>(count_)), recv_offsets(static_cast<size_t>(count_));
    int send_total = 0, recv_total = 0;
    for (int p = 0; p < count_; ++p) {
        send_offsets[size_t(p)] = send_total;
        recv_offsets[size_t(p)] = recv_total;
        send_total += send_counts[size_t(p)];
        recv_total += recv_counts[size_t(p)];
    }
    std::vector<MoleculeRecord> send(size_t(send_total) / sizeof(MoleculeRecord));
    for (int p = 0, e = 0; p < count_; ++p)
        for (const MoleculeRecord& r : out[size_t(p)]) send[size_t(e++)] = r;
    std::vector<MoleculeRecord> recv(size_t(recv_total) / sizeof(MoleculeRecord));
    MPI_Alltoallv(send.data(), send_counts.data(), send_offsets.data(), MPI_BYTE, recv.data(),
                  recv_counts.data(), recv_offsets.data(), MPI_BYTE, MPI_COMM_WORLD);
    stats_.molecules_sent += send.size();
    stats_.bytes_sent += uint64_t(send_total);
    for (const MoleculeRecord& r : recv) {
        take(r);
        const uint32_t m = r.index;
        const Vec3 c = domain_point(scene_.molecules[m]);
        const bool mine = owner(c) == rank_;
        owned_[m] = mine;
        const int64_t i = part_of_[m];
        if (i < 0) {
            rebuild_ = rebuild_ || mine || near_domain(c, rank_, halo_);
            continue;
        }
        part_.molecules[size_t(i)] = scene_.molecules[m];
        part_.fixed[size_t(i)] = !mine || (!scene_.fixed.empty() && scene_.fixed[m]);
        solver_->changed_from_outside(size_t(i), !mine);
        if (mine) solver_->set_molecule_state(size_t(i), state_[m]);
    }
    uint64_t all = 0;
    MPI_Allreduce(&migrations, &all, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    stats_.migrations += all;
}

// Every process gets every molecule (each from its owner), so the whole scene is current on
// all of them; then the world coordinates of every atom.
void DistributedSolver::sync_scene() {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<MoleculeRecord> mine;
    for (size_t i = 0; i < part_index_.size(); ++i)
        if (owned_[part_index_[i]]) scene_.molecules[part_index_[i]] = part_.molecules[i];
    for (size_t m = 0; m < scene_.molecules.size(); ++m)
        if (owned_[m]) mine.push_back(record(uint32_t(m)));
    const int bytes = int(mine.size() * sizeof(MoleculeRecord));
    std::vector<int> counts(static_cast<size_t>(count_)), offsets(static_cast<size_t>(count_));
    MPI_Allgather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    int total = 0;
    for (int p = 0; p < count_; ++p) {
        offsets[size_t(p)] = total;
        total += counts[size_t(p)];
    }
    std::vector<MoleculeRecord> all(size_t(total) / sizeof(MoleculeRecord));
    MPI_Allgatherv(mine.data(), bytes, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE,
                   MPI_COMM_WORLD);
    if (all.size() != scene_.molecules.size())
        throw std::runtime_error("the processes do not own every molecule exactly once");
    for (const MoleculeRecord& r : all) take(r);
    // The part's halo copies are current again too.
    for (size_t i = 0; i < part_index_.size(); ++i)
        if (const Molecule& m = scene_.molecules[part_index_[i]];
            !owned_[part_index_[i]] && (part_.molecules[i].position != m.position ||
                                        part_.molecules[i].orientation != m.orientation || part_.molecules[i].type != m.type)) {
            part_.molecules[i] = scene_.molecules[part_index_[i]];
            solver_->changed_from_outside(i, true);
        }
    world_coordinates(scene_, x_, y_, z_);
    const std::vector<uint32_t> first = atom_offsets(scene_);
    body_.resize(first.back());
    for (size_t m = 0; m + 1 < first.size(); ++m)
        std::fill(body_.begin() + first[m], body_.begin() + first[m + 1], uint32_t(m));
    stats_.exchange_seconds += seconds_since(t0);
}

namespace {
// A failed write or close of the shared file, named by its errno.
[[noreturn]] void throw_write_failed(const std::string& path, int error) {
    throw std::runtime_error(path + ": write failed (" + std::strerror(error) + ")");
}
} // namespace

// One file that every process writes its share of (add_stream_together): the text around
// the tables by process 0, each table's chunks [count x rank / ranks, count x (rank + 1) /
// ranks) by each process at the offset the shares before it end at. A process streams its
// share of a table into a file of its own beside the shared one (`share_path`), then copies it
// into place once the shares' lengths are known (copy_file_range). Measured: formatting the
// share into memory first (glibc's open_memstream) took 0.47 s for 450,000 PDB atoms, 3.5x
// the time of streaming them to a file.
class SharedFileSink final : public TextSink {
public:
    SharedFileSink(int fd, std::string path, std::string share_path)
        : fd_(fd), path_(std::move(path)), share_path_(std::move(share_path)) {
        rank_ = processes().rank;
        count_ = processes().count;
    }
    ~SharedFileSink() override {
        if (share_) {
            std::fclose(share_);
            unlink(share_path_.c_str());
        }
    }
    SharedFileSink(const SharedFileSink&) = delete;
    SharedFileSink& operator=(const SharedFileSink&) = delete;
    void put(const std::string& text) override {
        if (rank_ == 0) write_at(text.data(), text.size(), offset_);
        offset_ += text.size();
    }
    void chunks(size_t count, const WriteSettings& settings,
                const std::function<void(size_t, std::string&)>& format) override {
        const size_t c0 = count * size_t(rank_) / size_t(count_), c1 = count * size_t(rank_ + 1) / size_t(count_);
        if (!share_ && !(share_ = std::fopen(share_path_.c_str(), "w+b")))
            throw std::runtime_error(share_path_ + ": cannot create this process's share of " + path_ + ": " + std::strerror(errno));
        std::rewind(share_);
        write_chunks(share_, c1 - c0, settings, [&](size_t c, std::string& text) { format(c0 + c, text); });
        if (std::fflush(share_) != 0) throw_write_failed(share_path_, errno);
        const off_t end = ftello(share_);
        if (end < 0) throw_write_failed(share_path_, errno);
        uint64_t length = uint64_t(end), before = 0, total = 0;
        MPI_Exscan(&length, &before, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
        if (rank_ == 0) before = 0; // MPI_Exscan leaves process 0's undefined
        MPI_Allreduce(&length, &total, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
        copy_share(length, offset_ + before);
        offset_ += total;
    }

private:
    void write_at(const char* text, size_t size, uint64_t offset) {
        for (size_t done = 0; done < size;) {
            const ssize_t n = pwrite(fd_, text + done, size - done, off_t(offset + done));
            if (n <= 0) throw_write_failed(path_, n < 0 ? errno : ENOSPC);
            done += size_t(n);
        }
    }
    // The share's first `length` bytes to `offset` of the shared file: in the kernel where it
    // can (copy_file_range), else through a buffer.
    void copy_share(uint64_t length, uint64_t offset) {
        const int in = fileno(share_);
        off_t from = 0, to = off_t(offset);
        while (uint64_t(from) < length) {
            const ssize_t n = copy_file_range(in, &from, fd_, &to, size_t(length - uint64_t(from)), 0);
            if (n > 0) continue;
            if (n == 0) throw_write_failed(path_, ENOSPC);
            if (errno != EXDEV && errno != EINVAL && errno != ENOSYS && errno != EOPNOTSUPP) throw_write_failed(path_, errno);
            std::vector<char> buffer(size_t(1) << 20);
            while (uint64_t(from) < length) {
                const ssize_t r = pread(in, buffer.data(), std::min<uint64_t>(buffer.size(), length - uint64_t(from)), from);
                if (r <= 0) throw_write_failed(share_path_, r < 0 ? errno : EIO);
                write_at(buffer.data(), size_t(r), uint64_t(to));
                from += r;
                to += r;
            }
        }
    }
    int fd_;
    std::string path_, share_path_;
    std::FILE* share_ = nullptr;
    int rank_ = 0, count_ = 1;
    uint64_t offset_ = 0;
};

namespace {
// Where process `rank` streams its shares of the shared temporary `tmp` (SharedFileSink).
std::string share_path(const std::string& tmp, int rank) { return tmp + ".share" + std::to_string(rank); }
} // namespace

void add_stream_together(OutputBatch& batch, const std::string& path, const std::function<void(TextSink&)>& write) {
    const Processes& p = processes();
    if (!p.mpi || p.count == 1 || ends_with_gz(path)) {
        if (p.rank == 0)
            batch.add_stream(path, [&](std::FILE* f) {
                FileSink sink(f);
                write(sink);
            });
        return;
    }
    // Process 0's temporary, by name to every process (an empty name: it could not make one).
    std::string tmp, failure;
    if (p.rank == 0) {
        try {
            tmp = batch.add_temporary(path);
        } catch (const std::exception& e) {
            failure = e.what();
        }
    }
    uint64_t length = tmp.size();
    MPI_Bcast(&length, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    if (length == 0) throw std::runtime_error(p.rank == 0 ? failure : path + ": process 0 could not create it");
    tmp.resize(length);
    MPI_Bcast(tmp.data(), int(length), MPI_CHAR, 0, MPI_COMM_WORLD);
    const int fd = open(tmp.c_str(), O_WRONLY);
    if (fd < 0) throw std::runtime_error(path + ": cannot write " + tmp + ": " + std::strerror(errno));
    try {
        SharedFileSink sink(fd, path, share_path(tmp, p.rank));
        write(sink);
    } catch (...) {
        close(fd);
        // A process that fails here aborts every process (main.cpp), process 0 among them,
        // before its OutputBatch can remove the temporary, or the others their shares: so this
        // process removes them (its own share went with its sink).
        if (p.rank != 0) unlink(tmp.c_str());
        for (int r = 0; r < p.count; ++r) unlink(share_path(tmp, r).c_str());
        throw;
    }
    if (close(fd) != 0) throw_write_failed(path, errno);
    MPI_Barrier(MPI_COMM_WORLD); // every share is in the file before process 0 publishes it
}

std::unique_ptr<StepSolver> make_distributed_solver(Scene& scene, const SolverSettings& settings) {
    if (!processes().mpi) throw std::logic_error("make_distributed_solver: MPI was not started");
    return std::make_unique<DistributedSolver>(scene, settings);
}

nlohmann::json exchange_report(const StepSolver& solver) {
    const auto* d = dynamic_cast<const DistributedSolver*>(&solver);
    if (!d) return nlohmann::json::object();
    const ExchangeStats& s = d->stats();
    const int count = s.processes;
    double mine[6] = {double(s.owned_atoms), double(s.halo_atoms), double(s.molecules_sent),
                      double(s.bytes_sent), s.exchange_seconds, s.part_seconds};
    std::vector<double> all(static_cast<size_t>(6 * count));
    MPI_Allgather(mine, 6, MPI_DOUBLE, all.data(), 6, MPI_DOUBLE, MPI_COMM_WORLD);
    nlohmann::json per = nlohmann::json::array();
    const double steps = double(std::max<uint64_t>(1, s.steps));
    for (int p = 0; p < count; ++p) {
        const double* v = &all[size_t(6 * p)];
        per.push_back({{"rank", p},
                       {"owned_atoms", uint64_t(v[0])},
                       {"halo_atoms", uint64_t(v[1])},
                       {"halo_share", v[0] > 0 ? v[1] / v[0] : 0.0},
                       {"molecules_sent_per_step", v[2] / steps},
                       {"bytes_sent_per_step", v[3] / steps},
                       {"exchange_seconds", v[4]},
                       {"part_seconds", v[5]}});
    }
    return {{"ranks", count},
            {"halo_width", s.halo_width},
            {"steps", s.steps},
            {"migrations", s.migrations},
            {"part_builds", s.part_builds},
            {"per_rank", per}};
}

#endif

} // namespace declash
