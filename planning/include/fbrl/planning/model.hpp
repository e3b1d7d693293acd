// The contracts between the planners and what they plan in: a generative model, a belief that can
// draw a root state, and a rollout policy.
//
// # Generative model
//
// A type `M` is a `GenerativeModel` when it provides
//
//   typename M::State        the simulator's state; default-constructible and copy-assignable.
//                            POMCP keeps ONE State and lets the belief assign into it at the start
//                            of every simulation, so a State may own buffers (they are reused).
//   typename M::Action       the model's action type. Actions are also numbered 0..num_actions()-1:
//                            `m.action(i)` maps an index to an Action when the model has it,
//                            otherwise `static_cast<Action>(i)` must compile (ints, enums).
//   typename M::Observation  equality-comparable and hashable (std::hash), OR the model has
//                            `m.observation_index(o) -> integer` that numbers observations
//                            uniquely. Integral and enum observations are their own index.
//   m.step(s, a, rng)        on a const model: samples s' and o given (s, a), overwrites s with s'
//                            and returns StepResult<Observation>{observation, reward, terminal}
//                            (or any struct with those three named fields, convertible to
//                            Observation, double and bool: a module that cannot name planning's
//                            types, like domains, returns its own).
//   m.num_actions()          number of actions (>= 1).
//   m.discount()             the discount factor gamma in [0, 1].
//
// Optional hooks, detected with `requires` (a model without them pays nothing):
//
//   m.is_legal(s, i) -> bool       action index i is allowed in state s. Searches and the default
//                                  rollout only choose legal actions; every state needs >= 1.
//   m.end_simulation(s)            called once when a simulation ends (after its last step),
//                                  before the next root state is drawn. Bayes-adaptive models use
//                                  it to undo the count increments their steps made in place.
//   m.rollout_step(s, a, rng)      -> RolloutStepResult{reward, terminal} (or any struct with those
//                                  named fields): the same transition as
//                                  step() but without producing the observation; used in rollouts
//                                  when present (a model whose observations are costly saves them).
//
// `step` must be callable on a const model: scratch memory a step needs lives in the State (which
// the planner owns), so one model can be shared by several planners and threads.
//
// # Belief (root sampler)
//
// `b.sample(out, rng)` assigns a state drawn from the belief into the existing `out` (no new State
// per simulation). Particle filters, exact distributions and "the true state" (for testing) all
// fit.
//
// # Rollout policy
//
// `p(m, s, rng) -> int` returns an action index for state s; `UniformRollout` (the default) picks
// uniformly among the legal actions. rollout.hpp has the named policies and the leaf estimate.
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <type_traits>

#include "fbrl/bn/random.hpp"

namespace fbrl::planning {

/// What one simulated step produced. Named fields: nobody has to remember the order.
template <class Observation>
struct StepResult {
  /// The observation drawn.
  Observation observation{};
  /// The reward of the step.
  double reward = 0.0;
  /// Whether the step ended the episode.
  bool terminal = false;
};

/// What a rollout step produced (a step whose observation nobody looks at).
struct RolloutStepResult {
  /// The reward of the step.
  double reward = 0.0;
  /// Whether the step ended the episode.
  bool terminal = false;
};

/// What a step returns: named fields observation, reward and terminal.
template <class R, class Observation>
concept StepResultLike = requires(const R& r) {
  { r.observation } -> std::convertible_to<Observation>;
  { r.reward } -> std::convertible_to<double>;
  { r.terminal } -> std::convertible_to<bool>;
};

/// What a rollout step returns: named fields reward and terminal.
template <class R>
concept RolloutStepResultLike = requires(const R& r) {
  { r.reward } -> std::convertible_to<double>;
  { r.terminal } -> std::convertible_to<bool>;
};

/// The observation type of a model is numbered by the model itself.
template <class M>
concept IndexedObservations = requires(const M& m, const typename M::Observation& o) {
  { m.observation_index(o) } -> std::convertible_to<std::int64_t>;
};

/// Observations that are their own index (integers and enums).
template <class O>
concept IntegralObservation = std::is_integral_v<O> || std::is_enum_v<O>;

/// Observations a planner can key a table with: equality plus std::hash.
template <class O>
concept HashableObservation = std::equality_comparable<O> && requires(const O& o) {
  { std::hash<O>{}(o) } -> std::convertible_to<std::size_t>;
};

/// The model maps action indices 0..num_actions()-1 to its Action type.
template <class M>
concept ActionIndexable = requires(const M& m, int i) {
  { m.action(i) } -> std::convertible_to<typename M::Action>;
}
|| requires(int i) { static_cast<typename M::Action>(i); };

/// A simulator POMCP (and its Bayes-adaptive consumers) can plan in; see the header comment.
template <class M>
concept GenerativeModel = std::default_initializable<typename M::State> &&
    std::is_copy_assignable_v<typename M::State> && ActionIndexable<M> &&
    (IndexedObservations<M> || IntegralObservation<typename M::Observation> ||
     HashableObservation<typename M::Observation>)&&std::
        default_initializable<typename M::Observation>&& requires(const M& m, typename M::State& s,
                                                                  const typename M::Action& a,
                                                                  bn::Rng& rng) {
  { m.step(s, a, rng) } -> StepResultLike<typename M::Observation>;
  { m.num_actions() } -> std::convertible_to<int>;
  { m.discount() } -> std::convertible_to<double>;
};

/// Optional hook: per-state legal actions.
template <class M>
concept HasLegalActions = requires(const M& m, const typename M::State& s, int i) {
  { m.is_legal(s, i) } -> std::convertible_to<bool>;
};

/// Optional hook: called when a simulation ends (undo in-place updates, release scratch).
template <class M>
concept HasEndSimulation = requires(const M& m, typename M::State& s) {
  m.end_simulation(s);
};

/// Optional hook: a step without an observation, used by rollouts.
template <class M>
concept HasRolloutStep = requires(const M& m, typename M::State& s, const typename M::Action& a,
                                  bn::Rng& rng) {
  { m.rollout_step(s, a, rng) } -> RolloutStepResultLike;
};

/// A belief POMCP can draw root states from: `b.sample(out, rng)` assigns into `out`.
template <class B, class State>
concept StateSampler = requires(B& b, State& out, bn::Rng& rng) {
  b.sample(out, rng);
};

/// A rollout policy: `p(model, state, rng)` returns an action index.
template <class P, class M>
concept RolloutPolicy = requires(P& p, const M& m, const typename M::State& s, bn::Rng& rng) {
  { p(m, s, rng) } -> std::convertible_to<int>;
};

/// The Action of index `i` (0 <= i < num_actions()).
template <class M>
requires ActionIndexable<M>
[[nodiscard]] constexpr typename M::Action action_at(const M& m, int i) {
  if constexpr (requires { m.action(i); }) {
    return m.action(i);
  } else {
    return static_cast<typename M::Action>(i);
  }
}

/// True when the model's observation keys identify observations exactly (no stored copies needed).
template <class M>
inline constexpr bool kExactObservationKeys =
    IndexedObservations<M> || IntegralObservation<typename M::Observation>;

/// A 64-bit key of an observation: its index when exact, else its std::hash.
template <class M>
[[nodiscard]] constexpr std::uint64_t observation_key(const M& m,
                                                      const typename M::Observation& o) {
  if constexpr (IndexedObservations<M>) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(m.observation_index(o)));
  } else if constexpr (IntegralObservation<typename M::Observation>) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(o));
  } else {
    return static_cast<std::uint64_t>(std::hash<typename M::Observation>{}(o));
  }
}

/// Whether action index i is legal in s (always true for models without `is_legal`).
template <class M>
[[nodiscard]] constexpr bool is_legal_action(const M& m, const typename M::State& s, int i) {
  if constexpr (HasLegalActions<M>) {
    return static_cast<bool>(m.is_legal(s, i));
  } else {
    (void)m;
    (void)s;
    (void)i;
    return true;
  }
}

/// The default rollout: uniform over the legal actions (rejection sampling when the model has
/// legal-action rules; one draw otherwise).
struct UniformRollout {
  /// A uniformly drawn legal action of `m` at `s`.
  template <class M>
  int operator()(const M& m, const typename M::State& s, bn::Rng& rng) const {
    const auto n = static_cast<std::uint64_t>(m.num_actions());
    if constexpr (HasLegalActions<M>) {
      // Rejection first (cheap when most actions are legal), then an exact scan.
      for (int attempt = 0; attempt < 16; ++attempt) {
        const int i = static_cast<int>(rng.below(n));
        if (m.is_legal(s, i)) return i;
      }
      int chosen = -1;
      std::uint64_t seen = 0;
      for (int i = 0; i < static_cast<int>(n); ++i) {
        if (m.is_legal(s, i) && rng.below(++seen) == 0) chosen = i;
      }
      return chosen < 0 ? 0 : chosen;
    } else {
      (void)s;
      return static_cast<int>(rng.below(n));
    }
  }
};

}  // namespace fbrl::planning
