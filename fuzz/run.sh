#!/usr/bin/env bash
# Runs every harness for SECONDS (fuzz/fuzz_one.sh) over a working corpus in BUILD/fuzz/work/<h>,
# kept between runs and seeded from fuzz/corpus/<h> and fuzz/regressions/<h> (only read),
# configuring and building the fuzz preset first if BUILD is missing. Prints each harness's
# executions, exec/s, coverage (cov, ft) and any crash, leak or timeout file (in
# BUILD/fuzz/artifacts/<h>); exits 1 if any harness found one. Logs: BUILD/fuzz/<h>.log.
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
  log=$build/fuzz/$h.log
  dirs=("$src/fuzz/corpus/$h")
  [ -d "$src/fuzz/regressions/$h" ] && dirs+=("$src/fuzz/regressions/$h")
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
    "$src/fuzz/fuzz_one.sh" "$build/fuzz/fuzz_$h" "$build/fuzz/work/$h" "$build/fuzz/artifacts/$h" "$seconds" \
    "$src/fuzz/dict/$h.dict" "${dirs[@]}" >"$log" 2>&1
  rc=$?
  # Executions summed over libFuzzer's runs (fuzz_one.sh goes on after a timeout that was the
  # machine's load); cov and ft from the last status line.
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | awk '{n += $1} END {print n + 0}')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  new=$(sed -n 's/^fuzz_one: found //p' "$log" | tr '\n' ' ')
  if [ "$rc" -ne 0 ]; then
    found=1
    [ -n "$new" ] || new="exit $rc, see $log"
  fi
  printf '%-10s %12s %8s %7s %7s  %s\n' "$h" "$execs" "$(( execs / seconds ))" "${cov:-?}" "${ft:-?}" "${new:--}"
done
exit $found
