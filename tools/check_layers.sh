#!/usr/bin/env bash
# Checks that includes run one way (docs/conventions.md, "Layers"): a file may include its
# own folder and the layers below its own, never a layer above it or beside it.
#   error.h < vk < tensor.h < io < model < ops < {au, render, frontend, eval} < nn < trainer
# tests/, bench/ and tools' fuzz targets sit above everything and are not checked.
set -euo pipefail
cd "$(dirname "$0")/.."

rank_of() {  # layer name -> rank ("" for a path that is not a layer)
  case "$1" in
    error) echo 0 ;; vk) echo 1 ;; tensor) echo 2 ;; io) echo 3 ;; model) echo 4 ;; ops) echo 5 ;;
    au | render | frontend | eval) echo 6 ;; nn) echo 7 ;; trainer) echo 8 ;; *) echo "" ;;
  esac
}
layer_of_include() {  # "ops/gemm.h" -> ops, "tensor.h" -> tensor, "error.h" -> error
  case "$1" in
    */*) echo "${1%%/*}" ;;
    tensor.h) echo tensor ;; error.h) echo error ;; version.h) echo error ;;
    *) echo "" ;;
  esac
}

bad=0
while IFS= read -r f; do
  case "$f" in
    engine/*/*) own=$(basename "$(dirname "$f")") ;;
    engine/tensor.*) own=tensor ;;
    engine/*) own=error ;;
    trainer/*) own=trainer ;;
  esac
  r=$(rank_of "$own")
  while IFS= read -r inc; do
    l=$(layer_of_include "$inc")
    [ -z "$l" ] || [ "$l" = "$own" ] && continue
    ri=$(rank_of "$l")
    [ -z "$ri" ] && continue
    if ((ri >= r)); then
      echo "layers: $f includes \"$inc\" ($l is not below $own)" >&2
      bad=$((bad + 1))
    fi
  done < <(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$f")
done < <(git ls-files 'engine/*.h' 'engine/*.cpp' 'trainer/*.h' 'trainer/*.cpp')

if ((bad)); then
  echo "tools/check_layers.sh: $bad include(s) against the layer order" >&2
  exit 1
fi
echo "layers: includes run one way"
