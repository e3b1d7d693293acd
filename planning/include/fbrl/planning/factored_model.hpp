// A factored POMDP with KNOWN dynamics as a generative model: POMCP on the true model of a
// factored domain, and the state-only particle belief that goes with it.
//
// # The model
//
// Per action a, a 2-slice bn::Network whose tables hold probabilities (or counts: everything is
// read through expected CPTs, count / row total). With n state features and m observation
// features every network has the node layout of fbrl::inference's Bayes-adaptive models:
//
//   node 0 .. n-1        state feature i at time t        (input i)
//   node n .. 2n-1       state feature i at time t+1      (output index i)
//   node 2n .. 2n+m-1    observation feature k            (output index n+k)
//
// The rewards and terminal conditions are known functions of (s, a, s'). A step
//
//   s', o ~ prod over outputs j of P_a(x_j | parents(x_j))   (topological order)
//   r = reward(s, a, s'),  terminal = terminal(s, a, s'),  s <- s'
//
// writes s' and o into the State in place (no allocation; a row that puts all its mass on one
// value, e.g. an identity transition, is read without a random draw) and returns the FLAT
// observation index: the mixed-radix encoding of the observation features, feature 0 most
// significant (the same numbering as bn::FactoredSpace::encode and the run-time Agent interface).
//
// # The state
//
// `FactoredModel::State` is the full node assignment [s, s', o] of one step (2n + m ints); the
// current state is its first n values. Copy-assigning one State into another reuses the buffer,
// so a particle belief of States can serve as POMCP's root sampler without allocating.
//
// Rollouts use `rollout_step`: only the next-state nodes are sampled (observation nodes have no
// children among the next-state nodes, so skipping them does not change the distribution of
// the rewards).
//
// # Failure modes
//
// The constructor validates the layout (cardinalities, that no next-state node has an
// observation parent, that the start network has no inputs and n outputs, that the callbacks
// are set, the discount) and throws fbrl::InvalidArgument naming the first problem. The hot
// path checks nothing beyond debug assertions.
#pragma once

#include <cassert>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/particle_filter.hpp"
#include "fbrl/planning/model.hpp"

namespace fbrl::planning {

/// Everything a FactoredModel is made of (plain data; see the file comment for the layout).
struct FactoredModelSpec {
  bn::FactoredSpace state_space;        ///< n >= 1 state features
  bn::FactoredSpace observation_space;  ///< m >= 0 observation features
  /// Per action, the network of the true dynamics (tables read as expected CPTs).
  std::vector<bn::Network> dynamics;
  /// The start distribution: no inputs, one output per state feature.
  bn::Network start;
  /// The known reward r(s, a, s').
  inference::RewardFn reward;
  /// The known end of an episode.
  inference::TerminalFn terminal;
  /// The discount factor.
  double discount = 0.95;
};

/// The spec of a domain's true model. `Domain` is duck-typed like fbrl::domains::FactoredDomain:
/// state_space, observation_space, true_model (per-action networks), start, reward, terminal,
/// discount. Everything is copied (the result does not refer to the domain).
template <class Domain>
[[nodiscard]] FactoredModelSpec factored_model_spec(const Domain& domain) {
  FactoredModelSpec spec;
  spec.state_space = domain.state_space;
  spec.observation_space = domain.observation_space;
  spec.dynamics = domain.true_model;
  spec.start = domain.start;
  spec.reward = domain.reward;
  spec.terminal = domain.terminal;
  spec.discount = domain.discount;
  return spec;
}

/// A factored POMDP with known dynamics: a GenerativeModel (see the file comment).
class FactoredModel {
 public:
  /// The full node assignment [s, s', o] of one step; the current state is the first n values.
  struct State {
    /// The node values [s, s', o].
    std::vector<int> values;
    /// Same values.
    friend bool operator==(const State&, const State&) = default;
  };
  /// An action index.
  using Action = int;
  /// A flat observation index.
  using Observation = std::int64_t;

  /// Validates and takes the spec (InvalidArgument naming the first problem).
  explicit FactoredModel(FactoredModelSpec spec);

  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return static_cast<int>(spec_.dynamics.size()); }
  /// The discount factor.
  [[nodiscard]] double discount() const noexcept { return spec_.discount; }
  /// The spec.
  [[nodiscard]] const FactoredModelSpec& spec() const noexcept { return spec_; }
  /// The number n of state features.
  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  /// The number m of observation features.
  [[nodiscard]] int num_observation_features() const noexcept { return m_; }
  /// 2n + m.
  [[nodiscard]] int num_nodes() const noexcept { return 2 * n_ + m_; }
  /// The number of flat observations (product of the observation cardinalities).
  [[nodiscard]] std::int64_t num_observations() const noexcept { return num_observations_; }

  /// A State of the right size, every value 0.
  [[nodiscard]] State make_state() const { return State{std::vector<int>(num_nodes(), 0)}; }
  /// Draws a start state into the first n values of `s` (sized by make_state()). No allocation.
  void sample_start(State& s, bn::Rng& rng) const {
    spec_.start.sample_outputs(std::span<int>(s.values).first(static_cast<std::size_t>(n_)), rng);
  }

  /// One step of the true dynamics (see the file comment). No allocation.
  StepResult<std::int64_t> step(State& s, int a, bn::Rng& rng) const {
    assert(a >= 0 && a < num_actions() && s.values.size() == static_cast<std::size_t>(num_nodes()));
    const std::span<int> v(s.values);
    const bn::Network& net = spec_.dynamics[a];
    const auto& st = net.structure();
    for (int j : st.topological_order()) v[n_ + j] = sample_output(a, net, j, v, rng);
    const StepResult<std::int64_t> out{encode_observation_values(v), reward_of(a, v),
                                       terminal_of(a, v)};
    shift(v);
    return out;
  }

  /// The same transition without the observation nodes (rollouts). No allocation.
  RolloutStepResult rollout_step(State& s, int a, bn::Rng& rng) const {
    const std::span<int> v(s.values);
    sample_next_state(a, v, rng);
    const RolloutStepResult out{reward_of(a, v), terminal_of(a, v)};
    shift(v);
    return out;
  }

  // -- Pieces of a step, for beliefs -------------------------------------------------------

  /// Samples the next-state part of `values` ([s, s', o], s filled) under action a.
  void sample_next_state(int a, std::span<int> values, bn::Rng& rng) const {
    const bn::Network& net = spec_.dynamics[a];
    for (int j : state_order_[a]) values[n_ + j] = sample_output(a, net, j, values, rng);
  }
  /// P(o | s') under action a, with s' and o read from `values`.
  [[nodiscard]] double observation_likelihood(int a, std::span<const int> values) const {
    const bn::Network& net = spec_.dynamics[a];
    const auto& st = net.structure();
    double p = 1.0;
    for (int k = 0; k < m_; ++k) {
      const int j = n_ + k;
      p *= net.table(j).expected(st.parent_config(j, values), values[2 * n_ + k]);
    }
    return p;
  }
  /// The flat index of the observation part of `values`.
  [[nodiscard]] std::int64_t encode_observation_values(std::span<const int> values) const noexcept {
    std::int64_t index = 0;
    for (int k = 0; k < m_; ++k) index += values[2 * n_ + k] * observation_strides_[k];
    return index;
  }
  /// The observation features of flat index `observation` into `out` (size m). InvalidArgument
  /// when the index is outside [0, num_observations()).
  void decode_observation(std::int64_t observation, std::span<int> out) const {
    if (observation < 0 || observation >= num_observations_) {
      throw InvalidArgument("FactoredModel: observation index " + std::to_string(observation) +
                            " outside [0, " + std::to_string(num_observations_) + ")");
    }
    for (int k = 0; k < m_; ++k) {
      out[k] = static_cast<int>(observation / observation_strides_[k]);
      observation %= observation_strides_[k];
    }
  }
  /// r(s, a, s') and terminal(s, a, s') of the s and s' parts of `values`.
  /// The reward of the step whose [s, s', o] are `values`.
  [[nodiscard]] double reward_of(int a, std::span<const int> values) const {
    return spec_.reward(values.first(static_cast<std::size_t>(n_)), a,
                        values.subspan(static_cast<std::size_t>(n_), static_cast<std::size_t>(n_)));
  }
  /// Whether the step whose [s, s', o] are `values` ends the episode.
  [[nodiscard]] bool terminal_of(int a, std::span<const int> values) const {
    return spec_.terminal(
        values.first(static_cast<std::size_t>(n_)), a,
        values.subspan(static_cast<std::size_t>(n_), static_cast<std::size_t>(n_)));
  }
  /// s <- s' in `values`.
  void shift(std::span<int> values) const noexcept {
    for (int i = 0; i < n_; ++i) values[i] = values[n_ + i];
  }

 private:
  // The value of output j: a deterministic row (one cell with all the mass) costs no draw.
  int sample_output(int a, const bn::Network& net, int j, std::span<const int> values,
                    bn::Rng& rng) const {
    const int c = net.structure().parent_config(j, values);
    const int det = deterministic_[deterministic_begin_[a][j] + c];
    return det >= 0 ? det : net.table(j).sample(c, rng);
  }

  FactoredModelSpec spec_;
  int n_ = 0;
  int m_ = 0;
  std::int64_t num_observations_ = 1;
  std::vector<std::int64_t> observation_strides_;
  std::vector<std::vector<int>> state_order_;  // per action: next-state outputs, topological
  std::vector<std::vector<std::size_t>> deterministic_begin_;  // per action, output: offset
  std::vector<int> deterministic_;  // per (action, output, config): the certain value or -1
};

/// The importance-sampling step of a state-only particle belief on a FactoredModel:
/// s' ~ P_a(. | s), weight = P_a(o | s') [x evidence(s, a, s', r, terminal)], s <- s'. The
/// propagator of `FactoredStateFilter`. Holds the model by pointer (it must outlive the filter).
class FactoredStatePropagator {
 public:
  /// A propagator of `model` (which must outlive it), with optional transition evidence.
  explicit FactoredStatePropagator(const FactoredModel& model,
                                   inference::TransitionEvidenceFn evidence = {})
      : model_(&model), evidence_(std::move(evidence)) {}

  /// One importance-sampling step of `x` with the real percept; returns the weight factor.
  double operator()(FactoredModel::State& x, const int& action, const inference::Percept& percept,
                    bn::Rng& rng) const {
    const std::span<int> v(x.values);
    const int n = model_->num_state_features();
    const int m = model_->num_observation_features();
    model_->sample_next_state(action, v, rng);
    for (int k = 0; k < m; ++k) v[2 * n + k] = percept.observation[k];
    double w = model_->observation_likelihood(action, v);
    if (w > 0.0 && evidence_) {
      const auto nn = static_cast<std::size_t>(n);
      w *= evidence_(v.first(nn), action, v.subspan(nn, nn), percept.reward, percept.terminal);
    }
    model_->shift(v);
    return w;
  }

 private:
  const FactoredModel* model_;
  inference::TransitionEvidenceFn evidence_;
};

/// A particle belief over the states of a FactoredModel (importance sampling with the true
/// observation likelihood). `filter.sample(state, rng)` is POMCP's root sampler.
using FactoredStateFilter =
    inference::ParticleFilter<FactoredModel::State, FactoredStatePropagator>;

static_assert(GenerativeModel<FactoredModel>);
static_assert(HasRolloutStep<FactoredModel>);
static_assert(StateSampler<FactoredStateFilter, FactoredModel::State>);

}  // namespace fbrl::planning
