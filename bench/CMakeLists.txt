# Benchmarks: built with the project, run by hand or `cmake --build build --target bench`;
# never part of ctest (timings are not pass/fail).
add_executable(bench_project bench_project.cpp)
target_link_libraries(bench_project PRIVATE shbake PkgConfig::OpenImageIO TBB::tbb)
target_compile_definitions(bench_project PRIVATE SHBAKE_BIN="$<TARGET_FILE:shbake-cli>")
add_dependencies(bench_project shbake-cli)
add_custom_target(bench COMMAND bench_project ${CMAKE_BINARY_DIR}/bench-data DEPENDS bench_project USES_TERMINAL)

# shbake prt's ray tracing against plain Embree calls on the same rays.
add_executable(bench_prt bench_prt.cpp)
target_link_libraries(bench_prt PRIVATE shbake embree TBB::tbb nlohmann_json::nlohmann_json)
target_compile_definitions(bench_prt PRIVATE SHBAKE_BIN="$<TARGET_FILE:shbake-cli>")
add_dependencies(bench_prt shbake-cli)

# shbake evaluate's frame rates (issue 5): `cmake --build build --target bench-evaluate`.
add_executable(bench_evaluate bench_evaluate.cpp)
target_link_libraries(bench_evaluate PRIVATE nlohmann_json::nlohmann_json)
target_include_directories(bench_evaluate PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # fixtures.h
target_compile_definitions(bench_evaluate PRIVATE SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples")
add_dependencies(bench_evaluate shbake-cli)
add_custom_target(bench-evaluate COMMAND bench_evaluate ${CMAKE_BINARY_DIR}/bench-data DEPENDS bench_evaluate USES_TERMINAL)

# Exact irradiance (issue 14): `bench_irradiance DATA_DIR [BASELINE_SHBAKE]`.
add_executable(bench_irradiance bench_irradiance.cpp)
target_link_libraries(bench_irradiance PRIVATE shbake PkgConfig::OpenImageIO TBB::tbb)
target_compile_definitions(bench_irradiance PRIVATE SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples")
add_dependencies(bench_irradiance shbake-cli)

# The medium's ray marcher (issue 17): `bench_medium DATA_DIR [FRAMES [REPEATS]]`.
add_executable(bench_medium bench_medium.cpp)
target_link_libraries(bench_medium PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(bench_medium PRIVATE SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples")
add_dependencies(bench_medium shbake-cli)
