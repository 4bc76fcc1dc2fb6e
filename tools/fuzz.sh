#!/usr/bin/env bash
# Fuzzes one of auface's parsers with libFuzzer (clang, ASan + UBSan):
#   bash tools/fuzz.sh TARGET SECONDS     TARGET: pts landmarks3d obj csv params prior
#                                         safetensors model config manifest, or all
#   bash tools/fuzz.sh TARGET runs:N      a fixed, repeatable run: seed 1, N executions
#                                         (CI: `all runs:30000`, so a run cannot pass or fail
#                                         by luck; a time budget explores new inputs each time)
#   bash tools/fuzz.sh configure          only configures ./build-fuzz (tools/test.sh --sanitize
#                                         builds and runs the unit tests there too)
# Builds ./build-fuzz (clang, AUFACE_FUZZ=ON) the first time, starts from the seed corpus in
# tests/fuzz/corpus/TARGET (copied; new inputs land in build-fuzz/corpus/TARGET) and stops
# after SECONDS. Exit status: 0 clean, else the fuzzer's (a crash input is saved as
# build-fuzz/crash-*; rerun it with build-fuzz/tests/fuzz/fuzz_TARGET FILE).
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: tools/fuzz.sh TARGET SECONDS}
seconds=${2:-30}
targets=(pts landmarks3d obj csv params prior safetensors model config manifest predictor)
if [ "$target" = all ]; then
  for t in "${targets[@]}"; do bash "$0" "$t" "$seconds"; done
  exit 0
fi
[[ " ${targets[*]} configure " == *" $target "* ]] || { echo "tools/fuzz.sh: unknown target '$target' (${targets[*]}, all, configure)" >&2; exit 2; }
command -v clang++ >/dev/null || { echo "tools/fuzz.sh: clang++ not found: apt-get install clang" >&2; exit 1; }
if [ ! -f build-fuzz/build.ninja ]; then
  # Everything under ASan + UBSan and coverage instrumentation: the fuzz targets and the test
  # suite (not the bench).
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DAUFACE_FUZZ=ON -DAUFACE_BUILD_TESTS=ON -DAUFACE_BUILD_BENCH=OFF >/dev/null
fi
[ "$target" = configure ] && exit 0
cmake --build build-fuzz -j "$(nproc)" --target "fuzz_$target"
corpus=build-fuzz/corpus/$target
mkdir -p "$corpus"
cp -n tests/fuzz/corpus/"$target"/* "$corpus"/ 2>/dev/null || true
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1:suppressions=$PWD/tests/fuzz/asan.supp}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/fuzz/lsan.supp}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
cd build-fuzz
if [[ "$seconds" == runs:* ]]; then
  # Repeatable: the committed seed corpus only (not what earlier local runs added), seed 1.
  runs=${seconds#runs:}
  rm -rf "corpus-fixed/$target" && mkdir -p "corpus-fixed/$target"
  cp ../tests/fuzz/corpus/"$target"/* "corpus-fixed/$target"/
  limits=(-seed=1 -runs="$runs" "corpus-fixed/$target")
  echo "fuzz: $target, $runs executions from seed 1"
else
  limits=(-max_total_time="$seconds" "corpus/$target")
  echo "fuzz: $target for $seconds s"
fi
set +e
./tests/fuzz/fuzz_"$target" "${limits[@]:0:${#limits[@]}-1}" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 \
  -print_final_stats=1 "${limits[@]: -1}" >"fuzz_$target.log" 2>&1
status=$?
set -e
# The summary (executions, coverage, corpus) and, on a finding, the report and its input.
grep -E "^#[0-9]+[[:space:]]+(INITED|DONE)|^stat::(number_of_executed_units|peak_rss_mb)|SUMMARY|ERROR|Test unit written" \
  "fuzz_$target.log" || tail -n 30 "fuzz_$target.log"
[ "$status" = 0 ] || echo "fuzz: $target FAILED (status $status): build-fuzz/fuzz_$target.log" >&2
exit "$status"
