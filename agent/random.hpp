#pragma once
// The agent's seeded random source. The distributions are written out here rather than
// taken from <random>, whose algorithms differ between standard libraries: a run must be
// the same function of its seed everywhere.
#include <cstdint>
#include <random>

namespace sanrl::agent {

// SplitMix64 finaliser: mixes a seed and an index into an independent stream seed.
constexpr std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) : engine_(seed) {}
  void reseed(std::uint64_t seed) { engine_.seed(seed); }

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  bool bernoulli(double p) { return uniform() < p; }

  // Uniform integer in [0, n), n > 0, without modulo bias: values below 2^64 mod n
  // are rejected, so every residue has the same number of preimages.
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t reject_below = (0 - n) % n;
    std::uint64_t r = engine_();
    while (r < reject_below) r = engine_();
    return r % n;
  }

 private:
  std::mt19937_64 engine_;  // the engine itself is fully specified by the standard
};

}  // namespace sanrl::agent
