find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(auface_tests
  vk_test.cpp
  op_check.cpp
  test_context.cpp
  test_memory.cpp
  test_reflect.cpp
  test_recorder.cpp
  test_dense.cpp
  test_cli.cpp
  test_cli_train.cpp
  test_model.cpp
  test_assemble.cpp
  test_project.cpp
  test_losses.cpp
  test_objective.cpp
  test_optim.cpp
  test_landmark_solver.cpp
  test_train.cpp
  test_data.cpp
  test_normals.cpp
  test_shade.cpp
  test_raster.cpp
  test_io.cpp
  test_video.cpp
  test_fit.cpp
  test_sequence.cpp
  test_au.cpp
  test_frontend.cpp
  test_nn_layers.cpp
  test_nn_net.cpp
  test_eval.cpp
  test_reliability.cpp
  test_importers.cpp
)
target_link_libraries(auface_tests PRIVATE auface_train auface_eval GTest::gtest auface_warnings Eigen3::Eigen auface_oiio auface_hdf5 auface_dlib)
target_compile_definitions(auface_tests PRIVATE
  AUFACE_BIN="$<TARGET_FILE:auface>"
  AUFACE_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets"
  AUFACE_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs"
  AUFACE_BENCH_BIN="$<$<TARGET_EXISTS:auface-bench>:$<TARGET_FILE:auface-bench>>")
add_dependencies(auface_tests auface)
if(TARGET auface-bench)
  add_dependencies(auface_tests auface-bench)
endif()
# Every test runs with the Khronos validation layer on; a validation message fails it.
gtest_discover_tests(auface_tests
  PROPERTIES ENVIRONMENT "AUFACE_VALIDATION=1;AUFACE_PIPELINE_CACHE=off"
  DISCOVERY_TIMEOUT 30)

# The conventions that a script can check (docs/conventions.md): includes run one way, and
# the C++ sources match .clang-format (clang-format 14, installed by tools/setup.sh).
add_test(NAME Conventions.Layers COMMAND bash ${PROJECT_SOURCE_DIR}/tools/check_layers.sh)
add_test(NAME Conventions.Format COMMAND bash ${PROJECT_SOURCE_DIR}/tools/format.sh --check)
# No function in trainer/ or app/ over 100 lines beyond the allow-list, no action lambda over 15.
add_executable(auface_function_length ${PROJECT_SOURCE_DIR}/tools/conventions/function_length.cpp)
target_link_libraries(auface_function_length PRIVATE auface_warnings)
add_test(NAME Conventions.FunctionLength
         COMMAND auface_function_length ${PROJECT_SOURCE_DIR} 100
                 ${PROJECT_SOURCE_DIR}/tools/conventions/function_length_allow.txt)
if(TARGET auface-bench)
  # The prepared GPU benchmark at small sizes: it runs here and its JSON is complete.
  add_test(NAME Bench.GpuScriptQuick
           COMMAND env AUFACE_BENCH_BIN=$<TARGET_FILE:auface-bench> AUFACE_BIN=$<TARGET_FILE:auface>
                   bash ${PROJECT_SOURCE_DIR}/bench/gpu.sh ${CMAKE_CURRENT_BINARY_DIR}/gpu_sh_quick --quick)
endif()
