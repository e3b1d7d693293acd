// Running a factored domain: a simulator with the shape of the planning module's generative
// model (for POMCP on the true model) and an environment that is stepped for real.
//
// `FactoredSimulator` has the members and semantics of fbrl::planning's GenerativeModel concept
// (State, Action, Observation, step, rollout_step, num_actions, discount); only its result types
// are its own (nested StepResult / RolloutStepResult with the same field names), because domains
// does not depend on planning. A planning-side wrapper that converts them makes it a model:
//
//   struct TrueModel {
//     domains::FactoredSimulator sim;
//     using State = ...::State; using Action = int; using Observation = std::int64_t;
//     planning::StepResult<std::int64_t> step(State& s, int a, bn::Rng& rng) const {
//       const auto r = sim.step(s, a, rng);
//       return {r.observation, r.reward, r.terminal};
//     }
//     ...
//   };
//
// Observations are flat indices of the domain's observation space (feature 0 most significant),
// states carry their factored values plus the scratch of one step, so a step allocates nothing.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// What one step of a domain returned: the flat observation index, the reward, whether the
/// episode ended.
struct ObservedStep {
  /// The flat index of the observation features.
  std::int64_t observation = 0;
  /// The reward of the step.
  double reward = 0.0;
  /// Whether the step ended the episode.
  bool terminal = false;
};

/// The true model of a domain as a generative simulator. Keeps a pointer to `domain`, which must
/// outlive it; const and thread-safe (all scratch lives in the State).
class FactoredSimulator {
 public:
  /// A simulator state: the full node assignment [s, s', o] of one step (size 2n+m); the current
  /// state is its first n values. Default-constructed States are empty: use make_state() or
  /// assign from one (copy-assignment reuses the buffer).
  struct State {
    /// The node values [s, s', o].
    std::vector<int> values;
    /// The current state: the first n values.
    [[nodiscard]] std::span<const int> features(std::size_t n) const { return {values.data(), n}; }
    /// Same values.
    friend bool operator==(const State&, const State&) = default;
  };
  /// An action index.
  using Action = int;
  /// A flat observation index.
  using Observation = std::int64_t;
  /// What step() returns.
  using StepResult = ObservedStep;
  /// What rollout_step() returns: the step without its observation.
  struct RolloutStepResult {
    /// The reward of the step.
    double reward = 0.0;
    /// Whether the step ended the episode.
    bool terminal = false;
  };

  /// A simulator of `domain`, which must outlive it.
  explicit FactoredSimulator(const FactoredDomain& domain);

  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return domain_->num_actions; }
  /// The discount factor.
  [[nodiscard]] double discount() const noexcept { return domain_->discount; }
  /// The domain simulated.
  [[nodiscard]] const FactoredDomain& domain() const noexcept { return *domain_; }
  /// The number n of state features.
  [[nodiscard]] std::size_t num_state_features() const noexcept { return n_; }

  /// A state of the right size (all features 0).
  [[nodiscard]] State make_state() const;
  /// Draws a start state into `s` (sized by make_state()).
  void sample_start(State& s, bn::Rng& rng) const {
    domain_->start.sample_outputs(std::span<int>(s.values).first(n_), rng);
  }
  /// Sets the current state of `s` from its flat index (0 <= index < |S|).
  void set_state(State& s, std::int64_t index) const;
  /// Flat index of the current state of `s`.
  [[nodiscard]] std::int64_t state_index(const State& s) const;

  /// Samples s' and o from the true model of `a` given the current state of `s`, evaluates the
  /// known reward and terminal condition, and makes s' the current state. No allocation;
  /// preconditions (0 <= a < num_actions(), s sized) checked only by assertions.
  StepResult step(State& s, Action a, bn::Rng& rng) const {
    const std::span<int> v(s.values);
    domain_->true_model[a].sample_outputs(v, rng);
    const std::span<const int> cur = v.first(n_);
    const std::span<const int> next = v.subspan(n_, n_);
    StepResult out{domain_->observation_space.encode(v.subspan(2 * n_, m_)),
                   domain_->reward(cur, a, next), domain_->terminal(cur, a, next)};
    shift(v);
    return out;
  }
  /// The same transition without sampling the observation nodes (for rollouts).
  RolloutStepResult rollout_step(State& s, Action a, bn::Rng& rng) const {
    const std::span<int> v(s.values);
    const bn::Network& net = domain_->true_model[a];
    for (int j : state_order_[a]) {
      v[n_ + j] = net.table(j).sample(net.structure().parent_config(j, v), rng);
    }
    const std::span<const int> cur = v.first(n_);
    const std::span<const int> next = v.subspan(n_, n_);
    RolloutStepResult out{domain_->reward(cur, a, next), domain_->terminal(cur, a, next)};
    shift(v);
    return out;
  }

 private:
  void shift(std::span<int> v) const {
    for (std::size_t i = 0; i < n_; ++i) v[i] = v[n_ + i];
  }

  const FactoredDomain* domain_;
  std::size_t n_;
  std::size_t m_;
  std::vector<std::vector<int>> state_order_;  // per action: next-state outputs, topological
};

/// A domain's true world, stepped for real: holds the current state and the last observation.
/// Keeps a pointer to `domain`, which must outlive it. Not thread-safe; one per run. (Its shape
/// is that of fbrl::planning::Environment: reset, step -> {observation, reward, terminal},
/// num_actions, discount.)
class DomainEnvironment {
 public:
  /// The world of `domain`, which must outlive it. Call reset() before the first step.
  explicit DomainEnvironment(const FactoredDomain& domain);
  /// Draws a start state.
  void reset(bn::Rng& rng);
  /// Applies `action` (0..num_actions-1; InvalidArgument otherwise): samples s' and o, returns
  /// the flat observation index, the reward and the terminal flag; s' becomes the current state.
  /// No allocation.
  ObservedStep step(int action, bn::Rng& rng);
  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return domain_->num_actions; }
  /// The discount factor.
  [[nodiscard]] double discount() const noexcept { return domain_->discount; }
  /// The current state's features.
  [[nodiscard]] std::span<const int> state() const { return {values_.data(), n_}; }
  /// The last observation's features (zeros before the first step).
  [[nodiscard]] std::span<const int> observation() const { return {values_.data() + 2 * n_, m_}; }
  /// Flat index of the last observation.
  [[nodiscard]] std::int64_t observation_index() const;
  /// Flat index of the current state.
  [[nodiscard]] std::int64_t state_index() const;
  /// The domain this world steps.
  [[nodiscard]] const FactoredDomain& domain() const { return *domain_; }

 private:
  const FactoredDomain* domain_;
  std::size_t n_;
  std::size_t m_;
  std::vector<int> values_;  // [s, s', o]
};

}  // namespace fbrl::domains
