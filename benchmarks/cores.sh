#!/usr/bin/env bash
# How a sweep should use the cores, measured in one go on the CPU: total env
# steps/s of the default A-SILfD step (Hopper-v5) with one process at all N threads against N
# processes at 1 thread each, side by side, as a sweep with `resources: {cpu: 1}` runs them.
#
#   bash benchmarks/cores.sh        # N = the machine's cores (nproc); STEPS, REPEATS to change
#
# Prints a Markdown table. Run it on an otherwise idle machine; it takes a few minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
N="${N:-$(nproc)}" STEPS="${STEPS:-400}" REPEATS="${REPEATS:-3}"
one() {  # threads precision → the env steps/s of one process
  python3 benchmarks/throughput.py --device cpu --precisions "$2" --threads "$1" --steps "$STEPS" \
    --repeats "$REPEATS" --algos asilfd --networks default --no-ensemble | awk -F'|' '/^\| asilfd/ {print $5}'
}
lscpu | awk -F: '/Model name/ {gsub(/^ +/, "", $2); print "CPU: " $2}'
echo "| precision | layout | env steps/s per process | total env steps/s |"
echo "|---|---|---|---|"
for precision in fp32 bf16; do
  rate=$(one "$N" "$precision" | tr -d ' ')
  echo "| $precision | 1 process × $N threads | $rate | $rate |"
  dir=$(mktemp -d) pids=()
  for i in $(seq "$N"); do one 1 "$precision" > "$dir/$i" & pids+=($!); done
  for pid in "${pids[@]}"; do wait "$pid"; done  # set -e: a failed process stops the script
  for f in "$dir"/*; do [ -s "$f" ] || { echo "a process printed no rate ($f)" >&2; exit 1; }; done
  rates=$(cat "$dir"/* | tr -d ' ' | paste -sd' ')
  total=$(echo "$rates" | tr ' ' '\n' | awk '{s += $1} END {printf "%.1f", s}')
  echo "| $precision | $N processes × 1 thread | $rates | $total |"
done
