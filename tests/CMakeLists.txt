find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# Unit tests mirror lib modules (tests/<module>_test.cpp); CLI tests drive the
# installed-layout binary through tests/cli_test.cpp.
set(SHBAKE_UNIT_TESTS sh rotation layout probe projection window irradiance coefficients matrix gltf output presets)
foreach(t ${SHBAKE_UNIT_TESTS})
  add_executable(${t}_test ${t}_test.cpp test_util.cpp)
  target_link_libraries(${t}_test PRIVATE shbake PkgConfig::OpenImageIO TBB::tbb GTest::gtest_main)
  target_compile_definitions(${t}_test PRIVATE
    SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
    SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  gtest_discover_tests(${t}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()

add_executable(cli_test cli_test.cpp test_util.cpp)
target_link_libraries(cli_test PRIVATE shbake PkgConfig::OpenImageIO GTest::gtest_main)
target_compile_definitions(cli_test PRIVATE
  SHBAKE_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  SHBAKE_MAN="${PROJECT_SOURCE_DIR}/man"
  SHBAKE_BIN="$<TARGET_FILE:shbake-cli>"
  SHBAKE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(cli_test shbake-cli)
gtest_discover_tests(cli_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# mandoc -Tlint must be clean on every page.
file(GLOB SHBAKE_MAN_PAGES ${PROJECT_SOURCE_DIR}/man/*.1)
foreach(page ${SHBAKE_MAN_PAGES})
  get_filename_component(name ${page} NAME)
  add_test(NAME mandoc_lint.${name} COMMAND mandoc -Tlint -W warning ${page})
endforeach()

# find_package(shbake) works from a consumer project against an install tree.
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DBUILD=${PROJECT_BINARY_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
