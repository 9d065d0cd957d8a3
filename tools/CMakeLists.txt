# The commands as a library: the shbake binary is main() around it, and the
# tests' fork server (tests/launcher.cpp) runs the same code.
add_library(shbake_commands STATIC run.cpp common.cpp project.cpp matrix.cpp info.cpp irradiance.cpp prt.cpp
  evaluate.cpp report.cpp sun.cpp basis.cpp volume.cpp)
target_link_libraries(shbake_commands PUBLIC shbake CLI11::CLI11 TBB::tbb)
target_include_directories(shbake_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Compiled as one translation unit: the CLI11 and nlohmann-json code that
# every command instantiates is then compiled once, not nine times (81 s of
# compiling -> 25 s here). No two files may define the same name.
set_target_properties(shbake_commands PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)

add_executable(shbake-cli main.cpp)
set_target_properties(shbake-cli PROPERTIES OUTPUT_NAME shbake)
target_link_libraries(shbake-cli PRIVATE shbake_commands)
install(TARGETS shbake-cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
