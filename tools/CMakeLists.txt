# The commands as a library: the shbake binary is main() around it, and the
# tests' fork server (tests/launcher.cpp) runs the same code.
add_library(shbake_commands STATIC run.cpp common.cpp project.cpp matrix.cpp info.cpp irradiance.cpp prt.cpp
  evaluate.cpp report.cpp)
target_link_libraries(shbake_commands PUBLIC shbake CLI11::CLI11 TBB::tbb)
target_include_directories(shbake_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(shbake-cli main.cpp)
set_target_properties(shbake-cli PROPERTIES OUTPUT_NAME shbake)
target_link_libraries(shbake-cli PRIVATE shbake_commands)
install(TARGETS shbake-cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
