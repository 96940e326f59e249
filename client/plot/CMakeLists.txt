# mocapnoise_plot: the SVG plots of analysis results, a library of its own so that tests and
# mocapnoised's web interface (the job's SVG download) draw what `result --plot` draws. Its
# headers are included as "plot/plot.h". Its own find_package: a service-only build
# (-DMOCAPNOISE_BUILD_CLIENT=OFF) finds nlohmann_json in core/ only, out of this directory's view.
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
add_library(mocapnoise_plot STATIC
  plot.cc
  plot_axes.cc
  plot_baseline.cc
  plot_components.cc
  plot_dynamic.cc
  plot_layout.cc
  plot_legend.cc
  plot_level.cc
  plot_map.cc
  plot_panel.cc
  plot_sinusoid.cc
  plot_study.cc
  plot_text.cc
  plot_units.cc)
target_include_directories(mocapnoise_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(mocapnoise_plot PUBLIC mocapnoise_core mocapnoise_report nlohmann_json::nlohmann_json)
mocapnoise_apply_warnings(mocapnoise_plot)
mocapnoise_apply_sanitizers(mocapnoise_plot)
