// GLSL 450 compute kernels of the GPU backend (kernels.cpp) and the storage-buffer bindings
// they share with gpu_solver.cpp.
#pragma once

#include <string>

namespace declash::gpu::kernels {

// Storage-buffer binding points (each kernel declares only the buffers it uses).
enum Binding : unsigned {
    b_body_atoms = 0,  // vec4 per body atom of every type (xyz Å)
    b_types = 1,       // TypeInfo per type
    b_mol_pos = 2,     // vec4 per molecule: position xyz, w = state (0 rest, 1 out of place, 2 colliding)
    b_mol_quat = 3,    // vec4 per molecule: quaternion x, y, z, w
    b_mol_info = 4,    // uvec4 per molecule: type, leaflet + 1, target radius bits, 0
    b_first_atom = 5,  // uint per molecule + 1
    b_frames = 6,      // Frame per molecule: rotation columns and centre at transform time
    b_atom_mol = 7,    // uint per atom: molecule
    b_world = 8,       // vec4 per atom (atom order): world position
    b_input_cell = 9,  // uint per atom: cell
    b_cell_start = 10, // uint per cell + 2: counts, then (after the scan) first slots
    b_cursor = 11,     // uint per cell + 2: the scatter's write cursors
    b_sorted_atom = 12,// uint per slot: atom
    b_atom_slot = 13,  // uint per atom: slot
    b_sorted_pos = 14, // vec4 per slot: position xyz, w = molecule bits
    b_atom_out = 15,   // AtomOut per atom (atom order)
    b_mol_sum = 16,    // MolSum per molecule
    b_mol_step = 17,   // MolStep per molecule
    b_counters = 18,   // uint[16]: box keys 0..5, colliding 6, out of place 7, contacts 8, non-finite 9
    b_block_sums = 19, // uint per scan block
    b_pair_offset = 20,// uint per atom (pairs mode)
    b_pairs = 21,      // uvec2 per directed contact (pairs mode)
};

constexpr unsigned local_size = 64;      // invocations per workgroup of the element kernels
constexpr unsigned scan_per_thread = 16; // scan: elements per invocation
constexpr unsigned scan_group = 256;     // scan: invocations per workgroup
constexpr unsigned scan_block = scan_per_thread * scan_group; // elements per scan block

// Kernel sources, complete (#version line included).
std::string frames();      // per molecule: rotation, centre, box -> bounding box (cell_assign)
std::string transform();   // per atom: world position and cell
std::string count();       // per atom: atomicAdd of its cell's count (integers)
std::string scan_local();  // prefix sum, pass 1: blocks of scan_block elements
std::string scan_blocks(); // prefix sum, pass 2: the block totals (one workgroup)
std::string scan_add();    // prefix sum, pass 3: block offsets added
std::string scatter();     // per atom: its slot from the cell's cursor (any order within a cell)
std::string cell_sort();   // per cell: its slots sorted by atom index (canonical order)
std::string gather();      // per slot: position and molecule in cell order, atom -> slot
std::string contacts();    // per atom: the 2 x 2 rows, force law, per-atom result (and pairs)
std::string reduce();      // per molecule: sequential sum of its atoms' results in atom order
std::string accumulate();  // per molecule: springs, step, status counters
std::string integrate();   // per molecule: position and orientation

} // namespace declash::gpu::kernels
