#pragma once
// What the bench programs measure alike: the process's CPU time, and percentiles of samples.
#include <sys/resource.h>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace sanrl::bench {

// User and system CPU seconds of this process so far (every thread).
inline double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// The p-th quantile (0 to 1) of v, 0 for none; p = 1 is the largest.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

}  // namespace sanrl::bench
