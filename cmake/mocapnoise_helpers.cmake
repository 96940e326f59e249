# mocapnoise_test(NAME SOURCES... [LIBS ...]): builds NAME from SOURCES, links gtest_main and
# registers each TEST with ctest. The working directory is the repository root, so tests read
# shared data as ../shared/refdata/... and the repository's own tests/data/...
function(mocapnoise_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock)
  mocapnoise_apply_warnings(${name})
  mocapnoise_apply_sanitizers(${name})
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "MOCAPNOISE_CLI=$<TARGET_FILE_DIR:${name}>/../client/mocapnoise")
endfunction()

# Build-tree only, like the warnings: the exported mocapnoise::core does not carry it.
function(mocapnoise_apply_sanitizers target)
  if(TARGET mocapnoise_sanitize)
    target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:mocapnoise_sanitize>)
  endif()
endfunction()
