# A host engine that embeds guidegraph from an installed tree (docs/embedding.md):
#   cmake --install <guidegraph build> --prefix /opt/guidegraph
#   cmake -S samples/host-embed -B build-host -DCMAKE_PREFIX_PATH=/opt/guidegraph
cmake_minimum_required(VERSION 3.25)
project(guidegraph_host_embed LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(guidegraph 0.1 REQUIRED)
find_package(Vulkan REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

# The host's own shaders, compiled to SPIR-V at build time as an engine would.
set(_spirv "")
foreach(_stage vert frag)
  set(_out ${CMAKE_CURRENT_BINARY_DIR}/gbuffer.${_stage}.spv)
  add_custom_command(OUTPUT ${_out}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.3 -o ${_out}
            ${CMAKE_CURRENT_SOURCE_DIR}/gbuffer.${_stage}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gbuffer.${_stage}
    COMMENT "host-embed: gbuffer.${_stage}")
  list(APPEND _spirv ${_out})
endforeach()
add_custom_target(host_embed_shaders DEPENDS ${_spirv})

add_executable(host-embed main.cpp)
add_dependencies(host-embed host_embed_shaders)
target_link_libraries(host-embed PRIVATE guidegraph::guidegraph guidegraph::scene Vulkan::Vulkan)
target_compile_definitions(host-embed PRIVATE
  HOST_EMBED_SHADER_DIR="${CMAKE_CURRENT_BINARY_DIR}")

# The host's own graph regression tests: one ctest test per case of tests/manifest.json, each
# `guidegraph test tests/manifest.json --filter <case>` (docs/testing.md). Run with ctest.
enable_testing()
guidegraph_add_graph_test(NAME host_graphs MANIFEST ${CMAKE_CURRENT_SOURCE_DIR}/tests/manifest.json
  ARGS --validate TIMEOUT 300)
