// Unit tests of declash-view's orbit camera (no OpenGL): framing keeps a whole sphere in view,
// zoom, orbit limits and panning across the view.
#include <gtest/gtest.h>

#include <cmath>

#include "camera.hpp"

namespace declash::view {
namespace {

TEST(OrbitCamera, FramedSphereIsInsideTheViewFromEveryDirection) {
    const glm::vec3 centre(10, -5, 3);
    const float radius = 40;
    for (float aspect : {0.75f, 1.0f, 4.0f / 3.0f, 2.0f})
        for (float yaw : {0.0f, 1.0f, 2.5f, -2.0f})
            for (float pitch : {-1.2f, 0.0f, 0.35f, 1.4f}) {
                OrbitCamera c;
                c.yaw = yaw;
                c.pitch = pitch;
                c.frame(centre, radius);
                const glm::mat4 vp = c.projection(aspect) * c.view();
                // Points spread over the sphere (a Fibonacci spiral).
                for (int i = 0; i < 200; ++i) {
                    const float t = float(i) * 2.399963f, z = 1.0f - 2.0f * (float(i) + 0.5f) / 200.0f;
                    const float s = std::sqrt(1 - z * z);
                    const glm::vec4 p = vp * glm::vec4(centre + radius * glm::vec3(s * std::cos(t), s * std::sin(t), z), 1);
                    ASSERT_GT(p.w, 0);
                    EXPECT_LE(std::abs(p.x / p.w), 1.0f);
                    EXPECT_LE(std::abs(p.y / p.w), 1.0f);
                    EXPECT_LE(std::abs(p.z / p.w), 1.0f); // between the near and far planes
                }
            }
}

TEST(OrbitCamera, ZoomOrbitAndPan) {
    OrbitCamera c;
    c.distance = 100;
    c.zoom(2);
    EXPECT_NEAR(c.distance, 81.0f, 1e-3f);
    c.orbit(0, 1e6f); // pitch stays short of the pole
    EXPECT_LT(c.pitch, 1.5708f);
    c.pitch = 0.3f;
    const glm::vec3 before = c.target, forward = glm::normalize(c.target - c.eye());
    c.pan(40, -25, 1000, 800);
    const glm::vec3 moved = c.target - before;
    EXPECT_GT(glm::length(moved), 0.1f);
    EXPECT_NEAR(glm::dot(moved, forward), 0.0f, 1e-3f); // across the view, not along it
    // Dragging right moves the target left in the view: the scene follows the mouse.
    const glm::mat4 v = c.view();
    EXPECT_LT(glm::dot(moved, glm::vec3(v[0][0], v[1][0], v[2][0])), 0.0f);
}

} // namespace
} // namespace declash::view
