#!/usr/bin/env bash
# Copy the compact record of every finished run directory under SRC into DEST/<run name>/:
# config.yaml, metrics.csv, status.json, provenance.json (the code version, CPU and precision of
# each stretch of training) and trial.json of a sweep trial. Checkpoints and actors stay behind.
# A run that has not finished is skipped, so a chunk can be collected as it goes.
#   bash evidence/collect.sh /path/to/runs evidence/check
set -euo pipefail
src=$1 dest=$2
for status in $(find "$src" -name status.json | sort); do
  run=$(dirname "$status")
  grep -q '"finished"' "$status" || continue
  out="$dest/$(basename "$run")"
  mkdir -p "$out"
  for f in config.yaml metrics.csv status.json provenance.json trial.json; do
    [ -f "$run/$f" ] && cp "$run/$f" "$out/"
  done
  echo "collected $(basename "$run")"
done
