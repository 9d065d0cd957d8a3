// Private to the library: the EGL context and the small OpenGL helpers the
// renderer (render_impl.h) is written with. OpenGL 4.5 core functions come from
// GLVND's libOpenGL, which exports every core entry point, so no loader.
#pragma once
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <string>
#include <vector>

namespace shbake::gl {

// An OpenGL 4.3+ core context on Mesa's surfaceless EGL platform, current on
// the calling thread while the object lives.
//
// Mesa picks its driver when the display is initialised, so before that the
// constructor sets, unless the user set them already: LIBGL_ALWAYS_SOFTWARE=1
// (llvmpipe even where a GPU exists: golden images need one rasteriser),
// EGL_LOG_LEVEL=fatal (Mesa's own warnings would break the one-line errors),
// and LP_NUM_THREADS=threads when threads > 0 (llvmpipe's rasteriser threads;
// the first context of the process decides: the display, and so the driver,
// then stays initialised until the process exits).
class Context {
public:
    explicit Context(int threads);
    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;
    std::string renderer() const;  // "GL_RENDERER, OpenGL GL_VERSION"

private:
    void* display_ = nullptr;
    void* context_ = nullptr;
};

// Throws Error("OpenGL", "<what>: GL_INVALID_...") if glGetError reports one
// (and drains the error queue).
void check(const char* what);

// A linked program and which uniform locations (explicit, < 32) are active
// in it: setting an inactive one is GL_INVALID_OPERATION.
struct Program {
    GLuint id = 0;
    unsigned active = 0;  // bit k: location k is an active uniform
    bool has(int location) const { return location >= 0 && location < 32 && (active >> location & 1u); }
};

// Compiles and links; a compile or link error throws with the first line of
// the driver's log.
Program program(const char* name, const std::vector<std::pair<GLenum, std::string>>& stages);

}  // namespace shbake::gl
