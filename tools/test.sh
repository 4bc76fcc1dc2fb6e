#!/usr/bin/env bash
# Runs the test suite: on lavapipe (Mesa's CPU Vulkan driver), with the Khronos validation
# layer on (a validation message fails the test that caused it). Builds first if needed.
# Set AUFACE_TEST_ON_GPU=1 to run on the device auface would choose instead of lavapipe.
# Extra arguments go to ctest (e.g. -R Sum, -V).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -f build/build.ninja ]; then
  bash tools/setup.sh --no-run
fi
cmake --build build -j "$(nproc)"

export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
if [ -z "${AUFACE_TEST_ON_GPU:-}" ]; then
  icd="/usr/share/vulkan/icd.d/lvp_icd.$(uname -m).json"
  [ -f "$icd" ] || { echo "test: lavapipe not found ($icd): apt-get install mesa-vulkan-drivers" >&2; exit 1; }
  export VK_DRIVER_FILES="$icd" VK_ICD_FILENAMES="$icd"
fi
ctest --test-dir build --output-on-failure -j "$(nproc)" "$@"
