#!/usr/bin/env bash
# Runs every harness for SECONDS over a working corpus in BUILD/fuzz/work/<h> (seeded from
# fuzz/corpus/<h> and fuzz/regressions/<h>, which are only read), configuring and building
# the fuzz preset first if BUILD is missing. Prints each harness's executions, exec/s,
# coverage (cov, ft) and any crash, leak or timeout file; exits 1 if any harness found one.
#   fuzz/run.sh SECONDS [BUILD]      BUILD defaults to build/fuzz
set -uo pipefail
seconds=${1:?usage: fuzz/run.sh SECONDS [BUILD]}
src=$(cd "$(dirname "$0")/.." && pwd)
build=$(realpath -m "${2:-$src/build/fuzz}")
harnesses=(network map world request rosbridge spread)

if [ ! -f "$build/CMakeCache.txt" ]; then
  if [ "$build" = "$src/build/fuzz" ]; then
    cmake --preset fuzz -S "$src" || exit 2
  else
    cmake -S "$src" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++-16 -DCMAKE_BUILD_TYPE=Debug \
      -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DSANRL_FUZZ=ON -DSANRL_WEB=OFF -DSANRL_BUILD_BENCHMARKS=OFF \
      -DSANRL_BUILD_TESTS=OFF -DSANRL_WARNINGS_AS_ERRORS=ON || exit 2
  fi
fi
cmake --build "$build" --target "${harnesses[@]/#/fuzz_}" || exit 2

found=0
printf '%-10s %12s %8s %7s %7s  %s\n' harness execs exec/s cov ft found
for h in "${harnesses[@]}"; do
  work=$build/fuzz/work/$h artifacts=$build/fuzz/artifacts/$h log=$build/fuzz/$h.log
  mkdir -p "$work" "$artifacts"
  dirs=("$work" "$src/fuzz/corpus/$h")
  [ -d "$src/fuzz/regressions/$h" ] && dirs+=("$src/fuzz/regressions/$h")
  before=$(ls "$artifacts" | wc -l)
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
    "$build/fuzz/fuzz_$h" -max_total_time="$seconds" -timeout=1 -rss_limit_mb=2048 -print_final_stats=1 \
    -dict="$src/fuzz/dict/$h.dict" -artifact_prefix="$artifacts/" "${dirs[@]}" >"$log" 2>&1
  rc=$?
  # The last status line ("#N DONE cov: C ft: F ... exec/s: E") and the final stats.
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  new=$(ls -t "$artifacts" | head -n $(( $(ls "$artifacts" | wc -l) - before )) | sed "s|^|$artifacts/|" | tr '\n' ' ')
  if [ "$rc" -ne 0 ] || [ -n "$new" ]; then
    found=1
    [ -n "$new" ] || new="exit $rc, see $log"
  fi
  printf '%-10s %12s %8s %7s %7s  %s\n' "$h" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" "${new:--}"
done
exit $found
