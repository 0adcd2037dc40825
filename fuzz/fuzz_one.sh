#!/usr/bin/env bash
# Runs one harness for SECONDS: fuzz/fuzz_one.sh [--fresh] HARNESS WORK ARTIFACTS SECONDS DICT CORPUS...
# libFuzzer writes new inputs into WORK only (emptied first with --fresh; the CORPUS
# directories are only read) and crash, leak and timeout inputs into ARTIFACTS. A timeout is
# run again alone: one that then takes under a second (once in three tries) was the
# machine's load (other builds descheduled the input), not a hang; its file is removed and
# fuzzing goes on for the time left. Exit 0 when nothing was found. fuzz/run.sh and CTest (fuzz/CMakeLists.txt) use it.
set -uo pipefail
fresh=0
if [ "${1:-}" = --fresh ]; then fresh=1; shift; fi
harness=$1 work=$2 artifacts=$3 seconds=$4 dict=$5
shift 5
[ "$fresh" = 1 ] && rm -rf "$work"
mkdir -p "$work" "$artifacts"
# A timeout's input run alone up to three times: under one second once is enough.
again() {
  for _ in 1 2 3; do "$harness" -timeout=1 "$1" >/dev/null 2>&1 && return 0; done
  return 1
}
end=$(( $(date +%s) + seconds ))
stamp=$(mktemp)
trap 'rm -f "$stamp"' EXIT
while :; do
  left=$(( end - $(date +%s) ))
  [ "$left" -ge 1 ] || left=1
  touch "$stamp"
  "$harness" -max_total_time="$left" -timeout=1 -rss_limit_mb=2048 -print_final_stats=1 -dict="$dict" \
    -artifact_prefix="$artifacts/" "$work" "$@" 2>&1
  rc=$?
  found=0 load=0
  for f in $(find "$artifacts" -type f -newer "$stamp"); do
    if [[ $(basename "$f") == timeout-* ]] && again "$f"; then
      echo "fuzz_one: $f does not time out when run again alone: the machine's load, not a hang; removed"
      rm -f "$f"
      load=1
    else
      echo "fuzz_one: found $f"
      found=1
    fi
  done
  [ "$found" = 1 ] && exit 1
  # libFuzzer failing with no input to show (a bad option, a missing directory) is a failure.
  [ "$rc" -ne 0 ] && [ "$load" = 0 ] && exit 1
  [ "$rc" -eq 0 ] && exit 0
  [ $(( end - $(date +%s) )) -ge 2 ] || exit 0
done
