#include "render/render_gl.h"

#include <cstdlib>
#include <cstring>
#include <mutex>

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include "shbake/core/error.h"

namespace shbake::gl {
namespace {

constexpr const char* kWhere = "OpenGL";

std::string eglErrorName(EGLint e) {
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
        default: {
            char buf[32];
            std::snprintf(buf, sizeof buf, "EGL error 0x%x", unsigned(e));
            return buf;
        }
    }
}

std::string glErrorName(GLenum e) {
    switch (e) {
        case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
        case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
        case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
        case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
        case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
        case GL_STACK_OVERFLOW: return "GL_STACK_OVERFLOW";
        case GL_STACK_UNDERFLOW: return "GL_STACK_UNDERFLOW";
        default: {
            char buf[32];
            std::snprintf(buf, sizeof buf, "GL error 0x%x", unsigned(e));
            return buf;
        }
    }
}

bool hasExtension(const char* list, const char* name) {
    if (!list) return false;
    const std::size_t n = std::strlen(name);
    for (const char* p = list; (p = std::strstr(p, name)); p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
    return false;
}

// Every context of the process shares the one surfaceless EGLDisplay (EGL
// returns the same handle for the same platform). It is initialised once and
// never terminated: eglTerminate would invalidate the other live contexts'
// resources, and unload llvmpipe only for the next Renderer to load it again
// (and the driver's own allocations could then not be attributed by leak
// checkers). The process's exit releases it.
std::mutex displayMutex;
}  // namespace

Context::Context(int threads) {
    std::unique_lock lock(displayMutex);
    // Before the display exists: Mesa reads these when it loads its driver.
    setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);
    setenv("EGL_LOG_LEVEL", "fatal", 0);
    if (threads > 0) setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 1);

    const char* clientExtensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!hasExtension(clientExtensions, "EGL_MESA_platform_surfaceless"))
        throw Error(kWhere, "no EGL surfaceless platform (EGL_MESA_platform_surfaceless); install Mesa's EGL "
                            "(Debian: libegl-mesa0 libgl1-mesa-dri)");
    auto getPlatformDisplay =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!getPlatformDisplay) throw Error(kWhere, "no eglGetPlatformDisplayEXT in the EGL library");
    EGLDisplay display = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display == EGL_NO_DISPLAY) throw Error(kWhere, "no EGL display on the surfaceless platform: " + eglErrorName(eglGetError()));
    EGLint major = 0, minor = 0;
    if (!eglInitialize(display, &major, &minor))
        throw Error(kWhere, "cannot initialise the EGL display (no usable Mesa driver: libgl1-mesa-dri?): " +
                                eglErrorName(eglGetError()));
    display_ = display;
    lock.unlock();
    try {
        if (!hasExtension(eglQueryString(display, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context"))
            throw Error(kWhere, "the EGL display cannot make a context current without a surface");
        if (!eglBindAPI(EGL_OPENGL_API)) throw Error(kWhere, "EGL has no desktop OpenGL: " + eglErrorName(eglGetError()));
        // 4.5 first (direct state access is used throughout), then 4.3 with
        // ARB_direct_state_access checked below.
        EGLContext context = EGL_NO_CONTEXT;
        for (int minorVersion : {5, 3}) {
            const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, minorVersion,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
            context = eglCreateContext(display, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
            if (context != EGL_NO_CONTEXT) break;
        }
        if (context == EGL_NO_CONTEXT)
            throw Error(kWhere, "no OpenGL 4.3 core context: " + eglErrorName(eglGetError()));
        context_ = context;
        if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
            throw Error(kWhere, "cannot make the context current: " + eglErrorName(eglGetError()));
        GLint glMajor = 0, glMinor = 0;
        glGetIntegerv(GL_MAJOR_VERSION, &glMajor);
        glGetIntegerv(GL_MINOR_VERSION, &glMinor);
        if (glMajor * 10 + glMinor < 45) {
            bool dsa = false;
            GLint n = 0;
            glGetIntegerv(GL_NUM_EXTENSIONS, &n);
            for (GLint i = 0; i < n; ++i)
                if (std::strcmp(reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, GLuint(i))),
                                "GL_ARB_direct_state_access") == 0)
                    dsa = true;
            if (!dsa) throw Error(kWhere, "OpenGL " + std::to_string(glMajor) + "." + std::to_string(glMinor) +
                                              " without GL_ARB_direct_state_access");
        }
        check("creating the context");
    } catch (...) {
        eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        if (context_) eglDestroyContext(display, context_);
        throw;
    }
}

Context::~Context() {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
}

std::string Context::renderer() const {
    const auto* name = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    return std::string(name ? name : "?") + ", OpenGL " + (version ? version : "?");
}

void check(const char* what) {
    const GLenum first = glGetError();
    if (first == GL_NO_ERROR) return;
    for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; ++i) {
    }
    throw Error(kWhere, std::string(what) + ": " + glErrorName(first));
}

Program program(const char* name, const std::vector<std::pair<GLenum, std::string>>& stages) {
    auto firstLine = [](std::string log) {
        if (auto nl = log.find('\n'); nl != std::string::npos) log.resize(nl);
        return log;
    };
    const GLuint prog = glCreateProgram();
    std::vector<GLuint> shaders;
    for (const auto& [type, source] : stages) {
        const GLuint s = glCreateShader(type);
        const char* text = source.c_str();
        glShaderSource(s, 1, &text, nullptr);
        glCompileShader(s);
        GLint ok = 0;
        glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
        if (!ok) {
            GLint length = 0;
            glGetShaderiv(s, GL_INFO_LOG_LENGTH, &length);
            std::string log(std::size_t(std::max(length, 1)), '\0');
            glGetShaderInfoLog(s, length, nullptr, log.data());
            glDeleteShader(s);
            for (GLuint t : shaders) glDeleteShader(t);
            glDeleteProgram(prog);
            throw Error(kWhere, std::string("shader ") + name + " does not compile: " + firstLine(log.c_str()));
        }
        glAttachShader(prog, s);
        shaders.push_back(s);
    }
    glLinkProgram(prog);
    for (GLuint s : shaders) glDeleteShader(s);
    GLint ok = 0;
    glGetProgramiv(prog, GL_LINK_STATUS, &ok);
    if (!ok) {
        GLint length = 0;
        glGetProgramiv(prog, GL_INFO_LOG_LENGTH, &length);
        std::string log(std::size_t(std::max(length, 1)), '\0');
        glGetProgramInfoLog(prog, length, nullptr, log.data());
        glDeleteProgram(prog);
        throw Error(kWhere, std::string("shader ") + name + " does not link: " + firstLine(log.c_str()));
    }
    Program out;
    out.id = prog;
    GLint count = 0;
    glGetProgramiv(prog, GL_ACTIVE_UNIFORMS, &count);
    for (GLint u = 0; u < count; ++u) {
        char buf[256];
        GLint size = 0;
        GLenum type = 0;
        glGetActiveUniform(prog, GLuint(u), sizeof buf, nullptr, &size, &type, buf);
        std::string base = buf;
        if (auto bracket = base.find('['); bracket != std::string::npos) base.resize(bracket);
        for (GLint k = 0; k < size; ++k) {
            const std::string element = size > 1 ? base + "[" + std::to_string(k) + "]" : base;
            const GLint location = glGetUniformLocation(prog, element.c_str());
            if (location >= 0 && location < 32) out.active |= 1u << location;
        }
    }
    check(name);
    return out;
}

}  // namespace shbake::gl
