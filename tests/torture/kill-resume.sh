#!/usr/bin/env bash
# Soak test of resume: SIGKILLs `homeo run` at random moments N times (default 50), resuming each
# time, then checks that every trial is done exactly once, the database is intact, no temporary
# file is left, and every metric and trajectory equals an uninterrupted run of the same spec.
#
#   tests/torture/kill-resume.sh [N] [SPEC]     (SPEC defaults to tests/specs/kill-resume.toml, 48 trials)
#
# Needs a built homeo (build/bin/homeo, or $HOMEO) and h5diff (Debian hdf5-tools).
set -euo pipefail
n=${1:-50}
root=$(cd "$(dirname "$0")/../.." && pwd)
homeo=${HOMEO:-$root/build/bin/homeo}
work=$(mktemp -d /tmp/homeo-torture.XXXXXX)
trap 'rm -rf "$work"' EXIT

spec=${2:-$root/tests/specs/kill-resume.toml}

kills=0
for ((i = 0; i < n; i++)); do
  "$homeo" run "$spec" --out "$work/run" -q &
  pid=$!
  sleep "0.$(printf '%03d' $((RANDOM % 400 + 20)))"
  if kill -9 "$pid" 2>/dev/null; then kills=$((kills + 1)); fi
  wait "$pid" 2>/dev/null || true
  done_now=$("$homeo" query "$work/run" "SELECT count(*) FROM trials WHERE status = 'done'" --format csv 2>/dev/null | tail -1 || echo "?")
  echo "kill $kills: $done_now trials done"
done
"$homeo" run "$spec" --out "$work/run" -q
"$homeo" run "$spec" --out "$work/ref" -q

fail=0
check() { if [ "$2" != "$3" ]; then echo "FAIL: $1: '$2' != '$3'"; fail=1; fi; }
q() { "$homeo" query "$1" "$2" --format csv; }
check "integrity" "$(q "$work/run" 'PRAGMA integrity_check' | tail -1)" "ok"
check "not done" "$(q "$work/run" "SELECT count(*) FROM trials WHERE status != 'done'" | tail -1)" "0"
check "duplicates" "$(q "$work/run" 'SELECT count(*) - count(DISTINCT key) FROM trials' | tail -1)" "0"
check "temporary files" "$(find "$work/run" -name '*.tmp' | wc -l)" "0"
metrics="SELECT t.key, m.name, m.value FROM trials t JOIN metrics m ON m.trial_key = t.key ORDER BY 1, 2"
check "metrics" "$(q "$work/run" "$metrics" | md5sum)" "$(q "$work/ref" "$metrics" | md5sum)"
files=0
for f in "$work/ref/trajectories/"*.h5; do
  files=$((files + 1))
  if ! h5diff -q "$f" "$work/run/trajectories/$(basename "$f")" >/dev/null 2>&1; then
    echo "FAIL: trajectory $(basename "$f") differs"
    fail=1
  fi
done
echo "$kills SIGKILLs, $files trajectories compared"
if [ $fail -eq 0 ]; then echo "1 passed, 0 failed"; else echo "0 passed, 1 failed"; exit 1; fi
