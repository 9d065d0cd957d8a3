// The one translation unit that compiles tinygltf's implementation.
//
// - KHR_draco_mesh_compression is not decoded here: gltf.cpp decodes each
//   stream once (with Debian's libdraco) to check it, and fills the Model's
//   accessors from that decode as tinygltf's TINYGLTF_ENABLE_DRACO would.
// - JSON goes through nlohmann::json, tinygltf's default.
// - No stb: images are kept as URIs or undecoded bytes and decoded later with
//   OpenImageIO, so tinygltf never decodes or writes pixels itself.
// - No default filesystem callbacks: tinygltf reads files only through the
//   callbacks gltf.cpp installs, which enforce the URI policy (SPEC §4).
// NO_STB_IMAGE, NO_STB_IMAGE_WRITE and NO_FS change the TinyGLTF class; they
// are defined once, in tinygltf.h, which every file includes instead of
// tiny_gltf.h. The two below only affect the implementation.
// shbake writes glTF itself (gltf_write.cpp) from the file's own JSON, so
// tinygltf's writer is compiled but unused.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_EXTERNAL_IMAGE
// tinygltf 2.7's writers use std::ofstream but include <fstream> only without
// TINYGLTF_NO_FS.
#include <fstream>

#include "mesh/tinygltf.h"
