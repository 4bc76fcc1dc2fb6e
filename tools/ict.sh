#!/usr/bin/env bash
# Unpacks the ICT-FaceKit archive (MIT; never committed to this repository) into
# build/data once and prints the folder. Archive: $AUFACE_ICT_ARCHIVE, default
# ../shared/ict-facekit/ICT-FaceKit.tar.xz beside the checkout. Prints nothing and exits 1
# when there is no archive.
set -euo pipefail
cd "$(dirname "$0")/.."
archive="${AUFACE_ICT_ARCHIVE:-../shared/ict-facekit/ICT-FaceKit.tar.xz}"
dest="build/data"
if [ ! -f "$dest/ICT-FaceKit/FaceXModel/vertex_indices.json" ]; then
  [ -f "$archive" ] || exit 1
  mkdir -p "$dest"
  tar -xJf "$archive" -C "$dest"
fi
echo "$PWD/$dest/ICT-FaceKit"
