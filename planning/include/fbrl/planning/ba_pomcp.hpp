// BA-POMCP (Katt, Oliehoek and Amato, 2017): POMCP on the Bayes-adaptive POMDP of a tabular
// model whose transition and observation probabilities are unknown and learned from Dirichlet
// counts. Reward and terminal are known functions of (s, a, s').
//
// # The hyper-state
//
// A BA particle is <s, chi>: a flat state and the counts chi (TabularCounts: transition counts
// per (s, a, s') and observation counts per (a, s', o)). The expected model of chi is
//   P_chi(s' | s, a) = chi_T(s, a, s') / sum_x chi_T(s, a, x),
//   P_chi(o | a, s') = chi_O(a, s', o) / sum_y chi_O(a, s', y).
//
// # The simulated step (the paper's Algorithm BA-POMCP-step)
//
//   s' ~ P_chi(. | s, a),  o ~ P_chi(. | a, s'),  chi <- chi + 1 at (s, a, s') and (a, s', o).
//
// `BaPomdp` is a GenerativeModel whose State is {s, pointer to a particle's counts, undo log}:
// the belief sampler points the State at the particle it drew, the steps increment that
// particle's counts IN PLACE (no copy of any table per simulation) and log the old values, and
// `end_simulation` restores them in reverse order, so every count and row total is bit-for-bit
// what it was (restoring saved values, not subtracting: x + 1 - 1 != x for fractional x).
// Rollouts take the same step without sampling an observation (`rollout_step`): observations
// cannot influence later transitions or rewards, so the returns have the same distribution.
//
// Options: `update_counts_in_simulation = false` freezes the counts at the sampled particle
// during a simulation (the original implementation's fast mode: the simulated model does not
// learn from its own simulated experience; cheaper, no undo log).
//
// # The real belief update
//
// `BaPomdp::propagate(particle, a, o, rng)` is one importance-sampling step for one particle
// (what a generic particle filter calls): s' ~ P_chi(. | s, a), weight = P_chi(o | a, s') with the
// counts BEFORE the update, then chi += (s, a, s') and (a, s', o) with the REAL observation o,
// s <- s'. Counts are written copy-on-write, so particles that share rows after resampling pay
// for two rows each, not for a table.
//
// # Threading
//
// One search per belief at a time: simulations write shared rows in place (and undo them). Real
// updates of different particles may run in parallel.
#pragma once

#include <cmath>
#include <concepts>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl/planning/tabular_counts.hpp"

namespace fbrl::planning {

/// Reward and terminal functions of (s, a, s'), known to the agent.
template <class K>
concept KnownRewardTerminal = requires(const K& k, int s, int a, int s_next) {
  { k.reward(s, a, s_next) } -> std::convertible_to<double>;
  { k.terminal(s, a, s_next) } -> std::convertible_to<bool>;
};

/// A BA-POMDP particle: a flat state and its own (copy-on-write shared) counts.
struct BaParticle {
  /// The flat state.
  int state = 0;
  /// The particle's Dirichlet counts.
  TabularCounts counts;
};

/// Settings of BaPomdp.
struct BaOptions {
  /// Increment the counts during simulations (and undo at the end); false = frozen counts.
  bool update_counts_in_simulation = true;
};

/// The Bayes-adaptive POMDP of a tabular model: a GenerativeModel for POMCP, and the real
/// belief-update step of its particles.
template <KnownRewardTerminal Known>
class BaPomdp {
 public:
  /// One saved value of the undo log.
  struct Undo {
    /// The overwritten count.
    double* where;
    /// Its value before.
    double value;
  };

  /// The simulator state: the flat state, the particle's counts (mutated in place during a
  /// simulation), and the undo log (its capacity is reused between simulations).
  struct State {
    /// The flat state.
    int state = 0;
    /// The counts being simulated (a particle's, changed in place and restored).
    TabularCounts* counts = nullptr;
    /// The undo log of the simulation.
    std::vector<Undo> undo;
  };
  /// An action index.
  using Action = int;
  /// An observation index.
  using Observation = int;

  /// Sizes must match the particles' counts. Throws InvalidArgument on bad sizes or discount.
  BaPomdp(int num_states, int num_actions, int num_observations, double discount, Known known,
          BaOptions options = {})
      : num_states_(num_states),
        num_actions_(num_actions),
        num_observations_(num_observations),
        discount_(discount),
        known_(std::move(known)),
        options_(options) {
    if (num_states < 1 || num_actions < 1 || num_observations < 1) {
      throw InvalidArgument("BaPomdp: sizes must be >= 1");
    }
    if (!(discount >= 0.0 && discount <= 1.0)) {
      throw InvalidArgument("BaPomdp: discount must be in [0, 1], got " + std::to_string(discount));
    }
  }

  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return num_actions_; }
  /// The number of flat states.
  [[nodiscard]] int num_states() const noexcept { return num_states_; }
  /// The number of observations.
  [[nodiscard]] int num_observations() const noexcept { return num_observations_; }
  /// The discount factor.
  [[nodiscard]] double discount() const noexcept { return discount_; }
  /// The known reward and terminal functions.
  [[nodiscard]] const Known& known() const noexcept { return known_; }
  /// The options.
  [[nodiscard]] const BaOptions& options() const noexcept { return options_; }

  /// Algorithm BA-POMCP-step, counts incremented in place (logged for end_simulation).
  StepResult<int> step(State& st, int a, bn::Rng& rng) const {
    TabularCounts& c = *st.counts;
    const int s = st.state;
    const CowRows& transitions = c.transitions();
    const std::int64_t tr = c.transition_row(s, a);
    double* trow = transitions.mutable_row_for_simulation(tr);
    double& ttotal = transitions.mutable_total_for_simulation(tr);
    const int s_next = draw(transitions, tr, trow, num_states_, ttotal, rng);

    const CowRows& observations = c.observations();
    const std::int64_t orow_index = c.observation_row(a, s_next);
    double* orow = observations.mutable_row_for_simulation(orow_index);
    double& ototal = observations.mutable_total_for_simulation(orow_index);
    const int o = draw(observations, orow_index, orow, num_observations_, ototal, rng);

    if (options_.update_counts_in_simulation) {
      st.undo.push_back(Undo{&trow[s_next], trow[s_next]});
      st.undo.push_back(Undo{&ttotal, ttotal});
      st.undo.push_back(Undo{&orow[o], orow[o]});
      st.undo.push_back(Undo{&ototal, ototal});
      trow[s_next] += 1.0;
      ttotal += 1.0;
      orow[o] += 1.0;
      ototal += 1.0;
    }
    st.state = s_next;
    return {o, static_cast<double>(known_.reward(s, a, s_next)),
            static_cast<bool>(known_.terminal(s, a, s_next))};
  }

  /// The same transition without the observation (rollouts): only transition counts change.
  RolloutStepResult rollout_step(State& st, int a, bn::Rng& rng) const {
    TabularCounts& c = *st.counts;
    const int s = st.state;
    const CowRows& transitions = c.transitions();
    const std::int64_t tr = c.transition_row(s, a);
    double* trow = transitions.mutable_row_for_simulation(tr);
    double& ttotal = transitions.mutable_total_for_simulation(tr);
    const int s_next = draw(transitions, tr, trow, num_states_, ttotal, rng);
    if (options_.update_counts_in_simulation) {
      st.undo.push_back(Undo{&trow[s_next], trow[s_next]});
      st.undo.push_back(Undo{&ttotal, ttotal});
      trow[s_next] += 1.0;
      ttotal += 1.0;
    }
    st.state = s_next;
    return {static_cast<double>(known_.reward(s, a, s_next)),
            static_cast<bool>(known_.terminal(s, a, s_next))};
  }

  /// Restores every count the simulation changed, newest first (exact).
  void end_simulation(State& st) const noexcept {
    for (auto it = st.undo.rbegin(); it != st.undo.rend(); ++it) *it->where = it->value;
    st.undo.clear();
  }

  /// One importance-sampling step of a particle for the real (action, observation); returns its
  /// weight P_chi(o | a, s') (counts before the update). See the header comment.
  double propagate(BaParticle& p, int action, int observation, bn::Rng& rng) const {
    TabularCounts& c = p.counts;
    const std::int64_t tr = c.transition_row(p.state, action);
    const int s_next = c.transitions().sample(tr, rng);
    const double weight = c.observation_probability(action, s_next, observation);
    c.add_transition(p.state, action, s_next);
    c.add_observation(action, s_next, observation);
    p.state = s_next;
    return weight;
  }

  /// Checks that a particle's counts have this model's sizes (InvalidArgument otherwise).
  void check(const BaParticle& p) const {
    const TabularCounts& c = p.counts;
    if (c.num_states() != num_states_ || c.num_actions() != num_actions_ ||
        c.num_observations() != num_observations_) {
      throw InvalidArgument("BaPomdp: particle counts are " + std::to_string(c.num_states()) +
                            " x " + std::to_string(c.num_actions()) + " x " +
                            std::to_string(c.num_observations()) + ", the model is " +
                            std::to_string(num_states_) + " x " + std::to_string(num_actions_) +
                            " x " + std::to_string(num_observations_));
    }
    if (p.state < 0 || p.state >= num_states_) {
      throw InvalidArgument("BaPomdp: particle state " + std::to_string(p.state) + " out of range");
    }
  }

 private:
  // A draw from row r (`row`, `length` cells, `total`): short rows are scanned whole as before;
  // long ones through CowRows::sample, which skips their leading zeros (the same cell). The
  // model's lengths are constants, so this branch is always predicted.
  static int draw(const CowRows& rows, std::int64_t r, const double* row, int length, double total,
                  bn::Rng& rng) noexcept {
    return length > CowRows::kShortRow ? rows.sample(r, rng)
                                       : bn::sample_cell(row, length, total, rng);
  }

  int num_states_;
  int num_actions_;
  int num_observations_;
  double discount_;
  Known known_;
  BaOptions options_;
};

/// The BA particle step as the callable fbrl::inference::ParticleFilter expects:
/// `p(particle, action, observation, rng) -> weight`. Borrows the model.
///
///     inference::ParticleFilter<BaParticle, BaPropagator<K>> belief(BaPropagator<K>{&model});
template <KnownRewardTerminal Known>
struct BaPropagator {
  /// The model (borrowed).
  const BaPomdp<Known>* model = nullptr;
  /// One importance-sampling step of `p` with the real observation; returns the weight factor.
  double operator()(BaParticle& p, const int& action, const int& observation, bn::Rng& rng) const {
    return model->propagate(p, action, observation, rng);
  }
};

/// Dense known reward and terminal tables indexed (s, a, s').
class DenseRewardTerminal {
 public:
  /// All rewards 0 and no step terminal, for `num_states` states and `num_actions` actions.
  DenseRewardTerminal(int num_states, int num_actions)
      : num_states_(num_states),
        num_actions_(num_actions),
        reward_(static_cast<std::size_t>(num_states) * num_actions * num_states, 0.0),
        terminal_(reward_.size(), 0) {}
  /// r(s, a, s').
  [[nodiscard]] double reward(int s, int a, int s_next) const noexcept {
    return reward_[index(s, a, s_next)];
  }
  /// Whether (s, a, s') ends the episode.
  [[nodiscard]] bool terminal(int s, int a, int s_next) const noexcept {
    return terminal_[index(s, a, s_next)] != 0;
  }
  /// Sets r(s, a, s') and whether the step ends the episode.
  void set(int s, int a, int s_next, double reward, bool terminal) {
    reward_[index(s, a, s_next)] = reward;
    terminal_[index(s, a, s_next)] = terminal ? 1 : 0;
  }

 private:
  [[nodiscard]] std::size_t index(int s, int a, int s_next) const noexcept {
    return (static_cast<std::size_t>(s) * num_actions_ + a) * num_states_ + s_next;
  }
  int num_states_;
  int num_actions_;
  std::vector<double> reward_;
  std::vector<unsigned char> terminal_;
};

/// Root sampler over BA particles: draws a particle (uniformly, or by weight) and points the
/// simulator state at it. The particles must stay where they are while the sampler is used.
class BaParticleSampler {
 public:
  /// `weights` empty = uniform; otherwise one non-negative weight per particle, not all zero.
  explicit BaParticleSampler(std::span<BaParticle> particles, std::span<const double> weights = {})
      : particles_(particles) {
    if (particles.empty()) throw InvalidArgument("BaParticleSampler: no particles");
    if (!weights.empty()) {
      if (weights.size() != particles.size()) {
        throw InvalidArgument("BaParticleSampler: " + std::to_string(weights.size()) +
                              " weights for " + std::to_string(particles.size()) + " particles");
      }
      cumulative_.reserve(weights.size());
      double total = 0.0;
      for (double w : weights) {
        if (!(w >= 0.0) || !std::isfinite(w)) {
          throw InvalidArgument("BaParticleSampler: weights must be finite and >= 0");
        }
        total += w;
        cumulative_.push_back(total);
      }
      if (!(total > 0.0)) throw InvalidArgument("BaParticleSampler: all weights are zero");
    }
  }

  /// Index of a particle drawn from the belief.
  [[nodiscard]] std::size_t draw(bn::Rng& rng) const noexcept {
    if (cumulative_.empty()) return static_cast<std::size_t>(rng.below(particles_.size()));
    const double target = rng.uniform() * cumulative_.back();
    std::size_t lo = 0;
    std::size_t hi = cumulative_.size() - 1;
    while (lo < hi) {  // first index with cumulative > target (skips zero-weight particles)
      const std::size_t mid = lo + (hi - lo) / 2;
      if (cumulative_[mid] > target) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    return lo;
  }

  /// Points `out` at a particle drawn from the belief (its state and counts).
  template <class State>
  void sample(State& out, bn::Rng& rng) const noexcept {
    BaParticle& p = particles_[draw(rng)];
    out.state = p.state;
    out.counts = &p.counts;
  }

 private:
  std::span<BaParticle> particles_;
  std::vector<double> cumulative_;
};

}  // namespace fbrl::planning
