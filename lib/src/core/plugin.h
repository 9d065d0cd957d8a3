// Private to the library: shbake's plugin libraries, loaded when a command
// first needs them. Each is a module library installed beside libshbake
// (libshbake-NAME.so in the folder libshbake itself was loaded from, as
// dladdr reports it, in the build tree and the installed tree alike), and
// exports one C entry point returning its table of functions.
//  - libshbake-oiio.so: OpenImageIO, for image formats shbake has no reader
//    or writer of its own for (image_source.h);
//  - libshbake-render.so: the OpenGL renderer (render.h), with EGL and GL;
//  - libshbake-vdb.so: OpenVDB density grids (vdb_plugin.h).
#pragma once
#include <string>

namespace shbake::detail {

// The entry point `symbol` of plugin `name` ("oiio", "render"), loaded once
// (dlopen, RTLD_NOW | RTLD_LOCAL) and kept for the life of the process.
// Throws Error(plugin path, dlerror's cause) when it cannot be loaded.
void* pluginEntry(const std::string& name, const char* symbol);

}  // namespace shbake::detail
