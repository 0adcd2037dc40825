#pragma once
// The agent's seeded random source. The distributions are written out here rather than
// taken from <random>, whose algorithms differ between standard libraries: a run must be
// the same function of its seed everywhere.
#include <cstdint>

namespace sanrl::agent {

// SplitMix64 finaliser: mixes a seed and an index into an independent stream seed.
constexpr std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// xoshiro256** (Blackman and Vigna, 2018): 256 bits of state, so reseeding costs four
// SplitMix64 steps. The world and every learner reseed once per episode; the 312-word
// Mersenne Twister this replaces spent more time seeding than drawing.
class Rng {
 public:
  constexpr explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

  // The state is SplitMix64's outputs 0..3 from `seed`, as the authors recommend; never all
  // zero, since SplitMix64 is a bijection of distinct inputs.
  constexpr void reseed(std::uint64_t seed) {
    for (std::uint64_t i = 0; i < 4; ++i) s_[i] = mix_seed(seed, i);
  }

  // A given state (not all zero): the reference test vectors start from one.
  static constexpr Rng with_state(std::uint64_t s0, std::uint64_t s1, std::uint64_t s2, std::uint64_t s3) {
    Rng r;
    r.s_[0] = s0;
    r.s_[1] = s1;
    r.s_[2] = s2;
    r.s_[3] = s3;
    return r;
  }

  // The next 64 random bits.
  constexpr std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  bool bernoulli(double p) { return uniform() < p; }

  // Uniform integer in [0, n), n > 0, without modulo bias: values below 2^64 mod n
  // are rejected, so every residue has the same number of preimages.
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t reject_below = (0 - n) % n;
    std::uint64_t r = next();
    while (r < reject_below) r = next();
    return r % n;
  }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::uint64_t s_[4] = {};
};

}  // namespace sanrl::agent
