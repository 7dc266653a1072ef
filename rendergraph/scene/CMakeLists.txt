# Scenes: glTF and scene-description loading, textures and environment maps, the BVH, and
# GpuScene, the SceneResources (a core interface) a graph renders. Shared like the core, whose
# Device, buffers and programs it uses.
add_library(guidegraph_scene SHARED
  src/acceleration_structure.cpp
  src/bvh.cpp
  src/environment.cpp
  src/gltf_accessors.cpp
  src/gltf_compression.cpp
  src/gltf_loader.cpp
  src/gltf_materials.cpp
  src/gpu_scene.cpp
  src/sampling_tables.cpp
  src/scene.cpp
  src/scene_description.cpp
  src/texture.cpp
)
add_library(guidegraph::scene ALIAS guidegraph_scene)
target_include_directories(guidegraph_scene PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(guidegraph_scene
  PUBLIC guidegraph
  PRIVATE PkgConfig::OIIO TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer guidegraph_draco)
# Draco's symbols stay out of our exports (see guidegraph_draco in cmake/Dependencies.cmake).
target_link_options(guidegraph_scene PRIVATE "LINKER:--exclude-libs,libdraco_codec.a")
set_target_properties(guidegraph_scene PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0
  EXPORT_NAME scene)
