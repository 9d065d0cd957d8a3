# libFuzzer harnesses (issue 7) for the three readers of untrusted files:
# the probe reader (OpenImageIO: EXR, HDR, PNG, JPEG), the glTF reader
# (tinygltf + Draco, then the scene builder and the writer) and the SH JSON
# reader. Built only with -DSHBAKE_FUZZ=ON and clang; scripts/fuzz.sh
# configures, builds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SHBAKE_FUZZ=ON needs clang (libFuzzer ships with it): "
                      "configure with -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()

# Coverage instrumentation for libFuzzer on the library the harnesses
# exercise (the sanitizers are on everywhere: SHBAKE_FUZZ implies
# SHBAKE_SANITIZE). The same instrumented library serves the sanitized test
# suite of that build, so lib/ is compiled once for both.
target_compile_options(shbake PRIVATE -fsanitize=fuzzer-no-link)

foreach(target probe gltf shjson)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${target} PRIVATE shbake PkgConfig::OpenImageIO)
endforeach()

# Writes the seed corpora (fuzz/corpus/*) from scratch: run by hand when the
# readers learn new input; the seeds are committed.
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE shbake PkgConfig::OpenImageIO draco::draco)
