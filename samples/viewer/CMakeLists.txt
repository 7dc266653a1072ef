# guidegraph-view (docs/viewer.md): GLFW + Vulkan swapchain + Dear ImGui, from Debian packages
# (libglfw3-dev, libimgui-dev). Debian ships ImGui's GLFW and Vulkan backends as sources under
# /usr/share/doc/libimgui-dev/examples/backends; they are compiled in here.
find_package(glfw3 CONFIG QUIET)
find_path(GUIDEGRAPH_IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui)
find_library(GUIDEGRAPH_IMGUI_LIBRARY imgui)
find_library(GUIDEGRAPH_STB_LIBRARY stb)
find_path(GUIDEGRAPH_IMGUI_BACKENDS imgui_impl_vulkan.cpp
  PATHS /usr/share/doc/libimgui-dev/examples/backends /usr/share/imgui/backends NO_DEFAULT_PATH)

if(NOT (glfw3_FOUND AND GUIDEGRAPH_IMGUI_INCLUDE_DIR AND GUIDEGRAPH_IMGUI_LIBRARY AND
        GUIDEGRAPH_STB_LIBRARY AND GUIDEGRAPH_IMGUI_BACKENDS))
  message(STATUS "guidegraph-view: skipped (needs libglfw3-dev and libimgui-dev)")
  return()
endif()

set(_backends ${GUIDEGRAPH_IMGUI_BACKENDS}/imgui_impl_glfw.cpp
              ${GUIDEGRAPH_IMGUI_BACKENDS}/imgui_impl_vulkan.cpp)
set_source_files_properties(${_backends} PROPERTIES COMPILE_OPTIONS "-w")
add_library(guidegraph_viewer_lib STATIC viewer.cpp viewer_window.cpp viewer_camera.cpp
  viewer_capture.cpp viewer_panel.cpp viewer_tools.cpp guide_inspector.cpp ${_backends})
target_include_directories(guidegraph_viewer_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${GUIDEGRAPH_IMGUI_INCLUDE_DIR} ${GUIDEGRAPH_IMGUI_INCLUDE_DIR}/backends)
target_link_libraries(guidegraph_viewer_lib PUBLIC guidegraph guidegraph_scene guidegraph_passes
  PRIVATE glfw ${GUIDEGRAPH_IMGUI_LIBRARY} ${GUIDEGRAPH_STB_LIBRARY} Vulkan::Vulkan)

add_executable(guidegraph_view main.cpp)
set_target_properties(guidegraph_view PROPERTIES OUTPUT_NAME guidegraph-view)
target_link_libraries(guidegraph_view PRIVATE guidegraph_viewer_lib)
