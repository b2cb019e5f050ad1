#!/usr/bin/env bash
# Stage of scripts/test: builds the libFuzzer targets (preset `fuzz`: clang, ASan + UBSan)
# and runs each for a bounded time from its committed seed corpus. Fails on any crash,
# sanitizer report, leak, timeout or out-of-memory.
#   MAGCAL_FUZZ_SECONDS=N   seconds per target (default 60)
#   MAGCAL_FUZZ_KEEP=DIR    keep the corpora libFuzzer grows in DIR/<target> (default: a
#                           temporary folder, removed afterwards)
# Targets are listed by tests/fuzz/CMakeLists.txt in build/fuzz/tests/fuzz/fuzzers.txt;
# each reads its seeds from tests/fuzz/corpus/<target>/.
set -euo pipefail
source "$(dirname "$0")/common.sh"

seconds="${MAGCAL_FUZZ_SECONDS:-60}"
configure_and_build fuzz
fuzz_dir="$MAGCAL_ROOT/build/fuzz/tests/fuzz"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

status=0
while read -r target; do
  [ -n "$target" ] || continue
  seeds="$MAGCAL_ROOT/tests/fuzz/corpus/$target"
  grown="${MAGCAL_FUZZ_KEEP:+$MAGCAL_FUZZ_KEEP/$target}"
  grown="${grown:-$work/corpus-$target}"
  mkdir -p "$grown" "$work/artifacts-$target"
  log "fuzzing $target for ${seconds} s"
  # The first folder receives new inputs; the committed seeds are only read.
  if "$fuzz_dir/$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$work/artifacts-$target/" \
      "$grown" "$seeds" >"$work/$target.log" 2>&1; then
    # E.g. "#123456 DONE cov: 1234 ft: 5678 corp: 90/12Kb ..." and "Done 123456 runs in 30 s".
    grep -E "DONE|^Done" "$work/$target.log" | tail -2 | sed "s/^/  $target: /" >&2
  else
    status=1
    echo "FUZZ FAILURE in $target; last lines of its log:" >&2
    tail -40 "$work/$target.log" >&2
    for crash in "$work/artifacts-$target"/*; do
      [ -e "$crash" ] || continue
      echo "reproducer ${crash##*/} (hex):" >&2
      od -A x -t x1z -N 512 "$crash" >&2
    done
  fi
done <"$fuzz_dir/fuzzers.txt"
exit "$status"
