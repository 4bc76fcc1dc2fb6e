#!/usr/bin/env bash
# The prepared GPU benchmark: on a machine with a GPU and its Vulkan driver (and, optionally,
# python3-torch with CUDA for the PyTorch + cuDNN fp32 peers), about 5 minutes:
#   ceilings.json   copy, axpy, reduce, fma, sgemm ceilings + one fitting step at B = 1, 8, 30
#   conv.json       convolution fwd / input grad / weight grad at ResNet-18 shapes, batch 8
#   resnet50.json   a ResNet-50 training step at batch 30, 224^2, with its planned memory
#   photo.json      a portrait from file to fitted face (needs $AUFACE_PORTRAITS_DIR)
#   fit.json        `auface fit` of one photo as fresh processes: the first (cold) and the median
#                   of the next 4 (warm pipeline cache), wall seconds
#   torch.json      PyTorch on CUDA: the same convolutions and the ResNet-50 step (if available)
#   summary.json    all of the above in one file
# Usage: bash bench/gpu.sh [OUT_DIR] [--quick] (default build/bench-gpu). --quick: small sizes,
# one repetition, one fit (the test `Bench.GpuScriptQuick` runs it so the script cannot rot). Environment: AUFACE_DEVICE picks
# the device; AUFACE_BENCH_MODEL the face model (default build/models/ict_narrow.h5 if present).
# On lavapipe it runs too (about 4 minutes on 2 cores, with the ResNet-50 step at batch 2), so
# the script is tested where no GPU is.
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/bench-gpu quick=()
for arg in "$@"; do
  case "$arg" in
    --quick) quick=(--quick) ;;
    -*) echo "gpu.sh: unknown option '$arg' (use --quick)" >&2; exit 2 ;;
    *) out=$arg ;;
  esac
done
reps() { if ((${#quick[@]})); then echo "--quick --reps 1 --warmup 0"; else echo "--reps $1 --warmup $2"; fi; }
bench=${AUFACE_BENCH_BIN:-build/bench/auface-bench}
auface=${AUFACE_BIN:-build/app/auface}
[ -x "$bench" ] && [ -x "$auface" ] || { echo "gpu.sh: build first (bash tools/setup.sh --no-run)" >&2; exit 2; }
mkdir -p "$out"
model=${AUFACE_BENCH_MODEL:-build/models/ict_narrow.h5}
model_args=()
[ -f "$model" ] && [ -z "${AUFACE_SKIP_LARGE_DATA:-}" ] && model_args=(--model "$model")
py=/usr/bin/python3
[ -x "$py" ] || py=python3

step() {  # name, auface-bench arguments...
  local name=$1
  shift
  echo "gpu.sh: $name ($(date +%T))"
  "$bench" "$@" --json "$out/$name.json" > "$out/$name.txt"
}
# shellcheck disable=SC2046 # reps prints separate arguments
step ceilings "${model_args[@]}" --batch 1 8 30 $(reps 5 2)
# shellcheck disable=SC2046
step conv --filter conv $(reps 5 1)
# A CPU device (lavapipe) can neither hold the batch-30 arena in one allocation (2 GiB there)
# nor run it in minutes: it runs the same step at batch 2, once, to test the script.
rn_batch=30 rn_reps=($(reps 3 1))
if "$py" -c "import json, sys; sys.exit(0 if json.load(open('$out/ceilings.json'))['device']['type'] == 'cpu' else 1)"; then
  echo "gpu.sh: a CPU device: the ResNet-50 step at batch 2, one repetition (a GPU runs batch 30)"
  rn_batch=2 rn_reps=($(reps 1 0))
fi
step resnet50 --filter resnet_step --arch resnet50 --batch "$rn_batch" "${rn_reps[@]}"
if [ -n "${AUFACE_PORTRAITS_DIR:-}" ]; then
  # shellcheck disable=SC2046
  step photo --filter photo "${model_args[@]}" $(reps 3 1)
  photo="$AUFACE_PORTRAITS_DIR/astronaut.png"
else
  echo "gpu.sh: no \$AUFACE_PORTRAITS_DIR (bash tools/portraits.sh prints one): no photo benchmarks"
  photo=""
fi

if [ -n "$photo" ] && ((${#model_args[@]})); then
  echo "gpu.sh: auface fit ($(date +%T))"
  times=()
  runs=5
  ((${#quick[@]})) && runs=1
  for ((i = 0; i < runs; ++i)); do
    rm -rf "$out/fit_run"
    t0=$(date +%s%N)
    "$auface" fit --model "$model" "$photo" -o "$out/fit_run" > "$out/fit.txt" 2>&1
    t1=$(date +%s%N)
    times+=("$(((t1 - t0) / 1000000))")
  done
  "$py" - "$out/fit.json" "${times[@]}" <<'PY'
import json, statistics, sys
t = [int(x) / 1000 for x in sys.argv[2:]]  # ms -> s
json.dump({"what": "auface fit of astronaut.png, fresh processes", "cold_s": t[0],
           "warm_median_s": statistics.median(t[1:]) if len(t) > 1 else None, "all_s": t}, open(sys.argv[1], "w"), indent=2)
PY
fi

if "$py" -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 1)" 2>/dev/null; then
  echo "gpu.sh: PyTorch CUDA peers ($(date +%T))"
  convs=$("$py" -c "import json; r = json.load(open('$out/conv.json'))['results']; print(json.dumps([[s['sizes'][k] for k in ('N', 'Cin', 'HW', 'HW', 'Cout', 'k', 's', 'p')] for s in r if s['kernel'].startswith('conv_fwd')]))" 2>/dev/null || echo "")
  "$py" bench/torch_nn.py --device cuda --arch resnet50 --step 30,224 ${convs:+--convs "$convs"} --reps 5 > "$out/torch.json"
else
  echo "gpu.sh: no PyTorch with CUDA here: no PyTorch peers"
fi

"$py" - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
summary = {}
for name in ("ceilings", "conv", "resnet50", "photo", "fit", "torch"):
    path = os.path.join(out, name + ".json")
    if os.path.exists(path):
        summary[name] = json.load(open(path))
json.dump(summary, open(os.path.join(out, "summary.json"), "w"), indent=1)
print("gpu.sh: wrote", os.path.join(out, "summary.json"), "with", ", ".join(summary))
# Complete means: the three device parts present, every result verified and timed.
bad = [n for n in ("ceilings", "conv", "resnet50") if n not in summary]
for name in ("ceilings", "conv", "resnet50", "photo"):
    for r in summary.get(name, {}).get("results", []):
        if not r.get("verified") or r.get("metric", {}).get("value", 0) <= 0:
            bad.append(name + ": " + r.get("kernel", "?"))
if bad:
    print("gpu.sh: incomplete or unverified:", "; ".join(bad), file=sys.stderr)
    sys.exit(1)
PY
