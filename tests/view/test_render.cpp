// Render test of declash-view's sphere impostors (needs an OpenGL 4.5 context: run under
// xvfb-run with Mesa's llvmpipe). Small scenes are drawn offscreen by the viewer's Renderer and
// compared pixel by pixel with a CPU ray tracer written here: atom centres from the library's
// world_coordinates() (not the vertex shader's quaternion code), exact ray-sphere hits, nearest
// wins. Where two spheres intersect, only a correct gl_FragDepth puts the colour boundary where
// the ray tracer does.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <glm/gtc/matrix_transform.hpp>

#include "camera.hpp"
#include "offscreen.hpp"
#include "renderer.hpp"

namespace declash::view {
namespace {

constexpr int width = 240, height = 180;

// A hidden window for its OpenGL 4.5 core context, for the whole test program.
struct Context : ::testing::Environment {
    GLFWwindow* window = nullptr;
    void SetUp() override {
        ASSERT_TRUE(glfwInit()) << "no display (run under xvfb-run -a)";
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
        glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
        glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
        window = glfwCreateWindow(64, 64, "render test", nullptr, nullptr);
        ASSERT_NE(window, nullptr) << "no OpenGL 4.5 core context";
        glfwMakeContextCurrent(window);
    }
    void TearDown() override {
        if (window) glfwDestroyWindow(window);
        glfwTerminate();
    }
};

enum Class : int { background = 0, red = 1, orange = 2, green = 3 };

Class classify(const uint8_t* rgb) {
    const float r = rgb[0], g = rgb[1], b = rgb[2];
    if (std::max({r, g, b}) < 45) return background;
    if (g > r) return green;
    if (g < 0.45f * r) return red;
    (void)b;
    return orange;
}

Class class_of(MoleculeState s) {
    return s == MoleculeState::colliding ? red : s == MoleculeState::out_of_place ? orange : green;
}

MoleculeType type_of(std::vector<std::pair<Vec3, float>> atoms) {
    MoleculeType t;
    for (auto& [p, r] : atoms) {
        BodyAtom a;
        a.position = p;
        a.radius = r;
        t.atoms.push_back(a);
        t.bounding_radius = std::max(t.bounding_radius, glm::length(p) + r);
    }
    return t;
}

// Draws the scene with the given states, returns the class of every pixel (rows top-down).
std::vector<Class> render(const Scene& scene, const std::vector<MoleculeState>& states,
                          const OrbitCamera& camera) {
    Renderer renderer;
    OffscreenTarget target(width, height);
    renderer.set_scene(scene);
    SceneSnapshot snap;
    snap.version = 1;
    for (const Molecule& m : scene.molecules) {
        snap.positions.push_back(m.position);
        snap.orientations.push_back(m.orientation);
        snap.types.push_back(m.type);
    }
    snap.state = states;
    renderer.update_instances(snap);
    glBindFramebuffer(GL_FRAMEBUFFER, target.framebuffer());
    glViewport(0, 0, width, height);
    const Palette palette;
    glClearColor(palette.background[0], palette.background[1], palette.background[2], 1);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    renderer.draw(camera.view(), camera.projection(float(width) / height), ViewOptions{}, palette);
    glFinish();
    const std::vector<uint8_t> rgb = read_rgb(target.framebuffer(), GL_COLOR_ATTACHMENT0, width, height);
    std::vector<Class> out(size_t(width) * height);
    for (size_t i = 0; i < out.size(); ++i) out[i] = classify(&rgb[3 * i]);
    return out;
}

// The CPU ray tracer: the class of the nearest sphere each pixel's eye ray hits.
std::vector<Class> ray_trace(const Scene& scene, const std::vector<MoleculeState>& states,
                             const OrbitCamera& camera) {
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    const std::vector<uint32_t> first = atom_offsets(scene);
    const glm::mat4 inverse = glm::inverse(camera.projection(float(width) / height) * camera.view());
    const glm::vec3 eye = camera.eye();
    std::vector<Class> out(size_t(width) * height, background);
    for (int py = 0; py < height; ++py)
        for (int px = 0; px < width; ++px) {
            const float nx = (float(px) + 0.5f) / width * 2 - 1, ny = 1 - (float(py) + 0.5f) / height * 2;
            const glm::vec4 far = inverse * glm::vec4(nx, ny, 1, 1);
            const glm::vec3 dir = glm::normalize(glm::vec3(far) / far.w - eye);
            double nearest = 1e30;
            for (size_t m = 0; m < scene.molecules.size(); ++m) {
                const MoleculeType& t = scene.types[scene.molecules[m].type];
                for (uint32_t a = first[m]; a < first[m + 1]; ++a) {
                    const glm::dvec3 c = glm::dvec3(x[a], y[a], z[a]) - glm::dvec3(eye);
                    const double r = t.atoms[a - first[m]].radius;
                    const double b = glm::dot(glm::dvec3(dir), c), h = b * b - glm::dot(c, c) + r * r;
                    if (h < 0) continue;
                    const double hit = b - std::sqrt(h);
                    if (hit > 0 && hit < nearest) {
                        nearest = hit;
                        out[size_t(py) * width + px] = class_of(states[m]);
                    }
                }
            }
        }
    return out;
}

// Pixels whose 3x3 neighbourhood in the reference is one class must match it exactly (the
// others straddle an edge, where a pixel centre decides); returns the mismatches.
int interior_mismatches(const std::vector<Class>& got, const std::vector<Class>& want, int* checked) {
    int bad = 0;
    *checked = 0;
    for (int y = 1; y + 1 < height; ++y)
        for (int x = 1; x + 1 < width; ++x) {
            const Class c = want[size_t(y) * width + x];
            bool uniform = true;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) uniform &= want[size_t(y + dy) * width + x + dx] == c;
            if (!uniform) continue;
            ++*checked;
            bad += got[size_t(y) * width + x] != c;
        }
    return bad;
}

size_t count(const std::vector<Class>& v, Class c) { return size_t(std::count(v.begin(), v.end(), c)); }

TEST(Render, IntersectingSpheresMeetWhereTheRayTracerSaysTheyDo) {
    // Radii 10 and 6 Å, centres 12 Å apart: seen along -z the front surfaces cross at x = 8/3 Å,
    // not where either quad ends, so the boundary is right only with per-fragment depth.
    Scene scene;
    scene.types = {type_of({{Vec3(0), 10.0f}}), type_of({{Vec3(0), 6.0f}})};
    scene.molecules.resize(2);
    scene.molecules[0].type = 0;
    scene.molecules[0].position = Vec3(-6, 0, 0);
    scene.molecules[1].type = 1;
    scene.molecules[1].position = Vec3(6, 0, 0);
    const std::vector<MoleculeState> states = {MoleculeState::colliding, MoleculeState::at_rest};
    OrbitCamera camera;
    camera.yaw = 0;
    camera.pitch = 0;
    camera.distance = 60;
    const std::vector<Class> got = render(scene, states, camera), want = ray_trace(scene, states, camera);
    int checked = 0;
    EXPECT_EQ(interior_mismatches(got, want, &checked), 0);
    EXPECT_GT(checked, width * height / 2);
    EXPECT_GT(count(want, red), 2000u);
    EXPECT_GT(count(want, green), 500u);
    // On the middle row the colour changes once, near x = 8/3 Å in front of the centres' plane.
    int boundary = -1;
    for (int x = 1; x < width; ++x)
        if (got[size_t(height / 2) * width + x - 1] == red && got[size_t(height / 2) * width + x] == green)
            boundary = x;
    ASSERT_GE(boundary, 0);
    EXPECT_GT(boundary, width / 2); // right of the image centre: x > 0
}

TEST(Render, RotatedMoleculesMatchTheLibraryTransform) {
    // Three molecules of two multi-atom types with arbitrary orientations and all three states.
    Scene scene;
    scene.types = {type_of({{Vec3(6, 0, 0), 2.5f}, {Vec3(-6, 0, 0), 2.0f}, {Vec3(0, 4, 1), 1.5f}}),
                   type_of({{Vec3(0, 0, 7), 3.0f}, {Vec3(0, 0, -3), 2.0f}})};
    const Vec3 positions[3] = {Vec3(-8, 3, 0), Vec3(7, -2, 4), Vec3(1, 8, -6)};
    const Quat orientations[3] = {glm::angleAxis(0.9f, glm::normalize(Vec3(1, 1, 0.3f))),
                                  glm::angleAxis(2.1f, glm::normalize(Vec3(-0.2f, 1, 0.5f))),
                                  glm::angleAxis(-1.3f, glm::normalize(Vec3(0.4f, -0.7f, 1)))};
    for (int m = 0; m < 3; ++m) {
        Molecule mol;
        mol.type = uint32_t(m % 2);
        mol.position = positions[m];
        mol.orientation = orientations[m];
        scene.molecules.push_back(mol);
    }
    const std::vector<MoleculeState> states = {MoleculeState::colliding, MoleculeState::out_of_place,
                                               MoleculeState::at_rest};
    OrbitCamera camera;
    camera.frame(Vec3(0), 20);
    camera.yaw = 0.5f;
    camera.pitch = 0.3f;
    const std::vector<Class> got = render(scene, states, camera), want = ray_trace(scene, states, camera);
    int checked = 0;
    EXPECT_EQ(interior_mismatches(got, want, &checked), 0);
    for (Class c : {red, orange, green}) EXPECT_GT(count(want, c), 200u) << "class " << c;
}

} // namespace
} // namespace declash::view

int main(int argc, char** argv) {
    ::testing::InitGoogleTest(&argc, argv);
    ::testing::AddGlobalTestEnvironment(new declash::view::Context);
    return RUN_ALL_TESTS();
}
