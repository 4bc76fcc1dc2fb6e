# libFuzzer targets (AUFACE_FUZZ=ON, clang): fuzz_<parser>, each with its seed corpus in
# tests/fuzz/corpus/<parser>. Run them with tools/fuzz.sh TARGET SECONDS.
set(AUFACE_FUZZ_TARGETS pts landmarks3d obj csv params prior safetensors model config manifest predictor)
foreach(t ${AUFACE_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_targets.cpp)
  target_compile_definitions(fuzz_${t} PRIVATE AUFACE_FUZZ_TARGET="${t}")
  target_link_libraries(fuzz_${t} PRIVATE auface_train auface_eval auface_dlib)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
add_custom_target(fuzz_all DEPENDS ${AUFACE_FUZZ_TARGETS_LIST})
foreach(t ${AUFACE_FUZZ_TARGETS})
  add_dependencies(fuzz_all fuzz_${t})
endforeach()
