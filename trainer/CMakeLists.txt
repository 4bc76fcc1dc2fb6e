# The training side as a library (the objective, the fit, stages, photo input) that the CLI,
# the tests and the benchmarks link; the `auface` executable is the CLI on top of it.
add_library(auface_train STATIC objective.cpp fitter.cpp sequence.cpp landmark_solver.cpp train_step.cpp photo_input.cpp face_results.cpp dataset.cpp synth.cpp config.cpp
  trainer.cpp importers.cpp)
target_include_directories(auface_train PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(auface_train PUBLIC auface_engine auface_eval PRIVATE auface_warnings Eigen3::Eigen ${YAML_CPP_LIBRARIES})

add_executable(auface main.cpp cli_devices.cpp cli_model.cpp cli_render.cpp cli_fit.cpp cli_prior.cpp cli_net.cpp
  cli_landmarks.cpp cli_train.cpp cli_reconstruct.cpp cli_eval.cpp cli_report.cpp cli_data.cpp)
target_link_libraries(auface PRIVATE auface_train auface_eval CLI11::CLI11 auface_warnings)

# The charting library `auface report` inlines (assets/vendor/chart.js), embedded at configure
# time as a raw string.
set(AUFACE_CHARTJS ${PROJECT_SOURCE_DIR}/assets/vendor/chart.js/chart.umd.js)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${AUFACE_CHARTJS})
file(READ ${AUFACE_CHARTJS} AUFACE_CHARTJS_TEXT)
string(FIND "${AUFACE_CHARTJS_TEXT}" ")auface_vendor\"" AUFACE_CHARTJS_CLASH)
if(NOT AUFACE_CHARTJS_CLASH EQUAL -1)
  message(FATAL_ERROR "auface: ${AUFACE_CHARTJS} contains the raw-string delimiter; change it in trainer/CMakeLists.txt")
endif()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/vendor_chartjs.cpp
     CONTENT "// Generated from assets/vendor/chart.js/chart.umd.js.\nextern const char* const kAufaceChartJs;\nconst char* const kAufaceChartJs = R\"auface_vendor(@AUFACE_CHARTJS_TEXT@)auface_vendor\";\n"
     @ONLY)
target_sources(auface_train PRIVATE report.cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/vendor_chartjs.cpp)
