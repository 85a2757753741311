/**
 * @file
 * @brief miqd::Rng, the seeded random stream every stochastic component takes explicitly.
 *
 * miqd has no global random state. A run owns one root stream; each offspring, worker or
 * component gets its own stream derived from it with Rng::split(), so that results depend
 * only on the seed and never on how many threads consume the streams or in what order.
 *
 * The generator is xoshiro256** (Blackman & Vigna, 2018, "Scrambled linear pseudorandom
 * number generators", arXiv:1805.01407), seeded through SplitMix64. The distributions are
 * written here rather than taken from `<random>`, whose distributions differ between
 * standard libraries: the same seed gives the same numbers with any compiler.
 */
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace miqd {

/**
 * @brief A seeded, splittable pseudo-random stream (xoshiro256**).
 *
 * @code{.cpp}
 * miqd::Rng root(42);
 * miqd::Rng child = root.split(3);   // stream 3 of the root; the root is not advanced
 * double u = child.uniform();        // in [0, 1)
 * double z = child.normal();         // standard normal
 * @endcode
 *
 * Models std::uniform_random_bit_generator, so it also drives `<random>` and `<algorithm>`
 * (e.g. std::shuffle), although miqd's own code uses only the members below.
 */
class Rng {
 public:
  /// Type of the raw 64-bit output.
  using result_type = std::uint64_t;

  /// @param seed any 64-bit value; equal seeds give equal streams.
  explicit Rng(std::uint64_t seed = 0) noexcept { reseed(seed); }

  /// @param seed root seed. @param stream index of the stream under that seed.
  Rng(std::uint64_t seed, std::uint64_t stream) noexcept {
    reseed(mix(seed) ^ mix(stream + 0x632be59bd9b4e019ULL));
  }

  /// Restarts the stream from `seed`.
  void reseed(std::uint64_t seed) noexcept {
    std::uint64_t x = seed;
    for (auto& s : state_) s = splitmix(x);
  }

  /// Smallest raw output.
  static constexpr result_type min() noexcept { return 0; }
  /// Largest raw output.
  static constexpr result_type max() noexcept { return std::numeric_limits<result_type>::max(); }

  /// Next raw 64-bit output.
  result_type operator()() noexcept {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  /**
   * @brief An independent child stream, derived from this stream's current state and `key`.
   *
   * Does not advance this stream: `split(k)` called twice with the same state and key gives
   * the same child. Use distinct keys (e.g. the offspring index) for distinct children.
   */
  [[nodiscard]] Rng split(std::uint64_t key) const noexcept {
    std::uint64_t h = mix(key + 0x9e3779b97f4a7c15ULL);
    for (auto s : state_) h = mix(h ^ s);
    return Rng(h);
  }

  /// Uniform double in [0, 1), 53 random bits.
  double uniform() noexcept { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }

  /// Uniform double in [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }

  /// Uniform integer in [0, n); `n` must be positive. Unbiased (Lemire, 2019).
  std::uint64_t uniform_int(std::uint64_t n) noexcept {
    std::uint64_t x = (*this)();
    __uint128_t m = static_cast<__uint128_t>(x) * n;
    auto low = static_cast<std::uint64_t>(m);
    if (low < n) {
      const std::uint64_t threshold = (0 - n) % n;
      while (low < threshold) {
        x = (*this)();
        m = static_cast<__uint128_t>(x) * n;
        low = static_cast<std::uint64_t>(m);
      }
    }
    return static_cast<std::uint64_t>(m >> 64);
  }

  /// Standard normal deviate (Box-Muller; one draw per call, nothing cached).
  double normal() noexcept {
    // 1 - uniform() is in (0, 1], so the logarithm is finite.
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586476925 * u2);
  }

  /// Normal deviate with the given mean and standard deviation.
  double normal(double mean, double stddev) noexcept { return mean + stddev * normal(); }

  /// True with probability `p`.
  bool bernoulli(double p) noexcept { return uniform() < p; }

  /// The full internal state, for checkpoints.
  [[nodiscard]] const std::array<std::uint64_t, 4>& state() const noexcept { return state_; }

  /// Restores a state saved with state().
  void set_state(const std::array<std::uint64_t, 4>& s) noexcept { state_ = s; }

  /// Two streams are equal when their states are.
  friend bool operator==(const Rng& a, const Rng& b) noexcept { return a.state_ == b.state_; }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << k) | (x >> (64 - k));
  }
  static constexpr std::uint64_t splitmix(std::uint64_t& x) noexcept {
    x += 0x9e3779b97f4a7c15ULL;
    return mix(x);
  }
  // SplitMix64's finaliser: a bijective 64-bit mixer.
  static constexpr std::uint64_t mix(std::uint64_t z) noexcept {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  std::array<std::uint64_t, 4> state_{};
};

}  // namespace miqd
