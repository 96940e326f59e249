# mocapnoise_core: readers, channels, cleaning, stability, statistics. Depends on Eigen and
# NLopt only (no gRPC, protobuf or logging sinks).
add_library(mocapnoise_core STATIC
  io/error.cc
  io/text_util.cc
  io/text_tracks.cc
  io/csv_reader.cc
  io/vicon_csv.cc
  io/plain_csv.cc
  io/pose_columns.cc
  io/vicon_segments.cc
  io/qtm_tsv.cc
  io/trc_reader.cc
  io/series_reader.cc
  io/c3d_parameters.cc
  io/c3d_decode.cc
  io/c3d_deferred.cc
  io/c3d_reader.cc
  io/c3d_units.cc
  io/time_column.cc
  io/column_units.cc
  io/c3d_writer.cc
  io/csv_writer.cc
  io/read_recording.cc
  io/recording_format.cc
  stability/estimators.cc
  stability/fused.cc
  stability/confidence.cc
  stability/noise_id.cc
  stability/acf_chain.cc
  stability/tau_grid.cc
  stability/dynamic.cc
  stability/change_points.cc
  util/mapped_file.cc
  util/parallel.cc
  util/format.cc
  util/cpu_features.cc
  signal/hampel.cc
  signal/welch.cc
  signal/real_fft.cc
  channels/channels.cc
  body/so3.cc
  body/kabsch.cc
  body/reference_shape.cc
  body/rigid_body.cc
  body/body_definition.cc
  body/body_channels.cc
  body/pose_series.cc
  body/pose_rotations.cc
  body/pose_channels.cc
  body/visible_sets.cc
  signal/pair_stats.cc
  analysis/analyze.cc
  analysis/job_progress.cc
  analysis/static_check.cc
  analysis/body_stillness.cc
  analysis/noise_map.cc
  model/noise_model.cc
  simulate/simulate.cc
  simulate/rigid_body.cc
  fit/nnls.cc
  fit/problem.cc
  fit/polish.cc
  fit/refine.cc
  fit/varpro.cc
  fit/full_params.cc
  fit/sa_aco.cc
  fit/lm.cc
  fit/model_selection.cc
  fit/bootstrap.cc
  fit/avar_correlation.cc
  fit/asymptotic.cc
  fit/whittle.cc
  fit/model_average.cc
  fit/fit.cc
  study/study.cc
  monitor/channel_fingerprint.cc
  monitor/channel_match.cc
  monitor/not_compared.cc
  monitor/room_check.cc
)
add_library(mocapnoise::core ALIAS mocapnoise_core)
# mocapnoise/version.h: the project version, generated into the build tree.
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/mocapnoise/version.h @ONLY)
target_include_directories(mocapnoise_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# No public header includes Eigen (header-only): it stays out of the exported interface.
target_link_libraries(mocapnoise_core PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen> NLopt::nlopt
                                              Threads::Threads)
# FFTW for the Welch PSD (signal/real_fft.cc): Debian ships fftw3.pc and no CMake package.
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
target_link_libraries(mocapnoise_core PRIVATE PkgConfig::FFTW3)
target_compile_features(mocapnoise_core PUBLIC cxx_std_20)
target_compile_options(mocapnoise_core PRIVATE -fopenmp-simd)
mocapnoise_apply_warnings(mocapnoise_core)
mocapnoise_apply_sanitizers(mocapnoise_core)
# Exported (cmake/mocapnoise_install.cmake) as mocapnoise::core, like the alias above.
set_target_properties(mocapnoise_core PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME core)
if(MOCAPNOISE_BUILD_FUZZERS)
  target_compile_options(mocapnoise_core PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(mocapnoise_core INTERFACE -fsanitize=address,undefined)
endif()

# mocapnoise_report: the spec words and the analysis JSON shared by the CLI and the server
# (kept out of mocapnoise_core so the numerical library needs no JSON library).
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
add_library(mocapnoise_report STATIC report/escape.cc report/spec_args.cc report/result_json.cc report/model_json.cc
            report/physical.cc report/study_json.cc report/noise_map_json.cc report/analysis_csv.cc)
target_include_directories(mocapnoise_report PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/report/include>)
target_link_libraries(mocapnoise_report PUBLIC mocapnoise_core nlohmann_json::nlohmann_json)
mocapnoise_apply_warnings(mocapnoise_report)
mocapnoise_apply_sanitizers(mocapnoise_report)
