#!/usr/bin/env bash
# Checks that includes run one way (docs/conventions.md, "Layers"): a file may include its
# own folder and the layers below its own, never a layer above it or beside it.
#   engine:  error.h < vk < tensor.h < io < model < ops < nn < {au, render, frontend, eval}
#   trainer: < {objective, data} < fit < results < train
#   the program: < app
# Each folder of engine/ and trainer/ is a layer (its namespace is auface::<folder>); app/ is
# the `auface` program. tests/, bench/ and tools' fuzz targets sit above everything and are not
# checked. A folder that is not in the order fails the check, so a new one must be placed.
set -euo pipefail
cd "$(dirname "$0")/.."

rank_of() {  # layer name -> rank ("" for a path that is not a layer)
  case "$1" in
    error) echo 0 ;; vk) echo 1 ;; tensor) echo 2 ;; io) echo 3 ;; model) echo 4 ;; ops) echo 5 ;; nn) echo 6 ;;
    au | render | frontend | eval) echo 7 ;;
    objective | data) echo 8 ;; fit) echo 9 ;; results) echo 10 ;; train) echo 11 ;;
    app) echo 12 ;;
    *) echo "" ;;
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
    engine/*/*/* | trainer/*/*/*) own=$(echo "$f" | cut -d/ -f2) ;;
    engine/*/* | trainer/*/*) own=$(basename "$(dirname "$f")") ;;
    engine/tensor.*) own=tensor ;;
    engine/*) own=error ;;
    app/*) own=app ;;
    trainer/*)
      echo "layers: $f is not in a district of trainer/ (objective, data, fit, results, train)" >&2
      bad=$((bad + 1))
      continue
      ;;
  esac
  r=$(rank_of "$own")
  if [ -z "$r" ]; then
    echo "layers: $f is in '$own', which has no place in the layer order (tools/check_layers.sh)" >&2
    bad=$((bad + 1))
    continue
  fi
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
done < <(git ls-files --cached --others --exclude-standard 'engine/*.h' 'engine/*.cpp' 'trainer/*.h' 'trainer/*.cpp' 'app/*.h' 'app/*.cpp')

if ((bad)); then
  echo "tools/check_layers.sh: $bad include(s) or file(s) against the layer order" >&2
  exit 1
fi
echo "layers: includes run one way"
