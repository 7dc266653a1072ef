# libFuzzer harnesses for the input parsers (issue 13), built with clang and
# -fsanitize=fuzzer,address,undefined. A project of its own so the main build keeps its
# compiler; scripts/fuzz.sh configures, builds and runs it.
#
#   CXX=clang++ cmake -G Ninja -S fuzz -B build-fuzz && ninja -C build-fuzz
cmake_minimum_required(VERSION 3.25)
project(guidegraph_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzzers need clang (CXX=clang++); got ${CMAKE_CXX_COMPILER_ID}")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
find_package(Threads REQUIRED)
find_package(Vulkan REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
include(${ROOT}/cmake/DracoCodec.cmake)

set(SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
               -fno-omit-frame-pointer)
# The parsers, instrumented for coverage (fuzzer-no-link) and the sanitizers.
add_library(guidegraph_parsers STATIC
  ${ROOT}/rendergraph/src/graph_desc.cpp
  ${ROOT}/rendergraph/src/json_text.cpp
  ${ROOT}/rendergraph/src/format.cpp
  ${ROOT}/rendergraph/src/image_io.cpp
  ${ROOT}/rendergraph/src/resource.cpp
  ${ROOT}/rendergraph/src/camera.cpp
  ${ROOT}/rendergraph/src/device.cpp
  ${ROOT}/rendergraph/scene/src/bvh.cpp
  ${ROOT}/rendergraph/scene/src/environment.cpp
  ${ROOT}/rendergraph/scene/src/gltf_accessors.cpp
  ${ROOT}/rendergraph/scene/src/gltf_compression.cpp
  ${ROOT}/rendergraph/scene/src/gltf_loader.cpp
  ${ROOT}/rendergraph/scene/src/gltf_materials.cpp
  ${ROOT}/rendergraph/scene/src/scene.cpp
  ${ROOT}/rendergraph/scene/src/scene_description.cpp
  ${ROOT}/rendergraph/scene/src/texture.cpp)
target_include_directories(guidegraph_parsers PUBLIC ${ROOT}/rendergraph/include
                                              ${ROOT}/rendergraph/scene/include
                                              ${ROOT}/rendergraph/src
                                              ${ROOT}/rendergraph/scene/src)
target_compile_options(guidegraph_parsers PUBLIC ${SANITIZERS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(guidegraph_parsers PUBLIC ${SANITIZERS})
target_link_libraries(guidegraph_parsers
  PUBLIC Vulkan::Vulkan nlohmann_json::nlohmann_json glm::glm PkgConfig::OIIO
         TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer guidegraph_draco
         Threads::Threads)

foreach(target fuzz_graph fuzz_scene_description fuzz_gltf fuzz_image)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE guidegraph_parsers)
endforeach()
target_compile_definitions(fuzz_scene_description PRIVATE
  GUIDEGRAPH_SCENES_DIR="${ROOT}/samples/scenes")

# The unit tests that need no GPU (scene, glTF, scene-description and image loading, the
# BVH), built with ASan and UBSan against the same sanitized parsers; scripts/fuzz.sh runs
# them before fuzzing.
find_package(GTest REQUIRED)
add_executable(guidegraph_sanitized_tests
  ${ROOT}/tests/scene/bvh_tests.cpp
  ${ROOT}/tests/scene/error_tests.cpp
  ${ROOT}/tests/scene/generated_scene_tests.cpp
  ${ROOT}/tests/scene/gltf_extensions_tests.cpp
  ${ROOT}/tests/scene/input_limits_tests.cpp
  ${ROOT}/tests/scene/real_scene_tests.cpp
  ${ROOT}/tests/scene/test_util.cpp)
target_include_directories(guidegraph_sanitized_tests PRIVATE ${ROOT}/tests/scene)
target_compile_definitions(guidegraph_sanitized_tests PRIVATE
  GUIDEGRAPH_TEST_SCENES_DIR="${ROOT}/samples/scenes")
target_link_libraries(guidegraph_sanitized_tests PRIVATE guidegraph_parsers GTest::gmock
                                                         GTest::gtest_main)
