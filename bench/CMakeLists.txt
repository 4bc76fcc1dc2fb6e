add_executable(auface-bench main.cpp harness.cpp bench_core.cpp bench_ops.cpp bench_nn.cpp bench_eval.cpp bench_data.cpp)
target_link_libraries(auface-bench PRIVATE auface_train CLI11::CLI11 auface_warnings)
target_compile_definitions(auface-bench PRIVATE AUFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
