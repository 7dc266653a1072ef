# guidegraph_draco: Draco's codec for KHR_draco_mesh_compression (needs find_package(draco)).
# Draco without its private copy of tinygltf. Debian's libdraco (.so and .a alike) carries a
# tinygltf built for draco's own glTF tools with another configuration; linked as it is, that
# copy replaces libtinygltf's symbols ("FS callback not set", crashes): the shared library by
# interposition, the archive because ld pulls its tinygltf member to satisfy libtinygltf.so's
# stbi_* references. The codec needs none of draco's glTF I/O, so we link a copy of the
# archive without those members.
get_target_property(_draco_archive draco::draco_static IMPORTED_LOCATION_NONE)
if(NOT _draco_archive)
  get_target_property(_draco_archive draco::draco_static LOCATION)
endif()
set(GUIDEGRAPH_DRACO_CODEC ${CMAKE_BINARY_DIR}/draco/libdraco_codec.a)
add_custom_command(
  OUTPUT ${GUIDEGRAPH_DRACO_CODEC}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/draco
  COMMAND ${CMAKE_COMMAND} -E copy ${_draco_archive} ${GUIDEGRAPH_DRACO_CODEC}
  COMMAND ${CMAKE_AR} d ${GUIDEGRAPH_DRACO_CODEC} tiny_gltf_utils.cc.o gltf_decoder.cc.o
          gltf_encoder.cc.o gltf_utils.cc.o
  DEPENDS ${_draco_archive}
  COMMENT "Draco codec archive without draco's tinygltf")
add_custom_target(guidegraph_draco_codec DEPENDS ${GUIDEGRAPH_DRACO_CODEC})
add_library(guidegraph_draco INTERFACE)
add_dependencies(guidegraph_draco guidegraph_draco_codec)
get_target_property(_draco_includes draco::draco_static INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(guidegraph_draco SYSTEM INTERFACE ${_draco_includes})
target_link_libraries(guidegraph_draco INTERFACE ${GUIDEGRAPH_DRACO_CODEC})
