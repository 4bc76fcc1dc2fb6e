#!/usr/bin/env bash
# Runs the test suite: on lavapipe (Mesa's CPU Vulkan driver), with the Khronos validation
# layer on (a validation message fails the test that caused it). Builds first if needed.
# Set AUFACE_TEST_ON_GPU=1 to run on the device auface would choose instead of lavapipe.
# Extra arguments go to ctest (e.g. -R Sum, -V).
#   tools/test.sh --sanitize [ctest args]   the same suite built with clang, AddressSanitizer
#     and UBSan in ./build-fuzz (tools/fuzz.sh's build), without the tests that need the
#     large model or the portraits (they skip): a sanitizer report fails the test.
set -euo pipefail
cd "$(dirname "$0")/.."

build=build
if [ "${1:-}" = --sanitize ]; then
  shift
  # The clang build that the fuzz targets use (tools/fuzz.sh configures it).
  build=build-fuzz
  bash tools/fuzz.sh configure
  # Memory errors and undefined behaviour fail; leak checking is off here: lavapipe and the
  # validation layer leak a few blocks per process, which LeakSanitizer attributes to an
  # "<unknown module>" once the loader has unloaded them (the CLI's processes), so no
  # suppression can name them. The parsers are leak-checked under the fuzzers instead.
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  unset AUFACE_ICT_DIR AUFACE_PORTRAITS_DIR
  export AUFACE_SKIP_LARGE_DATA=1
elif [ ! -f build/build.ninja ]; then
  bash tools/setup.sh --no-run
fi
cmake --build "$build" -j "$(nproc)"

export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
if [ -z "${AUFACE_TEST_ON_GPU:-}" ]; then
  icd="/usr/share/vulkan/icd.d/lvp_icd.$(uname -m).json"
  [ -f "$icd" ] || { echo "test: lavapipe not found ($icd): apt-get install mesa-vulkan-drivers" >&2; exit 1; }
  export VK_DRIVER_FILES="$icd" VK_ICD_FILENAMES="$icd"
fi
# Test data that cannot be committed: exported when its script finds it; the tests that need
# it skip without it, except in CI, which must have it.
#   need_data VARIABLE SCRIPT WHAT-IT-IS HOW-TO-GET-IT
need_data() {
  local var=$1 script=$2 what=$3 how=$4 dir
  [ -n "${!var:-}" ] && return 0
  [ -n "${AUFACE_SKIP_LARGE_DATA:-}" ] && return 0
  if dir=$(bash "$script"); then
    export "$var=$dir"
  elif [ -n "${CI:-}" ]; then
    echo "test: CI needs $what ($how)" >&2
    exit 1
  else
    echo "test: $what not found: the tests that need it will be skipped ($how)" >&2
  fi
}
need_data AUFACE_ICT_DIR tools/ict.sh "the ICT-FaceKit archive" \
  "../shared/ict-facekit/ICT-FaceKit.tar.xz, or set AUFACE_ICT_DIR or AUFACE_ICT_ARCHIVE"
need_data AUFACE_PORTRAITS_DIR tools/portraits.sh "the two Debian portraits" \
  "tools/portraits.sh: apt-get download python3-skimage python-matplotlib-data"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" "$@"
