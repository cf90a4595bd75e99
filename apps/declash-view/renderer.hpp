// declash-view: OpenGL 4.5 drawing of a scene. The atoms of each molecule type are uploaded once
// (set_scene); per frame only the molecule poses, states and type indices change
// (update_instances, which groups the instances by type); each type is one instanced draw of
// sphere impostors. Also the overlays: cell grid, axes, debug views.
// Needs a current OpenGL 4.5 core context (libepoxy) for its whole life.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <epoxy/gl.h>
#include <glm/mat4x4.hpp>

#include "declash/engine/scene.hpp"
#include "solver_worker.hpp"

namespace declash::view {

enum class ColourMode : int { state = 0, molecule_type = 1, leaflet = 2 };

// RGB colours of the legend (0..1).
struct Palette {
    float colliding[3] = {0.86f, 0.12f, 0.10f};
    float out_of_place[3] = {0.95f, 0.70f, 0.15f};
    float at_rest[3] = {0.20f, 0.75f, 0.30f};
    float outer_leaflet[3] = {0.25f, 0.50f, 0.95f};
    float inner_leaflet[3] = {0.85f, 0.45f, 0.90f};
    float no_leaflet[3] = {0.70f, 0.70f, 0.70f};
    float background[3] = {0.07f, 0.08f, 0.11f};
};

struct ViewOptions {
    ColourMode colour = ColourMode::state;
    float radius_scale = 1.0f;     // display radius / atom radius
    bool spheres = true;           // the molecules as spheres
    bool show_grid = false;        // every 10th cell plane of the solver's grid
    bool show_axes = false;        // x (red), y (green), z (blue) through the scene centre
    bool molecule_centres = false; // debug: a point at each molecule's centre
    bool atom_points = false;      // debug: each atom as a point
    bool sorted_order = false;     // debug: a line through the atoms in cell-sorted order
};

class Renderer {
public:
    Renderer();  // compiles the shaders; throws std::runtime_error with the GL log on failure
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Uploads the body-frame atoms of every type; keeps the leaflets and the scene's extent.
    void set_scene(const Scene& scene);
    // Uploads this snapshot's poses, states and types (and the overlay data it carries).
    void update_instances(const SceneSnapshot& snapshot);
    // --backend gpu: the instances straight from the GPU solver's storage buffers in this
    // context (per molecule vec4 position + state and vec4 quaternion x, y, z, w), gathered into
    // the instance buffer by a compute pass: no read-back. `types` per molecule (fixed: the GPU
    // backend has no pose trials). The overlays that need CPU positions (centres, grid, sorted
    // order) stay empty.
    void update_instances_from_solver(GLuint positions, GLuint orientations,
                                      const std::vector<uint32_t>& types);
    void draw(const glm::mat4& view, const glm::mat4& projection, const ViewOptions& options,
              const Palette& palette);

private:
    GLuint program(std::initializer_list<const char*> vertex, const char* fragment);
    void draw_lines(const std::vector<float>& vertices, GLenum mode, float point_size,
                    const glm::mat4& view, const glm::mat4& projection);

    GLuint sphere_program_ = 0, point_program_ = 0, line_program_ = 0, gather_program_ = 0;
    GLuint order_buffer_ = 0;
    bool order_uploaded_ = false; // order_buffer_ and the static buffer hold the solver's order
    GLuint body_buffer_ = 0, static_buffer_ = 0, dynamic_buffer_ = 0, line_buffer_ = 0;
    GLuint instance_vao_ = 0, line_vao_ = 0;
    size_t line_capacity_ = 0;
    // Instances are stored grouped by type: instance i is molecule order_[i].
    std::vector<uint32_t> order_;
    std::vector<int8_t> leaflet_;  // per molecule
    std::vector<uint32_t> type_first_atom_, type_atom_count_;   // per type
    std::vector<uint32_t> type_first_instance_, type_instances_; // per type
    std::vector<float> dynamic_;  // per instance: position + state, quaternion (8 floats)
    std::vector<float> statics_;  // per instance: type, leaflet (2 floats)
    // Overlays (world-space vertices: xyz rgb).
    std::vector<float> grid_lines_, axes_lines_, centre_points_, sorted_line_;
    Vec3 scene_centre_{0.0f};
    float scene_radius_ = 1.0f;
};

} // namespace declash::view
