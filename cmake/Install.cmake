# Installation and the CMake package (find_package(guidegraph)): docs/embedding.md.
#
#   <prefix>/include/guidegraph/*.h                  public headers (rendergraph/include and
#                                                    rendergraph/scene/include)
#   <prefix>/<libdir>/libguidegraph.so*              the runtime core
#   <prefix>/<libdir>/libguidegraph_scene.so*        scenes (guidegraph::scene)
#   <prefix>/<libdir>/libguidegraph_pass*.a          passes to link (guidegraph::passes)
#   <prefix>/<libdir>/guidegraph/plugins/<Type>.so   plugins, found relative to the library
#   <prefix>/<datadir>/guidegraph/shaders/...        GLSL sources, found relative to the library
#   <prefix>/<datadir>/guidegraph/graphs/*.json      the stock graphs
#   <prefix>/<libdir>/cmake/guidegraph/              guidegraphConfig.cmake and friends
#   <prefix>/bin/guidegraph                          the command line
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(GUIDEGRAPH_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/guidegraph/plugins)
set(GUIDEGRAPH_INSTALL_SHADER_DIR ${CMAKE_INSTALL_DATADIR}/guidegraph/shaders)
set(GUIDEGRAPH_INSTALL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/guidegraph)

# The runtime finds plugins and shaders relative to its own file, so an installed tree works
# wherever the host's executable is.
file(RELATIVE_PATH _lib_to_shaders ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}
     ${CMAKE_INSTALL_PREFIX}/${GUIDEGRAPH_INSTALL_SHADER_DIR})
target_compile_definitions(guidegraph PRIVATE
  GUIDEGRAPH_LIB_TO_PLUGINS="guidegraph/plugins"
  GUIDEGRAPH_LIB_TO_SHADERS="${_lib_to_shaders}")

get_property(_guidegraph_passes GLOBAL PROPERTY GUIDEGRAPH_PASSES)

# The pass libraries include "common/..." from the source tree; installed, they only need the
# runtime's headers and guidegraph/all_passes.h.
set(_pass_libraries guidegraph_passes)
foreach(_type IN LISTS _guidegraph_passes)
  list(APPEND _pass_libraries guidegraph_pass_${_type})
endforeach()
foreach(_target IN LISTS _pass_libraries)
  set_property(TARGET ${_target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES
    "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/passes>")
endforeach()
set_target_properties(guidegraph_passes PROPERTIES EXPORT_NAME passes)
foreach(_type IN LISTS _guidegraph_passes)
  set_target_properties(guidegraph_pass_${_type} PROPERTIES EXPORT_NAME pass_${_type})
endforeach()
if(NOT TARGET guidegraph::passes)
  add_library(guidegraph::passes ALIAS guidegraph_passes)
endif()

set_target_properties(guidegraph PROPERTIES INSTALL_RPATH "")
# The scene library finds the core beside it.
set_target_properties(guidegraph_scene PROPERTIES INSTALL_RPATH "$ORIGIN")
install(TARGETS guidegraph guidegraph_scene ${_pass_libraries}
  EXPORT guidegraphTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/rendergraph/include/guidegraph
                  ${PROJECT_SOURCE_DIR}/rendergraph/scene/include/guidegraph
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(FILES ${PROJECT_SOURCE_DIR}/passes/common/all_passes.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/guidegraph)

# Plugins resolve libguidegraph.so from the library folder two levels up.
foreach(_type IN LISTS _guidegraph_passes)
  set_target_properties(${_type} PROPERTIES INSTALL_RPATH "$ORIGIN/../..")
endforeach()
install(TARGETS ${_guidegraph_passes} LIBRARY DESTINATION ${GUIDEGRAPH_INSTALL_PLUGIN_DIR})

install(DIRECTORY ${PROJECT_SOURCE_DIR}/passes/ DESTINATION ${GUIDEGRAPH_INSTALL_SHADER_DIR}
  FILES_MATCHING PATTERN "*.comp" PATTERN "*.vert" PATTERN "*.frag" PATTERN "*.glsl")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/graphs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/guidegraph/graphs
  FILES_MATCHING PATTERN "*.json")

file(RELATIVE_PATH _bin_to_lib ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR})
if(TARGET guidegraph_cli)
  set_target_properties(guidegraph_cli PROPERTIES INSTALL_RPATH "$ORIGIN/${_bin_to_lib}")
  install(TARGETS guidegraph_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(TARGET guidegraph_view)
  set_target_properties(guidegraph_view PROPERTIES INSTALL_RPATH "$ORIGIN/${_bin_to_lib}")
  install(TARGETS guidegraph_view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(EXPORT guidegraphTargets NAMESPACE guidegraph:: DESTINATION ${GUIDEGRAPH_INSTALL_CMAKE_DIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/guidegraphConfig.cmake.in
  ${PROJECT_BINARY_DIR}/guidegraphConfig.cmake
  INSTALL_DESTINATION ${GUIDEGRAPH_INSTALL_CMAKE_DIR}
  PATH_VARS GUIDEGRAPH_INSTALL_PLUGIN_DIR GUIDEGRAPH_INSTALL_SHADER_DIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/guidegraphConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/guidegraphConfig.cmake
  ${PROJECT_BINARY_DIR}/guidegraphConfigVersion.cmake
  ${CMAKE_CURRENT_LIST_DIR}/GuidegraphGraphTest.cmake
  DESTINATION ${GUIDEGRAPH_INSTALL_CMAKE_DIR})
