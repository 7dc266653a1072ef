# The runtime: a shared library, so plugins and the host share one copy of its state.
add_library(guidegraph SHARED
  src/device.cpp
  src/format.cpp
  src/gpu_scene.cpp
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
  src/sampling_tables.cpp
  src/scene/bvh.cpp
  src/scene/environment.cpp
  src/scene/gltf_accessors.cpp
  src/scene/gltf_compression.cpp
  src/scene/gltf_loader.cpp
  src/scene/gltf_materials.cpp
  src/scene/scene.cpp
  src/scene/scene_description.cpp
  src/scene/texture.cpp
)
add_library(guidegraph::guidegraph ALIAS guidegraph)
target_include_directories(guidegraph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(guidegraph
  PUBLIC Vulkan::Vulkan nlohmann_json::nlohmann_json glm::glm
  PRIVATE glslang::glslang glslang::SPIRV glslang::glslang-default-resource-limits
          spirv-cross-c-shared PkgConfig::OIIO TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer guidegraph_draco
          ${CMAKE_DL_LIBS})
# Draco's symbols stay out of our exports (see guidegraph_draco in cmake/Dependencies.cmake).
target_link_options(guidegraph PRIVATE "LINKER:--exclude-libs,libdraco_codec.a")
target_compile_definitions(guidegraph PRIVATE
  GUIDEGRAPH_SOURCE_SHADER_DIR="${PROJECT_SOURCE_DIR}/passes")
set_target_properties(guidegraph PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)
