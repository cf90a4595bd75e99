// declash-view: OpenGL drawing of the scene and its overlays (see renderer.hpp).
#include "renderer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <glm/gtc/type_ptr.hpp>

#include "shaders.hpp"

namespace declash::view {

namespace {

// Throws with the info log of a shader or program whose compile / link status is false.
template <class GetIv, class GetLog>
void check_status(GLuint object, GLenum status, GetIv get_iv, GetLog get_log, const char* what) {
    GLint ok = 0;
    get_iv(object, status, &ok);
    if (ok) return;
    GLint length = 0;
    get_iv(object, GL_INFO_LOG_LENGTH, &length);
    std::string log(size_t(std::max(length, 1)), '\0');
    get_log(object, length, nullptr, log.data());
    throw std::runtime_error(std::string(what) + " failed: " + log);
}

GLuint compile(GLenum kind, std::initializer_list<const char*> sources) {
    const GLuint shader = glCreateShader(kind);
    std::vector<const char*> parts(sources);
    glShaderSource(shader, GLsizei(parts.size()), parts.data(), nullptr);
    glCompileShader(shader);
    check_status(shader, GL_COMPILE_STATUS, glGetShaderiv, glGetShaderInfoLog, "shader compilation");
    return shader;
}

void set_mat4(GLuint program, const char* name, const glm::mat4& m) {
    glProgramUniformMatrix4fv(program, glGetUniformLocation(program, name), 1, GL_FALSE,
                              glm::value_ptr(m));
}

void push_vertex(std::vector<float>& out, Vec3 p, const float* rgb) {
    out.insert(out.end(), {p.x, p.y, p.z, rgb[0], rgb[1], rgb[2]});
}

} // namespace

GLuint Renderer::program(std::initializer_list<const char*> vertex, const char* fragment) {
    const GLuint vs = compile(GL_VERTEX_SHADER, vertex);
    const GLuint fs = compile(GL_FRAGMENT_SHADER, {fragment});
    const GLuint p = glCreateProgram();
    glAttachShader(p, vs);
    glAttachShader(p, fs);
    glLinkProgram(p);
    glDeleteShader(vs);
    glDeleteShader(fs);
    check_status(p, GL_LINK_STATUS, glGetProgramiv, glGetProgramInfoLog, "shader link");
    return p;
}

Renderer::Renderer() {
    sphere_program_ = program({shaders::instancing, shaders::sphere_vertex}, shaders::sphere_fragment);
    point_program_ = program({shaders::instancing, shaders::atom_point_vertex}, shaders::flat_fragment);
    line_program_ = program({shaders::line_vertex}, shaders::flat_fragment);
    {
        const GLuint cs = compile(GL_COMPUTE_SHADER, {shaders::instance_gather});
        gather_program_ = glCreateProgram();
        glAttachShader(gather_program_, cs);
        glLinkProgram(gather_program_);
        glDeleteShader(cs);
        check_status(gather_program_, GL_LINK_STATUS, glGetProgramiv, glGetProgramInfoLog, "shader link");
    }

    GLuint buffers[5];
    glCreateBuffers(5, buffers);
    body_buffer_ = buffers[0];
    static_buffer_ = buffers[1];
    dynamic_buffer_ = buffers[2];
    line_buffer_ = buffers[3];
    order_buffer_ = buffers[4];

    // Instance attributes: 0 = position + state, 1 = quaternion (dynamic buffer, binding 0),
    // 2 = type + leaflet (static buffer, binding 1); one value per instance.
    glCreateVertexArrays(1, &instance_vao_);
    glVertexArrayVertexBuffer(instance_vao_, 0, dynamic_buffer_, 0, 8 * sizeof(float));
    glVertexArrayVertexBuffer(instance_vao_, 1, static_buffer_, 0, 2 * sizeof(float));
    glVertexArrayBindingDivisor(instance_vao_, 0, 1);
    glVertexArrayBindingDivisor(instance_vao_, 1, 1);
    const struct { GLuint index, size, offset, binding; } attributes[] = {
        {0, 4, 0, 0}, {1, 4, 4 * sizeof(float), 0}, {2, 2, 0, 1}};
    for (const auto& a : attributes) {
        glEnableVertexArrayAttrib(instance_vao_, a.index);
        glVertexArrayAttribFormat(instance_vao_, a.index, GLint(a.size), GL_FLOAT, GL_FALSE, a.offset);
        glVertexArrayAttribBinding(instance_vao_, a.index, a.binding);
    }

    glCreateVertexArrays(1, &line_vao_);
    glVertexArrayVertexBuffer(line_vao_, 0, line_buffer_, 0, 6 * sizeof(float));
    for (GLuint a = 0; a < 2; ++a) {
        glEnableVertexArrayAttrib(line_vao_, a);
        glVertexArrayAttribFormat(line_vao_, a, 3, GL_FLOAT, GL_FALSE, a * 3 * sizeof(float));
        glVertexArrayAttribBinding(line_vao_, a, 0);
    }
}

Renderer::~Renderer() {
    const GLuint buffers[] = {body_buffer_, static_buffer_, dynamic_buffer_, line_buffer_, order_buffer_};
    glDeleteBuffers(5, buffers);
    const GLuint arrays[] = {instance_vao_, line_vao_};
    glDeleteVertexArrays(2, arrays);
    glDeleteProgram(sphere_program_);
    glDeleteProgram(point_program_);
    glDeleteProgram(line_program_);
    glDeleteProgram(gather_program_);
}

void Renderer::set_scene(const Scene& scene) {
    const size_t types = scene.types.size();
    type_first_atom_.assign(types, 0);
    type_atom_count_.assign(types, 0);
    std::vector<float> body;
    for (size_t t = 0; t < types; ++t) {
        type_first_atom_[t] = uint32_t(body.size() / 4);
        type_atom_count_[t] = uint32_t(scene.types[t].atoms.size());
        for (const BodyAtom& a : scene.types[t].atoms)
            body.insert(body.end(), {a.position.x, a.position.y, a.position.z, a.radius});
    }
    glNamedBufferData(body_buffer_, GLsizeiptr(std::max<size_t>(1, body.size()) * sizeof(float)),
                      body.empty() ? nullptr : body.data(), GL_STATIC_DRAW);

    const size_t n = scene.molecules.size();
    leaflet_.resize(n);
    for (size_t m = 0; m < n; ++m) leaflet_[m] = int8_t(scene.molecules[m].leaflet);
    order_.assign(n, 0);
    type_first_instance_.assign(types, 0);
    type_instances_.assign(types, 0);
    dynamic_.assign(8 * n, 0.0f);
    statics_.assign(2 * n, 0.0f);
    const GLsizeiptr dynamic_bytes = GLsizeiptr(std::max<size_t>(1, dynamic_.size()) * sizeof(float));
    const GLsizeiptr static_bytes = GLsizeiptr(std::max<size_t>(1, statics_.size()) * sizeof(float));
    glNamedBufferData(dynamic_buffer_, dynamic_bytes, nullptr, GL_STREAM_DRAW);
    glNamedBufferData(static_buffer_, static_bytes, nullptr, GL_STREAM_DRAW);

    // Scene extent for the axes.
    scene_centre_ = scene.centre;
    float r = 1.0f;
    for (const Molecule& m : scene.molecules) {
        const float reach = glm::length(m.position - scene.centre) + scene.types[m.type].bounding_radius;
        r = std::max(r, reach);
    }
    scene_radius_ = r;
    const float red[3] = {0.9f, 0.2f, 0.2f}, green[3] = {0.2f, 0.9f, 0.2f}, blue[3] = {0.3f, 0.4f, 1.0f};
    const float* colours[3] = {red, green, blue};
    axes_lines_.clear();
    for (int a = 0; a < 3; ++a) {
        Vec3 end = scene_centre_;
        end[a] += 1.2f * r;
        push_vertex(axes_lines_, scene_centre_, colours[a]);
        push_vertex(axes_lines_, end, colours[a]);
    }
    grid_lines_.clear();
    centre_points_.clear();
    sorted_line_.clear();
    order_uploaded_ = false;
}

void Renderer::update_instances_from_solver(GLuint positions, GLuint orientations,
                                            const std::vector<uint32_t>& types) {
    const size_t n = order_.size(), type_count = type_instances_.size();
    if (types.size() != n) return; // another scene's
    if (!order_uploaded_) { // group by type once (the types do not change on the GPU backend)
        std::fill(type_instances_.begin(), type_instances_.end(), 0);
        for (uint32_t t : types)
            if (t < type_count) ++type_instances_[t];
        for (size_t t = 1; t < type_count; ++t)
            type_first_instance_[t] = type_first_instance_[t - 1] + type_instances_[t - 1];
        std::vector<uint32_t> cursor(type_first_instance_);
        for (size_t m = 0; m < n; ++m)
            if (types[m] < type_count) order_[cursor[types[m]]++] = uint32_t(m);
        for (size_t i = 0; i < n; ++i) {
            statics_[2 * i] = float(types[order_[i]]);
            statics_[2 * i + 1] = float(leaflet_[order_[i]]);
        }
        glNamedBufferData(order_buffer_, GLsizeiptr(std::max<size_t>(1, n) * sizeof(uint32_t)),
                          n ? order_.data() : nullptr, GL_STATIC_DRAW);
        if (n)
            glNamedBufferSubData(static_buffer_, 0, GLsizeiptr(statics_.size() * sizeof(float)), statics_.data());
        order_uploaded_ = true;
    }
    if (n == 0) return;
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, positions);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, orientations);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, order_buffer_);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, dynamic_buffer_);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT); // the solver's last writes
    glUseProgram(gather_program_);
    glProgramUniform1ui(gather_program_, glGetUniformLocation(gather_program_, "instances"), GLuint(n));
    const GLuint groups = GLuint((n + 63) / 64);
    const GLuint gx = std::min<GLuint>(groups, 32768), gy = (groups + gx - 1) / gx;
    glDispatchCompute(gx, gy, 1);
    glMemoryBarrier(GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT);
    glUseProgram(0);
}

void Renderer::update_instances(const SceneSnapshot& snap) {
    const size_t n = order_.size(), types = type_instances_.size();
    if (snap.positions.size() != n) return; // a snapshot of another scene
    order_uploaded_ = false; // the instance order below is this snapshot's
    // Group the instances by type (counting sort, stable), so each type is one instanced draw.
    std::fill(type_instances_.begin(), type_instances_.end(), 0);
    for (uint32_t t : snap.types)
        if (t < types) ++type_instances_[t];
    for (size_t t = 1; t < types; ++t)
        type_first_instance_[t] = type_first_instance_[t - 1] + type_instances_[t - 1];
    std::vector<uint32_t> cursor(type_first_instance_);
    for (size_t m = 0; m < n; ++m)
        if (snap.types[m] < types) order_[cursor[snap.types[m]]++] = uint32_t(m);
    for (size_t i = 0; i < n; ++i) {
        const uint32_t m = order_[i];
        const Vec3 p = snap.positions[m];
        const Quat q = snap.orientations[m];
        float* d = &dynamic_[8 * i];
        d[0] = p.x, d[1] = p.y, d[2] = p.z, d[3] = float(int(snap.state[m]));
        d[4] = q.x, d[5] = q.y, d[6] = q.z, d[7] = q.w;
        statics_[2 * i] = float(snap.types[m]);
        statics_[2 * i + 1] = float(leaflet_[m]);
    }
    if (n) {
        glNamedBufferSubData(dynamic_buffer_, 0, GLsizeiptr(dynamic_.size() * sizeof(float)), dynamic_.data());
        glNamedBufferSubData(static_buffer_, 0, GLsizeiptr(statics_.size() * sizeof(float)), statics_.data());
    }

    // Molecule centres (debug view), white.
    const float white[3] = {1.0f, 1.0f, 1.0f};
    centre_points_.clear();
    for (const Vec3& p : snap.positions) push_vertex(centre_points_, p, white);

    // Every 10th cell plane of the solver's grid, as lines on the grid's box.
    grid_lines_.clear();
    const float* cell = snap.grid_cell_edge;
    if (cell[0] > 0) {
        const float grey[3] = {0.35f, 0.38f, 0.45f};
        const Vec3 lo(snap.grid_origin[0], snap.grid_origin[1], snap.grid_origin[2]);
        Vec3 hi;
        for (int a = 0; a < 3; ++a) hi[a] = lo[a] + float(snap.grid_dims[a]) * cell[a];
        for (int a = 0; a < 3; ++a) { // lines along axis a
            const int b = (a + 1) % 3, c = (a + 2) % 3;
            for (int64_t i = 0; i <= snap.grid_dims[b]; i += 10)
                for (int64_t j = 0; j <= snap.grid_dims[c]; j += 10) {
                    Vec3 p0;
                    p0[a] = lo[a];
                    p0[b] = lo[b] + float(i) * cell[b];
                    p0[c] = lo[c] + float(j) * cell[c];
                    Vec3 p1 = p0;
                    p1[a] = hi[a];
                    push_vertex(grid_lines_, p0, grey);
                    push_vertex(grid_lines_, p1, grey);
                }
        }
    }

    // Atoms in cell-sorted order (debug view): a line from blue (first slot) to yellow (last).
    sorted_line_.clear();
    const size_t s = snap.sorted_atoms.size();
    for (size_t k = 0; k < s; ++k) {
        const float f = s > 1 ? float(k) / float(s - 1) : 0.0f;
        const float rgb[3] = {0.2f + 0.8f * f, 0.3f + 0.6f * f, 1.0f - 0.8f * f};
        push_vertex(sorted_line_, snap.sorted_atoms[k], rgb);
    }
}

void Renderer::draw_lines(const std::vector<float>& vertices, GLenum mode, float point_size,
                          const glm::mat4& view, const glm::mat4& projection) {
    if (vertices.empty()) return;
    const size_t bytes = vertices.size() * sizeof(float);
    if (bytes > line_capacity_) {
        line_capacity_ = bytes;
        glNamedBufferData(line_buffer_, GLsizeiptr(bytes), nullptr, GL_STREAM_DRAW);
    }
    glNamedBufferSubData(line_buffer_, 0, GLsizeiptr(bytes), vertices.data());
    glUseProgram(line_program_);
    set_mat4(line_program_, "view", view);
    set_mat4(line_program_, "projection", projection);
    glProgramUniform1f(line_program_, glGetUniformLocation(line_program_, "point_size"), point_size);
    glBindVertexArray(line_vao_);
    glDrawArrays(mode, 0, GLsizei(vertices.size() / 6));
}

void Renderer::draw(const glm::mat4& view, const glm::mat4& projection, const ViewOptions& o,
                    const Palette& palette) {
    glEnable(GL_DEPTH_TEST);
    glEnable(GL_PROGRAM_POINT_SIZE);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, body_buffer_);

    auto draw_instanced = [&](GLuint p, int vertices_per_atom, GLenum mode) {
        glUseProgram(p);
        set_mat4(p, "view", view);
        set_mat4(p, "projection", projection);
        glProgramUniform1i(p, glGetUniformLocation(p, "colour_mode"), int(o.colour));
        const float states[9] = {palette.at_rest[0], palette.at_rest[1], palette.at_rest[2],
                                 palette.out_of_place[0], palette.out_of_place[1], palette.out_of_place[2],
                                 palette.colliding[0], palette.colliding[1], palette.colliding[2]};
        glProgramUniform3fv(p, glGetUniformLocation(p, "state_colours"), 3, states);
        const float leaflets[9] = {palette.inner_leaflet[0], palette.inner_leaflet[1], palette.inner_leaflet[2],
                                   palette.no_leaflet[0], palette.no_leaflet[1], palette.no_leaflet[2],
                                   palette.outer_leaflet[0], palette.outer_leaflet[1], palette.outer_leaflet[2]};
        glProgramUniform3fv(p, glGetUniformLocation(p, "leaflet_colours"), 3, leaflets);
        const GLint scale = glGetUniformLocation(p, "radius_scale");
        if (scale >= 0) glProgramUniform1f(p, scale, o.radius_scale);
        const GLint first = glGetUniformLocation(p, "type_first_atom");
        glBindVertexArray(instance_vao_);
        for (size_t t = 0; t < type_instances_.size(); ++t) {
            if (!type_instances_[t] || !type_atom_count_[t]) continue;
            glProgramUniform1i(p, first, GLint(type_first_atom_[t]));
            glDrawArraysInstancedBaseInstance(mode, 0, GLsizei(vertices_per_atom * type_atom_count_[t]),
                                              GLsizei(type_instances_[t]), type_first_instance_[t]);
        }
    };
    if (o.spheres) draw_instanced(sphere_program_, 6, GL_TRIANGLES);
    if (o.atom_points) draw_instanced(point_program_, 1, GL_POINTS);
    if (o.molecule_centres) draw_lines(centre_points_, GL_POINTS, 5.0f, view, projection);
    if (o.sorted_order) draw_lines(sorted_line_, GL_LINE_STRIP, 1.0f, view, projection);
    if (o.show_grid) draw_lines(grid_lines_, GL_LINES, 1.0f, view, projection);
    if (o.show_axes) draw_lines(axes_lines_, GL_LINES, 1.0f, view, projection);
    glBindVertexArray(0);
    glUseProgram(0);
}

} // namespace declash::view
