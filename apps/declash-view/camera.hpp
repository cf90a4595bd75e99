// declash-view: the orbit camera (orbit about a target, pan the target, zoom the distance).
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace declash::view {

struct OrbitCamera {
    glm::vec3 target{0.0f};   // Å, the point orbited
    float distance = 100.0f;  // Å from the target to the eye
    float yaw = 0.6f;         // rad about +y
    float pitch = 0.35f;      // rad above the xz plane, within (-pi/2, pi/2)
    float fov = 0.8f;         // rad, field of view across the narrower side of the viewport

    // Looks at a sphere of radius `radius` about `centre` so that all of it is in view.
    void frame(glm::vec3 centre, float radius);
    void orbit(float dx_pixels, float dy_pixels);            // drag: 0.005 rad per pixel
    // Drag by pixels in a viewport of that size: the point under the mouse follows it.
    void pan(float dx_pixels, float dy_pixels, float viewport_width, float viewport_height);
    void zoom(float wheel_steps);                            // 10% closer per step

    glm::vec3 eye() const;
    glm::mat4 view() const;
    glm::mat4 projection(float aspect) const; // aspect = width / height; near/far from the distance
    float fov_y(float aspect) const;          // rad, vertical field of view at that aspect
};

} // namespace declash::view
