add_library(shbake SHARED
  src/core/error.cpp
  src/core/sh.cpp
  src/core/math.cpp
  src/core/rotation.cpp
  src/probe/colour.cpp
  src/probe/depfile.cpp
  src/probe/layout.cpp
  src/probe/probe.cpp
  src/probe/png_check.cpp
  src/probe/exr_check.cpp
  src/probe/exr_io.cpp
  src/probe/hdr_io.cpp
  src/core/plugin.cpp
  src/lighting/projection.cpp
  src/lighting/coefficients.cpp
  src/lighting/matrix.cpp
  src/mesh/gltf.cpp
  src/mesh/tinygltf_impl.cpp
  src/core/output.cpp
  src/lighting/window.cpp
  src/probe/image.cpp
  src/lighting/irradiance.cpp
  src/lighting/presets.cpp
  src/lighting/sun.cpp
  src/lighting/basis.cpp
  src/lighting/prefilter.cpp
  src/core/format.cpp
  src/quality/quality.cpp
  src/quality/glossy_quality.cpp
  src/mesh/volume_format.cpp
  src/transfer/volume.cpp
  src/quality/report.cpp
  src/quality/report_goals.cpp
  src/quality/report_texel.cpp
  src/quality/svg.cpp
  src/mesh/scene.cpp
  src/mesh/tangent_frame.cpp
  src/core/sampling.cpp
  src/transfer/raytrace.cpp
  src/transfer/transfer.cpp
  src/transfer/texel.cpp
  src/transfer/texel_glossy.cpp
  src/mesh/texel_format.cpp
  src/transfer/brdf.cpp
  src/transfer/brdf_table.cpp
  src/transfer/merl.cpp
  src/transfer/glossy_transfer.cpp
  src/mesh/gltf_write.cpp
  src/mesh/gltf_lights.cpp
  src/mesh/transfer_format.cpp
  src/render/load_render.cpp
  src/render/medium.cpp
  src/render/grid_light.cpp
)
add_library(shbake::shbake ALIAS shbake)
target_include_directories(shbake PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(shbake PRIVATE
  SHBAKE_VERSION="${PROJECT_VERSION}"
  SHBAKE_OCIO_BUILD_CONFIG="${PROJECT_SOURCE_DIR}/share/ocio/config.ocio"
  SHBAKE_OCIO_INSTALL_CONFIG="${CMAKE_INSTALL_FULL_DATADIR}/shbake/ocio/config.ocio")
# `#pragma omp simd` marks the reductions that may be vectorised (no -ffast-math).
target_compile_options(shbake PRIVATE -fopenmp-simd)
# The renderer's per-pixel loops call sqrt and select between computed
# values; without errno to set and with floating-point exception flags never
# read, GCC can vectorise them. No result changes (IEEE arithmetic either way).
set_source_files_properties(src/render/render.cpp src/render/render_background.cpp src/render/render_radiance.cpp
  src/render/render_resolve.cpp src/render/render_pipelines.cpp src/render/render_upload.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
# tinygltf's implementation is compiled here (tinygltf_impl.cpp), its warnings off.
set_source_files_properties(src/mesh/tinygltf_impl.cpp PROPERTIES COMPILE_OPTIONS "-w")
# Private headers by stage: #include "core/format.h".
target_include_directories(shbake PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src /usr/include/stb)
# What every command may need is linked; OpenImageIO and EGL/OpenGL are not
# (plugins below). Nothing here may link them: `ldd libshbake.so` is checked
# by the startup test (tests/CMakeLists.txt).
target_link_libraries(shbake
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE OpenEXR::OpenEXR PkgConfig::OpenColorIO PNG::PNG TBB::tbb draco::draco meshoptimizer::meshoptimizer embree ${CMAKE_DL_LIBS})
set_target_properties(shbake PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  OUTPUT_NAME shbake)

# Plugins (src/core/plugin.h), loaded by libshbake from its own folder when a
# command first needs them. Debian's OpenImageIO alone pulls in ~260
# libraries (0.3 s and 100 MB at every start when linked).
#  - libshbake-oiio.so: OpenImageIO, for image formats without a reader or
#    writer of shbake's own (src/probe/image_source.h);
add_library(shbake-oiio MODULE src/probe/oiio_plugin.cpp)
target_link_libraries(shbake-oiio PRIVATE shbake PkgConfig::OpenImageIO)
#  - libshbake-render.so: the renderer (every src/render/render*.cpp) with EGL and
#    OpenGL, for `evaluate`; libshbake's forwarders (src/render/load_render.cpp)
#    load it. It exports its entry point only (src/render/render_plugin.map).
file(GLOB shbake_render_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/render/render*.cpp)
add_library(shbake-render MODULE ${shbake_render_sources})
target_link_libraries(shbake-render PRIVATE shbake TBB::tbb OpenGL::OpenGL OpenGL::EGL)
target_compile_options(shbake-render PRIVATE -fopenmp-simd)
target_link_options(shbake-render PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/src/render/render_plugin.map)
set_property(TARGET shbake-render APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/render/render_plugin.map)
#  - libshbake-vdb.so: OpenVDB (with Blosc and Boost's iostreams), for
#    `shbake volume --density FILE.vdb` (src/transfer/vdb_plugin.h); volume.cpp loads it.
list(APPEND CMAKE_MODULE_PATH /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB)
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
add_library(shbake-vdb MODULE src/transfer/vdb_plugin.cpp)
target_link_libraries(shbake-vdb PRIVATE shbake OpenVDB::openvdb)
if(SHBAKE_SANITIZE)
  # OpenVDB's headers (the tree's accessor registry, a TBB concurrent_hash_map)
  # downcast a sentinel iterator, which UBSan's alignment check reports inside
  # them; this file is a thin wrapper over OpenVDB, so UBSan is off for it
  # (ASan stays on).
  target_compile_options(shbake-vdb PRIVATE -fno-sanitize=undefined)
endif()
foreach(plugin shbake-oiio shbake-render shbake-vdb)
  target_include_directories(${plugin} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  # Every symbol resolved when it is linked (not when it is loaded). Not
  # under the sanitizers: clang leaves their runtime's symbols to the
  # executable, so a shared object has them undefined.
  if(NOT SHBAKE_SANITIZE)
    target_link_options(${plugin} PRIVATE -Wl,--no-undefined)
  endif()
endforeach()

install(TARGETS shbake EXPORT shbakeTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS shbake-oiio shbake-render shbake-vdb LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/shbake DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

include(CMakePackageConfigHelpers)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/shbakeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/shbakeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shbake)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/shbakeConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(EXPORT shbakeTargets NAMESPACE shbake:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shbake)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/shbakeConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/shbakeConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shbake)
