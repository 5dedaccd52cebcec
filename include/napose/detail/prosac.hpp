// napose/detail/prosac.hpp: PROSAC (Chum and Matas, "Matching with PROSAC - Progressive Sample
// Consensus", CVPR 2005), the sampler and stopping rule of estimate() when the caller gives match
// scores (estimate.hpp). Private.
//
// The N candidates are sorted by score, best first (position 0 the best). Samples of k points (k =
// 3 for P3P, 2 for up2p) are drawn from the top n positions U_n, n growing with the trial count t
// as the paper's growth function: with T_n = T_N C(n, k) / C(N, k), the number of the T_N samples
// of RANSAC on all N candidates that lie in U_n, and its integer version T'_k = 1,
// T'_{n+1} = T'_n + ceil(T_{n+1} - T_n), trial t draws from U_n with n the least such that
// T'_n >= t: the candidate at position n - 1 and k - 1 others drawn uniformly from U_{n-1} (the
// samples of U_n that U_{n-1} does not hold); once t exceeds T'_n (after T'_N, or when n is held
// at n* below), k drawn uniformly from U_n. So after
// T'_N (about T_N) trials PROSAC samples as RANSAC does. Here T_N = options.max_trials (the paper
// used 200000): within the trial budget every candidate is reached, so that scores that do not
// predict the inliers cost no more than the budget of RANSAC.
//
// Stopping (the paper's maximality with its non-randomness constraint): for the best pose so far
// with I_n inliers among U_n, and s_n the samples drawn so far that lie in U_n, the search may stop
// once s_n >= k_n = log(1 - confidence) / log(1 - (I_n / n)^k) (the RANSAC bound of estimate.hpp
// applied to U_n) for some n whose I_n passes the non-randomness test: P(B >= I_n - k) < kProsacPsi
// for B ~ Binomial(n - k, kProsacBeta), the inliers that a wrong pose would gather by chance
// besides its own k. kProsacBeta = 0.05 is a conservative probability that a wrong match agrees
// with a wrong pose (a 4 px disc covers 1.6e-4 of a 640 x 480 image); kProsacPsi = 0.05 is the
// paper's. n = N is always allowed and is RANSAC's rule, so PROSAC never needs more trials than
// that for the same best pose. n* is the n that is nearest to stopping (least k_n - s_n); the
// growth of n stops at n*, as in the paper, so that the samples fall in U_{n*}.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "napose/detail/sampler.hpp"

namespace napose {
namespace detail {

// The probability that a wrong match agrees with a wrong pose, and the significance of the
// non-randomness test (see the top of this file).
constexpr double kProsacBeta = 0.05;
constexpr double kProsacPsi = 0.05;

// The trials after which a good sample of sample_size points has been drawn, and its hypothesis
// kept, with probability `confidence`: log(1 - confidence) / log(1 - eps^k (1 - rejection)), k =
// sample_size, `rejection` the probability that the SPRT rejects a good hypothesis (estimate.hpp);
// in [0, max_trials] (max_trials when eps^k is 0).
inline int needed_trials(double inlier_ratio, double confidence, int max_trials, double rejection,
                         int sample_size) {
  double p = 1.0;
  for (int i = 0; i < sample_size; ++i) p *= inlier_ratio;
  p *= 1.0 - rejection;
  if (!(p > 0.0)) return max_trials;
  if (p >= 1.0) return 0;
  const double k = std::log(1.0 - confidence) / std::log1p(-p);
  return k < static_cast<double>(max_trials) ? static_cast<int>(std::ceil(k)) : max_trials;
}

class Prosac {
 public:
  // N candidates (>= 3) in positions 0 .. N - 1, best first; samples of sample_size points (2 or
  // 3); T_N = growth_trials (>= 1); drawn[j] counts the samples whose worst position is j (N
  // entries, all 0 to begin with).
  Prosac(int N, int sample_size, int growth_trials, int* drawn)
      : N_(N),
        k_(sample_size),
        n_(sample_size),
        n_star_(N),
        k_star_(growth_trials),
        k_all_(growth_trials),
        drawn_(drawn) {
    T_n_ = static_cast<double>(growth_trials);
    for (int i = 0; i < k_; ++i) T_n_ *= static_cast<double>(k_ - i) / static_cast<double>(N - i);
  }

  // The positions of trial t's sample (t = 1, 2, ... in turn): sample_size distinct positions in
  // [0, N), in the first sample_size entries (Sampler::distinct_below()).
  std::array<int, 3> draw(Sampler* sampler, int t) {
    while (n_<n_star_&& static_cast<double>(t)> T_prime_n_) grow();
    std::array<int, 3> sample;
    if (static_cast<double>(t) > T_prime_n_) {
      sample = sampler->distinct_below(n_, k_);
    } else {
      sample = sampler->distinct_below(n_ - 1, k_ - 1);
      sample[k_ - 1] = n_ - 1;
    }
    const int worst = std::max(sample[0], std::max(sample[1], sample[2]));
    ++drawn_[worst];
    within_star_ += worst < n_star_;
    return sample;
  }

  // A new best pose: is_inlier(j) tells whether the candidate at position j is its inlier;
  // rejection as for needed_trials(). Chooses n* and its bound (see the top of this file).
  template <class IsInlier>
  void set_best(const IsInlier& is_inlier, double confidence, int max_trials,
                double rejection = 0.0) {
    // B ~ Binomial(n - k, kProsacBeta); the least c with P(B >= c) < kProsacPsi, kept with
    // tail = P(B >= c) and pmf = P(B = c - 1), updated exactly as n and c grow.
    const double odds = kProsacBeta / (1.0 - kProsacBeta);
    int c = 1;
    double tail = 0.0, pmf = 1.0;
    int inliers = 0;
    long long within = 0, best_remaining = 0;
    bool chosen = false;
    for (int j = 0; j < N_; ++j) {
      inliers += is_inlier(j) ? 1 : 0;
      within += drawn_[j];
      const int n = j + 1;
      if (n < k_) continue;
      if (n > k_) {  // from Binomial(n - k - 1) to Binomial(n - k)
        const double trials = static_cast<double>(n - k_);
        tail += kProsacBeta * pmf;
        pmf *= trials * (1.0 - kProsacBeta) / (trials - static_cast<double>(c - 1));
      }
      while (tail >= kProsacPsi) {  // c + 1
        pmf *= static_cast<double>(n - k_ - c + 1) / static_cast<double>(c) * odds;
        tail -= pmf;
        ++c;
      }
      if (n < N_ && inliers - k_ < c) continue;  // not significant
      const int k =
          needed_trials(static_cast<double>(inliers) / n, confidence, max_trials, rejection, k_);
      if (n == N_) k_all_ = k;
      if (chosen && static_cast<long long>(k) - within >= best_remaining) continue;
      chosen = true;
      best_remaining = static_cast<long long>(k) - within;
      n_star_ = n;
      k_star_ = k;
      within_star_ = within;
    }
  }

  // The trial count at which the search may stop, after t trials: when U_{n*} or, for RANSAC's
  // rule, U_N has its samples (no stop before set_best()).
  long long trials_needed(int t) const {
    return std::min(static_cast<long long>(t) + k_star_ - within_star_,
                    static_cast<long long>(k_all_));
  }

 private:
  void grow() {
    const double next = T_n_ * static_cast<double>(n_ + 1) / static_cast<double>(n_ + 1 - k_);
    T_prime_n_ += std::ceil(next - T_n_);
    T_n_ = next;
    ++n_;
  }

  int N_;
  int k_;  // the sample size
  int n_;
  double T_n_;                 // T_n
  double T_prime_n_ = 1.0;     // T'_n
  int n_star_;                 // growth stops here
  int k_star_;                 // k_{n*} (T_N before the first best pose: no stop)
  int k_all_;                  // k_N
  long long within_star_ = 0;  // s_{n*}: samples drawn in U_{n*}
  int* drawn_;
};

}  // namespace detail
}  // namespace napose
