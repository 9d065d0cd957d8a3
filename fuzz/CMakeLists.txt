# libFuzzer harnesses (issue 7) for the readers of untrusted files:
# the probe reader (EXR through OpenEXR, Radiance by shbake's reader, PNG
# through libpng, JPEG and the rest through the OpenImageIO plugin), the glTF reader
# (tinygltf + Draco, then the scene builder and the writer) and the SH JSON
# reader; and the OpenVDB density reader (issue 17, fuzz_vdb). Built only
# with -DSHBAKE_FUZZ=ON and clang; scripts/fuzz.sh configures, builds and
# runs them.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SHBAKE_FUZZ=ON needs clang (libFuzzer ships with it): "
                      "configure with -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()

# Coverage instrumentation for libFuzzer on the readers the harnesses
# exercise: where the input decides the branches. The sanitizers are on
# everywhere (SHBAKE_FUZZ implies SHBAKE_SANITIZE), and the same library
# serves the sanitized test suite of that build, so lib/ is compiled once for
# both. The numeric kernels stay uninstrumented: coverage counters and
# comparison hooks in their inner loops made the suite's brute-force bakes
# ~25x slower (irradiance --method exact: 0.44 s normal, 10.9 s).
set(readers core/error probe/layout probe/probe probe/image probe/png_check probe/exr_check probe/exr_io probe/hdr_io probe/colour
  lighting/coefficients core/output mesh/gltf mesh/tinygltf_impl mesh/scene mesh/gltf_write)
list(TRANSFORM readers PREPEND ${PROJECT_SOURCE_DIR}/lib/src/)
list(TRANSFORM readers APPEND .cpp)
set_property(SOURCE ${readers} ${PROJECT_SOURCE_DIR}/lib/src/probe/oiio_plugin.cpp DIRECTORY ${PROJECT_SOURCE_DIR}/lib
             APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)

foreach(target probe gltf shjson vdb)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${target} PRIVATE shbake PkgConfig::OpenImageIO)
endforeach()

# fuzz_vdb reads through libshbake-vdb.so, which the build's suite loads too:
# its one source gains the coverage hooks and nothing is compiled twice
# (the plugin's OpenVDB templates are the expensive part of the build).
set_property(SOURCE ${PROJECT_SOURCE_DIR}/lib/src/transfer/vdb_plugin.cpp DIRECTORY ${PROJECT_SOURCE_DIR}/lib
             APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
add_dependencies(fuzz_vdb shbake-vdb)

# Writes the seed corpora (fuzz/corpus/*) from scratch: run by hand when the
# readers learn new input; the seeds are committed.
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE shbake PkgConfig::OpenImageIO draco::draco meshoptimizer::meshoptimizer)
add_dependencies(fuzz_make_seeds shbake-vdb)
