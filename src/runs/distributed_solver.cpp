// The solve over several processes: see the note at the top of runs/distributed_solver.hpp.
// One step of DistributedSolver:
//   part (the owned molecules and the halo copies, in scene order, into part_) -> the part's
//   Solver step (its status joined with every process's before the rest decision) -> take the
//   owned molecules' poses and run state back -> exchange (each owned molecule to every process
//   whose halo held it before the step or holds it now; the receiver owns it when its centroid
//   is in the receiver's slab).
// Invariant between steps: every process's copy of every molecule whose centroid lies in its
// slab or halo is current (a molecule that entered or left the halo was sent). sync_scene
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
#include <mpi.h>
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

#if !defined(DECLASH_HAVE_MPI)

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
    float slab_coordinate(const Molecule& m) const;
    int owner(float c) const;
    bool in_halo(float c, int rank) const; // within rank's slab or its halo
    MoleculeRecord record(uint32_t m) const;
    void take(const MoleculeRecord& r);
    void exchange(const std::vector<float>& before);

    Scene& scene_;
    SolverSettings settings_;
    int threads_ = 1;
    int rank_ = 0, count_ = 1;
    int axis_ = 0;
    bool periodic_axis_ = false;
    float period_lo_ = 0, period_ = 0;
    std::vector<float> bounds_; // slab k is [bounds_[k], bounds_[k + 1])
    float halo_ = 0;
    std::vector<uint8_t> owned_;            // per molecule of the scene
    std::vector<MoleculeRunState> state_;   // per molecule (current for the owned ones)
    std::vector<uint32_t> part_index_;      // this step's part: scene index per part molecule
    Scene part_;                            // the part (types copied once)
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
    const Processes& p = processes();
    rank_ = p.rank;
    count_ = p.count;
    // The cores of this machine, shared among its processes (unless the user set --threads).
    const int cores = std::max(1, omp_get_max_threads());
    threads_ = settings.threads > 0 ? settings.threads : std::max(1, cores / std::max(1, p.on_this_host));
    settings_.threads = threads_;
    const size_t n = scene.molecules.size();
    // The slab axis: the box's longest edge, else the longest extent of the centroids.
    Vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (const Molecule& m : scene.molecules) {
        lo = glm::min(lo, m.position);
        hi = glm::max(hi, m.position);
    }
    const bool boxed = scene.periodic.enabled() && !scene.periodic.triclinic;
    const Vec3 extent = boxed ? scene.periodic.length() : hi - lo;
    axis_ = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    periodic_axis_ = boxed;
    if (boxed) {
        period_lo_ = scene.periodic.lo[axis_];
        period_ = scene.periodic.length()[axis_];
    }
    // The halo: a halo molecule's atoms can touch an owned molecule's atoms, or those of any
    // pose a trial gives it (a conformer about its tail end, a jump, a jam shift), in this step.
    float bounding = 0, below = 0;
    for (const MoleculeType& t : scene.types) {
        bounding = std::max(bounding, t.bounding_radius);
        below = std::max(below, t.extent_below);
    }
    const float trial_reach = 2.0f * below + settings_.overlap.jam_shift + 2.0f * settings_.contact_distance + 0.5f;
    halo_ = 2.0f * bounding + largest_contact_distance(scene, settings_) + trial_reach + 1.0f;
    stats_.processes = count_;
    stats_.halo_width = halo_;
    // Slabs of equal atom counts, from the centroids' order along the axis.
    std::vector<float> c(n);
    for (size_t m = 0; m < n; ++m) c[m] = slab_coordinate(scene.molecules[m]);
    std::vector<uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return c[a] < c[b]; });
    const std::vector<uint32_t> first = atom_offsets(scene);
    const double atoms = double(first.back());
    bounds_.assign(size_t(count_) + 1, 0.0f);
    bounds_.front() = periodic_axis_ ? period_lo_ : -std::numeric_limits<float>::infinity();
    bounds_.back() = periodic_axis_ ? period_lo_ + period_ : std::numeric_limits<float>::infinity();
    double sum = 0;
    int k = 1;
    for (size_t i = 0; i < n && k < count_; ++i) {
        const uint32_t m = order[i];
        while (k < count_ && sum >= atoms * double(k) / double(count_)) bounds_[size_t(k++)] = c[m];
        sum += double(first[m + 1] - first[m]);
    }
    for (; k < count_; ++k) bounds_[size_t(k)] = bounds_.back();
    owned_.resize(n);
    for (size_t m = 0; m < n; ++m) owned_[m] = owner(c[m]) == rank_;
    state_.assign(n, MoleculeRunState{});
    part_.types = scene.types;
    part_.centre = scene.centre;
    part_.leaflet_normal = scene.leaflet_normal;
    part_.periodic = scene.periodic;
    part_.type_constraints = scene.type_constraints;
}

float DistributedSolver::slab_coordinate(const Molecule& m) const {
    const float c = m.position[axis_];
    if (!periodic_axis_) return c;
    float w = c - period_ * std::floor((c - period_lo_) / period_);
    if (!(w < period_lo_ + period_)) w = period_lo_; // rounding at the top edge
    return w;
}

int DistributedSolver::owner(float c) const {
    const auto it = std::upper_bound(bounds_.begin() + 1, bounds_.end() - 1, c);
    return int(it - (bounds_.begin() + 1));
}

bool DistributedSolver::in_halo(float c, int r) const {
    const float a = bounds_[size_t(r)] - halo_, b = bounds_[size_t(r) + 1] + halo_;
    if (!periodic_axis_) return c >= a && c < b;
    if (b - a >= period_) return true;
    for (const float shift : {0.0f, period_, -period_})
        if (c + shift >= a && c + shift < b) return true;
    return false;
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
    r.collide_streak = state_[m].collide_streak;
    r.trial_overlap = state_[m].trial_overlap;
    r.jam_move = state_[m].jam_move;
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

StepStatus DistributedSolver::step(bool move) {
    auto t0 = std::chrono::steady_clock::now();
    const size_t n = scene_.molecules.size();
    // This step's part: the molecules of the slab and its halo, in scene order.
    part_index_.clear();
    std::vector<float> before(n, std::numeric_limits<float>::quiet_NaN());
    uint64_t owned_atoms = 0, halo_atoms = 0;
    for (size_t m = 0; m < n; ++m) {
        const float c = slab_coordinate(scene_.molecules[m]);
        if (owned_[m]) before[m] = c;
        if (owned_[m] || in_halo(c, rank_)) part_index_.push_back(uint32_t(m));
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
        const bool halo = !owned_[m];
        part.halo[i] = halo;
        part_.fixed[i] = halo || (!scene_.fixed.empty() && scene_.fixed[m]);
        const uint64_t atoms = scene_.types[scene_.molecules[m].type].atoms.size();
        (halo ? halo_atoms : owned_atoms) += atoms;
    }
    stats_.owned_atoms = owned_atoms;
    stats_.halo_atoms = halo_atoms;
    Solver solver(part_, settings_);
    for (size_t i = 0; i < k; ++i)
        if (!part.halo[i]) solver.set_molecule_state(i, state_[part_index_[i]]);
    JamCounts joined_jams;
    double join_seconds = 0;
    part.join_status = [&](StepStatus& s) {
        const auto tj = std::chrono::steady_clock::now();
        uint64_t v[7] = {s.colliding_molecules, s.out_of_place, s.atom_contacts, s.jammed,
                         s.jams_broken.push, s.jams_broken.pose_trial, s.jams_broken.relocation};
        uint64_t sum[7];
        MPI_Allreduce(v, sum, 7, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
        s.colliding_molecules = uint32_t(sum[0]);
        s.out_of_place = uint32_t(sum[1]);
        s.atom_contacts = sum[2];
        s.jammed = uint32_t(sum[3]);
        s.resting = sum[0] == 0 && sum[1] == 0;
        joined_jams = JamCounts{sum[4], sum[5], sum[6]};
        join_seconds += seconds_since(tj);
    };
    solver.set_part(std::move(part));
    stats_.part_seconds += seconds_since(t0);
    StepStatus status = solver.step(move);
    // The part's solver is new each step, so its jam counts are this step's.
    jams_.push += joined_jams.push;
    jams_.pose_trial += joined_jams.pose_trial;
    jams_.relocation += joined_jams.relocation;
    status.jams_broken = jams_;
    iterations_ = solver.iterations();
    status.iteration = iterations_;
    for (size_t i = 0; i < k; ++i) {
        const uint32_t m = part_index_[i];
        if (!owned_[m]) continue;
        scene_.molecules[m] = part_.molecules[i];
        state_[m] = solver.molecule_state(i);
    }
    last_ = solver.last_profile();
    total_.add(last_);
    const auto te = std::chrono::steady_clock::now();
    uint64_t active[1] = {status.active_atoms}, active_sum[1];
    MPI_Allreduce(active, active_sum, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    status.active_atoms = active_sum[0];
    if (move && !status.resting) exchange(before);
    stats_.exchange_seconds += seconds_since(te) + join_seconds;
    ++stats_.steps;
    return status;
}

// Each owned molecule to every process whose halo held it before the step (`before`, NaN for
// molecules this process did not own) or holds it now; ownership follows the new centroid.
void DistributedSolver::exchange(const std::vector<float>& before) {
    const size_t n = scene_.molecules.size();
    std::vector<std::vector<MoleculeRecord>> out(static_cast<size_t>(count_));
    uint64_t migrations = 0;
    for (size_t m = 0; m < n; ++m) {
        if (!owned_[m]) continue;
        const float c0 = before[m], c1 = slab_coordinate(scene_.molecules[m]);
        const MoleculeRecord r = record(uint32_t(m));
        for (int p = 0; p < count_; ++p)
            if (p != rank_ && (in_halo(c0, p) || in_halo(c1, p))) out[size_t(p)].push_back(r);
        if (owner(c1) != rank_) {
            owned_[m] = 0;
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
        owned_[r.index] = owner(slab_coordinate(scene_.molecules[r.index])) == rank_;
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
    world_coordinates(scene_, x_, y_, z_);
    const std::vector<uint32_t> first = atom_offsets(scene_);
    body_.resize(first.back());
    for (size_t m = 0; m + 1 < first.size(); ++m)
        std::fill(body_.begin() + first[m], body_.begin() + first[m + 1], uint32_t(m));
    stats_.exchange_seconds += seconds_since(t0);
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
            {"per_rank", per}};
}

#endif

} // namespace declash
