find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(guidegraph_tests
  test_main.cpp
  test_passes.cpp
  graph_errors_test.cpp
  graph_compile_test.cpp
  history_test.cpp
  shader_library_test.cpp
  plugin_test.cpp
  bench_specs_test.cpp
  passes_test.cpp
  image_io_test.cpp
  params_test.cpp
  json_schema_test.cpp
  guide_debug_test.cpp
  graph_desc_header_test.cpp
  core_headers_test.cpp
  pathtrace_test.cpp
  texture_transform_test.cpp
  mirrored_normal_map_test.cpp
  reference_cache_test.cpp
  harness.cpp
  sampling_harness.cpp
  sampling_statistics_test.cpp
  sampling_mapping_test.cpp
  sampling_brdf_test.cpp
  sampling_glass_test.cpp
  sampling_lights_test.cpp
  sampling_guided_test.cpp
  guiding_test.cpp
  world_guide_test.cpp
  error_measure_test.cpp
  flip_reference_test.cpp
  svgf_test.cpp
  scene/bvh_tests.cpp
  scene/bvh_trace_test.cpp
  tracing_test.cpp
  ray_lanes_test.cpp
  gbuffer_raycast_test.cpp
  scene/error_tests.cpp
  scene/input_limits_tests.cpp
  scene/generated_scene_tests.cpp
  scene/glass_tests.cpp
  scene/gltf_extensions_tests.cpp
  scene/real_scene_tests.cpp
  scene/test_util.cpp
  embed_test.cpp
  mixture_train_window_test.cpp
  reproject_pass_test.cpp
  guided_bias_test.cpp
  glass_render_test.cpp
  reliability_test.cpp
  fuzz_regressions_test.cpp
  ceiling_fit_test.cpp
  efficiency_test.cpp
  mixture_update_test.cpp
  peer_export_test.cpp
  graph_test_stats_test.cpp
  graph_test_cli_test.cpp
)
# meshoptimizer's and Draco's encoders write the compressed test files.
target_link_libraries(guidegraph_tests PRIVATE guidegraph guidegraph_scene guidegraph_passes guidegraph_cli_lib GTest::gmock GTest::gtest_main
                      meshoptimizer::meshoptimizer guidegraph_draco)
target_include_directories(guidegraph_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(guidegraph_tests PRIVATE
  GUIDEGRAPH_TEST_PLUGIN_DIR="${GUIDEGRAPH_PLUGIN_OUTPUT_DIR}"
  GUIDEGRAPH_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  GUIDEGRAPH_TEST_SCENES_DIR="${PROJECT_SOURCE_DIR}/samples/scenes"
  GUIDEGRAPH_TEST_CLI="$<TARGET_FILE:guidegraph_cli>"
  GUIDEGRAPH_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}"
  GUIDEGRAPH_TEST_CMAKE="${CMAKE_COMMAND}")
get_property(_passes GLOBAL PROPERTY GUIDEGRAPH_PASSES)
add_dependencies(guidegraph_tests guidegraph_cli ${_passes})
# The viewer's tests need a display: discovered, they skip; ctest runs them under xvfb-run.
# The camera controller's (ViewerCamera.*) need none.
if(TARGET guidegraph_viewer_lib)
  target_sources(guidegraph_tests PRIVATE viewer_test.cpp viewer_camera_test.cpp)
  target_link_libraries(guidegraph_tests PRIVATE guidegraph_viewer_lib)
  find_program(GUIDEGRAPH_XVFB_RUN xvfb-run)
  if(GUIDEGRAPH_XVFB_RUN)
    add_test(NAME viewer_under_xvfb
      COMMAND ${GUIDEGRAPH_XVFB_RUN} -a -s "-screen 0 1024x768x24"
              $<TARGET_FILE:guidegraph_tests> --gtest_filter=ViewerTest.*)
    set_tests_properties(viewer_under_xvfb PROPERTIES ENVIRONMENT "GUIDEGRAPH_DEVICE=lavapipe")
  endif()
endif()
# Every command example in README.md and docs/*.md runs, small and validated (issue 31;
# tests/doc_commands.py has the skip-list). The viewer's examples need a display: under
# xvfb-run when the viewer is built.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set(_doc_commands ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/doc_commands.py
      --bin $<TARGET_FILE_DIR:guidegraph_cli>)
  if(TARGET guidegraph_viewer_lib AND GUIDEGRAPH_XVFB_RUN)
    add_test(NAME doc_commands
      COMMAND ${GUIDEGRAPH_XVFB_RUN} -a -s "-screen 0 1024x768x24" ${_doc_commands})
  else()
    add_test(NAME doc_commands COMMAND ${_doc_commands})
  endif()
  # About 90 s alone; beside the rest of the suite on 2 cores it has taken over 300.
  set_tests_properties(doc_commands PROPERTIES ENVIRONMENT "GUIDEGRAPH_DEVICE=lavapipe"
                       TIMEOUT 900)
endif()
# Every test runs with validation on: a fresh cache folder per run keeps results independent of
# earlier runs' SPIR-V.
gtest_discover_tests(guidegraph_tests
  PROPERTIES ENVIRONMENT "GUIDEGRAPH_DEVICE=lavapipe"
  DISCOVERY_TIMEOUT 60)
# The project's own graph tests (tests/graphs/manifest.json, docs/testing.md): one ctest test per
# case, `guidegraph test ... --filter <case> --validate`, as a host project registers its own.
include(${PROJECT_SOURCE_DIR}/cmake/GuidegraphGraphTest.cmake)
guidegraph_add_graph_test(NAME graphs MANIFEST ${CMAKE_CURRENT_SOURCE_DIR}/graphs/manifest.json
  COMMAND $<TARGET_FILE:guidegraph_cli> ARGS --validate
  ENVIRONMENT GUIDEGRAPH_DEVICE=lavapipe LABELS graphs TIMEOUT 300)
