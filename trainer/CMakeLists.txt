# The training side as a library that the program (app/), the tests and the benchmarks link.
# Its districts, each a folder and a namespace (auface::<folder>), in layer order
# (tools/check_layers.sh):
#   objective (the shared objective, stages, the face head), data (batches, datasets,
#   importers, synthetic sets) < fit (the fitter, landmark solver, sequences) < results (photo
#   input, the results writer, the HTML report) < train (the run, the step, its config, the
#   predictor).
add_library(auface_train STATIC
  objective/objective.cpp
  objective/head.cpp
  data/dataset.cpp
  data/importers.cpp
  data/synth.cpp
  fit/fitter.cpp
  fit/landmark_solver.cpp
  fit/sequence.cpp
  results/photo_input.cpp
  results/face_results.cpp
  results/report.cpp
  train/config.cpp
  train/train_step.cpp
  train/run.cpp
  train/checkpoint_info.cpp
  train/predictor.cpp
)
target_include_directories(auface_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(auface_train PUBLIC auface_engine auface_eval PRIVATE auface_warnings Eigen3::Eigen ${YAML_CPP_LIBRARIES})

# Text files that `auface report` writes into its page, embedded at configure time as raw
# strings: auface_embed_text(TARGET SYMBOL FILE) defines `const char* const SYMBOL`.
function(auface_embed_text target symbol file)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
  file(READ ${file} text)
  string(FIND "${text}" ")auface_embed\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "auface: ${file} contains the raw-string delimiter; change it in trainer/CMakeLists.txt")
  endif()
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${file})
  set(out ${CMAKE_CURRENT_BINARY_DIR}/generated/${symbol}.cpp)
  file(CONFIGURE OUTPUT ${out}
       CONTENT "// Generated from ${rel}.\nextern const char* const ${symbol};\nconst char* const ${symbol} = R\"auface_embed(@text@)auface_embed\";\n"
       @ONLY)
  target_sources(${target} PRIVATE ${out})
endfunction()
# The charting library (assets/vendor/chart.js) and the page itself (assets/report/page.html).
auface_embed_text(auface_train kAufaceChartJs ${PROJECT_SOURCE_DIR}/assets/vendor/chart.js/chart.umd.js)
auface_embed_text(auface_train kAufaceReportPage ${PROJECT_SOURCE_DIR}/assets/report/page.html)
