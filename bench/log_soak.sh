#!/usr/bin/env bash
# Longer soak of magcal_log against magcal_sim --pty: does the logger keep up in real
# time? The device drops every line the pty has no room for (about 20 KB, i.e. 0.1 s at
# 5 kHz), as a real UART does; a lost line then shows as a sequence gap. Prints the
# counts; exits non-zero if any line was lost or the CSV differs from what was sent.
#   bench/log_soak.sh [RATE_HZ] [SECONDS]     (default 5000 Hz for 60 s)
# Needs a release build: cmake --preset release && cmake --build build/release
set -euo pipefail
rate="${1:-5000}"
seconds="${2:-60}"
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/build/release/apps"
work="$(mktemp -d /tmp/magcal_log_soak.XXXXXX)"
trap 'kill "$sim_pid" 2>/dev/null || true; rm -rf "$work"' EXIT
samples=$((rate * seconds))

"$bin/magcal_sim/magcal_sim" --pty --rate "$rate" --samples "$samples" --drop-when-full \
  --trajectory tumble --record "$work/sent.csv" >"$work/path" 2>"$work/sim.err" </dev/null &
sim_pid=$!
for _ in $(seq 100); do [ -s "$work/path" ] && break; sleep 0.1; done
pty="$(head -n1 "$work/path")"
status=0
"$bin/magcal_log/magcal_log" -p "$pty" -o "$work/out.csv" --status plain \
  --summary-json "$work/summary.json" 2>"$work/log.err" || status=$?
wait "$sim_pid" || true
cat "$work/sim.err" "$work/log.err"
python3 - "$work" "$samples" <<'PY'
import csv, json, sys
work, samples = sys.argv[1], int(sys.argv[2])
summary = json.load(open(f"{work}/summary.json"))
sent = list(csv.reader(open(f"{work}/sent.csv")))[1:]
logged = [r for r in csv.reader(l for l in open(f"{work}/out.csv") if not l.startswith("#"))][1:]
same = len(sent) == len(logged) and all(
    s[0] == l[4] and all(float(a) == float(b) for a, b in zip(s[1:], l[1:4]))
    for s, l in zip(sent, logged))
print(f"soak: {samples} samples due, {len(sent)} sent, {summary['samples']} logged, "
      f"{summary['seq_missing']} missing, {summary['bad_total']} bad, "
      f"{summary['rate_hz']:.1f} Hz over {summary['elapsed_s']:.1f} s; CSV == sent: {same}")
sys.exit(0 if same and summary["seq_missing"] == 0 and len(sent) == samples else 1)
PY
