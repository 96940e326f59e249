find_package(ZLIB REQUIRED)
# The Python tests need Debian's interpreter with python3-grpcio and python3-yaml: prefer
# /usr/bin/python3 over whatever python3 comes first on PATH (-DPython3_EXECUTABLE=... wins).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Interpreter of the Python tests")
endif()
find_package(Python3 COMPONENTS Interpreter REQUIRED)
if(MOCAPNOISE_BUILD_SERVICE AND MOCAPNOISE_BUILD_CLIENT)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import grpc, google.protobuf"
                  RESULT_VARIABLE py_grpc_missing OUTPUT_QUIET ERROR_QUIET)
  if(py_grpc_missing)
    message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import grpc and google.protobuf, which the "
            "service tests need: install python3-grpcio and python3-protobuf (scripts/setup.sh), "
            "pass -DPython3_EXECUTABLE=/usr/bin/python3, or configure with -DBUILD_TESTING=OFF")
  endif()
endif()
add_library(mocapnoise_test_support STATIC support/refdata.cc support/run_cli.cc)
target_include_directories(mocapnoise_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mocapnoise_test_support PUBLIC mocapnoise_core ZLIB::ZLIB GTest::gtest)
target_compile_definitions(mocapnoise_test_support
  PUBLIC MOCAPNOISE_REFDATA_REQUIRED=$<BOOL:${MOCAPNOISE_REQUIRE_REFDATA}>)
if(MOCAPNOISE_REQUIRE_REFDATA)
  set(refdata_env "MOCAPNOISE_REQUIRE_REFDATA=1")
else()
  set(refdata_env "MOCAPNOISE_REQUIRE_REFDATA=0")
endif()
mocapnoise_apply_warnings(mocapnoise_test_support)
mocapnoise_apply_sanitizers(mocapnoise_test_support)

mocapnoise_test(stable32_test SOURCES stable32_test.cc LIBS mocapnoise_test_support)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
mocapnoise_test(c3d_test SOURCES c3d_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json)

mocapnoise_test(model_test SOURCES model_test.cc LIBS mocapnoise_core)
mocapnoise_test(simulate_test SOURCES simulate_test.cc LIBS mocapnoise_core)
mocapnoise_test(fit_test SOURCES fit_test.cc LIBS mocapnoise_core)
mocapnoise_test(compare_study_test SOURCES compare_study_test.cc LIBS mocapnoise_report)
mocapnoise_test(monitor_test SOURCES monitor_test.cc LIBS mocapnoise_core)
mocapnoise_test(room_short_session_test SOURCES room_short_session_test.cc LIBS mocapnoise_core)
mocapnoise_test(room_chart_order_test SOURCES room_chart_order_test.cc LIBS mocapnoise_core)
mocapnoise_test(room_warn_rate_test SOURCES room_warn_rate_test.cc LIBS mocapnoise_core)
mocapnoise_test(recovery_test SOURCES recovery_test.cc LIBS mocapnoise_core)
mocapnoise_test(avar_correlation_test SOURCES avar_correlation_test.cc LIBS mocapnoise_core)
mocapnoise_test(model_average_test SOURCES model_average_test.cc LIBS mocapnoise_core)
target_include_directories(avar_correlation_test PRIVATE ${PROJECT_SOURCE_DIR}/core)
target_include_directories(model_average_test PRIVATE ${PROJECT_SOURCE_DIR}/core)
mocapnoise_test(whittle_test SOURCES whittle_test.cc LIBS mocapnoise_core)
target_include_directories(whittle_test PRIVATE ${PROJECT_SOURCE_DIR}/core)
mocapnoise_test(study_test SOURCES study_test.cc LIBS mocapnoise_fit_study)
mocapnoise_test(global_stage_test SOURCES global_stage_test.cc LIBS mocapnoise_fit_study)
mocapnoise_test(property_test SOURCES property_test.cc LIBS mocapnoise_core)
mocapnoise_test(edf_model_test SOURCES edf_model_test.cc LIBS mocapnoise_core)
mocapnoise_test(welch_reference_test SOURCES welch_reference_test.cc LIBS mocapnoise_core)
mocapnoise_test(hampel_test SOURCES hampel_test.cc LIBS mocapnoise_core)
mocapnoise_test(stillness_builder_test SOURCES stillness_builder_test.cc LIBS mocapnoise_core)
# Rigid bodies (issue 15): SO(3) maps, Kabsch, invariances, gaps, bad definitions; the internal
# headers of core/body are reached through the core directory.
mocapnoise_test(body_test SOURCES body_test.cc LIBS mocapnoise_core Eigen3::Eigen)
target_include_directories(body_test PRIVATE ${PROJECT_SOURCE_DIR}/core)
mocapnoise_test(body_recovery_test SOURCES body_recovery_test.cc LIBS mocapnoise_core Eigen3::Eigen)
mocapnoise_test(body_invariance_test SOURCES body_invariance_test.cc LIBS mocapnoise_core Eigen3::Eigen)
mocapnoise_test(weak_term_interval_test SOURCES weak_term_interval_test.cc LIBS mocapnoise_core)
mocapnoise_test(pose_input_test SOURCES pose_input_test.cc LIBS mocapnoise_core Eigen3::Eigen)
mocapnoise_test(pose_gaps_test SOURCES pose_gaps_test.cc LIBS mocapnoise_core Eigen3::Eigen)
mocapnoise_test(body_rigidity_test SOURCES body_rigidity_test.cc LIBS mocapnoise_core Eigen3::Eigen)
mocapnoise_test(body_visible_sets_test SOURCES body_visible_sets_test.cc LIBS mocapnoise_report Eigen3::Eigen)
mocapnoise_test(noise_map_test SOURCES noise_map_test.cc LIBS mocapnoise_report)
mocapnoise_test(rotation_motion_test SOURCES rotation_motion_test.cc LIBS mocapnoise_core Eigen3::Eigen)
mocapnoise_test(body_realdata_test SOURCES body_realdata_test.cc LIBS mocapnoise_test_support Eigen3::Eigen)
# Dynamic ADEV (issue 13 item 4): change points over seeds, windows against cut-out files.
mocapnoise_test(dynamic_test SOURCES dynamic_test.cc LIBS mocapnoise_core)
mocapnoise_test(c3d_subset_test SOURCES c3d_subset_test.cc LIBS mocapnoise_test_support)
mocapnoise_test(c3d_deferred_test SOURCES c3d_deferred_test.cc LIBS mocapnoise_test_support mocapnoise_report)
mocapnoise_test(frame_runs_test SOURCES frame_runs_test.cc LIBS mocapnoise_test_support)
mocapnoise_test(noise_id_cache_test SOURCES noise_id_cache_test.cc LIBS mocapnoise_report)
mocapnoise_test(noise_id_stability_test SOURCES noise_id_stability_test.cc LIBS mocapnoise_test_support)
mocapnoise_test(escape_test SOURCES escape_test.cc LIBS mocapnoise_report)
mocapnoise_test(analyze_owned_test SOURCES analyze_owned_test.cc LIBS mocapnoise_report)
mocapnoise_test(analysis_progress_test SOURCES analysis_progress_test.cc LIBS mocapnoise_core)
# JobProgress is internal to core: the test reaches its header (core/analysis/job_progress.h).
target_include_directories(analysis_progress_test PRIVATE ${PROJECT_SOURCE_DIR}/core)
# exit_codes.h (header-only) is the CLI's mapping; the test needs only its directory.
mocapnoise_test(error_test SOURCES error_test.cc LIBS mocapnoise_report)
mocapnoise_test(csv_header_test SOURCES csv_header_test.cc LIBS mocapnoise_core)
target_include_directories(error_test PRIVATE ${PROJECT_SOURCE_DIR}/client)

if(MOCAPNOISE_BUILD_CLIENT)
  mocapnoise_test(cli_test SOURCES cli_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json)
  add_dependencies(cli_test mocapnoise)
  mocapnoise_test(cli_body_test SOURCES cli_body_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json)
  add_dependencies(cli_body_test mocapnoise)
  mocapnoise_test(cli_rotation_test SOURCES cli_rotation_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json Eigen3::Eigen)
  add_dependencies(cli_rotation_test mocapnoise)
  mocapnoise_test(cli_pose_report_test SOURCES cli_pose_report_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json Eigen3::Eigen)
  add_dependencies(cli_pose_report_test mocapnoise)
  mocapnoise_test(plot_unit_test SOURCES plot_unit_test.cc LIBS mocapnoise_plot)
  mocapnoise_test(csv_output_test SOURCES csv_output_test.cc LIBS mocapnoise_report nlohmann_json::nlohmann_json)
  target_include_directories(csv_output_test PRIVATE ${PROJECT_SOURCE_DIR}/client)
  # The SVG of `analyze --plot`, parsed (Python's xml.etree): legend, curves, components,
  # ticks, titles and the pages of a 26-marker file (issue 16 item 7).
  add_test(NAME plot_svg COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/plot_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(plot_svg PROPERTIES TIMEOUT 900
    ENVIRONMENT "MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>;${refdata_env}")
  # compare and simulate --family (issue 12): curves and fits as analyze gives them, exit
  # codes, the study SVG.
  add_test(NAME study_cli COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/study_cli_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(study_cli PROPERTIES TIMEOUT 600
    ENVIRONMENT "MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>")
  mocapnoise_test(cli_realdata_test SOURCES cli_realdata_test.cc LIBS mocapnoise_test_support nlohmann_json::nlohmann_json)
  add_dependencies(cli_realdata_test mocapnoise)
  # The fixture's analysis JSON (plain, --psd, --fit auto) to the last bit against
  # tests/data/golden/ (tests/golden_test.py --regenerate after a deliberate numeric change).
  add_test(NAME golden_analysis COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/golden_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(golden_analysis PROPERTIES TIMEOUT 600
    ENVIRONMENT "MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>")
endif()
mocapnoise_test(realdata_test SOURCES realdata_test.cc LIBS mocapnoise_core)

# Regenerates tests/data/static_two_markers.c3d (committed); not run by ctest.
add_executable(make_fixture tools/make_fixture.cc)
target_link_libraries(make_fixture PRIVATE mocapnoise_core)
mocapnoise_apply_warnings(make_fixture)

# Service tests: Python (Python3_EXECUTABLE: Debian's /usr/bin/python3 with python3-grpcio)
# drives the real mocapnoised and mocapnoise binaries on 127.0.0.1 (so they need both).
if(MOCAPNOISE_BUILD_SERVICE AND MOCAPNOISE_BUILD_CLIENT)
  set(py_stubs ${CMAKE_BINARY_DIR}/python-stubs)
  add_custom_command(
    OUTPUT ${py_stubs}/mocapnoise/v1/noise_analysis_service_pb2_grpc.py ${py_stubs}/health_pb2.py
           ${py_stubs}/reflection_pb2.py
    COMMAND ${PROJECT_SOURCE_DIR}/client/python/generate.sh ${py_stubs}
    DEPENDS ${PROJECT_SOURCE_DIR}/proto/mocapnoise/v1/noise_analysis_service.proto
            ${PROJECT_SOURCE_DIR}/client/python/generate.sh
    COMMENT "Generating Python stubs")
  add_custom_target(mocapnoise_python_stubs ALL
    DEPENDS ${py_stubs}/mocapnoise/v1/noise_analysis_service_pb2_grpc.py)
  foreach(suite api options errors durability security bad_input load config ops soak replicas
                monitor_findings monitor_tester monitor_outside
                cancel_reasons stream_float stream_files web
                hardening_identity hardening_disk hardening_limits hardening_amplification
                hardening_connections study
                monitor baseline)
    add_test(NAME service_${suite}
             COMMAND ${Python3_EXECUTABLE} -W ignore::ResourceWarning
                     ${CMAKE_CURRENT_SOURCE_DIR}/service/test_${suite}.py
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(service_${suite} PROPERTIES
      TIMEOUT 900
      ENVIRONMENT "MOCAPNOISED=$<TARGET_FILE:mocapnoised>;MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>;MOCAPNOISE_PY_STUBS=${py_stubs};${refdata_env}")
  endforeach()
endif()

if(MOCAPNOISE_BUILD_SERVICE AND MOCAPNOISE_BUILD_CLIENT)
  add_test(NAME deploy COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(deploy PROPERTIES
    ENVIRONMENT "MOCAPNOISED=$<TARGET_FILE:mocapnoised>;MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>;MOCAPNOISE_PY_STUBS=${py_stubs}")
endif()

# The web interface in Debian's Chromium driven by playwright-core (tests/web/): login, room
# isolation, the job page's numbers against `result --json`, progress, cancel, CSRF, XSS and
# headers; screenshots of each page into build/web-screenshots.
if(MOCAPNOISE_BUILD_SERVICE AND MOCAPNOISE_BUILD_CLIENT)
  add_test(NAME web_browser
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web/run.sh ${CMAKE_BINARY_DIR}/web-tests
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web_browser PROPERTIES TIMEOUT 900
    ENVIRONMENT "MOCAPNOISED=$<TARGET_FILE:mocapnoised>;MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>;SCREENSHOTS=${CMAKE_BINARY_DIR}/web-screenshots")
endif()

# The shipped Prometheus rules: promtool check rules / test rules / check config.
add_test(NAME prometheus_rules COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_rules_test.py)

# The README's three server commands, read from README.md and run as written.
if(MOCAPNOISE_BUILD_SERVICE AND MOCAPNOISE_BUILD_CLIENT)
  add_test(NAME readme_server COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(readme_server PROPERTIES TIMEOUT 900
    ENVIRONMENT "MOCAPNOISED=$<TARGET_FILE:mocapnoised>;MOCAPNOISE_CLI=$<TARGET_FILE:mocapnoise>;MOCAPNOISE_PY_STUBS=${py_stubs};${refdata_env}")
endif()

# The JobStore contract against SQLite and PostgreSQL: ctest wraps the run in a throw-away
# PostgreSQL cluster (tests/support/pg_cluster.py) so the postgres instances run too.
if(MOCAPNOISE_BUILD_SERVICE)
  add_executable(store_contract_test store_contract_test.cc store_contract_monitor_test.cc)
  target_link_libraries(store_contract_test PRIVATE mocapnoise_server PkgConfig::PQXX GTest::gtest_main)
  mocapnoise_apply_warnings(store_contract_test)
  mocapnoise_apply_sanitizers(store_contract_test)
  add_test(NAME store_contract
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/support/pg_cluster.py --
                   $<TARGET_FILE:store_contract_test>)
  set_tests_properties(store_contract PROPERTIES TIMEOUT 300)
  mocapnoise_test(spool_file_test SOURCES spool_file_test.cc LIBS mocapnoise_server)
  mocapnoise_test(frame_blocks_test SOURCES frame_blocks_test.cc LIBS mocapnoise_server)
  mocapnoise_test(block_cache_test SOURCES block_cache_test.cc LIBS mocapnoise_server)
  mocapnoise_test(block_spooler_test SOURCES block_spooler_test.cc LIBS mocapnoise_server)
  mocapnoise_test(frames_file_test SOURCES frames_file_test.cc LIBS mocapnoise_server)
  mocapnoise_test(worker_pool_test SOURCES worker_pool_test.cc LIBS mocapnoise_server)
  mocapnoise_test(error_status_test SOURCES error_status_test.cc LIBS mocapnoise_server)
  mocapnoise_test(dynamic_cost_test SOURCES dynamic_cost_test.cc LIBS mocapnoise_server)
  mocapnoise_test(documented_contracts_test SOURCES documented_contracts_test.cc LIBS mocapnoise_server)
  mocapnoise_test(room_metrics_test SOURCES room_metrics_test.cc LIBS mocapnoise_server)
  mocapnoise_test(room_words_test SOURCES room_words_test.cc LIBS mocapnoise_server)
  mocapnoise_test(disk_reserve_test SOURCES disk_reserve_test.cc LIBS mocapnoise_server)
  mocapnoise_test(web_auth_test SOURCES web_auth_test.cc LIBS mocapnoise_server)
  mocapnoise_test(web_compress_test SOURCES web_compress_test.cc LIBS mocapnoise_server ZLIB::ZLIB)
  mocapnoise_test(web_connections_test SOURCES web_connections_test.cc LIBS mocapnoise_server)
  mocapnoise_test(web_jobs_api_test SOURCES web_jobs_api_test.cc LIBS mocapnoise_server)
  mocapnoise_test(web_query_test SOURCES web_query_test.cc LIBS mocapnoise_server)
  mocapnoise_test(web_login_throttle_test SOURCES web_login_throttle_test.cc LIBS mocapnoise_server)
  mocapnoise_test(loopback_test SOURCES loopback_test.cc LIBS mocapnoise_api)
endif()

# The installed package as a lab would use it (like {fmt}'s find-package test): install this
# build into a temporary prefix, then configure, build and run tests/consumer against it.
if(MOCAPNOISE_INSTALL)
  set(consumer_dir ${CMAKE_CURRENT_BINARY_DIR}/consumer)
  add_test(NAME consumer_install
           COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${consumer_dir}/prefix)
  set_tests_properties(consumer_install PROPERTIES FIXTURES_SETUP mocapnoise_installed)
  # A sanitized core needs the sanitizer runtime at link time (not part of the package).
  set(consumer_link_flags "")
  if(MOCAPNOISE_SANITIZE)
    set(consumer_link_flags "-fsanitize=address,undefined")
  elseif(MOCAPNOISE_SANITIZE_THREAD)
    set(consumer_link_flags "-fsanitize=thread")
  endif()
  add_test(NAME consumer
           COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumer
                   ${consumer_dir}/build --build-generator ${CMAKE_GENERATOR}
                   --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                   --build-options -DCMAKE_PREFIX_PATH=${consumer_dir}/prefix
                                   -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
                                   -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
                                   -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
                                   -DCMAKE_EXE_LINKER_FLAGS=${consumer_link_flags}
                   --test-command ${consumer_dir}/build/consumer)
  set_tests_properties(consumer PROPERTIES FIXTURES_REQUIRED mocapnoise_installed TIMEOUT 300)
endif()

# The tree configures without the CLI and without the service (issue 17 defect 7: the tests
# referred to the CLI target unconditionally). Configure only: a few seconds each.
foreach(variant MOCAPNOISE_BUILD_CLIENT MOCAPNOISE_BUILD_SERVICE)
  add_test(NAME configure_without_${variant}
           COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR}
                   -B ${CMAKE_CURRENT_BINARY_DIR}/configure-without-${variant} -G Ninja
                   -D${variant}=OFF -DMOCAPNOISE_BUILD_BENCHMARKS=OFF)
  set_tests_properties(configure_without_${variant} PROPERTIES TIMEOUT 120)
endforeach()

# Without ../shared/refdata a reference test fails in a -DMOCAPNOISE_REQUIRE_REFDATA=ON build
# (CI) and skips otherwise (issue 17 defect 7: it passed by skipping in CI too).
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/no-refdata/cwd)
add_test(NAME refdata_absent COMMAND stable32_test --gtest_filter=Hp8663a.*
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/no-refdata/cwd)
set_tests_properties(refdata_absent PROPERTIES WILL_FAIL ${MOCAPNOISE_REQUIRE_REFDATA})
# Noise identification's lag-1 chain (issue 11 goal 2) against the materialised procedure; the
# internal header is reached through the core directory.
mocapnoise_test(acf_chain_test SOURCES acf_chain_test.cc LIBS mocapnoise_core Eigen3::Eigen)
target_include_directories(acf_chain_test PRIVATE ${PROJECT_SOURCE_DIR}/core)
