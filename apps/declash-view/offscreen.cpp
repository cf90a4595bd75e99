// declash-view: offscreen render target and pixel read-back (see offscreen.hpp).
#include "offscreen.hpp"

#include <cstring>
#include <stdexcept>

namespace declash::view {

OffscreenTarget::OffscreenTarget(int width, int height) {
    glCreateFramebuffers(1, &fbo_);
    glCreateRenderbuffers(1, &colour_);
    glCreateRenderbuffers(1, &depth_);
    glNamedRenderbufferStorage(colour_, GL_RGBA8, width, height);
    glNamedRenderbufferStorage(depth_, GL_DEPTH_COMPONENT24, width, height);
    glNamedFramebufferRenderbuffer(fbo_, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_);
    glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
    if (glCheckNamedFramebufferStatus(fbo_, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw std::runtime_error("cannot create an offscreen framebuffer");
}

OffscreenTarget::~OffscreenTarget() {
    glDeleteFramebuffers(1, &fbo_);
    glDeleteRenderbuffers(1, &colour_);
    glDeleteRenderbuffers(1, &depth_);
}

std::vector<uint8_t> read_rgb(GLuint framebuffer, GLenum buffer, int width, int height) {
    const size_t row = size_t(width) * 3;
    std::vector<uint8_t> bottom_up(row * size_t(height)), image(bottom_up.size());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer);
    glReadBuffer(buffer);
    glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, bottom_up.data());
    for (int y = 0; y < height; ++y)
        std::memcpy(&image[size_t(y) * row], &bottom_up[size_t(height - 1 - y) * row], row);
    return image;
}

} // namespace declash::view
