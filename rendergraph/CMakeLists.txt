# The runtime core: a shared library, so plugins and the host share one copy of its state.
# Scenes are a library of their own (scene/), which links this one.
add_library(guidegraph SHARED
  src/camera.cpp
  src/compute_pass.cpp
  src/device.cpp
  src/format.cpp
  src/graph.cpp
  src/graph_compile.cpp
  src/graph_execute.cpp
  src/graph_validate.cpp
  src/graph_desc.cpp
  src/json_text.cpp
  src/image_io.cpp
  src/params.cpp
  src/pass.cpp
  src/program.cpp
  src/paths.cpp
  src/registry.cpp
  src/resource.cpp
  src/shader_library.cpp
)
add_library(guidegraph::guidegraph ALIAS guidegraph)
target_include_directories(guidegraph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(guidegraph
  PUBLIC Vulkan::Vulkan nlohmann_json::nlohmann_json glm::glm
  PRIVATE glslang::glslang glslang::SPIRV glslang::glslang-default-resource-limits
          spirv-cross-c-shared PkgConfig::OIIO ${CMAKE_DL_LIBS})
target_compile_definitions(guidegraph PRIVATE
  GUIDEGRAPH_SOURCE_SHADER_DIR="${PROJECT_SOURCE_DIR}/passes")
set_target_properties(guidegraph PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)

add_subdirectory(scene)
