#!/usr/bin/env bash
# The control path's latency with and without a Foxglove /cmd_vel flood (about 30 000 Twists a
# second from Foxglove's own client library), each in turn, ROUNDS times: real time, 1500
# ticks at 100 Hz, the teleop scenario, unrecorded. Prints a row a run: p50 and p99 of the
# control path (Feedback published to Joints at the link), and the deadline misses. The
# flooding client stands in for the operator's laptop: it is kept off the control CPU (the last
# one, where a placed graph runs its control path), as another machine would be.
# Usage: scripts/teleop-flood-bench.sh [ROUNDS] [extra hexapod run arguments...]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-2}
shift || true
hexapod=target/release/hexapod
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-6s %10s %10s %8s\n' run p50_us p99_us misses
for r in $(seq 1 "$rounds"); do
  for mode in quiet flood; do
    port=$((20000 + RANDOM % 10000))
    "$hexapod" run --scenario configs/scenarios/teleop.toml --ticks 1500 \
      --foxglove "127.0.0.1:$port" --no-record --json "$@" >"$out/$mode.json" 2>/dev/null &
    pid=$!
    if [ "$mode" = flood ]; then
      for _ in $(seq 1 100); do
        (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null && break
        sleep 0.1
      done
      cpus=$(nproc)
      others="0-$((cpus > 1 ? cpus - 2 : 0))"
      taskset -c "$others" node tests/foxglove-client/teleop.mjs "ws://127.0.0.1:$port" 11 1 0.02794 1 30 >/dev/null
    fi
    wait "$pid"
    python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print('%-6s %10.0f %10.0f %8d' % (sys.argv[2], d['latency_p50_us'], d['latency_p99_us'], d['deadline_misses'] or 0))" "$out/$mode.json" "$mode"
  done
done
