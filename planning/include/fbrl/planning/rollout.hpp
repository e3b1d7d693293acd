// Rollout policies: how POMCP estimates the value of a history it has just added to the tree.
//
// A rollout starts from the simulated state of the new leaf and plays the policy until the depth
// limit or a terminal step; the leaf's estimate is the discounted sum of the rewards
// (`rollout_return`). A policy is any `RolloutPolicy<Model>` (model.hpp): `p(model, state, rng)`
// returns an action index.
//
// # The registry
//
//   uniform    (UniformRollout) uniform over the legal actions. The paper presets' choice and the
//              default everywhere: it needs nothing from the domain.
//   preferred  (DomainRollout with the domain's preferred actions) uniform over the actions the
//              domain prefers in the simulated state (Silver and Veness' "preferred actions"),
//              uniform over the legal ones where the domain prefers none. A domain supplies them
//              as `preferred_actions(state, out) -> count` over its state features; a domain
//              without that function refuses the policy (InvalidArgument naming the domain).
//   value      (DomainRollout with the domain's leaf value) no rollout: the new leaf is worth the
//              domain's value estimate of its simulated state, `leaf_value(state) -> double`
//              (RockSample: the value of the fully observed problem). POMCP asks the policy for
//              it (`DomainRollout::leaf_value`) before playing; a domain without that function
//              refuses the policy.
//
// uniform and preferred play to the depth limit; value replaces the play by one estimate (no
// variance, but the estimate's bias: RockSample's is an upper bound).
//
// # The simulated state
//
// DomainRollout reads the state features from the planner's simulated state: the first n node
// values of the factored models (FactoredModel, FbaModel: State::values = [s, s', o]) or the flat
// state index of the tabular ones (BaPomdp: State::state; a flat int State), decoded with the
// domain's state space. Decoding writes into a buffer the policy owns and the preferred actions
// go into another: nothing is allocated per rollout step.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/planning/model.hpp"

namespace fbrl::planning {

/// The rollout policies by name (see the file comment).
enum class RolloutKind {
  uniform,    ///< uniform over the legal actions
  preferred,  ///< uniform over the domain's preferred actions of the simulated state
  value,      ///< no rollout: the domain's value estimate of the leaf's state
};

/// "uniform", "preferred", "value".
[[nodiscard]] std::string_view to_string(RolloutKind kind) noexcept;
/// The inverse of to_string; InvalidArgument listing the choices.
[[nodiscard]] RolloutKind parse_rollout_kind(std::string_view name);
/// Every rollout policy's name, in the enum's order.
[[nodiscard]] std::span<const std::string_view> rollout_names() noexcept;

/// The error of the `preferred` rollout asked of a domain (named `domain`) without preferred
/// actions: one line naming the domain and the policy to use instead.
[[nodiscard]] InvalidArgument no_preferred_actions(const std::string& domain);
/// The same for the `value` policy asked of a domain without a leaf value.
[[nodiscard]] InvalidArgument no_leaf_value(const std::string& domain);

/// A domain's preferred actions: writes the indices of the actions it prefers in the state
/// whose features are `state` into `out` (room for every action) and returns how many it wrote
/// (0: no preference there). Called once per rollout step: it must not allocate.
using PreferredActionsFn = std::function<int(std::span<const int> state, std::span<int> out)>;
/// A domain's value estimate of the state whose features are `state` (the `value` policy).
/// Called once per new leaf: it must not allocate.
using LeafValueFn = std::function<double(std::span<const int> state)>;

/// The rollout of the agents: uniform (default-constructed) or the domain's preferred actions
/// (see the file comment). Owns its buffers; copy one per planner (a planner is single-threaded).
class DomainRollout {
 public:
  /// The uniform policy.
  DomainRollout() = default;
  /// The preferred-action policy of a domain with `state_space` and `num_actions` actions;
  /// InvalidArgument when `preferred` is empty or num_actions < 1.
  DomainRollout(PreferredActionsFn preferred, bn::FactoredSpace state_space, int num_actions);
  /// The value policy of a domain with `state_space`; InvalidArgument when `value` is empty.
  DomainRollout(LeafValueFn value, bn::FactoredSpace state_space);

  /// The policy of `kind` for `domain` (duck-typed like fbrl::domains::FactoredDomain: name,
  /// state_space, num_actions, preferred_actions, leaf_value). InvalidArgument naming the domain
  /// when the domain lacks what `kind` needs.
  template <class Domain>
  [[nodiscard]] static DomainRollout of(RolloutKind kind, const Domain& domain) {
    if (kind == RolloutKind::uniform) return {};
    if (kind == RolloutKind::value) {
      if (!domain.leaf_value) throw no_leaf_value(domain.name);
      return DomainRollout(domain.leaf_value, domain.state_space);
    }
    if (!domain.preferred_actions) throw no_preferred_actions(domain.name);
    return DomainRollout(domain.preferred_actions, domain.state_space, domain.num_actions);
  }

  /// Which policy this is.
  [[nodiscard]] RolloutKind kind() const noexcept {
    if (value_) return RolloutKind::value;
    return preferred_ ? RolloutKind::preferred : RolloutKind::uniform;
  }

  /// The value policy's estimate of state `s` of model `m`; nullopt for the other policies (the
  /// planner then plays the rollout).
  template <class M>
  std::optional<double> leaf_value(const M& m, const typename M::State& s) {
    (void)m;
    if (!value_) return std::nullopt;
    return value_(state_values(s));
  }

  /// The domain's preferred actions of state `s` of model `m` (the legal ones when the model has
  /// legal-action rules), as a view of the policy's buffer valid until the next call; empty for
  /// the uniform policy or where the domain prefers nothing.
  template <class M>
  std::span<const int> preferred(const M& m, const typename M::State& s) {
    if (!preferred_) return {};
    const int count = preferred_(state_values(s), actions_);
    if (count <= 0) return {};
    std::size_t kept = 0;
    for (int i = 0; i < count && i < static_cast<int>(actions_.size()); ++i) {
      const int a = actions_[static_cast<std::size_t>(i)];
      if (a >= 0 && a < m.num_actions() && is_legal_action(m, s, a)) actions_[kept++] = a;
    }
    return std::span<const int>(actions_).first(kept);
  }

  /// An action for state `s`: uniform among the preferred ones, or UniformRollout where there
  /// are none (and always for the uniform policy, with UniformRollout's draws exactly).
  template <class M>
  int operator()(const M& m, const typename M::State& s, bn::Rng& rng) {
    const std::span<const int> p = preferred(m, s);
    if (p.empty()) return UniformRollout{}(m, s, rng);
    if (p.size() == 1) return p[0];
    return p[static_cast<std::size_t>(rng.below(p.size()))];
  }

 private:
  // The n state features of a simulated state (see the file comment).
  template <class State>
  std::span<const int> state_values(const State& s) {
    if constexpr (requires { s.values; }) {
      return std::span<const int>(s.values).first(values_.size());
    } else if constexpr (requires { s.state; }) {
      space_.decode(static_cast<std::int64_t>(s.state), values_);
      return values_;
    } else {
      static_assert(std::is_integral_v<State>, "DomainRollout: unknown simulated state");
      space_.decode(static_cast<std::int64_t>(s), values_);
      return values_;
    }
  }

  PreferredActionsFn preferred_;
  LeafValueFn value_;
  bn::FactoredSpace space_;
  std::vector<int> values_;   // decoded state features
  std::vector<int> actions_;  // the preferred actions of the last call
};

/// The discounted return of a rollout by `policy` from `state` (changed in place) for at most
/// `steps` steps, stopping after a terminal step: sum_t discount^t r_t. Uses the model's
/// rollout_step when it has one. The leaf estimate of POMCP.
template <GenerativeModel Model, RolloutPolicy<Model> Policy>
double rollout_return(const Model& model, Policy& policy, typename Model::State& state, int steps,
                      double discount, bn::Rng& rng) {
  double total = 0.0;
  double weight = 1.0;
  for (int d = 0; d < steps; ++d) {
    const int a = static_cast<int>(policy(model, state, rng));
    double reward = 0.0;
    bool terminal = false;
    if constexpr (HasRolloutStep<Model>) {
      const auto r = model.rollout_step(state, action_at(model, a), rng);
      reward = static_cast<double>(r.reward);
      terminal = static_cast<bool>(r.terminal);
    } else {
      const auto r = model.step(state, action_at(model, a), rng);
      reward = static_cast<double>(r.reward);
      terminal = static_cast<bool>(r.terminal);
    }
    total += weight * reward;
    if (terminal) break;
    weight *= discount;
  }
  return total;
}

}  // namespace fbrl::planning
