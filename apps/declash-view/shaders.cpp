// declash-view: GLSL sources (OpenGL 4.5 core). Instancing as in thesis section 4.1: the atoms of
// every molecule type live once in a storage buffer (body frame), each instance brings only its
// position, quaternion and state, and the vertex shader rotates.
#include "shaders.hpp"

namespace declash::view::shaders {

// Shared by both instanced programs: instance inputs, body atoms, rotation and colouring.
const char* const instancing = R"(#version 450 core
layout(location = 0) in vec4 instance_position_state; // xyz: Å; w: MoleculeState
layout(location = 1) in vec4 instance_orientation;    // unit quaternion (x, y, z, w)
layout(location = 2) in vec2 instance_type_leaflet;   // type index, leaflet (-1, 0, 1)
layout(std430, binding = 0) readonly buffer BodyAtoms { vec4 body_atoms[]; }; // xyz Å, radius Å
uniform int type_first_atom;  // first body atom of the type drawn
uniform mat4 view;
uniform mat4 projection;
uniform int colour_mode;      // 0 state, 1 molecule type, 2 leaflet
uniform vec3 state_colours[3];
uniform vec3 leaflet_colours[3]; // inner, none, outer

vec3 rotate(vec4 q, vec3 v) {
    vec3 t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}
vec3 hue(float h) {
    vec3 k = clamp(abs(mod(h * 6.0 + vec3(0.0, 4.0, 2.0), 6.0) - 3.0) - 1.0, 0.0, 1.0);
    return mix(vec3(0.55), k, 0.6);
}
vec3 molecule_colour() {
    if (colour_mode == 1) return hue(fract(instance_type_leaflet.x * 0.618034));
    if (colour_mode == 2) return leaflet_colours[int(instance_type_leaflet.y) + 1];
    return state_colours[int(instance_position_state.w)];
}
)";

const char* const sphere_vertex = R"(
uniform float radius_scale;
out vec3 sphere_centre;   // view space
out float sphere_radius;
out vec3 quad_point;      // view space
flat out vec3 base_colour;

const vec2 corners[6] = vec2[](vec2(-1, -1), vec2(1, -1), vec2(1, 1),
                               vec2(-1, -1), vec2(1, 1), vec2(-1, 1));
void main() {
    vec4 atom = body_atoms[type_first_atom + gl_VertexID / 6];
    vec3 world = instance_position_state.xyz + rotate(instance_orientation, atom.xyz);
    vec3 c = (view * vec4(world, 1.0)).xyz;
    float r = atom.w * radius_scale;
    // A square of half-size r perpendicular to the eye ray, r in front of the centre: the
    // silhouette cone of the sphere is narrower than r there, so the square covers the sphere.
    vec3 to_eye = normalize(-c);
    vec3 side = normalize(cross(to_eye, abs(to_eye.y) < 0.99 ? vec3(0, 1, 0) : vec3(1, 0, 0)));
    vec3 up = cross(side, to_eye);
    vec2 k = corners[gl_VertexID % 6];
    quad_point = c + to_eye * r + (side * k.x + up * k.y) * r;
    sphere_centre = c;
    sphere_radius = r;
    base_colour = molecule_colour();
    gl_Position = projection * vec4(quad_point, 1.0);
}
)";

const char* const sphere_fragment = R"(#version 450 core
// The hit lies behind the square on the same eye ray (the square is on the sphere's tangent plane
// nearest the eye), so the written depth only ever grows: the early depth test stays valid.
layout(depth_greater) out float gl_FragDepth;
in vec3 sphere_centre;
in float sphere_radius;
in vec3 quad_point;
flat in vec3 base_colour;
uniform mat4 projection;
out vec4 colour;
void main() {
    // Ray from the eye (view-space origin) through this fragment, first hit with the sphere.
    vec3 dir = normalize(quad_point);
    float b = dot(dir, sphere_centre);
    float h = b * b - dot(sphere_centre, sphere_centre) + sphere_radius * sphere_radius;
    if (h < 0.0) discard;
    float t = b - sqrt(h);
    vec3 hit = dir * t;
    vec3 n = (hit - sphere_centre) / sphere_radius;
    vec4 clip = projection * vec4(hit, 1.0);
    gl_FragDepth = clip.z / clip.w * 0.5 + 0.5;
    vec3 light = normalize(vec3(0.4, 0.6, 1.0));
    float diffuse = max(dot(n, light), 0.0);
    float specular = pow(max(dot(reflect(-light, n), -dir), 0.0), 32.0);
    colour = vec4(base_colour * (0.3 + 0.7 * diffuse) + vec3(0.2 * specular), 1.0);
}
)";

const char* const atom_point_vertex = R"(
out vec3 line_colour;
void main() {
    vec4 atom = body_atoms[type_first_atom + gl_VertexID];
    vec3 world = instance_position_state.xyz + rotate(instance_orientation, atom.xyz);
    line_colour = molecule_colour();
    gl_Position = projection * view * vec4(world, 1.0);
    gl_PointSize = 2.0;
}
)";

const char* const line_vertex = R"(#version 450 core
layout(location = 0) in vec3 position; // Å, world
layout(location = 1) in vec3 colour;
uniform mat4 view;
uniform mat4 projection;
uniform float point_size;
out vec3 line_colour;
void main() {
    line_colour = colour;
    gl_Position = projection * view * vec4(position, 1.0);
    gl_PointSize = point_size;
}
)";

const char* const flat_fragment = R"(#version 450 core
in vec3 line_colour;
out vec4 colour;
void main() { colour = vec4(line_colour, 1.0); }
)";

// --backend gpu: instance i = molecule order[i]; positions (xyz + state) and quaternions come
// straight from the GpuSolver's storage buffers, so nothing per molecule leaves the GPU.
const char* const instance_gather = R"(#version 450 core
layout(local_size_x = 64) in;
layout(std430, binding = 1) readonly buffer SolverPositions { vec4 solver_position[]; };
layout(std430, binding = 2) readonly buffer SolverOrientations { vec4 solver_orientation[]; };
layout(std430, binding = 3) readonly buffer Order { uint order[]; };
layout(std430, binding = 4) writeonly buffer Instances { vec4 instance[]; };
uniform uint instances;
void main() {
    uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    if (i >= instances) return;
    uint m = order[i];
    instance[2u * i] = solver_position[m];
    instance[2u * i + 1u] = solver_orientation[m];
}
)";

} // namespace declash::view::shaders
