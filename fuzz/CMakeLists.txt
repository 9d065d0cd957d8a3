# libFuzzer harnesses (issue 7) for the three readers of untrusted files:
# the probe reader (OpenImageIO: EXR, HDR, PNG, JPEG), the glTF reader
# (tinygltf + Draco, then the scene builder and the writer) and the SH JSON
# reader. Built only with -DSHBAKE_FUZZ=ON and clang; scripts/fuzz.sh
# configures, builds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SHBAKE_FUZZ=ON needs clang (libFuzzer ships with it): "
                      "configure with -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()

# Coverage instrumentation for libFuzzer and the sanitizers that turn silent
# memory errors and undefined behaviour into crashes it can report.
set(SHBAKE_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)

# The readers' sources, compiled again with those flags into a static
# library: libshbake itself is built without coverage instrumentation, so
# libFuzzer would see nothing of the code it exercises. Only the modules the
# readers need (not the renderer, ray tracer or transfer), which keeps this
# second compile of lib/ short.
set(SHBAKE_FUZZ_LIB_SOURCES error sh rotation matrix colour layout probe window coefficients gltf gltf_write output tinygltf_impl scene)
list(TRANSFORM SHBAKE_FUZZ_LIB_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/lib/src/)
list(TRANSFORM SHBAKE_FUZZ_LIB_SOURCES APPEND .cpp)
add_library(shbake_fuzzlib STATIC ${SHBAKE_FUZZ_LIB_SOURCES})
target_include_directories(shbake_fuzzlib PUBLIC ${PROJECT_SOURCE_DIR}/lib/include PRIVATE /usr/include/stb)
target_compile_definitions(shbake_fuzzlib PRIVATE
  SHBAKE_VERSION="${PROJECT_VERSION}"
  SHBAKE_OCIO_BUILD_CONFIG="${PROJECT_SOURCE_DIR}/share/ocio/config.ocio"
  SHBAKE_OCIO_INSTALL_CONFIG="${CMAKE_INSTALL_FULL_DATADIR}/shbake/ocio/config.ocio")
target_compile_options(shbake_fuzzlib PRIVATE ${SHBAKE_FUZZ_FLAGS} -fopenmp-simd)
set_source_files_properties(${PROJECT_SOURCE_DIR}/lib/src/tinygltf_impl.cpp PROPERTIES COMPILE_OPTIONS "-w")
target_link_libraries(shbake_fuzzlib
  PUBLIC nlohmann_json::nlohmann_json PkgConfig::OpenImageIO
  PRIVATE PkgConfig::OpenColorIO PNG::PNG TBB::tbb draco::draco)

foreach(target probe gltf shjson)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE ${SHBAKE_FUZZ_FLAGS})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${target} PRIVATE shbake_fuzzlib TBB::tbb draco::draco PkgConfig::OpenColorIO)
endforeach()

# Writes the seed corpora (fuzz/corpus/*) from scratch: run by hand when the
# readers learn new input; the seeds are committed.
add_executable(fuzz_make_seeds make_seeds.cpp)
target_compile_options(fuzz_make_seeds PRIVATE ${SHBAKE_FUZZ_FLAGS})
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
target_link_libraries(fuzz_make_seeds PRIVATE shbake_fuzzlib TBB::tbb draco::draco PkgConfig::OpenColorIO)
