add_executable(shbake-cli main.cpp common.cpp project.cpp matrix.cpp info.cpp irradiance.cpp prt.cpp evaluate.cpp report.cpp)
set_target_properties(shbake-cli PROPERTIES OUTPUT_NAME shbake)
target_link_libraries(shbake-cli PRIVATE shbake CLI11::CLI11 TBB::tbb)
install(TARGETS shbake-cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
