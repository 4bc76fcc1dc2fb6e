add_executable(auface main.cpp cli_devices.cpp cli_model.cpp cli_render.cpp cli_fit.cpp cli_prior.cpp cli_net.cpp
  cli_landmarks.cpp photo_input.cpp)
target_link_libraries(auface PRIVATE auface_engine CLI11::CLI11 auface_warnings)
