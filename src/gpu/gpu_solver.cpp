// GpuSolver: the stages of pipeline.hpp as the compute kernels of kernels.cpp, dispatched in the
// order of Solver::step() and timed into the same StageProfile slots (glFinish at each stage
// boundary, so a slot holds that stage's device time plus the dispatch cost).
//
// Per step the host reads back 6 floats (the bounding box: the grid's dimensions are chosen on
// the host by the CPU's own grid_set_box, so both backends size grids by one rule) and 3 status
// counters; nothing per atom or per molecule unless asked (world_x, sync_scene, ...).
#include <epoxy/gl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "declash/engine/cell_grid.hpp"
#include "declash/gpu/gpu_backend.hpp"
#include "declash/engine/pipeline.hpp"
#include "kernels.hpp"

namespace declash::gpu {

namespace {

struct TypeInfo {
    float box_centre[4];
    float box_half[4];
    float up[4]; // xyz, bounding radius
    uint32_t first[4];
};
struct Frame {
    float c0[4], c1[4], c2[4], centre[4];
};
struct AtomOut {
    float f[4];
    float t[4];
};
struct alignas(32) MolSum {
    double f[4];
    double t[4];
    uint32_t n[4];
};
static_assert(sizeof(MolSum) == 96, "MolSum must match the std430 layout of kernels.cpp");
constexpr uint32_t counter_count = 16;

GLuint compile(const std::string& source, const char* name) {
    const GLuint shader = glCreateShader(GL_COMPUTE_SHADER);
    const char* text = source.c_str();
    glShaderSource(shader, 1, &text, nullptr);
    glCompileShader(shader);
    GLint ok = 0;
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    std::string log;
    if (!ok) {
        GLint length = 0;
        glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
        log.resize(size_t(std::max(length, 1)));
        glGetShaderInfoLog(shader, length, nullptr, log.data());
        glDeleteShader(shader);
        throw GpuUnavailable(std::string("the driver (") + current_renderer() +
                             ") did not compile the compute kernel '" + name + "': " + log);
    }
    const GLuint program = glCreateProgram();
    glAttachShader(program, shader);
    glLinkProgram(program);
    glDeleteShader(shader);
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
        GLint length = 0;
        glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
        log.resize(size_t(std::max(length, 1)));
        glGetProgramInfoLog(program, length, nullptr, log.data());
        glDeleteProgram(program);
        throw GpuUnavailable(std::string("the driver did not link the compute kernel '") + name + "': " + log);
    }
    return program;
}

float decode_key(uint32_t key) {
    const uint32_t bits = (key & 0x80000000u) ? (key & 0x7fffffffu) : ~key;
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return f;
}

} // namespace

struct GpuSolver::Impl {
    enum Program {
        p_frames, p_transform, p_count, p_scan_local, p_scan_blocks, p_scan_add, p_scatter,
        p_cell_sort, p_gather, p_contacts, p_reduce, p_accumulate, p_integrate, program_count
    };
    GLuint programs[program_count] = {};
    GLuint buffers[22] = {};
    size_t capacity[22] = {};
    uint32_t atoms = 0, molecules = 0;
    CellGrid grid; // dimensions only (grid_set_box), the arrays live on the device
    float min_cell = 0;
    SolverSettings settings;

    Impl(const SolverSettings& s) : settings(s) {
        require_compute_context();
        const std::pair<std::string, const char*> sources[program_count] = {
            {kernels::frames(), "frames"},         {kernels::transform(), "transform"},
            {kernels::count(), "count"},           {kernels::scan_local(), "scan_local"},
            {kernels::scan_blocks(), "scan_blocks"}, {kernels::scan_add(), "scan_add"},
            {kernels::scatter(), "scatter"},       {kernels::cell_sort(), "cell_sort"},
            {kernels::gather(), "gather"},         {kernels::contacts(), "contacts"},
            {kernels::reduce(), "reduce"},         {kernels::accumulate(), "accumulate"},
            {kernels::integrate(), "integrate"},
        };
        try {
            for (int p = 0; p < program_count; ++p) programs[p] = compile(sources[p].first, sources[p].second);
        } catch (...) {
            release();
            throw;
        }
        glCreateBuffers(22, buffers);
        min_cell = std::max(settings.cell_size, settings.contact_distance);
        // Settings uniforms (constant for the solver's life).
        set_f(p_contacts, "r2", settings.contact_distance * settings.contact_distance);
        set_f(p_contacts, "threshold", settings.contact_distance);
        const bool thesis = settings.force_model == ForceModel::thesis;
        for (Program p : {p_contacts, p_accumulate}) set_i(p, "thesis_model", thesis ? 1 : 0);
        set_f(p_contacts, "k_force", settings.thesis.k_force);
        set_f(p_contacts, "k_torque", settings.thesis.k_torque);
        set_f(p_contacts, "skin", settings.overlap.skin);
        set_f(p_contacts, "centre_part", settings.overlap.centre_push);
        set_i(p_contacts, "write_pairs", 0);
        set_f(p_accumulate, "leeway_position", settings.leeway_position);
        set_f(p_accumulate, "leeway_angle", settings.leeway_angle);
        set_f(p_accumulate, "k_spring", settings.thesis.k_spring);
        set_f(p_accumulate, "k_spring_torque", settings.thesis.k_spring_torque);
        set_f(p_accumulate, "translation_gain", settings.overlap.translation_gain);
        set_f(p_accumulate, "rotation_gain", settings.overlap.rotation_gain);
        set_f(p_accumulate, "max_step", settings.overlap.max_step);
        set_f(p_accumulate, "spring_rate", settings.overlap.spring_rate);
        set_f(p_accumulate, "spring_angle_rate", settings.overlap.spring_angle_rate);
    }
    ~Impl() { release(); }
    void release() {
        for (GLuint& p : programs)
            if (p) glDeleteProgram(p), p = 0;
        if (buffers[0]) glDeleteBuffers(22, buffers);
        std::fill(std::begin(buffers), std::end(buffers), 0u);
    }

    GLint loc(Program p, const char* name) const { return glGetUniformLocation(programs[p], name); }
    void set_u(Program p, const char* name, uint32_t v) { glProgramUniform1ui(programs[p], loc(p, name), v); }
    void set_i(Program p, const char* name, int v) { glProgramUniform1i(programs[p], loc(p, name), v); }
    void set_f(Program p, const char* name, float v) { glProgramUniform1f(programs[p], loc(p, name), v); }

    // Buffer `b` holds at least `bytes` (contents kept only when not grown; data: uploaded).
    void reserve(unsigned b, size_t bytes, const void* data = nullptr) {
        bytes = std::max<size_t>(bytes, 16);
        if (capacity[b] < bytes) {
            glNamedBufferData(buffers[b], GLsizeiptr(bytes), data, GL_DYNAMIC_DRAW);
            capacity[b] = bytes;
        } else if (data) {
            glNamedBufferSubData(buffers[b], 0, GLsizeiptr(bytes), data);
        }
    }
    void bind_all() const {
        for (unsigned b = 0; b < 22; ++b) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, b, buffers[b]);
    }
    void dispatch(Program p, uint64_t count, unsigned local = kernels::local_size) const {
        if (count == 0) return;
        const uint64_t groups = (count + local - 1) / local;
        const uint64_t gx = std::min<uint64_t>(groups, 32768);
        const uint64_t gy = (groups + gx - 1) / gx;
        glUseProgram(programs[p]);
        glDispatchCompute(GLuint(gx), GLuint(gy), 1);
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
    }

    // The per-atom and per-molecule buffers for n atoms and m molecules.
    void size_for(uint32_t n, uint32_t m) {
        atoms = n;
        molecules = m;
        reserve(kernels::b_world, size_t(n) * 16);
        reserve(kernels::b_input_cell, size_t(n) * 4);
        reserve(kernels::b_sorted_atom, size_t(n) * 4);
        reserve(kernels::b_atom_slot, size_t(n) * 4);
        reserve(kernels::b_sorted_pos, size_t(n) * 16);
        reserve(kernels::b_atom_out, size_t(n) * sizeof(AtomOut));
        reserve(kernels::b_mol_sum, size_t(m) * sizeof(MolSum));
        reserve(kernels::b_mol_step, size_t(m) * 32);
        reserve(kernels::b_frames, size_t(m) * sizeof(Frame));
        reserve(kernels::b_counters, counter_count * 4);
        reserve(kernels::b_pair_offset, 16);
        reserve(kernels::b_pairs, 16);
        for (Program p : {p_transform, p_count, p_scatter, p_gather, p_contacts}) set_u(p, "atoms", n);
        for (Program p : {p_frames, p_reduce, p_accumulate, p_integrate}) set_u(p, "molecules", m);
    }

    // cell_assign, second half: the grid over [lo, hi] by the CPU's rule, uniforms and cell buffers.
    void set_grid(const float lo[3], const float hi[3]) {
        grid_set_box(grid, lo, hi, atoms, min_cell, default_max_cells(atoms));
        const int64_t cells = grid.cell_count();
        reserve(kernels::b_cell_start, size_t(cells + 2) * 4);
        reserve(kernels::b_cursor, size_t(cells + 2) * 4);
        const int64_t blocks = (cells + 2 + kernels::scan_block - 1) / kernels::scan_block;
        reserve(kernels::b_block_sums, size_t(blocks) * 4);
        for (Program p : {p_transform, p_contacts}) {
            glProgramUniform3f(programs[p], loc(p, "grid_origin"), grid.origin[0], grid.origin[1], grid.origin[2]);
            glProgramUniform3d(programs[p], loc(p, "grid_inverse_cell"), grid.inverse_cell[0],
                               grid.inverse_cell[1], grid.inverse_cell[2]);
            glProgramUniform3i(programs[p], loc(p, "grid_dims"), GLint(grid.dims[0]), GLint(grid.dims[1]),
                               GLint(grid.dims[2]));
        }
        set_u(p_cell_sort, "cells", uint32_t(cells));
        set_u(p_scan_local, "length", uint32_t(cells + 2));
        set_u(p_scan_add, "length", uint32_t(cells + 2));
        set_u(p_scan_blocks, "blocks", uint32_t(blocks));
    }

    void count_cells() {
        const uint32_t zero = 0;
        glClearNamedBufferSubData(buffers[kernels::b_cell_start], GL_R32UI, 0,
                                  GLsizeiptr((grid.cell_count() + 2) * 4), GL_RED_INTEGER,
                                  GL_UNSIGNED_INT, &zero);
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
        dispatch(p_count, atoms);
    }
    void prefix_sum() {
        const uint64_t length = uint64_t(grid.cell_count()) + 2;
        const uint64_t blocks = (length + kernels::scan_block - 1) / kernels::scan_block;
        dispatch(p_scan_local, blocks * kernels::scan_group, kernels::scan_group);
        if (blocks > 1) {
            glUseProgram(programs[p_scan_blocks]);
            glDispatchCompute(1, 1, 1);
            glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
            dispatch(p_scan_add, length);
        }
    }
    void scatter() {
        glCopyNamedBufferSubData(buffers[kernels::b_cell_start], buffers[kernels::b_cursor], 0, 0,
                                 GLsizeiptr((grid.cell_count() + 2) * 4));
        glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
        dispatch(p_scatter, atoms);
        dispatch(p_cell_sort, uint64_t(grid.cell_count()));
        dispatch(p_gather, atoms);
    }
    void contacts() {
        dispatch(p_contacts, atoms);
        dispatch(p_reduce, molecules);
    }
    void read(unsigned b, size_t offset, size_t bytes, void* out) const {
        glGetNamedBufferSubData(buffers[b], GLintptr(offset), GLsizeiptr(bytes), out);
    }
    void reset_counters() {
        uint32_t c[counter_count] = {};
        c[0] = c[1] = c[2] = 0xffffffffu; // min keys start at the largest key
        glNamedBufferSubData(buffers[kernels::b_counters], 0, sizeof c, c);
        glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    }
};

// ---- support checks ---------------------------------------------------------------------------

void check_gpu_support(const Scene& scene, const SolverSettings& s) {
    validate(s);
    if (s.radii.mode != RadiusMode::uniform)
        throw std::invalid_argument("--backend gpu supports one uniform contact distance only (radii mode '" +
                                    std::string(to_string(s.radii.mode)) + "' needs --backend cpu)");
    if (scene.periodic.enabled())
        throw std::invalid_argument("--backend gpu does not support periodic boxes (use --backend cpu)");
    if (scene.leaflet_normal != Vec3(0.0f))
        throw std::invalid_argument("--backend gpu does not support planar leaflets (use --backend cpu)");
    for (const ConstraintSet& c : scene.type_constraints)
        if (!c.entries.empty() || c.fixed_orientation || c.orientation_bounds.any())
            throw std::invalid_argument("--backend gpu does not support region constraints (use --backend cpu)");
    if (!scene.anchors.empty() || !scene.fixed.empty())
        throw std::invalid_argument("--backend gpu does not support anchors or fixed molecules (use --backend cpu)");
    if (s.force_model == ForceModel::overlap && s.overlap.trial_interval > 0)
        throw std::invalid_argument("--backend gpu has no pose trials: overlap.trial_interval must be 0 "
                                    "(gpu_settings() sets it)");
    if (scene.atom_count() >= size_t(std::numeric_limits<uint32_t>::max()) / 64)
        throw std::invalid_argument("--backend gpu: too many atoms for its 32-bit indices");
}

SolverSettings gpu_settings(const SolverSettings& settings, std::vector<std::string>* notes) {
    SolverSettings s = settings;
    if (s.force_model == ForceModel::overlap && s.overlap.trial_interval > 0) {
        s.overlap.trial_interval = 0;
        if (notes)
            notes->push_back("--backend gpu: pose trials are not implemented on the GPU; running "
                             "without them (overlap.trial_interval 0), which takes more iterations");
    }
    return s;
}

// ---- GpuSolver --------------------------------------------------------------------------------

GpuSolver::GpuSolver(Scene& scene, const SolverSettings& settings)
    : scene_(scene), settings_(settings) {
    check_gpu_support(scene, settings_);
    for (const Molecule& m : scene.molecules)
        if (m.type >= scene.types.size())
            throw std::invalid_argument("a molecule refers to a missing molecule type");
    impl_ = std::make_unique<Impl>(settings_);
    Impl& g = *impl_;
    // Types: body atoms, box, up axis, bounding radius.
    std::vector<float> body;
    std::vector<TypeInfo> types;
    for (const MoleculeType& t : scene.types) {
        if (t.atoms.empty()) throw std::invalid_argument("molecule type '" + t.name + "' has no atoms");
        TypeInfo info{};
        info.first[0] = uint32_t(body.size() / 4);
        info.first[1] = uint32_t(t.atoms.size());
        Vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
        for (const BodyAtom& a : t.atoms) {
            body.insert(body.end(), {a.position.x, a.position.y, a.position.z, 0.0f});
            lo = glm::min(lo, a.position);
            hi = glm::max(hi, a.position);
        }
        const Vec3 c = 0.5f * (lo + hi), h = 0.5f * (hi - lo);
        std::copy_n(&c.x, 3, info.box_centre);
        std::copy_n(&h.x, 3, info.box_half);
        std::copy_n(&t.up.x, 3, info.up);
        info.up[3] = t.bounding_radius;
        types.push_back(info);
    }
    g.reserve(kernels::b_body_atoms, body.size() * 4, body.data());
    g.reserve(kernels::b_types, types.size() * sizeof(TypeInfo), types.data());
    const std::vector<uint32_t> first = atom_offsets(scene);
    const uint32_t atoms = first.back(), molecules = uint32_t(scene.molecules.size());
    body_.resize(atoms);
    for (uint32_t m = 0; m < molecules; ++m)
        std::fill(body_.begin() + first[m], body_.begin() + first[m + 1], m);
    g.reserve(kernels::b_first_atom, first.size() * 4, first.data());
    g.reserve(kernels::b_atom_mol, body_.size() * 4, body_.data());
    std::vector<float> pos(size_t(molecules) * 4), quat(size_t(molecules) * 4);
    std::vector<uint32_t> info(size_t(molecules) * 4);
    for (uint32_t m = 0; m < molecules; ++m) {
        const Molecule& mol = scene.molecules[m];
        pos[4 * m] = mol.position.x; pos[4 * m + 1] = mol.position.y; pos[4 * m + 2] = mol.position.z;
        quat[4 * m] = mol.orientation.x; quat[4 * m + 1] = mol.orientation.y;
        quat[4 * m + 2] = mol.orientation.z; quat[4 * m + 3] = mol.orientation.w;
        info[4 * m] = mol.type;
        info[4 * m + 1] = uint32_t(int(mol.leaflet) + 1);
        std::memcpy(&info[4 * m + 2], &mol.target_radius, 4);
    }
    g.reserve(kernels::b_mol_pos, pos.size() * 4, pos.data());
    g.reserve(kernels::b_mol_quat, quat.size() * 4, quat.data());
    g.reserve(kernels::b_mol_info, info.size() * 4, info.data());
    g.size_for(atoms, molecules);
    glProgramUniform3f(g.programs[Impl::p_accumulate], g.loc(Impl::p_accumulate, "scene_centre"),
                       scene.centre.x, scene.centre.y, scene.centre.z);
}

GpuSolver::~GpuSolver() = default;

StepStatus GpuSolver::step(bool move) {
    Impl& g = *impl_;
    g.bind_all();
    StageTimer timer;
    StageProfile p;
    StepStatus status;
    // The stages in the order of pipeline.hpp, each timed into its slot.
    for (const Stage stage : pipeline_order) {
        switch (stage) {
        case Stage::cell_assign: { // rotations, centres, the bounding box of the molecules' boxes
            g.reset_counters();
            g.dispatch(Impl::p_frames, g.molecules);
            uint32_t keys[10];
            g.read(kernels::b_counters, 0, sizeof keys, keys);
            if (keys[9])
                throw std::runtime_error("a molecule has a non-finite position or orientation (NaN or inf)");
            float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
            if (g.molecules > 0)
                for (int a = 0; a < 3; ++a) {
                    lo[a] = decode_key(keys[a]);
                    hi[a] = decode_key(keys[3 + a]);
                }
            g.set_grid(lo, hi);
            break;
        }
        case Stage::transform: g.dispatch(Impl::p_transform, g.atoms); break;
        case Stage::cell_count: g.count_cells(); break;
        case Stage::prefix_sum: g.prefix_sum(); break;
        case Stage::scatter: g.scatter(); break;
        case Stage::contacts: g.contacts(); break;
        case Stage::accumulate: {
            g.dispatch(Impl::p_accumulate, g.molecules);
            uint32_t counters[3];
            g.read(kernels::b_counters, 6 * 4, sizeof counters, counters);
            status.colliding_molecules = counters[0];
            status.out_of_place = counters[1];
            status.atom_contacts = counters[2];
            status.resting = counters[0] == 0 && counters[1] == 0;
            break;
        }
        case Stage::pose_trials: break; // not on the GPU (pipeline_stages[...].on_gpu)
        case Stage::integrate:
            if (move && !status.resting) {
                g.dispatch(Impl::p_integrate, g.molecules);
                ++iterations_;
            }
            break;
        }
        glFinish(); // a stage's time is its device time plus its dispatch
        p[stage] = timer.lap();
    }
    world_stale_ = true;
    status.iteration = iterations_;
    last_ = p;
    total_.add(p);
    return status;
}

void GpuSolver::sync_world() const {
    if (!world_stale_) return;
    std::vector<float> w(size_t(impl_->atoms) * 4);
    impl_->read(kernels::b_world, 0, w.size() * 4, w.data());
    x_.resize(impl_->atoms); y_.resize(impl_->atoms); z_.resize(impl_->atoms);
    for (size_t a = 0; a < impl_->atoms; ++a) {
        x_[a] = w[4 * a]; y_[a] = w[4 * a + 1]; z_[a] = w[4 * a + 2];
    }
    world_stale_ = false;
}

void GpuSolver::sync_scene() {
    const size_t m = scene_.molecules.size();
    std::vector<float> pos(m * 4), quat(m * 4);
    impl_->read(kernels::b_mol_pos, 0, pos.size() * 4, pos.data());
    impl_->read(kernels::b_mol_quat, 0, quat.size() * 4, quat.data());
    for (size_t k = 0; k < m; ++k) {
        Molecule& mol = scene_.molecules[k];
        mol.position = Vec3(pos[4 * k], pos[4 * k + 1], pos[4 * k + 2]);
        mol.orientation = Quat(quat[4 * k + 3], quat[4 * k], quat[4 * k + 1], quat[4 * k + 2]);
    }
}

std::vector<MoleculeContact> GpuSolver::molecule_contacts() const {
    std::vector<MolSum> sums(impl_->molecules);
    impl_->read(kernels::b_mol_sum, 0, sums.size() * sizeof(MolSum), sums.data());
    std::vector<MoleculeContact> out(sums.size());
    for (size_t m = 0; m < sums.size(); ++m) {
        for (int k = 0; k < 3; ++k) {
            out[m].force[k] = sums[m].f[k];
            out[m].torque[k] = sums[m].t[k];
        }
        out[m].lever2 = sums[m].f[3];
        out[m].overlap2 = sums[m].t[3];
        out[m].touching = sums[m].n[0];
        out[m].contacts = sums[m].n[1];
    }
    return out;
}

std::vector<uint8_t> GpuSolver::colliding() const {
    std::vector<float> pos(size_t(impl_->molecules) * 4);
    impl_->read(kernels::b_mol_pos, 0, pos.size() * 4, pos.data());
    std::vector<uint8_t> out(impl_->molecules);
    for (size_t m = 0; m < out.size(); ++m) out[m] = pos[4 * m + 3] == 2.0f;
    return out;
}

unsigned GpuSolver::pose_buffer() const { return impl_->buffers[kernels::b_mol_pos]; }
unsigned GpuSolver::orientation_buffer() const { return impl_->buffers[kernels::b_mol_quat]; }

// ---- the contact stages on given positions (tests) --------------------------------------------

GpuContactResult gpu_contacts_for_positions(const std::vector<float>& x, const std::vector<float>& y,
                                            const std::vector<float>& z,
                                            const std::vector<uint32_t>& body,
                                            const std::vector<Vec3>& centres,
                                            const SolverSettings& settings, bool want_pairs) {
    const size_t n = x.size();
    if (y.size() != n || z.size() != n || body.size() != n)
        throw std::invalid_argument("x, y, z and body must have one entry per atom");
    const uint32_t molecules = uint32_t(centres.size());
    std::vector<uint32_t> first(size_t(molecules) + 1, 0);
    for (size_t a = 0; a < n; ++a) {
        if (body[a] >= molecules || (a > 0 && body[a] < body[a - 1]))
            throw std::invalid_argument("body ids must be ascending molecule indices");
        first[body[a] + 1] = uint32_t(a + 1);
    }
    for (size_t m = 1; m <= molecules; ++m) first[m] = std::max(first[m], first[m - 1]);
    SolverSettings s = settings;
    s.overlap.trial_interval = 0;
    GpuSolver::Impl g(s);
    g.size_for(uint32_t(n), molecules);
    std::vector<float> world(n * 4);
    float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (int a = 0; a < 3 && n > 0; ++a) {
        lo[a] = std::numeric_limits<float>::max();
        hi[a] = -std::numeric_limits<float>::max();
    }
    for (size_t a = 0; a < n; ++a) {
        world[4 * a] = x[a]; world[4 * a + 1] = y[a]; world[4 * a + 2] = z[a];
        const float p[3] = {x[a], y[a], z[a]};
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], p[k]);
            hi[k] = std::max(hi[k], p[k]);
        }
    }
    std::vector<Frame> frames(molecules);
    for (uint32_t m = 0; m < molecules; ++m) {
        frames[m] = Frame{};
        frames[m].centre[0] = centres[m].x; frames[m].centre[1] = centres[m].y; frames[m].centre[2] = centres[m].z;
    }
    g.reserve(kernels::b_world, world.size() * 4, world.data());
    g.reserve(kernels::b_frames, frames.size() * sizeof(Frame), frames.data());
    g.reserve(kernels::b_first_atom, first.size() * 4, first.data());
    g.reserve(kernels::b_atom_mol, body.size() * 4, body.data());
    g.bind_all();
    g.set_grid(lo, hi);
    // The transform is replaced by the upload; the cells come from the same formula on the host.
    std::vector<uint32_t> cells(n);
    for (size_t a = 0; a < n; ++a) cells[a] = g.grid.cell_of(x[a], y[a], z[a]);
    g.reserve(kernels::b_input_cell, n * 4, cells.data());
    g.bind_all();
    g.count_cells();
    g.prefix_sum();
    g.scatter();
    g.contacts();
    GpuContactResult out;
    std::vector<AtomOut> atoms(n);
    g.read(kernels::b_atom_out, 0, n * sizeof(AtomOut), atoms.data());
    out.atoms.resize(n);
    for (size_t a = 0; a < n; ++a) {
        AtomContact& c = out.atoms[a];
        for (int k = 0; k < 3; ++k) {
            c.force[k] = atoms[a].f[k];
            c.torque[k] = atoms[a].t[k];
        }
        c.overlap2 = atoms[a].f[3];
        std::memcpy(&c.contacts, &atoms[a].t[3], 4);
    }
    std::vector<MolSum> sums(molecules);
    g.read(kernels::b_mol_sum, 0, sums.size() * sizeof(MolSum), sums.data());
    out.molecules.resize(molecules);
    for (size_t m = 0; m < molecules; ++m) {
        for (int k = 0; k < 3; ++k) {
            out.molecules[m].force[k] = sums[m].f[k];
            out.molecules[m].torque[k] = sums[m].t[k];
        }
        out.molecules[m].lever2 = sums[m].f[3];
        out.molecules[m].overlap2 = sums[m].t[3];
        out.molecules[m].touching = sums[m].n[0];
        out.molecules[m].contacts = sums[m].n[1];
    }
    if (want_pairs) {
        std::vector<uint32_t> offset(n);
        uint64_t total = 0;
        for (size_t a = 0; a < n; ++a) {
            offset[a] = uint32_t(total);
            total += out.atoms[a].contacts;
        }
        g.reserve(kernels::b_pair_offset, n * 4, offset.data());
        g.reserve(kernels::b_pairs, size_t(total) * 8);
        g.bind_all();
        g.set_i(GpuSolver::Impl::p_contacts, "write_pairs", 1);
        g.dispatch(GpuSolver::Impl::p_contacts, n);
        std::vector<uint32_t> pairs(size_t(total) * 2);
        g.read(kernels::b_pairs, 0, pairs.size() * 4, pairs.data());
        out.pairs.resize(total);
        for (size_t k = 0; k < total; ++k) out.pairs[k] = {pairs[2 * k], pairs[2 * k + 1]};
    }
    return out;
}

} // namespace declash::gpu
