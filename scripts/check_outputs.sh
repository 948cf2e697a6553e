#!/usr/bin/env bash
# The byte-identical check of a refactor: run the user-facing outputs on fixed seeds into DIR,
# then compare two such directories.
#
#   bash scripts/check_outputs.sh run DIR [--quick]   # outputs of the code this checkout runs
#   bash scripts/check_outputs.sh diff DIR_A DIR_B    # exit 1 and list every file that differs
#
# Outputs: predict --json, predict --json --whole and complete --json on the logs of
# `dataset generate --n 40 --seed 2` (exported as one CSV per motion; positions integrated for
# complete), the demo's flight.jsonl for seeds 0-2, and the steady and intermittent studies'
# trials.csv (--pilots 4 --trials 2 --seed 0; skipped with --quick). The package comes from
# this checkout (PYTHONPATH=src), the Python from .venv/ (or $PYTHON).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=$(realpath -ms "${PYTHON:-.venv/bin/python}")
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}"
A3D=("$PY" -m autocomplete3d)

case "${1:-}" in
  run)
    out=$(realpath -m "$2"); quick=${3:-}
    mkdir -p "$out"
    data="$out/data"
    if [ ! -d "$data" ]; then
      "${A3D[@]}" dataset generate --n 40 --seed 2 --out "$out/generated" --workers 2 >/dev/null
      "${A3D[@]}" dataset export "$out/generated" --csv "$data" >/dev/null  # a CSV per motion
      rm -rf "$out/generated"
    fi
    mapfile -t vel < <(find "$data" -name '*.csv' -path '*motions*' | sort | head -40)
    if [ "${#vel[@]}" -eq 0 ]; then mapfile -t vel < <(find "$data" -name '*.csv' | sort | head -40); fi
    # position logs t,x,y,z integrated from the velocity logs (the same file names)
    mkdir -p "$out/pos"
    "$PY" - "$out/pos" "${vel[@]}" <<'EOF'
import sys
from pathlib import Path
import numpy as np
out = Path(sys.argv[1])
for f in sys.argv[2:]:
    a = np.genfromtxt(f, delimiter=",", names=True)
    t = a["t"]; v = np.stack([a["vx"], a["vy"], a["vz"]], axis=1)
    dt = np.diff(t, prepend=t[0])
    p = np.cumsum(v * dt[:, None], axis=0)
    np.savetxt(out / Path(f).name, np.column_stack([t, p]), delimiter=",", header="t,x,y,z",
               comments="", fmt="%.9g")
EOF
    (cd "$out" && "${A3D[@]}" predict --json --workers 1 "${vel[@]}" > predict.jsonl || true)
    (cd "$out" && "${A3D[@]}" predict --json --whole --workers 1 "${vel[@]}" > predict_whole.jsonl || true)
    (cd "$out" && "${A3D[@]}" complete --json pos/*.csv > complete.jsonl || true)
    sed -i "s#$data#DATA#g" "$out"/predict*.jsonl
    for s in 0 1 2; do
      "${A3D[@]}" demo --seed "$s" --out "$out/demo$s" >/dev/null || true  # 1: nothing accepted
      mv "$out/demo$s/flight.jsonl" "$out/demo$s.jsonl"; rm -rf "$out/demo$s"
    done
    if [ "$quick" != "--quick" ]; then
      for style in steady intermittent; do
        "${A3D[@]}" study --pilots 4 --trials 2 --seed 0 --out "$out/study_$style" \
          --workers 2 --backend local --pilot-style "$style" >/dev/null
        mv "$out/study_$style/trials.csv" "$out/trials_$style.csv"; rm -rf "$out/study_$style"
      done
    fi
    ls -l "$out"
    ;;
  diff)
    a=$2; b=$3; rc=0
    for f in "$a"/*.jsonl "$a"/*.csv; do
      [ -e "$f" ] || continue
      n=$(basename "$f")
      if ! cmp -s "$f" "$b/$n"; then echo "differs: $n"; rc=1; else echo "same:    $n"; fi
    done
    exit $rc
    ;;
  *)
    sed -n 2,12p "$0"; exit 2 ;;
esac
