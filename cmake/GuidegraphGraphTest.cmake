# guidegraph_add_graph_test: one ctest test per case of a `guidegraph test` manifest
# (docs/testing.md). Installed with the CMake package; find_package(guidegraph) includes it.
#
#   guidegraph_add_graph_test(NAME <prefix> MANIFEST <file.json>
#                             [COMMAND <guidegraph executable>] [ARGS <extra arguments>...]
#                             [ENVIRONMENT <VAR=value>...] [LABELS <label>...] [TIMEOUT <seconds>])
#
# Registers <prefix>.<case> for every case in the manifest, each running
#   <COMMAND> test <file.json> --filter <case> <ARGS...>
# so ctest runs, times and reports each case on its own (ctest -R <prefix>.). COMMAND defaults to
# ${guidegraph_EXECUTABLE} (the installed bin/guidegraph). The manifest is read at configure
# time; editing it re-runs CMake.
function(guidegraph_add_graph_test)
  cmake_parse_arguments(PARSE_ARGV 0 GGT "" "NAME;MANIFEST;COMMAND;TIMEOUT"
                        "ARGS;ENVIRONMENT;LABELS")
  if(NOT GGT_NAME OR NOT GGT_MANIFEST)
    message(FATAL_ERROR "guidegraph_add_graph_test: NAME and MANIFEST are required")
  endif()
  if(GGT_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "guidegraph_add_graph_test: unknown arguments: ${GGT_UNPARSED_ARGUMENTS}")
  endif()
  get_filename_component(_manifest "${GGT_MANIFEST}" ABSOLUTE)
  if(NOT EXISTS "${_manifest}")
    message(FATAL_ERROR "guidegraph_add_graph_test: ${_manifest}: no such manifest")
  endif()
  set(_command "${GGT_COMMAND}")
  if(NOT _command)
    set(_command "${guidegraph_EXECUTABLE}")
  endif()
  if(NOT _command)
    message(FATAL_ERROR "guidegraph_add_graph_test: no COMMAND and no guidegraph_EXECUTABLE")
  endif()
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_manifest}")
  file(READ "${_manifest}" _json)
  string(JSON _count ERROR_VARIABLE _error LENGTH "${_json}" cases)
  if(_error)
    message(FATAL_ERROR "guidegraph_add_graph_test: ${_manifest}: cases: ${_error}")
  endif()
  if(_count EQUAL 0)
    message(FATAL_ERROR "guidegraph_add_graph_test: ${_manifest}: cases: expected a non-empty array")
  endif()
  math(EXPR _last "${_count} - 1")
  foreach(_i RANGE ${_last})
    string(JSON _case ERROR_VARIABLE _error GET "${_json}" cases ${_i} name)
    if(_error)
      message(FATAL_ERROR "guidegraph_add_graph_test: ${_manifest}: cases[${_i}].name: ${_error}")
    endif()
    set(_test "${GGT_NAME}.${_case}")
    add_test(NAME "${_test}"
             COMMAND "${_command}" test "${_manifest}" --filter "${_case}" ${GGT_ARGS})
    if(GGT_ENVIRONMENT)
      set_tests_properties("${_test}" PROPERTIES ENVIRONMENT "${GGT_ENVIRONMENT}")
    endif()
    if(GGT_LABELS)
      set_tests_properties("${_test}" PROPERTIES LABELS "${GGT_LABELS}")
    endif()
    if(GGT_TIMEOUT)
      set_tests_properties("${_test}" PROPERTIES TIMEOUT "${GGT_TIMEOUT}")
    endif()
  endforeach()
endfunction()
