// GLSL 450 compute kernels of the GPU backend: the stages of pipeline.hpp, each written after
// the CPU code it mirrors (named in each kernel). Floating-point operations that decide which
// pairs are contacts are `precise` (no fused multiply-add, left-to-right order), so the pair
// decision is the CPU's bit for bit on the same float positions: dx = x_i - x_j per axis, then
// d2 = (dx*dx + dy*dy) + dz*dz, then d2 < r2 (the order of cell_grid.hpp's AVX-512 and scalar
// loops). The force law and springs are the same formulas; their last bits may differ from the
// CPU's (sqrt, division, acos and the CPU compiler's FMA contraction), see tests/test_gpu.cpp.
#include "kernels.hpp"

#include <string>

namespace declash::gpu::kernels {

namespace {

std::string binding(unsigned b) { return "layout(std430, binding = " + std::to_string(b) + ") "; }

// The header of every kernel: version, local size, the flat invocation index over a 2D dispatch
// (more workgroups than one dimension allows).
std::string head(unsigned local = local_size) {
    return "#version 450 core\nlayout(local_size_x = " + std::to_string(local) +
           ") in;\n"
           "uint gid() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * " +
           std::to_string(local) + "u; }\n";
}

const char* const quaternion = R"(
// glm::mat3_cast of a unit quaternion (x, y, z, w).
mat3 mat3_cast(vec4 q) {
    float qxx = q.x * q.x, qyy = q.y * q.y, qzz = q.z * q.z;
    float qxz = q.x * q.z, qxy = q.x * q.y, qyz = q.y * q.z;
    float qwx = q.w * q.x, qwy = q.w * q.y, qwz = q.w * q.z;
    mat3 r;
    r[0][0] = 1.0 - 2.0 * (qyy + qzz); r[0][1] = 2.0 * (qxy + qwz); r[0][2] = 2.0 * (qxz - qwy);
    r[1][0] = 2.0 * (qxy - qwz); r[1][1] = 1.0 - 2.0 * (qxx + qzz); r[1][2] = 2.0 * (qyz + qwx);
    r[2][0] = 2.0 * (qxz + qwy); r[2][1] = 2.0 * (qyz - qwx); r[2][2] = 1.0 - 2.0 * (qxx + qyy);
    return r;
}
// q * v (glm's quat * vec3).
vec3 rotate(vec4 q, vec3 v) {
    vec3 t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}
// Hamilton product p * q.
vec4 quat_mul(vec4 p, vec4 q) {
    return vec4(p.w * q.xyz + q.w * p.xyz + cross(p.xyz, q.xyz), p.w * q.w - dot(p.xyz, q.xyz));
}
)";

const char* const type_info = R"(
struct TypeInfo {
    vec4 box_centre; // xyz: centre of the body-frame atoms' box
    vec4 box_half;   // xyz: its half extents
    vec4 up;         // xyz: unit up axis (body frame), w: bounding radius
    uvec4 first;     // x: first body atom, y: atom count
};
)";

const char* const frame = R"(
struct Frame { vec4 c0, c1, c2, centre; }; // rotation columns, centre (xyz)
)";

const char* const atom_out = R"(
struct AtomOut { vec4 f; vec4 t; }; // force xyz, overlap2; torque xyz, contacts (uint bits)
)";

const char* const mol_sum = R"(
struct MolSum { dvec4 f; dvec4 t; uvec4 n; }; // force xyz, lever2; torque xyz, overlap2; touching, contacts
)";

const char* const mol_step = R"(
struct MolStep { vec4 move; vec4 turn; };
)";

// Grid uniforms and CellGrid::cell_of / axis_cell (doubles, as on the CPU).
const char* const grid = R"(
uniform vec3 grid_origin;
uniform dvec3 grid_inverse_cell;
uniform ivec3 grid_dims;
int axis_cell(double f, int axis) {
    return !(f >= 1.0lf) ? 1 : (f >= double(grid_dims[axis] - 2) ? grid_dims[axis] - 2 : int(f));
}
uint cell_of(vec3 p) {
    int cx = axis_cell((double(p.x) - double(grid_origin.x)) * grid_inverse_cell.x, 0);
    int cy = axis_cell((double(p.y) - double(grid_origin.y)) * grid_inverse_cell.y, 1);
    int cz = axis_cell((double(p.z) - double(grid_origin.z)) * grid_inverse_cell.z, 2);
    return uint(cx + cy * grid_dims.x + cz * grid_dims.x * grid_dims.y);
}
)";

// Order-preserving uint key of a float, for integer atomicMin/atomicMax (exact, so the box does
// not depend on the order of the atomics).
const char* const float_key = R"(
uint float_key(float f) {
    uint u = floatBitsToUint(f);
    return (u & 0x80000000u) != 0u ? ~u : (u | 0x80000000u);
}
)";

} // namespace

// The in-workgroup scan of scan_local and scan_blocks: each invocation gives the total of its
// run, gets the sum of the runs of the invocations before it (Hillis-Steele in shared memory);
// totals[last] is then the workgroup's total.
const char* const workgroup_scan = R"(
shared uint totals[gl_WorkGroupSize.x];
uint workgroup_offset(uint lid, uint sum) {
    totals[lid] = sum;
    barrier();
    for (uint step = 1u; step < gl_WorkGroupSize.x; step <<= 1) {
        uint v = lid >= step ? totals[lid - step] : 0u;
        barrier();
        totals[lid] += v;
        barrier();
    }
    return lid > 0u ? totals[lid - 1u] : 0u;
}
)";

std::string frames() {
    return head() + quaternion + type_info + frame + float_key + binding(b_types) +
           "readonly buffer Types { TypeInfo types[]; };\n" + binding(b_mol_pos) +
           "readonly buffer MolPos { vec4 mol_pos[]; };\n" + binding(b_mol_quat) +
           "readonly buffer MolQuat { vec4 mol_quat[]; };\n" + binding(b_mol_info) +
           "readonly buffer MolInfo { uvec4 mol_info[]; };\n" + binding(b_frames) +
           "writeonly buffer Frames { Frame frames[]; };\n" + binding(b_counters) +
           "buffer Counters { uint counters[]; };\n" + R"(
uniform uint molecules;
// Solver::set_grid_box: the world box of each molecule's rotated body-frame box, widened by a hair.
void main() {
    uint m = gid();
    if (m >= molecules) return;
    vec3 position = mol_pos[m].xyz;
    mat3 r = mat3_cast(mol_quat[m]);
    TypeInfo t = types[mol_info[m].x];
    frames[m] = Frame(vec4(r[0], 0.0), vec4(r[1], 0.0), vec4(r[2], 0.0), vec4(position, 0.0));
    vec3 c = position + r * t.box_centre.xyz;
    vec3 h = mat3(abs(r[0]), abs(r[1]), abs(r[2])) * t.box_half.xyz;
    vec3 margin = vec3(0.01) + 1e-5 * abs(c);
    vec3 lo = c - h - margin, hi = c + h + margin;
    if (any(isnan(lo)) || any(isinf(lo)) || any(isnan(hi)) || any(isinf(hi))) {
        atomicOr(counters[9], 1u);
        return;
    }
    for (int a = 0; a < 3; ++a) {
        atomicMin(counters[a], float_key(lo[a]));
        atomicMax(counters[3 + a], float_key(hi[a]));
    }
}
)";
}

std::string transform() {
    return head() + type_info + frame + grid + binding(b_body_atoms) +
           "readonly buffer BodyAtoms { vec4 body_atoms[]; };\n" + binding(b_types) +
           "readonly buffer Types { TypeInfo types[]; };\n" + binding(b_mol_info) +
           "readonly buffer MolInfo { uvec4 mol_info[]; };\n" + binding(b_first_atom) +
           "readonly buffer FirstAtom { uint first_atom[]; };\n" + binding(b_frames) +
           "readonly buffer Frames { Frame frames[]; };\n" + binding(b_atom_mol) +
           "readonly buffer AtomMol { uint atom_mol[]; };\n" + binding(b_world) +
           "writeonly buffer World { vec4 world[]; };\n" + binding(b_input_cell) +
           "writeonly buffer InputCell { uint input_cell[]; };\n" + R"(
uniform uint atoms;
// Solver::transform with world_point(): position + rotation * body atom.
void main() {
    uint a = gid();
    if (a >= atoms) return;
    uint m = atom_mol[a];
    Frame f = frames[m];
    vec3 b = body_atoms[types[mol_info[m].x].first.x + (a - first_atom[m])].xyz;
    vec3 w = vec3(f.c0.x * b.x + f.c1.x * b.y + f.c2.x * b.z + f.centre.x,
                  f.c0.y * b.x + f.c1.y * b.y + f.c2.y * b.z + f.centre.y,
                  f.c0.z * b.x + f.c1.z * b.y + f.c2.z * b.z + f.centre.z);
    world[a] = vec4(w, 0.0);
    input_cell[a] = cell_of(w);
}
)";
}

std::string count() {
    return head() + binding(b_input_cell) + "readonly buffer InputCell { uint input_cell[]; };\n" +
           binding(b_cell_start) + "buffer CellStart { uint cell_start[]; };\n" + R"(
uniform uint atoms;
// grid_count: the count of cell c goes to entry c + 1 (integer atomics: the counts are exact).
void main() {
    uint a = gid();
    if (a >= atoms) return;
    atomicAdd(cell_start[input_cell[a] + 1u], 1u);
}
)";
}

// Inclusive scan in place of `length` entries of cell_start (entry 0 is 0, so entry c is then
// the first slot of cell c, as grid_prefix_sum leaves it).
std::string scan_local() {
    return head(scan_group) + binding(b_cell_start) + "buffer CellStart { uint data[]; };\n" +
           binding(b_block_sums) + "writeonly buffer BlockSums { uint block_sums[]; };\n" +
           "const uint per_thread = " + std::to_string(scan_per_thread) + "u;\n" + R"(
uniform uint length;
)" + std::string(workgroup_scan) + R"(void main() {
    uint lid = gl_LocalInvocationID.x;
    uint group = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
    // A 2D dispatch may round the group count up: the extra groups have no block (uniform exit).
    if (group * gl_WorkGroupSize.x * per_thread >= length) return;
    uint base = (group * gl_WorkGroupSize.x + lid) * per_thread;
    uint sum = 0u;
    for (uint k = 0u; k < per_thread; ++k)
        if (base + k < length) { sum += data[base + k]; data[base + k] = sum; }
    uint offset = workgroup_offset(lid, sum);
    for (uint k = 0u; k < per_thread; ++k)
        if (base + k < length) data[base + k] += offset;
    if (lid == gl_WorkGroupSize.x - 1u) block_sums[group] = totals[lid];
}
)";
}

std::string scan_blocks() {
    return head(scan_group) + binding(b_block_sums) + "buffer BlockSums { uint block_sums[]; };\n" + R"(
uniform uint blocks;
)" + std::string(workgroup_scan) + R"(// One workgroup: each invocation scans a contiguous run of block totals, then the runs' totals.
void main() {
    uint lid = gl_LocalInvocationID.x;
    uint per = (blocks + gl_WorkGroupSize.x - 1u) / gl_WorkGroupSize.x;
    uint base = lid * per;
    uint sum = 0u;
    for (uint k = 0u; k < per; ++k)
        if (base + k < blocks) { sum += block_sums[base + k]; block_sums[base + k] = sum; }
    uint offset = workgroup_offset(lid, sum);
    for (uint k = 0u; k < per; ++k)
        if (base + k < blocks) block_sums[base + k] += offset;
}
)";
}

std::string scan_add() {
    return head() + binding(b_cell_start) + "buffer CellStart { uint data[]; };\n" +
           binding(b_block_sums) + "readonly buffer BlockSums { uint block_sums[]; };\n" +
           "const uint block = " + std::to_string(scan_block) + "u;\n" + R"(
uniform uint length;
void main() {
    uint i = gid();
    if (i >= length || i < block) return;
    data[i] += block_sums[i / block - 1u];
}
)";
}

std::string scatter() {
    return head() + binding(b_input_cell) + "readonly buffer InputCell { uint input_cell[]; };\n" +
           binding(b_cursor) + "buffer Cursor { uint cursor[]; };\n" + binding(b_sorted_atom) +
           "writeonly buffer SortedAtom { uint sorted_atom[]; };\n" + R"(
uniform uint atoms;
// grid_scatter, first half: each atom takes a slot of its cell (the order within the cell
// depends on timing here; cell_sort makes it canonical).
void main() {
    uint a = gid();
    if (a >= atoms) return;
    sorted_atom[atomicAdd(cursor[input_cell[a]], 1u)] = a;
}
)";
}

std::string cell_sort() {
    return head() + binding(b_cell_start) + "readonly buffer CellStart { uint cell_start[]; };\n" +
           binding(b_sorted_atom) + "buffer SortedAtom { uint sorted_atom[]; };\n" + R"(
uniform uint cells;
// The atoms of each cell in ascending atom index: the stable counting sort of atom-order input.
void main() {
    uint c = gid();
    if (c >= cells) return;
    uint begin = cell_start[c], end = cell_start[c + 1u];
    for (uint i = begin + 1u; i < end; ++i) {
        uint v = sorted_atom[i];
        uint j = i;
        while (j > begin && sorted_atom[j - 1u] > v) { sorted_atom[j] = sorted_atom[j - 1u]; --j; }
        sorted_atom[j] = v;
    }
}
)";
}

std::string gather() {
    return head() + binding(b_sorted_atom) + "readonly buffer SortedAtom { uint sorted_atom[]; };\n" +
           binding(b_world) + "readonly buffer World { vec4 world[]; };\n" + binding(b_atom_mol) +
           "readonly buffer AtomMol { uint atom_mol[]; };\n" + binding(b_sorted_pos) +
           "writeonly buffer SortedPos { vec4 sorted_pos[]; };\n" + binding(b_atom_slot) +
           "writeonly buffer AtomSlot { uint atom_slot[]; };\n" + R"(
uniform uint atoms;
// grid_scatter, second half: positions and molecule ids in cell order.
void main() {
    uint s = gid();
    if (s >= atoms) return;
    uint a = sorted_atom[s];
    sorted_pos[s] = vec4(world[a].xyz, uintBitsToFloat(atom_mol[a]));
    atom_slot[a] = s;
}
)";
}

std::string contacts() {
    return head() + frame + atom_out + grid + binding(b_cell_start) +
           "readonly buffer CellStart { uint cell_start[]; };\n" + binding(b_sorted_pos) +
           "readonly buffer SortedPos { vec4 sorted_pos[]; };\n" + binding(b_sorted_atom) +
           "readonly buffer SortedAtom { uint sorted_atom[]; };\n" + binding(b_atom_slot) +
           "readonly buffer AtomSlot { uint atom_slot[]; };\n" + binding(b_frames) +
           "readonly buffer Frames { Frame frames[]; };\n" + binding(b_atom_out) +
           "writeonly buffer AtomOuts { AtomOut atom_out[]; };\n" + binding(b_pair_offset) +
           "readonly buffer PairOffset { uint pair_offset[]; };\n" + binding(b_pairs) +
           "writeonly buffer Pairs { uvec2 pairs[]; };\n" + R"(
uniform uint atoms;
uniform float r2;          // search distance squared (float, as the CPU squares it)
uniform float threshold;   // the uniform contact distance
uniform int thesis_model;  // 1: ThesisLaw, 0: OverlapLaw (contacts.cpp)
uniform float k_force, k_torque, skin, centre_part;
uniform int write_pairs;

void main() {
    uint a = gid();
    if (a >= atoms) return;
    uint si = atom_slot[a];
    vec4 pi = sorted_pos[si];
    uint body_i = floatBitsToUint(pi.w);
    vec3 centre = frames[body_i].centre.xyz;
    vec3 local = vec3(pi.x - centre.x, pi.y - centre.y, pi.z - centre.z);
    float local2 = local.x * local.x + local.y * local.y + local.z * local.z;
    vec3 sum = vec3(0.0), dirs = vec3(0.0);
    uint n = 0u;
    float overlap2 = 0.0;
    uint pair_base = write_pairs != 0 ? pair_offset[a] : 0u;
    // for_each_in_rows: the atom's cell, and in y and z the neighbour on the side of its half.
    double fx = (double(pi.x) - double(grid_origin.x)) * grid_inverse_cell.x;
    double fy = (double(pi.y) - double(grid_origin.y)) * grid_inverse_cell.y;
    double fz = (double(pi.z) - double(grid_origin.z)) * grid_inverse_cell.z;
    int cx = axis_cell(fx, 0), cy = axis_cell(fy, 1), cz = axis_cell(fz, 2);
    int y0 = fy - double(cy) >= 0.5lf ? cy : cy - 1;
    int z0 = fz - double(cz) >= 0.5lf ? cz : cz - 1;
    int nx = grid_dims.x, nxy = grid_dims.x * grid_dims.y;
    int cell = cx + y0 * nx + z0 * nxy;
    for (int dz = 0; dz <= 1; ++dz)
        for (int dy = 0; dy <= 1; ++dy) {
            int row = cell + dy * nx + dz * nxy;
            uint begin = cell_start[row - 1], end = cell_start[row + 2];
            for (uint j = begin; j < end; ++j) {
                vec4 pj = sorted_pos[j];
                uint body_j = floatBitsToUint(pj.w);
                if (body_j == body_i) continue;
                precise float dx = pi.x - pj.x;
                precise float dy2 = pi.y - pj.y;
                precise float dz2 = pi.z - pj.z;
                precise float d2 = dx * dx + dy2 * dy2 + dz2 * dz2;
                if (!(d2 < r2)) continue;
                // add_contact: directions, then the law's pair().
                float d = sqrt(d2);
                vec3 dir;
                if (d > 1e-6) {
                    float inv = 1.0 / d;
                    dir = vec3(dx * inv, dy2 * inv, dz2 * inv);
                } else {
                    dir = vec3(body_i < body_j ? -1.0 : 1.0, 0.0, 0.0);
                }
                vec3 cd = frames[body_i].centre.xyz - frames[body_j].centre.xyz;
                float len2 = cd.x * cd.x + cd.y * cd.y + cd.z * cd.z;
                vec3 cdir = len2 > 1e-12 ? cd * (1.0 / sqrt(len2)) : dir;
                if (thesis_model != 0) {
                    float strength = 1.0 / (d2 + local2);
                    sum += dir * strength;
                    dirs += dir;
                } else {
                    float push = 0.5 * (threshold + skin - d);
                    float pa = push * (1.0 - centre_part), pc = push * centre_part;
                    sum += dir * pa + cdir * pc;
                }
                overlap2 += (threshold - d) * (threshold - d);
                if (write_pairs != 0) pairs[pair_base + n] = uvec2(a, sorted_atom[j]);
                ++n;
            }
        }
    vec3 force = vec3(0.0), torque = vec3(0.0);
    if (n > 0u) { // the law's finish()
        if (thesis_model != 0) {
            force = sum * k_force;
            torque = cross(local, dirs) * k_torque;
        } else {
            force = sum;
            torque = cross(local, sum);
        }
    } else {
        overlap2 = 0.0;
    }
    atom_out[a] = AtomOut(vec4(force, overlap2), vec4(torque, uintBitsToFloat(n)));
}
)";
}

std::string reduce() {
    return head() + frame + atom_out + mol_sum + binding(b_first_atom) +
           "readonly buffer FirstAtom { uint first_atom[]; };\n" + binding(b_frames) +
           "readonly buffer Frames { Frame frames[]; };\n" + binding(b_world) +
           "readonly buffer World { vec4 world[]; };\n" + binding(b_atom_out) +
           "readonly buffer AtomOuts { AtomOut atom_out[]; };\n" + binding(b_mol_sum) +
           "writeonly buffer MolSums { MolSum mol_sum[]; };\n" + R"(
uniform uint molecules;
// The segmented reduction: molecule m sums its own contiguous atom range in atom order, in double
// (molecule_pass in contacts.cpp), so the sums do not depend on scheduling. No atomics.
void main() {
    uint m = gid();
    if (m >= molecules) return;
    vec3 centre = frames[m].centre.xyz;
    dvec3 f = dvec3(0.0), t = dvec3(0.0);
    double lever2 = 0.0, overlap2 = 0.0;
    uint touching = 0u, contacts = 0u;
    for (uint a = first_atom[m]; a < first_atom[m + 1u]; ++a) {
        AtomOut o = atom_out[a];
        uint n = floatBitsToUint(o.t.w);
        if (n == 0u) continue;
        vec4 p = world[a];
        vec3 local = vec3(p.x - centre.x, p.y - centre.y, p.z - centre.z);
        f += dvec3(o.f.xyz);
        t += dvec3(o.t.xyz);
        precise double l2 = double(local.x) * double(local.x) + double(local.y) * double(local.y) +
                            double(local.z) * double(local.z);
        lever2 += l2;
        overlap2 += double(o.f.w);
        ++touching;
        contacts += n;
    }
    mol_sum[m] = MolSum(dvec4(f, lever2), dvec4(t, overlap2), uvec4(touching, contacts, 0u, 0u));
}
)";
}

std::string accumulate() {
    return head() + quaternion + type_info + mol_sum + mol_step + binding(b_types) +
           "readonly buffer Types { TypeInfo types[]; };\n" + binding(b_mol_pos) +
           "buffer MolPos { vec4 mol_pos[]; };\n" + binding(b_mol_quat) +
           "readonly buffer MolQuat { vec4 mol_quat[]; };\n" + binding(b_mol_info) +
           "readonly buffer MolInfo { uvec4 mol_info[]; };\n" + binding(b_mol_sum) +
           "readonly buffer MolSums { MolSum mol_sum[]; };\n" + binding(b_mol_step) +
           "writeonly buffer MolSteps { MolStep mol_step[]; };\n" + binding(b_counters) +
           "buffer Counters { uint counters[]; };\n" + R"(
uniform uint molecules;
uniform vec3 scene_centre;
uniform int thesis_model;
uniform float leeway_position, leeway_angle;
uniform float k_spring, k_spring_torque;                    // thesis
uniform float translation_gain, rotation_gain, max_step;    // overlap
uniform float spring_rate, spring_angle_rate;               // overlap
const float degrees_per_radian = 57.29577951308232;

vec3 any_perpendicular(vec3 v) {
    vec3 other = abs(v.x) < 0.9 ? vec3(1, 0, 0) : vec3(0, 1, 0);
    return normalize(cross(v, other));
}

// Solver::accumulate with leaflet_error, within_leeway, thesis_spring, overlap_spring (springs.cpp).
void main() {
    uint m = gid();
    if (m >= molecules) return;
    vec3 position = mol_pos[m].xyz;
    vec4 q = mol_quat[m];
    uvec4 info = mol_info[m];
    float sign = float(int(info.y) - 1);
    float target_radius = uintBitsToFloat(info.z);
    TypeInfo type = types[info.x];
    MolSum c = mol_sum[m];
    uint touching = c.n.x;
    // leaflet_error
    float radial = 0.0, angle = 0.0;
    vec3 radial_dir = vec3(0.0), axis = vec3(0.0);
    bool leaflet = info.y != 1u;
    if (leaflet) {
        vec3 p = position - scene_centre;
        float dist = length(p);
        radial = dist - target_radius;
        radial_dir = dist > 1e-6 ? p / dist : vec3(0, 0, 1);
        vec3 target = radial_dir * sign;
        vec3 current = normalize(rotate(q, type.up.xyz));
        float cosine = clamp(dot(current, target), -1.0, 1.0);
        angle = acos(cosine);
        vec3 ax = cross(current, target);
        float len = length(ax);
        axis = len > 1e-7 ? ax / len : any_perpendicular(current);
    }
    bool in_place = !leaflet ||
                    (abs(radial) <= leeway_position && angle * degrees_per_radian <= leeway_angle);
    vec3 move = vec3(0.0), turn = vec3(0.0);
    if (thesis_model != 0) {
        vec3 force = vec3(0.0), torque = vec3(0.0);
        if (leaflet) {
            vec3 p = position - scene_centre;
            if (radial > leeway_position) force = -p * k_spring;
            else if (radial < -leeway_position) force = p * k_spring;
            if (angle * degrees_per_radian > leeway_angle) torque = axis * (angle * k_spring_torque);
        }
        move = vec3(float(c.f.x), float(c.f.y), float(c.f.z)) + force;
        turn = vec3(float(c.t.x), float(c.t.y), float(c.t.z)) + torque;
    } else {
        if (touching > 0u) {
            double inv_n = 1.0lf / double(touching);
            move = vec3(float(c.f.x * inv_n), float(c.f.y * inv_n), float(c.f.z * inv_n)) * translation_gain;
            double inv_l = 1.0lf / max(c.f.w, 1e-6lf);
            turn = vec3(float(c.t.x * inv_l), float(c.t.y * inv_l), float(c.t.z * inv_l)) * rotation_gain;
        }
        if (leaflet) {
            if (abs(radial) > leeway_position) move += -radial_dir * (radial * spring_rate);
            if (angle * degrees_per_radian > leeway_angle) turn += axis * (angle * spring_angle_rate);
        }
        float step = length(move);
        if (step > max_step) move *= max_step / step;
        float sweep = length(turn) * max(type.up.w, 1e-3);
        if (sweep > max_step) turn *= max_step / sweep;
    }
    mol_step[m] = MolStep(vec4(move, 0.0), vec4(turn, 0.0));
    // The viewer's MoleculeState: 0 at rest, 1 out of place, 2 colliding.
    mol_pos[m].w = touching > 0u ? 2.0 : (in_place ? 0.0 : 1.0);
    if (touching > 0u) atomicAdd(counters[6], 1u);
    if (!in_place) atomicAdd(counters[7], 1u);
    if (c.n.y > 0u) atomicAdd(counters[8], c.n.y);
}
)";
}

std::string integrate() {
    return head() + quaternion + mol_step + binding(b_mol_pos) + "buffer MolPos { vec4 mol_pos[]; };\n" +
           binding(b_mol_quat) + "buffer MolQuat { vec4 mol_quat[]; };\n" + binding(b_mol_step) +
           "readonly buffer MolSteps { MolStep mol_step[]; };\n" + R"(
uniform uint molecules;
// Solver::integrate: position += step; orientation = normalize(angleAxis(|w|, w/|w|) * q).
void main() {
    uint m = gid();
    if (m >= molecules) return;
    MolStep s = mol_step[m];
    mol_pos[m].xyz += s.move.xyz;
    vec3 w = s.turn.xyz;
    float angle = length(w);
    if (angle > 0.0) {
        vec3 axis = w / angle;
        float h = angle * 0.5;
        vec4 r = vec4(axis * sin(h), cos(h));
        vec4 q = quat_mul(r, mol_quat[m]);
        float len = length(q);
        mol_quat[m] = len > 0.0 ? q / len : vec4(0, 0, 0, 1);
    }
}
)";
}

} // namespace declash::gpu::kernels
