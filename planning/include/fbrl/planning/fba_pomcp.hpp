// FBA-POMCP: POMCP on the factored Bayes-adaptive POMDP (the FBA-POMDP paper's "Solving
// FBA-POMDPs"), i.e. POMCP whose simulator is the paper's Algorithm FBA-POMCP-step.
//
// # The hyper-state and its step
//
// A belief particle is a hyper-state (s, G, chi): a factored state, a graph per action and the
// Dirichlet counts of every CPT row of that graph (fbrl::inference::BayesAdaptiveParticle: the
// state values plus, per action, the graph and one copy-on-write block with the counts of the
// LEARNED outputs; unlearned outputs have known CPTs stored once in the BayesAdaptiveModel). One
// simulated step for action a (Algorithm FBA-POMCP-step):
//
//   1. s', o ~ the EXPECTED CPTs of the particle's model of a (count / row total), every
//      output node in topological order;
//   2. for every LEARNED output node x of a with value v and parent configuration e:
//      chi[a][x][e][v] += 1 (in place);
//   3. r = reward(s, a, s'), terminal(s, a, s') (known functions), s <- s'.
// The graph never changes during a simulation. Unlearned outputs (the parts of the model the
// agent knows) are read but never counted.
//
// `FbaModel` is a GenerativeModel whose State is (the node values [s, s', o], a pointer to the
// particle drawn at the root, an undo log). `FbaRootSampler` draws the particle by weight from a
// BayesAdaptiveFilter and points the State at it. The increments of step 2 write straight into
// the particle's counts block and log (cell, saved count, saved row total) through
// BayesAdaptiveModel::sample_counted, which counts each cell as it is drawn; `end_simulation`,
// which POMCP calls when a simulation ends, writes the saved values back newest first, so every
// count and every cached row total is bit-for-bit what it was (saved values, not "- 1": x + 1 - 1
// != x for fractional prior counts). No count table is copied per simulation and no memory is
// allocated once the buffers have grown.
//
// # Why writing into shared copy-on-write counts is safe
//
// After resampling many particles share one counts block per action (inference::SharedCounts).
// The simulation writes through `SharedCounts::get_unchecked()`, i.e. into the block EVERY
// sharer sees, without cloning. This is sound because:
//   * planning is single-threaded: one planner searches one belief, simulations run one after
//     the other, and the belief is never updated (propagate, resampling, reinvigoration) while a
//     search runs;
//   * every increment of a simulation is undone exactly in end_simulation, before the next
//     simulation draws its root particle, i.e. before any other particle (sharer or not) is
//     read again;
//   * increments change cell values only (never a block's size), so the pointers in the undo
//     log stay valid, and the reference counts are not touched.
// Do not run two searches over the same belief concurrently, and discard the belief if an
// exception escapes a search (the simulation in flight may not have been undone).
//
// # Options (FbaOptions::counts)
//
//   incremental  the algorithm above (default).
//   frozen       the counts stay at the sampled particle during the whole simulation (the
//                original implementation's fast mode): the simulated agent does not learn from
//                its own simulated experience. Cheaper (no log, no undo), but the simulated
//                dynamics are the particle's expected model instead of the Bayes-adaptive
//                dynamics, so the value of information about the model is not planned for.
//   root_sample  BAMCP-style root sampling: once per simulation the learned CPTs are DRAWN from
//                the particle's Dirichlets, theta ~ Dir(chi), and the simulation runs on theta
//                without updating anything. Rows are drawn lazily, the first time a simulation
//                visits a (action, node, parent configuration), into a reusable buffer stamped
//                with the simulation's number; rows are independent, so this is the same
//                distribution as drawing every row at the root. Root sampling gives simulated
//                histories the same distribution as the incremental dynamics (Guez et al. 2012)
//                at the price of a Gamma variate per drawn cell.
//
// # Cost
//
// On top of a step of the known model: one saved (cell, count, total) per learned output per
// step (incremental), and the same number of stores to undo it. Factored Tiger (k = 7) learns a
// single node, o | listen; see bench/micro/planning_bench_fba.cpp.
#pragma once

#include <cassert>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/sampling.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/planning/model.hpp"

namespace fbrl::planning {

/// How a simulation treats the counts (see the file comment).
enum class FbaCounts {
  incremental,  ///< increment in place, undo at the end (Algorithm FBA-POMCP-step)
  frozen,       ///< no increments: the particle's expected model for the whole simulation
  root_sample,  ///< BAMCP root sampling: CPTs drawn from the Dirichlets once per simulation
};

/// "incremental", "frozen", "root-sample".
[[nodiscard]] std::string_view to_string(FbaCounts counts) noexcept;
/// The inverse of to_string (also accepts "root_sample"); InvalidArgument listing the choices.
[[nodiscard]] FbaCounts parse_fba_counts(std::string_view name);

/// Settings of FbaModel.
struct FbaOptions {
  /// What simulations do with the counts (see FbaCounts).
  FbaCounts counts = FbaCounts::incremental;
};

/// The factored Bayes-adaptive POMDP as a GenerativeModel for POMCP (see the file comment).
/// Holds the BayesAdaptiveModel by shared pointer; immutable and shareable between planners
/// (all scratch lives in the State), but one belief must be searched by one planner at a time.
class FbaModel {
 public:
  /// Root-sample draws of one (action, output): probabilities per (config, value) and the
  /// simulation number that drew each config's row.
  struct RowDraws {
    /// The drawn probabilities, [config][value].
    std::vector<double> probabilities;
    /// The simulation that drew each configuration's row.
    std::vector<std::uint64_t> stamp;
  };
  /// The simulator state (buffers grow once and are reused).
  struct State {
    std::vector<int> values;                               ///< [s, s', o]
    inference::BayesAdaptiveParticle* particle = nullptr;  ///< the root particle's model
    std::uint64_t generation = 1;                          ///< simulation number (root_sample)
    std::vector<inference::CountsUndo> undo;               ///< increments of this simulation
    std::vector<RowDraws> draws;                           ///< root_sample: per (action, output)
  };
  /// An action index.
  using Action = int;
  /// A flat observation index.
  using Observation = std::int64_t;

  /// `reward` and `terminal` are the known functions of (s, a, s'); discount in [0, 1].
  /// InvalidArgument on a null model or function or a bad discount.
  FbaModel(std::shared_ptr<const inference::BayesAdaptiveModel> model, inference::RewardFn reward,
           inference::TerminalFn terminal, double discount, FbaOptions options = {});

  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return num_actions_; }
  /// The discount factor.
  [[nodiscard]] double discount() const noexcept { return discount_; }
  /// The options.
  [[nodiscard]] const FbaOptions& options() const noexcept { return options_; }
  /// The Bayes-adaptive model of the particles.
  [[nodiscard]] const inference::BayesAdaptiveModel& bayes_model() const noexcept {
    return *model_;
  }
  /// The Bayes-adaptive model, shared.
  [[nodiscard]] const std::shared_ptr<const inference::BayesAdaptiveModel>& bayes_model_ptr()
      const noexcept {
    return model_;
  }
  /// The flat index of the observation part of `values` (feature 0 most significant).
  [[nodiscard]] std::int64_t encode_observation_values(std::span<const int> values) const noexcept {
    std::int64_t index = 0;
    for (int k = 0; k < m_; ++k) index += values[2 * n_ + k] * observation_strides_[k];
    return index;
  }

  /// Algorithm FBA-POMCP-step on the particle the State points at (see the file comment).
  StepResult<std::int64_t> step(State& st, int a, bn::Rng& rng) const {
    sample_outputs<true>(st, a, rng);
    const std::span<int> v(st.values);
    const StepResult<std::int64_t> out{encode_observation_values(v), reward_of(a, v),
                                       terminal_of(a, v)};
    shift(v);
    return out;
  }

  /// The same step without the observation nodes (rollouts); only next-state counts change.
  RolloutStepResult rollout_step(State& st, int a, bn::Rng& rng) const {
    sample_outputs<false>(st, a, rng);
    const std::span<int> v(st.values);
    const RolloutStepResult out{reward_of(a, v), terminal_of(a, v)};
    shift(v);
    return out;
  }

  /// Restores every count the simulation changed, newest first (exact), and starts a new
  /// simulation number for root sampling.
  void end_simulation(State& st) const noexcept {
    inference::BayesAdaptiveModel::undo_counts(st.undo);
    ++st.generation;
  }

 private:
  template <bool kObservation>
  void sample_outputs(State& st, int a, bn::Rng& rng) const {
    assert(st.particle != nullptr && a >= 0 && a < num_actions_);
    assert(st.values.size() == static_cast<std::size_t>(2 * n_ + m_));
    const std::span<int> v(st.values);
    inference::BayesAdaptiveParticle& particle = *st.particle;

    if (options_.counts == FbaCounts::root_sample) {
      sample_root_drawn<kObservation>(st, a, rng);
      return;
    }
    // Expected CPTs: learned outputs from the particle's counts, unlearned from the known tables.
    if (options_.counts == FbaCounts::incremental) {
      // Each drawn cell counted in place, without cloning shared counts: see "Why writing into
      // shared copy-on-write counts is safe" in the file comment. Logged for end_simulation.
      model_->sample_counted(particle, a, v, rng, kObservation, st.undo);
    } else {
      model_->sample_next_state(particle, a, v, rng);
      if constexpr (kObservation) model_->sample_observation(particle, a, v, rng);
    }
  }

  // Root sampling: learned outputs from rows drawn from Dir(counts) once per simulation (lazily,
  // per visited row), unlearned outputs from the known tables, in topological order.
  template <bool kObservation>
  void sample_root_drawn(State& st, int a, bn::Rng& rng) const {
    const std::size_t outputs = static_cast<std::size_t>(n_ + m_);
    if (st.draws.size() != static_cast<std::size_t>(num_actions_) * outputs) {
      st.draws.resize(static_cast<std::size_t>(num_actions_) * outputs);
    }
    const std::span<int> v(st.values);
    const inference::BayesAdaptiveParticle& particle = *st.particle;
    const inference::ActionGraph& graph = particle.action_graph(a);
    const std::span<const double> block = particle.counts(a);
    const bn::Network& known = model_->known_network(a);
    const bn::TwoSliceStructure& known_structure = known.structure();
    for (int j : graph.structure().topological_order()) {
      if (!kObservation && j >= n_) continue;
      const int li = graph.learned_index(j);
      if (li >= 0) {
        const inference::ActionGraph::LearnedOutput& l = graph.learned()[li];
        v[n_ + j] = sample_drawn(st.draws[static_cast<std::size_t>(a) * outputs + j], st.generation,
                                 block, l, graph.config(l, v), rng);
      } else {
        v[n_ + j] = known.table(j).sample(known_structure.parent_config(j, v), rng);
      }
    }
  }

  // A value from the root-sampled row `c` of learned output `l`, drawing the row from
  // Dir(counts) the first time simulation `generation` needs it.
  static int sample_drawn(RowDraws& d, std::uint64_t generation, std::span<const double> block,
                          const inference::ActionGraph::LearnedOutput& l, int c, bn::Rng& rng) {
    const int card = l.cardinality;
    const std::size_t cells = static_cast<std::size_t>(l.num_configs) * card;
    if (d.probabilities.size() < cells) d.probabilities.resize(cells);
    if (d.stamp.size() < static_cast<std::size_t>(l.num_configs)) {
      d.stamp.resize(static_cast<std::size_t>(l.num_configs), 0);
    }
    double* row = d.probabilities.data() + static_cast<std::size_t>(c) * card;
    if (d.stamp[c] != generation) {
      bn::dirichlet_variate(inference::ActionGraph::row(block, l, c), rng,
                            std::span<double>(row, static_cast<std::size_t>(card)));
      d.stamp[c] = generation;
    }
    return bn::pick_cell(row, card, rng.uniform());  // the row sums to 1 up to rounding
  }

  [[nodiscard]] double reward_of(int a, std::span<const int> v) const {
    const auto n = static_cast<std::size_t>(n_);
    return reward_(v.first(n), a, v.subspan(n, n));
  }
  [[nodiscard]] bool terminal_of(int a, std::span<const int> v) const {
    const auto n = static_cast<std::size_t>(n_);
    return terminal_(v.first(n), a, v.subspan(n, n));
  }
  void shift(std::span<int> v) const noexcept {
    for (int i = 0; i < n_; ++i) v[i] = v[n_ + i];
  }

  std::shared_ptr<const inference::BayesAdaptiveModel> model_;
  inference::RewardFn reward_;
  inference::TerminalFn terminal_;
  double discount_;
  FbaOptions options_;
  int n_ = 0;
  int m_ = 0;
  int num_actions_ = 0;
  std::vector<std::int64_t> observation_strides_;
};

/// POMCP's root sampler over a BayesAdaptiveFilter: draws a particle by weight, copies its node
/// values into the State and points the State at the particle's counts. The filter must stay
/// unchanged (no update, no resampling) while a search uses the sampler.
class FbaRootSampler {
 public:
  /// A sampler of `filter`, which must outlive it.
  explicit FbaRootSampler(inference::BayesAdaptiveFilter& filter) noexcept : filter_(&filter) {}

  /// Draws a particle by weight into `out` (its node values, and a pointer to its counts).
  void sample(FbaModel::State& out, bn::Rng& rng) const {
    inference::BayesAdaptiveParticle& p = filter_->mutable_particles()[filter_->sample_index(rng)];
    const std::span<const int> v = p.node_values();
    out.values.assign(v.begin(), v.end());
    out.particle = &p;
    ++out.generation;
  }

 private:
  inference::BayesAdaptiveFilter* filter_;
};

static_assert(GenerativeModel<FbaModel>);
static_assert(HasEndSimulation<FbaModel>);
static_assert(HasRolloutStep<FbaModel>);
static_assert(StateSampler<FbaRootSampler, FbaModel::State>);

/// Which graphs a factored Bayesian agent believes in.
enum class StructureKnowledge {
  structure_prior,  ///< the domain's structure prior (FBA-POMCP, no-reinvigoration)
  true_structure,   ///< exactly the true structure (knows-structure)
};

/// The BayesAdaptiveSpec of a domain. `Domain` is duck-typed like fbrl::domains::FactoredDomain:
/// state_space, observation_space, num_actions, start, structure_prior, true_structure,
/// prior_counts, learned, reward, terminal. With StructureKnowledge::true_structure every
/// action's structure prior is replaced by one that requires exactly the true edges and forbids
/// every other (the same prior counts, no graph uncertainty). With `condition_on_reward` the
/// observed reward and terminal flag become evidence (indicator of the known functions); the
/// paper's setting is off. Everything is copied.
template <class Domain>
[[nodiscard]] inference::BayesAdaptiveSpec bayes_adaptive_spec(const Domain& domain,
                                                               StructureKnowledge knowledge,
                                                               bool condition_on_reward = false) {
  inference::BayesAdaptiveSpec spec;
  spec.state_space = domain.state_space;
  spec.observation_space = domain.observation_space;
  spec.num_actions = domain.num_actions;
  spec.start = domain.start;
  if (knowledge == StructureKnowledge::true_structure) {
    const int n = spec.state_space.num_variables();
    const int m = spec.observation_space.num_variables();
    spec.structure_prior.reserve(static_cast<std::size_t>(domain.num_actions));
    for (int a = 0; a < domain.num_actions; ++a) {
      bn::StructurePrior prior(n, n + m, 0.0, true);
      const bn::TwoSliceStructure& truth = domain.true_structure[a];
      for (int j = 0; j < n + m; ++j) {
        for (int p : truth.parents(j)) prior.require_edge(p, j);
      }
      spec.structure_prior.push_back(std::move(prior));
    }
  } else {
    spec.structure_prior = domain.structure_prior;
  }
  spec.prior_counts = domain.prior_counts;
  spec.learned = domain.learned;
  if (condition_on_reward) {
    spec.evidence = inference::reward_terminal_evidence(domain.reward, domain.terminal);
  }
  return spec;
}

}  // namespace fbrl::planning
