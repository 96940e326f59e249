# mocapnoise_warnings: the project's warning flags, linked PRIVATE by every target we write
# (never by the generated protobuf/gRPC code in proto/). Use mocapnoise_apply_warnings(target):
# it links the target through $<BUILD_INTERFACE:...> so the exported mocapnoise::core does not
# carry it. MOCAPNOISE_WERROR=ON (CI) makes every warning an error.
#
# Not enabled because the tree does not pass them yet (in code being moved right now):
#   -Wshadow             core/fit/fit.cc, tests/store_contract_test.cc
#   -Wformat-nonliteral  client/table.cc (so -Wformat=2 minus that one)
#   -Wdouble-promotion   core/io/c3d.cc, tests/tools/make_fixture.cc
add_library(mocapnoise_warnings INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mocapnoise_warnings INTERFACE
    -Wall -Wextra -Wpedantic
    -Wnon-virtual-dtor      # a polymorphic class without a virtual destructor
    -Woverloaded-virtual    # a derived function hiding a base virtual
    -Wsuggest-override      # an overriding function without `override`
    -Wformat=2 -Wno-format-nonliteral  # printf-family misuse
    -Wimplicit-fallthrough  # an unmarked switch fall-through
    -Wmissing-declarations  # an external function with no prior declaration (make it static)
    -Wcast-qual             # casting away const
    -Wextra-semi            # stray semicolons after member functions
    -Wundef)                # #if on an undefined macro
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(mocapnoise_warnings INTERFACE
      -Wduplicated-cond     # if (a) ... else if (a)
      -Wlogical-op)         # a && a, a || a
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
     AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # GCC 12's false positive on `"literal" + std::string` at -O2 and above (GCC PR 105329,
    # fixed in 13): a warning inside libstdc++ about a memcpy that cannot overlap.
    target_compile_options(mocapnoise_warnings INTERFACE -Wno-restrict)
  endif()
  if(MOCAPNOISE_WERROR)
    target_compile_options(mocapnoise_warnings INTERFACE -Werror)
  endif()
endif()

function(mocapnoise_apply_warnings target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:mocapnoise_warnings>)
endfunction()
