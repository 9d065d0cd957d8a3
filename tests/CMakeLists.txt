find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# Test code at -O1: what is measured for speed is the library and the CLI,
# built as configured. -O1 compiles the tests ~2.5x faster than -O3
# (cli_test.cpp: 45 s -> 18 s here) and keeps their brute-force references
# quick. The flag comes after CMAKE_CXX_FLAGS_<CONFIG>, so it wins.
add_compile_options(-O1)

# What every test shares (temporary folders, sample paths, image reading,
# running the CLI: process.h), compiled once.
add_library(shbake_test_util STATIC test_util.cpp process.cpp)
target_link_libraries(shbake_test_util PUBLIC shbake PkgConfig::OpenImageIO GTest::gtest)
target_compile_definitions(shbake_test_util PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_LAUNCHER="$<TARGET_FILE:shbake_launcher>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
# The fork server that runs the CLI's commands for the tests (process.h).
add_executable(shbake_launcher launcher.cpp)
target_link_libraries(shbake_launcher PRIVATE shbake_commands)
add_dependencies(shbake_test_util shbake-cli shbake_launcher)

# Unit tests mirror lib modules (tests/<module>_test.cpp); CLI tests drive the
# installed-layout binary through tests/cli_test.cpp.
set(SHBAKE_UNIT_TESTS math transfer_format sh rotation layout probe colour image projection window irradiance coefficients matrix gltf output presets render scene sampling raytrace transfer brdf glossy_transfer glossy_quality report hardcases meshopt sun basis brdf_table glossy_material render_lights volume volume_medium texel prefilter gltf_lights tangent_frame)
foreach(t ${SHBAKE_UNIT_TESTS})
  add_executable(${t}_test ${t}_test.cpp)
  target_link_libraries(${t}_test PRIVATE shbake_test_util TBB::tbb GTest::gtest_main)
  target_compile_definitions(${t}_test PRIVATE
    SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
    SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  # One ctest test per test program (not per case), here and below: each case
  # as its own process would pay the ~0.2 s library load (process.h) hundreds
  # of times; --output-on-failure still names every failing case.
  add_test(NAME ${t} COMMAND ${t}_test)
  set_tests_properties(${t} PROPERTIES TIMEOUT 600)
endforeach()
# basis_test compiles the C header each basis writes, with this C compiler.
target_compile_definitions(basis_test PRIVATE SHBAKE_C_COMPILER="${CMAKE_C_COMPILER}")
# meshopt_test compresses its inputs with libmeshoptimizer's encoders.
target_link_libraries(meshopt_test PRIVATE meshoptimizer::meshoptimizer)
# image_test also checks the library's private readers and writers directly.
target_include_directories(image_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
# render_test builds glossy transfer the renderer reads (lib/src/render/render_glossy.h,
# compiled in: the render plugin exports its entry point only).
target_include_directories(render_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
target_sources(render_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/render/render_glossy.cpp
  ${PROJECT_SOURCE_DIR}/lib/src/render/render_material.cpp)
# glossy_material_test reads textured glossy materials as the renderer does
# (render_glossy.h, render_material.h; compiled in, as for render_test).
target_include_directories(glossy_material_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
target_sources(glossy_material_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/render/render_glossy.cpp
  ${PROJECT_SOURCE_DIR}/lib/src/render/render_material.cpp)
# texel_test decodes the texel PNGs with the library's private reader.
target_include_directories(texel_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
# The longest first when ctest has no timings of its own (a clean clone), so
# that -j 2 does not end on one of them alone. Seconds under the sanitizers.
set_tests_properties(report PROPERTIES COST 200)
set_tests_properties(hardcases projection transfer PROPERTIES COST 60)

add_executable(cli_test cli_test.cpp)
target_link_libraries(cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_MAN="${PROJECT_SOURCE_DIR}/man"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(cli_test shbake-cli)
add_test(NAME cli COMMAND cli_test)
set_tests_properties(cli PROPERTIES TIMEOUT 600)

# mandoc -Tlint must be clean on every page.
file(GLOB SHBAKE_MAN_PAGES ${PROJECT_SOURCE_DIR}/man/*.1)
foreach(page ${SHBAKE_MAN_PAGES})
  get_filename_component(name ${page} NAME)
  add_test(NAME mandoc_lint.${name} COMMAND mandoc -Tlint -W warning ${page})
endforeach()

# find_package(shbake) works from a consumer project against an install tree.
# The consumer is built with this build's compiler, and its sanitizers when
# there are any (the installed library needs their runtime).
set(SHBAKE_CONSUMER_FLAGS "")
if(SHBAKE_SANITIZE)
  set(SHBAKE_CONSUMER_FLAGS "-fsanitize=address,undefined")
endif()
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DBUILD=${PROJECT_BINARY_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer -DCXX=${CMAKE_CXX_COMPILER} "-DFLAGS=${SHBAKE_CONSUMER_FLAGS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)

# What the binary loads at start-up: no OpenImageIO, no EGL/OpenGL (they are
# plugins, lib/src/core/plugin.h).
add_test(NAME startup_links
  COMMAND ${CMAKE_COMMAND} -DBIN=$<TARGET_FILE:shbake-cli>
          "-DPLUGINS=$<TARGET_FILE:shbake-oiio>;$<TARGET_FILE:shbake-render>;$<TARGET_FILE:shbake-vdb>"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/startup_check.cmake)

# shbake prt end to end; every glTF it writes goes through the Khronos
# validator (node + npm gltf-validator, tests/validate.mjs).
add_executable(prt_cli_test prt_cli_test.cpp)
target_link_libraries(prt_cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(prt_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_MAN="${PROJECT_SOURCE_DIR}/man"
  SHBAKE_VALIDATE="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(prt_cli_test shbake-cli)
add_test(NAME prt_cli COMMAND prt_cli_test)
set_tests_properties(prt_cli PROPERTIES TIMEOUT 600)

# prt --brdf material with KHR_materials_ior/KHR_materials_specular, and
# evaluate of it, end to end (issue 15 item 2).
add_executable(material_cli_test material_cli_test.cpp)
target_link_libraries(material_cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(material_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(material_cli_test shbake-cli)
add_test(NAME material_cli COMMAND material_cli_test)

# prt --per-texel and evaluate of its output end to end (issue 16); its
# glTFs go through the Khronos validator too.
add_executable(texel_cli_test texel_cli_test.cpp)
target_link_libraries(texel_cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(texel_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_VALIDATE="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(texel_cli_test shbake-cli shbake-render)
add_test(NAME texel_cli COMMAND texel_cli_test)
set_tests_properties(texel_cli PROPERTIES TIMEOUT 600)

# prt --per-texel --brdf (glossy matrices per texel) and evaluate of it,
# against the per-vertex glossy bake at the texel centres (issue 16).
add_executable(texel_glossy_test texel_glossy_test.cpp)
target_link_libraries(texel_glossy_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(texel_glossy_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_VALIDATE="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(texel_glossy_test shbake-cli shbake-render)
add_test(NAME texel_glossy COMMAND texel_glossy_test)
set_tests_properties(texel_glossy PROPERTIES TIMEOUT 600)

# A bake in a web pipeline (issue 18): stale metadata (pipeline_stale), and
# the real optimisers from npm, which scripts/install-deps.sh installs into
# tests/npm/node_modules (pipeline_optimisers and pipeline_engines, the only
# tests that need them).
add_executable(pipeline_test pipeline_test.cpp)
target_link_libraries(pipeline_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(pipeline_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_VALIDATE="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
  SHBAKE_NPM="${CMAKE_CURRENT_SOURCE_DIR}/npm"
  SHBAKE_THREEJS_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/threejs_preset.mjs"
  SHBAKE_OCIO_CONFIG="${PROJECT_SOURCE_DIR}/share/ocio/config.ocio"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(pipeline_test shbake-cli)
add_test(NAME pipeline_stale COMMAND pipeline_test --gtest_filter=Stale.*)
add_test(NAME pipeline_optimisers COMMAND pipeline_test --gtest_filter=Optimisers.*)
add_test(NAME pipeline_engines COMMAND pipeline_test --gtest_filter=Engines.*)
add_test(NAME pipeline_depfile COMMAND pipeline_test --gtest_filter=Depfile.*)
add_test(NAME pipeline_compact COMMAND pipeline_test --gtest_filter=Compact.*)
add_test(NAME pipeline_glossy COMMAND pipeline_test --gtest_filter=GlossyOptimisers.*)
set_tests_properties(pipeline_stale pipeline_optimisers pipeline_engines pipeline_depfile pipeline_compact pipeline_glossy PROPERTIES TIMEOUT 600)

# The three.js web client (samples/web) in headless Chromium against shbake
# evaluate (issue 18), with its negative control; skipped (exit 77) when
# Chromium or tests/npm/node_modules is absent (scripts/install-deps.sh).
add_test(NAME web_client COMMAND /usr/bin/env node ${CMAKE_CURRENT_SOURCE_DIR}/web/web_client.mjs
  --shbake $<TARGET_FILE:shbake-cli> --samples ${PROJECT_SOURCE_DIR}/samples --npm ${CMAKE_CURRENT_SOURCE_DIR}/npm
  --web ${PROJECT_SOURCE_DIR}/samples/web --tmp ${CMAKE_CURRENT_BINARY_DIR}/tmp)
set_tests_properties(web_client PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
# prt --ibl / --sun: EXT_lights_image_based read by Babylon.js's loader,
# KHR_lights_punctual by glTF-Transform (both from tests/npm).
add_executable(gltf_lights_cli_test gltf_lights_cli_test.cpp)
target_link_libraries(gltf_lights_cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(gltf_lights_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_VALIDATE="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
  SHBAKE_NPM="${CMAKE_CURRENT_SOURCE_DIR}/npm"
  SHBAKE_BABYLON_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/babylon_ibl.mjs"
  SHBAKE_PUNCTUAL_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/punctual_lights.mjs"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(gltf_lights_cli_test shbake-cli)
add_test(NAME gltf_lights_cli COMMAND gltf_lights_cli_test)
set_tests_properties(gltf_lights_cli PROPERTIES TIMEOUT 600)

# --sun end to end (issue 19): project, matrix, irradiance, report.
add_executable(sun_cli_test sun_cli_test.cpp)
target_link_libraries(sun_cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(sun_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(sun_cli_test shbake-cli)
add_test(NAME sun_cli COMMAND sun_cli_test)

# shbake volume end to end (tests/volume_cli_test.cpp).
add_executable(volume_cli_test volume_cli_test.cpp)
target_link_libraries(volume_cli_test PRIVATE shbake_test_util GTest::gtest_main)
target_compile_definitions(volume_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(volume_cli_test shbake-cli)
add_test(NAME volume_cli COMMAND volume_cli_test)
set_tests_properties(sun_cli PROPERTIES TIMEOUT 600)

# shbake evaluate end to end: golden images of tests/golden (regenerated by
# `cmake --build BUILD --target golden`), determinism, errors.
add_executable(evaluate_cli_test evaluate_cli_test.cpp)
target_link_libraries(evaluate_cli_test PRIVATE shbake_test_util GTest::gtest_main)
# The shadowed bake of the sample mesh the golden cases use ("prt:" line of
# cases.txt), made once per ctest run by a fixture.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/golden/cases.txt SHBAKE_GOLDEN_PRT REGEX "^prt: ")
string(REPLACE "prt: " "" SHBAKE_GOLDEN_PRT "${SHBAKE_GOLDEN_PRT}")
separate_arguments(SHBAKE_GOLDEN_PRT)
set(SHBAKE_EVALUATE_BAKE ${CMAKE_CURRENT_BINARY_DIR}/evaluate-bake/suzanne_shadowed.glb)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/evaluate-bake)
add_test(NAME evaluate_bake COMMAND shbake-cli -q prt ${PROJECT_SOURCE_DIR}/samples/suzanne-draco.glb ${SHBAKE_GOLDEN_PRT}
  -o ${SHBAKE_EVALUATE_BAKE})
set_tests_properties(evaluate_bake PROPERTIES FIXTURES_SETUP evaluate_bake)
target_compile_definitions(evaluate_cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_GOLDEN="${CMAKE_CURRENT_SOURCE_DIR}/golden"
  SHBAKE_EVALUATE_BAKE="${SHBAKE_EVALUATE_BAKE}"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(evaluate_cli_test shbake-cli)
add_test(NAME evaluate_cli COMMAND evaluate_cli_test)
set_tests_properties(evaluate_cli PROPERTIES TIMEOUT 600 FIXTURES_REQUIRED evaluate_bake)
add_custom_target(golden COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/golden/regenerate.sh $<TARGET_FILE:shbake-cli>
  DEPENDS shbake-cli USES_TERMINAL)

# Reliability (issue 7): the bad-input corpus walked through every command,
# SIGKILL during bakes, and bit-identical outputs across --threads. tests/bad/
# holds the corpus generator; make_bad_corpus writes the corpus once per
# ctest run (a fixture).
add_library(shbake_reliability STATIC bad/corpus.cpp)
target_link_libraries(shbake_reliability PUBLIC shbake_test_util meshoptimizer::meshoptimizer)
add_executable(make_bad_corpus bad/make_bad_corpus.cpp)
target_link_libraries(make_bad_corpus PRIVATE shbake_reliability)
set(SHBAKE_BAD_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/bad-corpus/corpus)
add_test(NAME bad_corpus_generate COMMAND make_bad_corpus ${SHBAKE_BAD_CORPUS} ${PROJECT_SOURCE_DIR}/samples)
set_tests_properties(bad_corpus_generate PROPERTIES FIXTURES_SETUP bad_corpus LABELS reliability)
foreach(t corpus kill determinism)
  add_executable(${t}_test ${t}_test.cpp)
  target_link_libraries(${t}_test PRIVATE shbake_reliability GTest::gtest_main)
  target_compile_definitions(${t}_test PRIVATE
    SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
    SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
    SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
    SHBAKE_BAD_CORPUS="${SHBAKE_BAD_CORPUS}")
  add_dependencies(${t}_test shbake-cli)
endforeach()
# corpus_test runs its ~600 shbake children in parallel itself.
add_test(NAME corpus COMMAND corpus_test)
set_tests_properties(corpus PROPERTIES TIMEOUT 900 FIXTURES_REQUIRED bad_corpus LABELS reliability)
# Timing-driven (kill) and repeat-everything (determinism) tests.
add_test(NAME kill COMMAND kill_test)
add_test(NAME determinism COMMAND determinism_test)
set_tests_properties(kill determinism PROPERTIES TIMEOUT 900 LABELS reliability)
set_tests_properties(kill PROPERTIES COST 300)

# Stages include only earlier stages (cmake/stage_order.cmake); a planted
# backward include shows that the check fails when one does.
add_test(NAME stage_order COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/stage_order.cmake)
add_test(NAME stage_order_planted COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DPLANT=1
  -P ${PROJECT_SOURCE_DIR}/cmake/stage_order.cmake)
set_tests_properties(stage_order_planted PROPERTIES
  PASS_REGULAR_EXPRESSION "sh\\.cpp \\(core\\) includes transfer/transfer\\.h of a later stage \\(transfer\\)")

# The shader code shbake writes compiles and evaluates to the library's
# numbers: GLSL on Mesa through the renderer's EGL context (render_gl.cpp,
# compiled in), HLSL with Debian's glslang-tools.
add_executable(shader_output_test shader_output_test.cpp ${PROJECT_SOURCE_DIR}/lib/src/render/render_gl.cpp)
target_include_directories(shader_output_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
target_link_libraries(shader_output_test PRIVATE shbake_test_util OpenGL::OpenGL OpenGL::EGL GTest::gtest_main)
target_compile_definitions(shader_output_test PRIVATE SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_test(NAME shader_output COMMAND shader_output_test)
# volume_vdb_test writes the VDB files it hands the plugin with OpenVDB
# itself (a 10^9-voxel box of tiles, tests/volume_vdb_test.cpp). OpenVDB's
# headers trip UBSan's alignment check (lib/CMakeLists.txt): off here too.
list(APPEND CMAKE_MODULE_PATH /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB)
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
add_executable(volume_vdb_test volume_vdb_test.cpp)
target_link_libraries(volume_vdb_test PRIVATE shbake_test_util OpenVDB::openvdb GTest::gtest_main)
target_compile_definitions(volume_vdb_test PRIVATE SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
if(SHBAKE_SANITIZE)
  target_compile_options(volume_vdb_test PRIVATE -fno-sanitize=undefined)
endif()
add_dependencies(volume_vdb_test shbake-vdb)
add_test(NAME volume_vdb COMMAND volume_vdb_test)

# Every test program reuses one precompiled header of the third-party and
# standard headers the tests include (GoogleTest, nlohmann-json,
# OpenImageIO): ~6 s of parsing in each test's compile -> ~1.7 s to load it
# (measured on a test file including them). Applied here, after every
# add_executable above, to each program of this folder that links GoogleTest,
# so a new test needs no line of its own. Not to programs compiled with
# other sanitizer flags (volume_vdb_test's -fno-sanitize=undefined): clang
# refuses a precompiled header made with other ones.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/test_pch_host.cpp "int main() { return 0; }\n")
add_executable(shbake_test_pch ${CMAKE_CURRENT_BINARY_DIR}/test_pch_host.cpp)
target_link_libraries(shbake_test_pch PRIVATE shbake_test_util)
target_precompile_headers(shbake_test_pch PRIVATE <gtest/gtest.h> <nlohmann/json.hpp> <OpenImageIO/imageio.h>
  <algorithm> <cmath> <cstring> <filesystem> <fstream> <numbers> <string> <vector>)
get_property(shbake_test_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
foreach(target ${shbake_test_targets})
  get_target_property(type ${target} TYPE)
  get_target_property(libraries ${target} LINK_LIBRARIES)
  get_target_property(options ${target} COMPILE_OPTIONS)
  if(type STREQUAL "EXECUTABLE" AND NOT target STREQUAL "shbake_test_pch" AND "${libraries}" MATCHES "GTest::"
     AND NOT "${options}" MATCHES "-fno-sanitize=")
    target_precompile_headers(${target} REUSE_FROM shbake_test_pch)
  endif()
endforeach()
