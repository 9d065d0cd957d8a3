# A project that uses an installed shbake through find_package.
cmake_minimum_required(VERSION 3.25)
project(shbake_consumer CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(shbake REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE shbake::shbake)
