#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine for auface and runs the main job:
#   1. installs the build and run-time packages (needs root or sudo, only if some are missing),
#   2. configures and builds everything into ./build,
#   3. runs the main job: `auface devices` (the Vulkan devices auface sees and the one it
#      chooses); imports ICT-FaceKit into build/models/ict_narrow.h5 (tools/ict.sh); renders a
#      face from assets/demo_params.json and fits it from the mean face (build/demo/fit:
#      params.json, mesh_0.obj, overlay_0.png, report.json); renders the AU masks; fits the
#      raw astronaut.png portrait (Debian python3-skimage) from detection to AUs
#      (build/demo/astronaut: overlay_0.png, shape_0.png, mask_0.png, aus.csv, ...).
# Options: --werror (warnings are errors, as in CI), --no-run (skip step 3).
set -euo pipefail
cd "$(dirname "$0")/.."

werror=OFF
run=1
for arg in "$@"; do
  case "$arg" in
    --werror) werror=ON ;;
    --no-run) run=0 ;;
    *) echo "tools/setup.sh: unknown option '$arg' (use --werror, --no-run)" >&2; exit 2 ;;
  esac
done

# What each package is for: docs/README.md, "Dependencies".
packages=(
  cmake ninja-build g++ git
  libvulkan-dev glslang-tools libglm-dev
  mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  libcli11-dev nlohmann-json3-dev libgtest-dev
  libhdf5-dev libeigen3-dev libopenimageio-dev xz-utils
  libdlib-dev libdlib-data ffmpeg python3
  pkg-config libavformat-dev libavcodec-dev libswscale-dev libavutil-dev
  libyaml-cpp-dev
  libopen3d-dev libcoin-dev
  clang-format
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=""
  if [ "$(id -u)" != 0 ]; then
    command -v sudo >/dev/null || { echo "setup: run as root or install sudo to install: ${missing[*]}" >&2; exit 1; }
    sudo=sudo
  fi
  $sudo apt-get update
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAUFACE_WERROR="$werror" ${AUFACE_CMAKE_ARGS:-}
cmake --build build -j "$(nproc)"

if ((run)); then
  export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
  ./build/app/auface devices
  # The face model: ICT-FaceKit imported with the paper's AU masks and templates.
  if ict=$(bash tools/ict.sh); then
    mkdir -p build/models build/demo
    ./build/app/auface model import-ict "$ict" -o build/models/ict_narrow.h5
    # A synthetic photo from known parameters (assets/demo_params.json: the ICT narrow model's
    # 100 identity modes), then the analysis-by-synthesis fit of it from the mean face.
    ./build/app/auface render --model build/models/ict_narrow.h5 --params assets/demo_params.json \
      -o build/demo/target.png --landmarks-out build/demo/target.pts --mesh-out build/demo/target.obj
    ./build/app/auface fit --model build/models/ict_narrow.h5 build/demo/target.png \
      --landmarks build/demo/target.pts --landmark-embedding model -o build/demo/fit
    ./build/app/auface model render-masks build/models/ict_narrow.h5 -o build/demo/masks
    # A real photo, raw: dlib finds the face, the fit runs on the aligned crop, the results
    # come back in the photo's frame (overlay, shape picture, skin mask, aus.csv).
    if portraits=$(bash tools/portraits.sh); then
      ./build/app/auface fit --model build/models/ict_narrow.h5 "$portraits/astronaut.png" -o build/demo/astronaut
    else
      echo "setup: the Debian portraits could not be fetched; skipping the photo fit"
    fi
  else
    echo "setup: no ICT-FaceKit archive found (AUFACE_ICT_ARCHIVE); writing the procedural test model instead"
    mkdir -p build/models
    ./build/app/auface model make-test -o build/models/test_model.h5
  fi
fi
