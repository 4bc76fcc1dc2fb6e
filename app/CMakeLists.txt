# The `auface` program: main.cpp, one file per top-level command, and the option helpers they
# share (cli.h). Each command parses its options and calls a named function.
add_executable(auface main.cpp cli.cpp devices.cpp model.cpp render.cpp fit.cpp landmarks.cpp prior.cpp net.cpp
  train.cpp synth.cpp reconstruct.cpp eval.cpp report.cpp data.cpp corpus.cpp summary.cpp)
target_link_libraries(auface PRIVATE auface_train auface_eval CLI11::CLI11 auface_warnings)
