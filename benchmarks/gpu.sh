#!/usr/bin/env bash
# The GPU path, measured in one go: env steps/s of the default A-SILfD step (Hopper-v5) on one
# GPU with 1, 4 and 8 trials sharing it (fp32 and bf16), the same step with its batches gathered
# on the host (before the device mirror), plus the same machine's CPU at 1 thread for scale. Each trial is one process, as a sweep with fractional `resources.gpu` runs them.
#
#   bash benchmarks/gpu.sh            # on a machine with a CUDA GPU and this package installed
#
# A bare machine without gymnasium/mujoco: carry their wheels in .whl/ (see BENCHMARKS.md, "GPU")
# and this script installs them into /tmp/site first. It prints a Markdown table; takes minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
if compgen -G ".whl/*.whl" > /dev/null; then
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site .whl/*.whl
  export PYTHONPATH="/tmp/site:$PWD${PYTHONPATH:+:$PYTHONPATH}"
else
  export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
fi
export HARNESS_DEMOS_DIR="${HARNESS_DEMOS_DIR:-$PWD/shared/demos}"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader || true
STEPS="${STEPS:-1000}"
one() {  # device precision [more options] → the env steps/s of one process
  python3 benchmarks/throughput.py --device "$1" --precisions "$2" --threads 1 --steps "$STEPS" \
    --repeats 1 --algos asilfd --networks default --no-ensemble "${@:3}" | awk -F'|' '/^\| asilfd/ {print $5}'
}
echo "| device | precision | trials sharing it | env steps/s per trial (each) | total env steps/s |"
echo "|---|---|---|---|---|"
for precision in fp32 bf16; do
  for trials in 1 4 8; do
    dir=$(mktemp -d)
    for i in $(seq "$trials"); do one cuda "$precision" > "$dir/$i" & done
    wait
    rates=$(cat "$dir"/* | tr -d ' ' | paste -sd' ')
    total=$(echo "$rates" | tr ' ' '\n' | awk '{s += $1} END {printf "%.0f", s}')
    echo "| cuda | $precision | $trials | $rates | $total |"
  done
done
echo "| cuda, batches gathered on the host (--host-replay) | fp32 | 1 | $(one cuda fp32 --host-replay | tr -d ' ') | |"
echo "| cpu (1 thread) | bf16 | 1 | $(one cpu bf16 | tr -d ' ') | |"
