// napose/detail/sampler.hpp: the seeded pseudo-random generator of the robust estimator's samples
// (estimate.hpp) and of its PROSAC sampling (prosac.hpp). Private.
#pragma once

#include <array>
#include <cstdint>

namespace napose {
namespace detail {

// xoshiro256** (Blackman and Vigna), seeded through splitmix64.
class Sampler {
 public:
  explicit Sampler(std::uint64_t seed) {
    for (std::uint64_t& word : s_) {
      seed += 0x9E3779B97F4A7C15ull;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      word = z ^ (z >> 31);
    }
  }
  std::uint64_t next() {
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
  // Uniform in [0, m), m < 2^32 (multiply-shift on the top 32 bits; bias below 2^-32 m).
  int below(int m) {
    return static_cast<int>(((next() >> 32) * static_cast<std::uint64_t>(m)) >> 32);
  }
  // Two distinct, uniform in [0, m), m >= 2.
  std::array<int, 2> two_below(int m) {
    const int a = below(m);
    const int b = below(m - 1);
    return {a, b + (b >= a)};
  }
  // Three distinct, uniform in [0, m), m >= 3.
  std::array<int, 3> three_below(int m) {
    const std::array<int, 2> ab = two_below(m);
    int c = below(m - 2);
    const int lo = ab[0] < ab[1] ? ab[0] : ab[1], hi = ab[0] < ab[1] ? ab[1] : ab[0];
    c += c >= lo;
    c += c >= hi;
    return {ab[0], ab[1], c};
  }
  // k (1, 2 or 3) distinct, uniform in [0, m), m >= k, in the first k entries (the others -1):
  // the samples of the robust estimator, 3 points for P3P, 2 for up2p (estimate.hpp).
  std::array<int, 3> distinct_below(int m, int k) {
    if (k == 3) return three_below(m);
    if (k == 1) return {below(m), -1, -1};
    const std::array<int, 2> ab = two_below(m);
    return {ab[0], ab[1], -1};
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_;
};

}  // namespace detail
}  // namespace napose
