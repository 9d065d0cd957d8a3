cmake_minimum_required(VERSION 3.25)
project(shbake VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the numbers are the product, and benchmarks need -O2.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(SHBAKE_BUILD_TESTS "Build the test suite" ON)
option(SHBAKE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)
# The installed binary finds the installed library wherever the prefix is.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

# Strict IEEE arithmetic: no -ffast-math anywhere (results must be reproducible).
add_compile_options(-Wall -Wextra -Wpedantic -fno-fast-math)
# GCC 12 reports false positives inside libstdc++ and nlohmann-json templates.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-restrict -Wno-maybe-uninitialized)
endif()
# libFuzzer harnesses for the probe, glTF and SH JSON readers (clang only;
# scripts/fuzz.sh builds and runs them). They run under the sanitizers, and
# so does everything else in such a build.
option(SHBAKE_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang; implies SHBAKE_SANITIZE)" OFF)
if(SHBAKE_FUZZ)
  set(SHBAKE_SANITIZE ON)
endif()
if(SHBAKE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# pkg-config for these two: Debian's OpenColorIO puts its CMake config outside
# CMake's search path, and OpenImageIO's exports /usr/include/opencv4, which
# it does not depend on.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OpenColorIO REQUIRED IMPORTED_TARGET OpenColorIO)
pkg_check_modules(OpenImageIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(TBB CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(embree 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)

add_subdirectory(lib)
add_subdirectory(tools)

if(SHBAKE_FUZZ)
  add_subdirectory(fuzz)
endif()

install(DIRECTORY man/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 FILES_MATCHING PATTERN "*.1")
install(FILES share/ocio/config.ocio DESTINATION ${CMAKE_INSTALL_DATADIR}/shbake/ocio)

if(SHBAKE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

option(SHBAKE_BUILD_BENCH "Build the benchmarks" ON)
if(SHBAKE_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Programs linking libshbake load its plugins (lib/src/core/plugin.h) at run
# time: building one builds them (they link libshbake, so libshbake itself
# cannot depend on them).
foreach(target shbake_commands shbake_test_util bench_project bench_prt fuzz_probe fuzz_gltf fuzz_shjson fuzz_make_seeds)
  if(TARGET ${target})
    add_dependencies(${target} shbake-oiio shbake-render shbake-vdb)
  endif()
endforeach()
