// declash-view: an offscreen colour + depth render target (headless mode, render tests) and
// reading back what was drawn.
#pragma once

#include <cstdint>
#include <vector>

#include <epoxy/gl.h>

namespace declash::view {

class OffscreenTarget {
public:
    OffscreenTarget(int width, int height); // throws std::runtime_error if incomplete
    ~OffscreenTarget();
    OffscreenTarget(const OffscreenTarget&) = delete;
    OffscreenTarget& operator=(const OffscreenTarget&) = delete;
    GLuint framebuffer() const { return fbo_; }

private:
    GLuint fbo_ = 0, colour_ = 0, depth_ = 0;
};

// RGB bytes of the bound read framebuffer's colour buffer `buffer` (GL_BACK, GL_COLOR_ATTACHMENT0),
// rows top to bottom (image order, not OpenGL's bottom-up order).
std::vector<uint8_t> read_rgb(GLuint framebuffer, GLenum buffer, int width, int height);

} // namespace declash::view
