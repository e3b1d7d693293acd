// A small, self-contained Tiger problem: the example model of the planning module (its tests,
// benchmarks and docs use it). The domains module has the full Tiger and Factored Tiger of the
// experiments; this one exists so planning can be tested and read without them.
//
// Two doors, a tiger behind one. State 0 = tiger left, 1 = tiger right. Actions: 0 open left,
// 1 open right, 2 listen. Observations: 0 hear left, 1 hear right.
//   listen:  reward -1, state unchanged, hears the tiger's side with probability `accuracy`.
//   open d:  reward +10 if the tiger is behind the other door, -100 if behind d; the observation
//            is uniform. Continuing variant: the tiger is placed uniformly again. Episodic
//            variant: the step is terminal.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "fbrl/bn/random.hpp"
#include "fbrl/planning/model.hpp"

namespace fbrl::planning::examples {

/// The classic Tiger problem as a small generative model, for examples and tests: states 0
/// (tiger left) and 1 (tiger right); actions open-left, open-right, listen; observations 0
/// (heard left) and 1 (heard right).
class Tiger {
 public:
  /// 0 tiger left, 1 tiger right.
  using State = int;
  /// kOpenLeft, kOpenRight or kListen.
  using Action = int;
  /// 0 heard left, 1 heard right.
  using Observation = int;

  /// Opens the left door.
  static constexpr int kOpenLeft = 0;
  /// Opens the right door.
  static constexpr int kOpenRight = 1;
  /// Listens (-1; hears the tiger's side with probability `accuracy`).
  static constexpr int kListen = 2;

  /// Tiger with the given discount; continuing (a door resets the tiger) or episodic (a door
  /// ends the episode); `accuracy` of a listen.
  explicit constexpr Tiger(double discount = 0.95, bool continuing = true,
                           double accuracy = 0.85) noexcept
      : discount_(discount), accuracy_(accuracy), continuing_(continuing) {}

  /// Three actions.
  [[nodiscard]] constexpr int num_actions() const noexcept { return 3; }
  /// Two states.
  [[nodiscard]] constexpr int num_states() const noexcept { return 2; }
  /// Two observations.
  [[nodiscard]] constexpr int num_observations() const noexcept { return 2; }
  /// The discount factor.
  [[nodiscard]] constexpr double discount() const noexcept { return discount_; }
  /// Whether opening a door resets the tiger instead of ending the episode.
  [[nodiscard]] constexpr bool continuing() const noexcept { return continuing_; }
  /// P(hear the tiger's side | listen).
  [[nodiscard]] constexpr double accuracy() const noexcept { return accuracy_; }

  /// One step from `s` (updated in place).
  StepResult<int> step(int& s, int a, bn::Rng& rng) const noexcept {
    if (a == kListen) {
      const int heard = rng.uniform() < accuracy_ ? s : 1 - s;
      return {heard, -1.0, false};
    }
    const double r = reward(s, a);
    const int heard = static_cast<int>(rng.below(2));
    if (continuing_) s = static_cast<int>(rng.below(2));
    return {heard, r, !continuing_};
  }

  /// The same transition as step() without the observation (used by rollouts).
  /// Branch-free: a rollout's actions are random, so a branch on the action would be
  /// mispredicted about one step in three. A door's draw is made on a copy of the engine that
  /// is kept only for a door, so the engine advances exactly as with a branch (same draws).
  RolloutStepResult rollout_step(int& s, int a, bn::Rng& rng) const noexcept {
    // R(s, a) by lookup: [a][s].
    static constexpr double kReward[3][2] = {{-100.0, 10.0}, {10.0, -100.0}, {-1.0, -1.0}};
    const bool door = a != kListen;
    const double r = kReward[a][s];
    if (continuing_) {
      bn::Rng next = rng;
      const int drawn = static_cast<int>(next.below(2));
      keep_if(rng, next, door);
      s ^= (s ^ drawn) & -static_cast<int>(door);  // s = door ? drawn : s
    }
    return {r, door && !continuing_};
  }

  // The explicit model (for exact solvers and for building Bayes-adaptive priors).
  /// R(s, a): -1 for a listen, -100 for the tiger's door, 10 for the other door.
  [[nodiscard]] static constexpr double reward(int s, int a) noexcept {
    if (a == kListen) return -1.0;
    return a == s ? -100.0 : 10.0;
  }
  /// P(s' | s, a). Episodic opens are terminal; their s' is drawn as in the continuing variant.
  [[nodiscard]] static constexpr double transition(int s, int a, int s_next) noexcept {
    if (a == kListen) return s == s_next ? 1.0 : 0.0;
    return 0.5;
  }
  /// P(o | a, s').
  [[nodiscard]] constexpr double observation(int a, int s_next, int o) const noexcept {
    if (a != kListen) return 0.5;
    return o == s_next ? accuracy_ : 1.0 - accuracy_;
  }
  /// Whether action `a` ends the episode (a door, in the episodic variant).
  [[nodiscard]] constexpr bool terminal(int a) const noexcept {
    return !continuing_ && a != kListen;
  }

 private:
  // engine = take ? next : engine, without a branch.
  static void keep_if(bn::Rng& engine, const bn::Rng& next, bool take) noexcept {
    using Words = std::array<std::uint64_t, sizeof(bn::Rng) / sizeof(std::uint64_t)>;
    auto kept = std::bit_cast<Words>(engine);
    const auto drawn = std::bit_cast<Words>(next);
    const std::uint64_t mask = std::uint64_t{0} - static_cast<std::uint64_t>(take);
    for (std::size_t i = 0; i < kept.size(); ++i) kept[i] = (drawn[i] & mask) | (kept[i] & ~mask);
    engine = std::bit_cast<bn::Rng>(kept);
  }

  double discount_;
  double accuracy_;
  bool continuing_;
};

/// A belief over the Tiger state: P(tiger right) = p_right. Root sampler for POMCP.
struct TigerBelief {
  /// P(tiger right).
  double p_right = 0.5;
  /// Draws a state from the belief.
  void sample(int& out, bn::Rng& rng) const noexcept { out = rng.uniform() < p_right ? 1 : 0; }
};

}  // namespace fbrl::planning::examples
