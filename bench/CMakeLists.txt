# Benchmarks: built with the project, run by hand or `cmake --build build --target bench`;
# never part of ctest (timings are not pass/fail).
add_executable(bench_project bench_project.cpp)
target_link_libraries(bench_project PRIVATE shbake PkgConfig::OpenImageIO TBB::tbb)
target_compile_definitions(bench_project PRIVATE SHBAKE_BIN="$<TARGET_FILE:shbake-cli>")
add_dependencies(bench_project shbake-cli)
add_custom_target(bench COMMAND bench_project ${CMAKE_BINARY_DIR}/bench-data DEPENDS bench_project USES_TERMINAL)
