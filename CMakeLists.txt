cmake_minimum_required(VERSION 3.25)
project(guidegraph VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(GUIDEGRAPH_PLUGIN_OUTPUT_DIR ${PROJECT_BINARY_DIR}/plugins)

option(GUIDEGRAPH_BUILD_TESTS "Build the test suite" ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wno-missing-field-initializers)

include(cmake/Dependencies.cmake)

add_subdirectory(rendergraph)
add_subdirectory(passes)
add_subdirectory(samples)
include(cmake/Install.cmake)
if(GUIDEGRAPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
