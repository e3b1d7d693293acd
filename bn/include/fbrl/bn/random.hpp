// Random numbers for fbrl. Every draw in the library comes from an engine passed in explicitly;
// nothing owns a hidden, global or clock-seeded engine.
//
// `Rng` is xoshiro256++ (Blackman and Vigna): 32 bytes of state, a few cycles per draw, and a
// satisfactory UniformRandomBitGenerator, so it also works with <random> distributions.
// `derive_seed(root, index)` gives independent streams for parallel tasks (runs, chains), so
// results do not depend on the number of threads or on scheduling.
#pragma once

#include <cstdint>
#include <limits>

namespace fbrl::bn {

/// SplitMix64's finaliser: a bijective mixer used to expand seeds.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// The seed of task `index` under root seed `root` (e.g. run i of an experiment seeded S).
[[nodiscard]] constexpr std::uint64_t derive_seed(std::uint64_t root,
                                                  std::uint64_t index) noexcept {
  return splitmix64(splitmix64(root) ^ splitmix64(index + 0x632be59bd9b4e019ULL));
}

/// The random engine of fbrl (see the file comment). It satisfies
/// std::uniform_random_bit_generator.
class Rng {
 public:
  /// The type of the raw 64-bit draws.
  using result_type = std::uint64_t;

  /// An engine whose state is derived from `seed` (the same seed, the same sequence).
  explicit constexpr Rng(std::uint64_t seed = 0) noexcept { this->seed(seed); }

  /// Resets the state from `seed`, as the constructor does.
  constexpr void seed(std::uint64_t seed) noexcept {
    for (auto& word : s_) {
      seed += 0x9e3779b97f4a7c15ULL;
      word = splitmix64(seed);
    }
  }

  /// The smallest raw draw (0).
  static constexpr result_type min() noexcept { return 0; }
  /// The largest raw draw (2^64 - 1).
  static constexpr result_type max() noexcept { return std::numeric_limits<result_type>::max(); }

  /// The next raw 64-bit draw.
  constexpr result_type operator()() noexcept {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform double in [0, 1), 53 random bits.
  constexpr double uniform() noexcept { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }

  /// Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; bias below 2^-64 * n).
  constexpr std::uint64_t below(std::uint64_t n) noexcept {
    __extension__ using u128 = unsigned __int128;
    return static_cast<std::uint64_t>((static_cast<u128>((*this)()) * n) >> 64);
  }

  /// Same state: the two engines will draw the same sequence.
  friend constexpr bool operator==(const Rng&, const Rng&) = default;

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << k) | (x >> (64 - k));
  }
  std::uint64_t s_[4]{};
};

}  // namespace fbrl::bn
