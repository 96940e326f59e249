find_package(ZLIB REQUIRED)
add_library(mocapnoise_test_support STATIC support/refdata.cc)
target_include_directories(mocapnoise_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mocapnoise_test_support PUBLIC mocapnoise_core ZLIB::ZLIB GTest::gtest)
mocapnoise_apply_sanitizers(mocapnoise_test_support)

mocapnoise_test(stable32_test SOURCES stable32_test.cc LIBS mocapnoise_test_support)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
mocapnoise_test(c3d_test SOURCES c3d_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json)

mocapnoise_test(model_test SOURCES model_test.cc LIBS mocapnoise_core)
mocapnoise_test(simulate_test SOURCES simulate_test.cc LIBS mocapnoise_core)
mocapnoise_test(fit_test SOURCES fit_test.cc LIBS mocapnoise_core)
mocapnoise_test(recovery_test SOURCES recovery_test.cc LIBS mocapnoise_core)
mocapnoise_test(property_test SOURCES property_test.cc LIBS mocapnoise_core)

mocapnoise_test(cli_test SOURCES cli_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json)
add_dependencies(cli_test mocapnoise)

# Regenerates tests/data/static_two_markers.c3d (committed); not run by ctest.
add_executable(make_fixture tools/make_fixture.cc)
target_link_libraries(make_fixture PRIVATE mocapnoise_core)
