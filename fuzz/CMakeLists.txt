# libFuzzer targets, one per reader. Configure with clang and -DMOCAPNOISE_BUILD_FUZZERS=ON
# (scripts/fuzz.sh does); the core is then built with ASan + UBSan + fuzzer coverage.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MOCAPNOISE_BUILD_FUZZERS needs clang (CXX=clang++)")
endif()
set(readers c3d csv trc series)
foreach(i RANGE 3)
  list(GET readers ${i} reader)
  add_executable(fuzz_${reader} reader_fuzz.cc)
  target_compile_definitions(fuzz_${reader} PRIVATE MOCAPNOISE_FUZZ_READER=${i})
  target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${reader} PRIVATE mocapnoise_core)
endforeach()
