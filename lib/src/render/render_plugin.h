// Private to the library: the interface of libshbake-render.so (plugin.h),
// the renderer of render.h with EGL and OpenGL, which only `evaluate` needs.
//
// libshbake defines every entry point of render.h as a forwarder to this
// table (load_render.cpp), so a program calls render.h as it always did and
// loads EGL, GL and llvmpipe the first time it does. The plugin holds the
// renderer's own code (lib/src/render/*.cpp) and exports only
// shbake_render_plugin (render_plugin.map): its definitions of the render.h
// names stay local to it and never meet the forwarders. A new entry point
// in render.h needs a member here, a line in render_plugin.cpp and a
// forwarder in load_render.cpp.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "shbake/render/render.h"

namespace shbake::detail {

struct RenderPlugin {
    std::vector<PrimitiveTransfer> (*gltfTransfer)(const GltfDocument&, const Scene&);
    std::vector<Camera> (*gltfCameras)(const GltfDocument&);
    Camera (*frameBounds)(const Float3&, const Float3&, double, double, double, double, double);
    Camera (*orbitCamera)(const Camera&, const Float3&, double);
    Mat4 (*projectionMatrix)(const Camera&, double);
    Background (*shBackground)(const SHCoefficients&, int, int);
    Background (*probeBackground)(ProbeReader&, int);
    void (*unpremultiply)(Image&);
    // A Renderer of the plugin, as an opaque pointer.
    void* (*create)(const RenderScene&, const RenderSettings&);
    void (*destroy)(void*);
    std::string (*rendererName)(const void*);
    const std::vector<int>& (*supportedSamples)(const void*);
    Shading (*primitiveShading)(const void*, std::size_t);
    void (*setLighting)(void*, const SHCoefficients&);
    void (*setBackground)(void*, const Background&);
    Image (*render)(void*, const Camera&, const Mat3&, Pipeline, FrameTiming*);
    void (*draw)(void*, const Camera&, const Mat3&, Pipeline, FrameTiming*);
    void (*setVertexRadiance)(void*, std::vector<float>);
};

}  // namespace shbake::detail

extern "C" const shbake::detail::RenderPlugin* shbake_render_plugin();
