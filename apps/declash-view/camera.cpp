// declash-view: orbit camera (see camera.hpp).
#include "camera.hpp"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace declash::view {

void OrbitCamera::frame(glm::vec3 centre, float radius) {
    target = centre;
    distance = std::max(1.0f, radius / std::sin(fov / 2.0f) * 1.15f);
}

void OrbitCamera::orbit(float dx, float dy) {
    yaw -= dx * 0.005f;
    pitch = std::clamp(pitch + dy * 0.005f, -1.55f, 1.55f);
}

void OrbitCamera::pan(float dx, float dy, float viewport_width, float viewport_height) {
    const float h = std::max(1.0f, viewport_height), aspect = std::max(1.0f, viewport_width) / h;
    const float world_per_pixel = 2.0f * distance * std::tan(fov_y(aspect) / 2.0f) / h;
    const glm::mat4 v = view();
    const glm::vec3 right(v[0][0], v[1][0], v[2][0]), up(v[0][1], v[1][1], v[2][1]);
    target += (-dx * right + dy * up) * world_per_pixel;
}

void OrbitCamera::zoom(float steps) {
    distance = std::clamp(distance * std::pow(0.9f, steps), 1.0f, 1e6f);
}

glm::vec3 OrbitCamera::eye() const {
    return target + distance * glm::vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch),
                                         std::cos(pitch) * std::cos(yaw));
}

glm::mat4 OrbitCamera::view() const { return glm::lookAt(eye(), target, glm::vec3(0, 1, 0)); }

float OrbitCamera::fov_y(float aspect) const {
    // In a tall viewport the field of view holds across its width instead.
    return aspect >= 1.0f ? fov : 2.0f * std::atan(std::tan(fov / 2.0f) / aspect);
}

glm::mat4 OrbitCamera::projection(float aspect) const {
    const float near_plane = std::max(0.1f, distance * 0.01f);
    return glm::perspective(fov_y(aspect), aspect, near_plane, distance * 4.0f + 100.0f);
}

} // namespace declash::view
