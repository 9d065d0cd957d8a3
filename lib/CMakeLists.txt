add_library(shbake SHARED
  src/error.cpp
  src/sh.cpp
  src/rotation.cpp
  src/colour.cpp
  src/layout.cpp
  src/probe.cpp
  src/png_check.cpp
  src/exr_check.cpp
  src/projection.cpp
  src/coefficients.cpp
  src/matrix.cpp
  src/gltf.cpp
  src/tinygltf_impl.cpp
  src/output.cpp
  src/window.cpp
  src/image.cpp
  src/irradiance.cpp
  src/presets.cpp
  src/report.cpp
  src/scene.cpp
  src/sampling.cpp
  src/raytrace.cpp
  src/transfer.cpp
  src/gltf_write.cpp
  src/render.cpp
  src/render_background.cpp
  src/render_camera.cpp
  src/render_gl.cpp
  src/render_gltf.cpp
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
set_source_files_properties(src/render.cpp src/render_background.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
# tinygltf is compiled here (not Debian's libtinygltf) so that Draco is enabled.
set_source_files_properties(src/tinygltf_impl.cpp PROPERTIES COMPILE_OPTIONS "-w")
target_include_directories(shbake PRIVATE /usr/include/stb)
target_link_libraries(shbake
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::OpenImageIO PkgConfig::OpenColorIO PNG::PNG TBB::tbb draco::draco embree
  OpenGL::OpenGL OpenGL::EGL)
set_target_properties(shbake PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  OUTPUT_NAME shbake)

install(TARGETS shbake EXPORT shbakeTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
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
