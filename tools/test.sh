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
# ICT-FaceKit for the face-model tests (they skip without it; CI must have it).
if [ -z "${AUFACE_ICT_DIR:-}" ]; then
  if dir=$(bash tools/ict.sh); then
    export AUFACE_ICT_DIR="$dir"
  elif [ -n "${CI:-}" ]; then
    echo "test: CI needs the ICT-FaceKit archive (../shared/ict-facekit/ICT-FaceKit.tar.xz or \$AUFACE_ICT_ARCHIVE)" >&2
    exit 1
  else
    echo "test: ICT-FaceKit not found: its tests will be skipped (set AUFACE_ICT_DIR or AUFACE_ICT_ARCHIVE)" >&2
  fi
fi
# The two Debian portraits for the front-end tests (they skip without them; CI must have them).
if [ -z "${AUFACE_PORTRAITS_DIR:-}" ]; then
  if dir=$(bash tools/portraits.sh); then
    export AUFACE_PORTRAITS_DIR="$dir"
  elif [ -n "${CI:-}" ]; then
    echo "test: CI needs the portraits (tools/portraits.sh: apt-get download python3-skimage python-matplotlib-data)" >&2
    exit 1
  else
    echo "test: portraits not found: the front-end tests on real photos will be skipped" >&2
  fi
fi
ctest --test-dir build --output-on-failure -j "$(nproc)" "$@"
