# The command's implementation as a library, so tests can call it (reference cache, bench).
add_library(guidegraph_cli_lib STATIC commands.cpp bench.cpp compare.cpp quality_bench.cpp quality_spec.cpp
  efficiency.cpp reference_cache.cpp flicker_bench.cpp measurement.cpp paths.cpp
  ceiling_bench.cpp ceiling_fit.cpp peer_export.cpp ray_bench.cpp
  graph_test.cpp graph_test_golden.cpp graph_test_manifest.cpp graph_test_report.cpp graph_test_stats.cpp)
target_link_libraries(guidegraph_cli_lib PUBLIC guidegraph guidegraph_scene guidegraph_passes)
target_include_directories(guidegraph_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(guidegraph_cli_lib PRIVATE
  GUIDEGRAPH_SOURCE_GRAPH_DIR="${PROJECT_SOURCE_DIR}/graphs")

add_executable(guidegraph_cli main.cpp)
set_target_properties(guidegraph_cli PROPERTIES OUTPUT_NAME guidegraph)
target_link_libraries(guidegraph_cli PRIVATE guidegraph_cli_lib CLI11::CLI11)
# The command finds its plugins in <bin>/../plugins; build them with it.
get_property(_passes GLOBAL PROPERTY GUIDEGRAPH_PASSES)
add_dependencies(guidegraph_cli ${_passes})
