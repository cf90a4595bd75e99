// A headless OpenGL 4.5 core context through EGL, for the command line (no display needed):
// Mesa's surfaceless platform first, then the device platform (EGL_EXT_device_enumeration),
// each tried in turn; the context is made current with no surface (EGL_KHR_surfaceless_context).
// Every failure becomes a GpuUnavailable that says which step failed and the EGL error.
#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <string>
#include <vector>

#include "declash/gpu/gpu_backend.hpp"

namespace declash::gpu {

namespace {

std::string egl_error_name(EGLint e) {
    switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    default: return "EGL error " + std::to_string(e);
    }
}

bool has_extension(const char* list, const char* name) {
    if (!list) return false;
    const std::string all = std::string(" ") + list + " ";
    return all.find(std::string(" ") + name + " ") != std::string::npos;
}

// Initialises `display` and creates a current 4.5 core context on it, or says why not.
bool try_display(EGLDisplay display, EGLContext& context, std::string& why) {
    EGLint major = 0, minor = 0;
    if (display == EGL_NO_DISPLAY) {
        why = "no display (" + egl_error_name(eglGetError()) + ")";
        return false;
    }
    if (!eglInitialize(display, &major, &minor)) {
        why = "eglInitialize failed (" + egl_error_name(eglGetError()) + ")";
        return false;
    }
    const char* extensions = eglQueryString(display, EGL_EXTENSIONS);
    if (!has_extension(extensions, "EGL_KHR_surfaceless_context")) {
        why = "the display lacks EGL_KHR_surfaceless_context";
        eglTerminate(display);
        return false;
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
        why = "eglBindAPI(EGL_OPENGL_API) failed (" + egl_error_name(eglGetError()) + ")";
        eglTerminate(display);
        return false;
    }
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint configs = 0;
    const bool no_config = has_extension(extensions, "EGL_KHR_no_config_context") ||
                           has_extension(extensions, "EGL_MESA_configless_context");
    if (!eglChooseConfig(display, config_attributes, &config, 1, &configs) || configs < 1) {
        if (!no_config) {
            why = "no EGL config renders OpenGL (" + egl_error_name(eglGetError()) + ")";
            eglTerminate(display);
            return false;
        }
        config = nullptr; // EGL_NO_CONFIG_KHR
    }
    const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
    if (context == EGL_NO_CONTEXT) {
        why = "no OpenGL 4.5 core context (" + egl_error_name(eglGetError()) + ")";
        eglTerminate(display);
        return false;
    }
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
        why = "eglMakeCurrent without a surface failed (" + egl_error_name(eglGetError()) + ")";
        eglDestroyContext(display, context);
        eglTerminate(display);
        return false;
    }
    return true;
}

} // namespace

HeadlessContext::HeadlessContext() {
    std::vector<std::string> tried;
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!client || !*client)
        throw GpuUnavailable("EGL: no EGL implementation answered (no client extensions; Debian: "
                             "libegl-mesa0 for Mesa, or the GPU vendor's EGL driver)");
    // eglGetPlatformDisplayEXT: EGL 1.5's eglGetPlatformDisplay cannot be resolved before a
    // display exists.
    if (!has_extension(client, "EGL_EXT_platform_base"))
        throw GpuUnavailable("EGL: EGL_EXT_platform_base is not offered (client extensions: " +
                             std::string(client) + ")");
    EGLContext context = EGL_NO_CONTEXT;
    std::string why;
    if (has_extension(client, "EGL_MESA_platform_surfaceless")) {
        EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
        if (try_display(d, context, why)) {
            display_ = d;
            context_ = context;
        } else {
            tried.push_back("surfaceless: " + why);
        }
    } else {
        tried.push_back("surfaceless: EGL_MESA_platform_surfaceless not offered");
    }
    if (!context_ && has_extension(client, "EGL_EXT_device_enumeration") &&
        has_extension(client, "EGL_EXT_platform_device")) {
        EGLDeviceEXT devices[16];
        EGLint count = 0;
        if (eglQueryDevicesEXT(16, devices, &count)) {
            for (EGLint k = 0; k < count && !context_; ++k) {
                EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[k], nullptr);
                if (try_display(d, context, why)) {
                    display_ = d;
                    context_ = context;
                } else {
                    tried.push_back("device " + std::to_string(k) + ": " + why);
                }
            }
            if (count == 0) tried.push_back("device: no EGL devices");
        } else {
            tried.push_back("device: eglQueryDevicesEXT failed (" + egl_error_name(eglGetError()) + ")");
        }
    }
    if (!context_) {
        std::string all;
        for (const std::string& t : tried) all += (all.empty() ? "" : "; ") + t;
        throw GpuUnavailable("EGL: " + all);
    }
    try {
        require_compute_context();
    } catch (...) {
        eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        eglDestroyContext(display_, context_);
        eglTerminate(display_);
        throw;
    }
}

HeadlessContext::~HeadlessContext() {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    eglTerminate(display_);
}

std::string HeadlessContext::renderer() const { return current_renderer(); }

std::string current_renderer() {
    const GLubyte* r = glGetString(GL_RENDERER);
    return r ? reinterpret_cast<const char*>(r) : "unknown renderer";
}

void require_compute_context() {
    const int version = epoxy_gl_version();
    if (version < 45)
        throw GpuUnavailable("the OpenGL context is version " + std::to_string(version / 10) + "." +
                             std::to_string(version % 10) + " (" + current_renderer() +
                             "), 4.5 with compute shaders is needed");
    GLint groups = 0;
    glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &groups);
    GLint blocks = 0, bindings = 0;
    glGetIntegerv(GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS, &blocks);
    glGetIntegerv(GL_MAX_SHADER_STORAGE_BUFFER_BINDINGS, &bindings);
    if (groups < 65535 || blocks < 8 || bindings < 22)
        throw GpuUnavailable("the OpenGL device (" + current_renderer() + ") offers too few compute " +
                             "workgroups (" + std::to_string(groups) + "), storage blocks (" +
                             std::to_string(blocks) + ") or storage bindings (" +
                             std::to_string(bindings) + "; 65535, 8 and 22 are needed)");
}

} // namespace declash::gpu
