#!/usr/bin/env bash
# What recording costs in memory and on disk, by mode (docs/reference.md, "Recording for the field"): the
# default walk for SECONDS of the run (default 600) in lockstep, at 100 Hz with the 3D view,
# recorded continuously, as a series of 60 s parts within a budget of BUDGET_MB (default 50), and
# as a flight recorder keeping 30 s. Prints a row a mode: the launcher's peak resident memory
# (GNU time), what the flight recorder held at most, the files kept and their size, the parts
# rotated away, and the run's wall time.
# Usage: scripts/recording-bench.sh [SECONDS] [BUDGET_MB]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
budget=${2:-50}
ticks=$((seconds * 100))
hexapod=target/release/hexapod
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-12s %9s %9s %6s %9s %8s %7s\n' mode peak_MB held_MB files kept_MB rotated wall_s
for mode in continuous series snapshot; do
  dir="$out/$mode"
  mkdir -p "$dir"
  case $mode in
    continuous) extra=() ;;
    series) extra=(--split-s 60 --max-total-mb "$budget") ;;
    snapshot) extra=(--snapshot) ;;
  esac
  /usr/bin/time -f '%M' -o "$dir/rss" "$hexapod" run --lockstep \
    --scenario configs/scenarios/walk-short.toml --ticks "$ticks" \
    --record "$dir/run.mcap" --json "${extra[@]}" >"$dir/summary.json" 2>"$dir/err" || {
    cat "$dir/err" >&2
    exit 1
  }
  # The last snapshot is asked for at the end: a flight recorder with nothing to report
  # writes nothing, so its held memory is the row's point.
  python3 - "$dir" "$mode" <<'PY'
import json, os, sys
d, mode = sys.argv[1], sys.argv[2]
s = json.loads(open(f"{d}/summary.json").read().strip().splitlines()[-1])
rss_mb = int(open(f"{d}/rss").read().split()[-1]) / 1024
files = [f for f in os.listdir(d) if f.endswith(".mcap") and not os.path.islink(f"{d}/{f}")]
kept = sum(os.path.getsize(f"{d}/{f}") for f in files) / 2**20
held = s.get("snapshot_held_peak_bytes", 0) / 2**20
print(f"{mode:<12} {rss_mb:9.1f} {held:9.1f} {len(files):6d} {kept:9.1f} {s['recording_rotated']:8d} {s['wall_s']:7.1f}")
PY
done
