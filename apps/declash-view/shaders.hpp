// declash-view: GLSL 4.50 sources of the view, compiled into the binary (shaders.cpp).
#pragma once

namespace declash::view::shaders {

// The two instanced vertex shaders are compiled as {instancing, sphere_vertex} and
// {instancing, atom_point_vertex}: instancing holds the #version line and the shared code.
extern const char* const instancing;
extern const char* const sphere_vertex;   // instanced sphere impostor quads
extern const char* const sphere_fragment; // ray-cast sphere, lit, writes gl_FragDepth
extern const char* const atom_point_vertex; // one point per atom (debug view), same instancing
extern const char* const line_vertex;     // world-space lines and points with a colour
extern const char* const flat_fragment;   // the interpolated colour
// Compute: the instance buffer (position + state, quaternion per instance, grouped by type)
// gathered on the GPU from the GPU solver's per-molecule storage buffers (--backend gpu).
extern const char* const instance_gather;

} // namespace declash::view::shaders
