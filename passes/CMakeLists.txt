# guidegraph_add_pass(<Type> sources...) builds a pass two ways, as Falcor does:
#  - guidegraph_pass_<Type>: a static library a host links, exposing register<Type>(registry);
#  - <Type>.so in the plugin folder, exporting guidegraphRegisterPlugin, loaded at run time.
function(guidegraph_add_pass type)
  add_library(guidegraph_pass_${type} STATIC ${ARGN})
  target_link_libraries(guidegraph_pass_${type} PUBLIC guidegraph)
  target_include_directories(guidegraph_pass_${type} PUBLIC ${PROJECT_SOURCE_DIR}/passes)

  add_library(${type} MODULE ${PROJECT_SOURCE_DIR}/passes/common/plugin_entry.cpp)
  target_compile_definitions(${type} PRIVATE GUIDEGRAPH_PASS_REGISTER=register${type})
  target_link_libraries(${type} PRIVATE guidegraph_pass_${type})
  set_target_properties(${type} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
    LIBRARY_OUTPUT_DIRECTORY ${GUIDEGRAPH_PLUGIN_OUTPUT_DIR})
  set_property(GLOBAL APPEND PROPERTY GUIDEGRAPH_PASSES ${type})
endfunction()


guidegraph_add_pass(TestPattern TestPattern/TestPattern.cpp)
guidegraph_add_pass(Accumulate Accumulate/Accumulate.cpp)
guidegraph_add_pass(ToneMap ToneMap/ToneMap.cpp)
guidegraph_add_pass(GBuffer GBuffer/GBuffer.cpp)
guidegraph_add_pass(GuidedPathTrace GuidedPathTrace/GuidedPathTrace.cpp)
guidegraph_add_pass(ImageLoader ImageLoader/ImageLoader.cpp)
guidegraph_add_pass(ErrorMeasure ErrorMeasure/ErrorMeasure.cpp)
guidegraph_add_pass(SVGF SVGF/SVGF.cpp)
guidegraph_add_pass(Reproject Reproject/Reproject.cpp)
guidegraph_add_pass(MixtureTrain MixtureTrain/MixtureTrain.cpp)
guidegraph_add_pass(MixtureUpdate MixtureUpdate/MixtureUpdate.cpp)
guidegraph_add_pass(WorldGuide WorldGuide/WorldGuide.cpp)
guidegraph_add_pass(GuideDebug GuideDebug/GuideDebug.cpp)

# Every pass, for hosts that link them all: registerAllPasses(registry).
get_property(_passes GLOBAL PROPERTY GUIDEGRAPH_PASSES)
set(_declarations "")
set(_calls "")
foreach(_type IN LISTS _passes)
  string(APPEND _declarations "void register${_type}(PassRegistry&);\n")
  string(APPEND _calls "  register${_type}(registry);\n")
endforeach()
configure_file(common/all_passes.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/all_passes.cpp @ONLY)
add_library(guidegraph_passes STATIC ${CMAKE_CURRENT_BINARY_DIR}/all_passes.cpp)
target_include_directories(guidegraph_passes PUBLIC ${PROJECT_SOURCE_DIR}/passes)
foreach(_type IN LISTS _passes)
  target_link_libraries(guidegraph_passes PUBLIC guidegraph_pass_${_type})
endforeach()
