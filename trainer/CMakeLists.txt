# The training side as a library (the objective, the fit, stages, photo input) that the CLI,
# the tests and the benchmarks link; the `auface` executable is the CLI on top of it.
add_library(auface_train STATIC objective.cpp fitter.cpp train_step.cpp photo_input.cpp face_results.cpp dataset.cpp synth.cpp config.cpp
  trainer.cpp)
target_include_directories(auface_train PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(auface_train PUBLIC auface_engine PRIVATE auface_warnings ${YAML_CPP_LIBRARIES})

add_executable(auface main.cpp cli_devices.cpp cli_model.cpp cli_render.cpp cli_fit.cpp cli_prior.cpp cli_net.cpp
  cli_landmarks.cpp cli_train.cpp cli_reconstruct.cpp cli_eval.cpp)
target_link_libraries(auface PRIVATE auface_train auface_eval CLI11::CLI11 auface_warnings)
