// The planning agents: belief + planner + options behind the run-time planning::Agent seam.
//
// Every agent here is POMCP (pomcp.hpp) over some generative model, searching from a particle
// belief that is updated by importance sampling after each real step:
//
//   agent                 model POMCP simulates          belief (particles)
//   FactoredBayesAgent    FbaModel (FBA-POMCP-step)       BayesAdaptiveBelief: (s, G, chi), IS,
//                                                         optional MH-within-Gibbs reinvigoration
//   TabularBayesAgent     BaPomdp (BA-POMCP-step)         (flat s, tabular counts), IS
//   KnownModelAgent       FactoredModel (true dynamics)   factored states, IS with the true
//                                                         observation likelihood
//   FlatKnownModelAgent   a flat POMDP (e.g. a .pomdp)    flat states, IS
//
// The four agents of the paper's Figure 1 are configurations (make_agent_by_name):
//
//   "fba-pomcp"          FactoredBayesAgent, graphs from the structure prior, reinvigoration
//                        when the log-likelihood since the last one falls below `threshold`
//   "no-reinvigoration"  the same, never reinvigorating
//   "knows-structure"    FactoredBayesAgent with the true structure as its structure prior
//                        (same prior counts): IS and reinvigoration of counts and sequences
//   "knows-structure-is" the same with IS only (never reinvigorating)
//   "ba-pomcp"           TabularBayesAgent with the domain's flat (tabular) prior
//   "pomcp"              KnownModelAgent: POMCP on the true model (a reference; learns nothing)
//
// # Protocol
//
// Agents are constructed seed-free; the engines come with the calls. The belief is built from
// the prior lazily, by the first act/observe/end_episode, with that call's engine. Per real step:
// `act(rng)` searches (depth = min(planner.max_depth, horizon - steps taken in this episode) when
// a horizon is set) and returns the action; `observe(action, observation, reward, terminal, rng)`
// updates the belief (the observation is the flat index of the observation features, feature 0
// most significant) and moves the search tree to the real (action, observation) when tree reuse
// is on. `end_episode(rng)` redraws the STATE of every particle from the start distribution; the
// model belief (graphs, counts, weights) carries over, and the search tree is cleared.
//
// # When every particle has weight zero
//
// An observation impossible under every particle (particle depletion; it needs a zero
// probability somewhere, e.g. a structural zero of the prior) is counted in
// AgentStats::belief_failures. Then:
//   * with reinvigoration (fba-pomcp): the log-likelihood trigger fires (it is -inf) and the
//     belief is rebuilt from the whole history by MH-within-Gibbs; if no chain finds a model
//     that explains the history, the particles stay as below;
//   * otherwise: the particles are kept as propagated, with uniform weights and their counts
//     untouched by the impossible step (the inference filter's documented behaviour). The
//     observation is thereby ignored for one step, and everything learned so far is kept.
//     Resetting to the prior instead would erase hundreds of episodes of learning because of
//     one depletion event, and would turn "no reinvigoration" into an accidental restart
//     mechanism the paper does not have.
//
// # Threading
//
// One agent per run and per thread: an agent is not thread-safe. Reinvigoration may run its
// chains in parallel internally (ReinvigorationOptions::parallel).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/particle_filter.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "fbrl/planning/agent.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/factored_model.hpp"
#include "fbrl/planning/fba_pomcp.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/rollout.hpp"
#include "fbrl/planning/tabular_counts.hpp"

namespace fbrl::planning {

/// The settings shared by every agent (seed-free: engines are passed to act/observe).
struct AgentOptions {
  /// Particles of the belief (>= 1). The paper's preset: 1000 (a quick preset: 100).
  std::size_t particles = 1000;
  /// The search: UCB constant (the paper: the domain's reward range), depth limit, simulations
  /// per real step (1000), optional time limit, tree reuse, node cap. See pomcp.hpp.
  PomcpOptions planner{};
  /// The planner's rollout policy: uniform (default) or a domain's preferred actions
  /// (`DomainRollout::of(RolloutKind::preferred, domain)`; see rollout.hpp).
  DomainRollout rollout{};
  /// Maximum steps of an episode (0 = none). With a horizon the search depth at step t of an
  /// episode is min(planner.max_depth, horizon - t), at least 1.
  int horizon = 0;
  /// Resampling of the importance-sampling filters (scheme, every step or below an ESS
  /// fraction).
  inference::ParticleFilterOptions filter{};
  /// Weigh particles also by the observed reward and terminal flag (indicators of the known
  /// functions). Off in the paper.
  bool condition_on_reward = false;
  /// Reinvigoration trigger: the log-likelihood accumulated since the last reinvigoration falls
  /// below this (FactoredBayesAgent with reinvigoration only).
  double threshold = -10.0;
  /// The MH-within-Gibbs chains (FactoredBayesAgent with reinvigoration only).
  inference::ReinvigorationOptions reinvigoration{};
  /// What simulations do with the counts (Bayes-adaptive agents; see fba_pomcp.hpp). BA-POMCP
  /// supports incremental and frozen.
  FbaCounts counts = FbaCounts::incremental;
  /// Keep a ReinvigorationRecord of every reinvigoration until Agent::take_reinvigorations
  /// (off: nothing accumulates in an agent nobody asks).
  bool record_reinvigorations = false;
};

/// Throws fbrl::InvalidArgument on particles == 0, a negative horizon or a NaN threshold (the
/// planner options are checked by Pomcp).
void validate(const AgentOptions& options);

namespace detail {
/// The search depth at step `step` of an episode (see AgentOptions::horizon).
[[nodiscard]] inline int search_depth(const AgentOptions& options, int step) noexcept {
  int depth = options.planner.max_depth;
  if (options.horizon > 0) depth = std::min(depth, options.horizon - step);
  return std::max(depth, 1);
}
/// InvalidArgument unless 0 <= action < num_actions.
void check_action(const char* agent, int action, int num_actions);
}  // namespace detail

// ---- FBA-POMCP --------------------------------------------------------------------------

/// FBA-POMCP: POMCP over FbaModel from a BayesAdaptiveBelief (see the file comment).
class FactoredBayesAgent final : public Agent {
 public:
  /// `prior_graphs`: PriorGraphs::sample draws each particle's graphs from the structure prior
  /// (fba-pomcp, no-reinvigoration); PriorGraphs::required gives every particle the required
  /// edges (knows-structure: the structure prior holds exactly the true edges). InvalidArgument
  /// on bad options.
  FactoredBayesAgent(std::shared_ptr<const inference::BayesAdaptiveModel> model,
                     inference::RewardFn reward, inference::TerminalFn terminal, double discount,
                     inference::PriorGraphs prior_graphs, bool reinvigorate,
                     const AgentOptions& options);
  FactoredBayesAgent(const FactoredBayesAgent&) = delete;
  FactoredBayesAgent& operator=(const FactoredBayesAgent&) = delete;

  int act(bn::Rng& rng) override;
  void observe(int action, std::int64_t observation, double reward, bool terminal,
               bn::Rng& rng) override;
  void end_episode(bn::Rng& rng) override;
  /// The agent's statistics so far.
  [[nodiscard]] AgentStats stats() const override { return stats_; }
  void take_reinvigorations(std::vector<ReinvigorationRecord>& out) override;

  /// Builds the prior belief now (otherwise the first call does it).
  void initialize(bn::Rng& rng);
  /// Whether the belief has been built.
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }
  /// The belief (prior particles before initialization: empty).
  [[nodiscard]] const inference::BayesAdaptiveBelief& belief() const noexcept { return belief_; }
  /// The model the planner simulates.
  [[nodiscard]] const FbaModel& model() const noexcept { return model_; }
  /// The options.
  [[nodiscard]] const AgentOptions& options() const noexcept { return options_; }
  /// The result of the last search (empty before the first act).
  [[nodiscard]] const SearchResult& last_search() const noexcept { return last_; }

 private:
  AgentOptions options_;
  FbaModel model_;
  inference::BayesAdaptiveBelief belief_;
  Pomcp<FbaModel, DomainRollout> planner_;
  std::int64_t num_observations_ = 1;
  std::vector<int> observation_;
  SearchResult last_;
  AgentStats stats_;
  std::vector<ReinvigorationRecord> reinvigorations_;  // not yet taken
  int step_ = 0;
  bool initialized_ = false;
};

// ---- BA-POMCP ---------------------------------------------------------------------------

/// A real observation of a flat model with the optional evidence of its step.
struct FlatPercept {
  /// The flat observation index.
  int observation = 0;
  /// The reward of the step (evidence only).
  double reward = 0.0;
  /// Whether the step ended the episode (evidence only).
  bool terminal = false;
};

/// The importance-sampling step of a BA particle, with optional reward/terminal evidence:
/// s' ~ P_chi(. | s, a), weight = P_chi(o | a, s') (counts BEFORE the update) [x 1{known
/// reward and terminal of (s, a, s') match}], and when the weight is positive chi += (s, a, s')
/// and (a, s', o) with the real o (copy-on-write). s <- s'.
template <KnownRewardTerminal Known>
class BaEvidencePropagator {
 public:
  /// A step of `model`'s particles; with `use_evidence` the reward and terminal flag are weighed
  /// too.
  BaEvidencePropagator(const BaPomdp<Known>& model, bool use_evidence) noexcept
      : model_(&model), use_evidence_(use_evidence) {}

  /// One importance-sampling step of `p` with the real percept; returns the weight factor.
  double operator()(BaParticle& p, const int& action, const FlatPercept& percept,
                    bn::Rng& rng) const {
    TabularCounts& c = p.counts;
    const int s = p.state;
    const std::int64_t row = c.transition_row(s, action);
    const int s_next = c.transitions().sample(row, rng);
    double w = c.observation_probability(action, s_next, percept.observation);
    if (w > 0.0 && use_evidence_) {
      const bool match =
          std::abs(static_cast<double>(model_->known().reward(s, action, s_next)) -
                   percept.reward) <= 1e-9 &&
          static_cast<bool>(model_->known().terminal(s, action, s_next)) == percept.terminal;
      if (!match) w = 0.0;
    }
    if (w > 0.0) {
      c.add_transition(s, action, s_next);
      c.add_observation(action, s_next, percept.observation);
    }
    p.state = s_next;
    return w;
  }

 private:
  const BaPomdp<Known>* model_;
  bool use_evidence_;
};

/// POMCP's root sampler over a filter of BA particles: a particle by weight, the State pointed
/// at its counts. The filter must not change while a search uses it.
template <class Filter>
class BaFilterSampler {
 public:
  /// A sampler of `filter`, which must outlive it.
  explicit BaFilterSampler(Filter& filter) noexcept : filter_(&filter) {}
  /// Points `out` at a particle drawn by weight (its state and counts).
  template <class State>
  void sample(State& out, bn::Rng& rng) const {
    BaParticle& p = filter_->mutable_particles()[filter_->sample_index(rng)];
    out.state = p.state;
    out.counts = &p.counts;
  }

 private:
  Filter* filter_;
};

/// The known reward and terminal functions of a factored model on FLAT state indices.
/// KnownRewardTerminal for BA-POMCP. The features of every flat state are decoded once, at
/// construction (|S| x n ints, far less than the |S| x |A| x |S| counts of the tabular model it
/// serves), so a step reads two rows instead of decoding two states (n integer divisions each)
/// per call. Immutable, thread-safe.
class FactoredFlatRewardTerminal {
 public:
  /// InvalidArgument when a function is null or the space has more than INT_MAX states.
  FactoredFlatRewardTerminal(const bn::FactoredSpace& space, inference::RewardFn reward,
                             inference::TerminalFn terminal);
  /// r(s, a, s') on flat state indices.
  [[nodiscard]] double reward(int s, int a, int s_next) const {
    return reward_(features(s), a, features(s_next));
  }
  /// Whether (s, a, s') ends the episode, on flat state indices.
  [[nodiscard]] bool terminal(int s, int a, int s_next) const {
    return terminal_(features(s), a, features(s_next));
  }

 private:
  [[nodiscard]] std::span<const int> features(int s) const noexcept {
    return {features_.data() + static_cast<std::size_t>(s) * n_, n_};
  }
  std::size_t n_ = 0;
  std::vector<int> features_;  // [flat state][feature]
  inference::RewardFn reward_;
  inference::TerminalFn terminal_;
};

/// BA-POMCP: POMCP over BaPomdp from an importance-sampling filter of BA particles whose counts
/// share rows copy-on-write (see ba_pomcp.hpp and tabular_counts.hpp).
template <KnownRewardTerminal Known>
class TabularBayesAgent final : public Agent {
 public:
  /// The belief: BA particles updated by importance sampling.
  using Filter = inference::ParticleFilter<BaParticle, BaEvidencePropagator<Known>>;

  /// `prior`: the prior counts (every particle starts with them, shared); `start`: the start
  /// distribution over flat states (|S| non-negative numbers, not all zero). options.counts
  /// must be incremental or frozen. InvalidArgument otherwise.
  TabularBayesAgent(TabularCounts prior, std::vector<double> start, Known known, double discount,
                    const AgentOptions& options)
      : options_(checked(options)),
        model_(prior.num_states(), prior.num_actions(), prior.num_observations(), discount,
               std::move(known),
               BaOptions{.update_counts_in_simulation = options.counts == FbaCounts::incremental}),
        prior_(std::move(prior)),
        belief_(BaEvidencePropagator<Known>(model_, options.condition_on_reward), options.filter),
        planner_(model_, options.planner, options.rollout) {
    if (start.size() != static_cast<std::size_t>(model_.num_states())) {
      throw InvalidArgument("TabularBayesAgent: a start distribution of " +
                            std::to_string(start.size()) + " values for " +
                            std::to_string(model_.num_states()) + " states");
    }
    double total = 0.0;
    start_cumulative_.reserve(start.size());
    for (double p : start) {
      if (!(p >= 0.0) || !std::isfinite(p)) {
        throw InvalidArgument("TabularBayesAgent: start probabilities must be finite and >= 0");
      }
      total += p;
      start_cumulative_.push_back(total);
    }
    if (!(total > 0.0)) throw InvalidArgument("TabularBayesAgent: the start distribution is zero");
  }
  TabularBayesAgent(const TabularBayesAgent&) = delete;
  TabularBayesAgent& operator=(const TabularBayesAgent&) = delete;

  int act(bn::Rng& rng) override {
    initialize_if_needed(rng);
    BaFilterSampler<Filter> sampler(belief_);
    last_ = planner_.search(sampler, rng, detail::search_depth(options_, step_));
    return last_.action;
  }

  void observe(int action, std::int64_t observation, double reward, bool terminal,
               bn::Rng& rng) override {
    initialize_if_needed(rng);
    detail::check_action("TabularBayesAgent", action, model_.num_actions());
    if (observation < 0 || observation >= model_.num_observations()) {
      throw InvalidArgument("TabularBayesAgent: observation " + std::to_string(observation) +
                            " outside [0, " + std::to_string(model_.num_observations()) + ")");
    }
    const int o = static_cast<int>(observation);
    const auto r = belief_.update(action, FlatPercept{o, reward, terminal}, rng);
    if (!r.ok()) ++stats_.belief_failures;
    planner_.advance(action, o);
    ++step_;
  }

  void end_episode(bn::Rng& rng) override {
    initialize_if_needed(rng);
    for (BaParticle& p : belief_.mutable_particles()) p.state = draw_start(rng);
    planner_.clear();
    step_ = 0;
  }

  /// The agent's statistics so far.
  [[nodiscard]] AgentStats stats() const override { return stats_; }

  /// Builds the prior belief now (otherwise the first call does it).
  void initialize(bn::Rng& rng) {
    belief_.initialize(
        options_.particles,
        [&](BaParticle& p, bn::Rng& r) {
          p.counts = prior_;
          p.state = draw_start(r);
        },
        rng);
    initialized_ = true;
    step_ = 0;
  }
  /// Whether the belief has been built.
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }
  /// The belief.
  [[nodiscard]] const Filter& belief() const noexcept { return belief_; }
  /// The model the planner simulates.
  [[nodiscard]] const BaPomdp<Known>& model() const noexcept { return model_; }
  /// The result of the last search (empty before the first act).
  [[nodiscard]] const SearchResult& last_search() const noexcept { return last_; }

 private:
  static const AgentOptions& checked(const AgentOptions& options) {
    validate(options);
    if (options.counts == FbaCounts::root_sample) {
      throw InvalidArgument(
          "TabularBayesAgent: counts mode 'root-sample' is not supported by BA-POMCP (use "
          "incremental or frozen)");
    }
    return options;
  }
  void initialize_if_needed(bn::Rng& rng) {
    if (!initialized_) initialize(rng);
  }
  int draw_start(bn::Rng& rng) const {
    const double u = rng.uniform() * start_cumulative_.back();
    const auto it = std::upper_bound(start_cumulative_.begin(), start_cumulative_.end(), u);
    const auto i = static_cast<int>(it - start_cumulative_.begin());
    return std::min(i, model_.num_states() - 1);
  }

  AgentOptions options_;
  BaPomdp<Known> model_;
  TabularCounts prior_;
  Filter belief_;
  Pomcp<BaPomdp<Known>, DomainRollout> planner_;
  std::vector<double> start_cumulative_;
  SearchResult last_;
  AgentStats stats_;
  int step_ = 0;
  bool initialized_ = false;
};

/// The TabularCounts of a flat prior. `TabularPrior` is duck-typed like
/// fbrl::domains::TabularPrior: num_states, num_actions, num_observations, transitions and
/// observations with scatter(row, dense span), transition_row(s, a), observation_row(a, s').
/// InvalidArgument when a size does not fit in int.
template <class TabularPrior>
[[nodiscard]] TabularCounts tabular_counts_from(const TabularPrior& prior) {
  check_tabular_counts_fit(prior.num_states, prior.num_actions, prior.num_observations);
  const std::int64_t big = std::int64_t{1} << 30;
  if (prior.num_states < 1 || prior.num_states > big || prior.num_observations < 1 ||
      prior.num_observations > big || prior.num_actions < 1) {
    throw InvalidArgument("tabular_counts_from: sizes out of range (" +
                          std::to_string(prior.num_states) + " states, " +
                          std::to_string(prior.num_actions) + " actions, " +
                          std::to_string(prior.num_observations) + " observations)");
  }
  const int S = static_cast<int>(prior.num_states);
  const int A = static_cast<int>(prior.num_actions);
  const int O = static_cast<int>(prior.num_observations);
  TabularCounts counts(S, A, O);
  std::vector<double> trow(static_cast<std::size_t>(S));
  std::vector<double> orow(static_cast<std::size_t>(O));
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      prior.transitions.scatter(prior.transition_row(s, a), trow);
      counts.set_transition_row(s, a, trow);
    }
  }
  for (int a = 0; a < A; ++a) {
    for (int s = 0; s < S; ++s) {
      prior.observations.scatter(prior.observation_row(a, s), orow);
      counts.set_observation_row(a, s, orow);
    }
  }
  return counts;
}

// ---- POMCP on a known model ------------------------------------------------------------

/// POMCP on the true factored model, with a state particle belief (importance sampling with the
/// true observation likelihood).
class KnownModelAgent final : public Agent {
 public:
  /// InvalidArgument on a bad spec or bad options.
  KnownModelAgent(FactoredModelSpec spec, const AgentOptions& options);
  KnownModelAgent(const KnownModelAgent&) = delete;
  KnownModelAgent& operator=(const KnownModelAgent&) = delete;

  int act(bn::Rng& rng) override;
  void observe(int action, std::int64_t observation, double reward, bool terminal,
               bn::Rng& rng) override;
  void end_episode(bn::Rng& rng) override;
  /// The agent's statistics so far.
  [[nodiscard]] AgentStats stats() const override { return stats_; }

  /// Builds the belief now (otherwise the first call does it).
  void initialize(bn::Rng& rng);
  /// Whether the belief has been built.
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }
  /// The belief.
  [[nodiscard]] const FactoredStateFilter& belief() const noexcept { return belief_; }
  /// The true model the planner simulates.
  [[nodiscard]] const FactoredModel& model() const noexcept { return model_; }
  /// The result of the last search (empty before the first act).
  [[nodiscard]] const SearchResult& last_search() const noexcept { return last_; }

 private:
  AgentOptions options_;
  FactoredModel model_;
  FactoredStateFilter belief_;
  Pomcp<FactoredModel, DomainRollout> planner_;
  std::vector<int> observation_;
  SearchResult last_;
  AgentStats stats_;
  int step_ = 0;
  bool initialized_ = false;
};

/// A flat POMDP as a GenerativeModel. `Flat` is duck-typed like fbrl::domains::FlatPomdp:
/// State/Action/Observation = int, step(int&, int, Rng&) returning {observation, reward,
/// terminal}, num_actions(), num_states(), num_observations(), discount(), sample_start(rng),
/// sample_next_state(s, a, rng), observation_probability(a, s', o), reward(s, a, s', o),
/// terminal(s, a, s').
template <class Flat>
class FlatModel {
 public:
  /// A flat state index.
  using State = int;
  /// An action index.
  using Action = int;
  /// An observation index.
  using Observation = int;
  /// A generative model of `flat` (not null; InvalidArgument otherwise).
  explicit FlatModel(std::shared_ptr<const Flat> flat) : flat_(std::move(flat)) {
    if (!flat_) throw InvalidArgument("FlatModel: null model");
  }
  /// One simulated step from `s` (updated in place).
  StepResult<int> step(int& s, int a, bn::Rng& rng) const {
    const auto r = flat_->step(s, a, rng);
    return {static_cast<int>(r.observation), static_cast<double>(r.reward),
            static_cast<bool>(r.terminal)};
  }
  /// The number of actions.
  [[nodiscard]] int num_actions() const { return flat_->num_actions(); }
  /// The discount factor.
  [[nodiscard]] double discount() const { return flat_->discount(); }
  /// The flat model.
  [[nodiscard]] const Flat& flat() const noexcept { return *flat_; }

 private:
  std::shared_ptr<const Flat> flat_;
};

/// The bootstrap step of a flat state particle: s' ~ T(. | s, a), weight O(o | a, s')
/// [x 1{R(s, a, s', o) and terminal(s, a, s') match the percept}].
template <class Flat>
class FlatStatePropagator {
 public:
  /// A step of `flat`'s states; with `use_evidence` the reward and terminal flag are weighed too.
  FlatStatePropagator(const Flat& flat, bool use_evidence) noexcept
      : flat_(&flat), use_evidence_(use_evidence) {}
  /// One importance-sampling step of `s` with the real percept; returns the weight factor.
  double operator()(int& s, const int& action, const FlatPercept& percept, bn::Rng& rng) const {
    const int s_next = flat_->sample_next_state(s, action, rng);
    double w = flat_->observation_probability(action, s_next, percept.observation);
    if (w > 0.0 && use_evidence_) {
      const bool match = std::abs(flat_->reward(s, action, s_next, percept.observation) -
                                  percept.reward) <= 1e-9 &&
                         flat_->terminal(s, action, s_next) == percept.terminal;
      if (!match) w = 0.0;
    }
    s = s_next;
    return w;
  }

 private:
  const Flat* flat_;
  bool use_evidence_;
};

/// POMCP on a known flat POMDP (e.g. read from a .pomdp file) with a flat state particle belief.
template <class Flat>
class FlatKnownModelAgent final : public Agent {
 public:
  /// The belief: flat states updated by importance sampling.
  using Filter = inference::ParticleFilter<int, FlatStatePropagator<Flat>>;

  /// POMCP on `flat` (not null) with `options` (checked; InvalidArgument).
  FlatKnownModelAgent(std::shared_ptr<const Flat> flat, const AgentOptions& options)
      : options_(checked(options)),
        model_(std::move(flat)),
        belief_(FlatStatePropagator<Flat>(model_.flat(), options.condition_on_reward),
                options.filter),
        planner_(model_, options.planner, options.rollout) {}
  FlatKnownModelAgent(const FlatKnownModelAgent&) = delete;
  FlatKnownModelAgent& operator=(const FlatKnownModelAgent&) = delete;

  int act(bn::Rng& rng) override {
    initialize_if_needed(rng);
    last_ = planner_.search(belief_, rng, detail::search_depth(options_, step_));
    return last_.action;
  }
  void observe(int action, std::int64_t observation, double reward, bool terminal,
               bn::Rng& rng) override {
    initialize_if_needed(rng);
    detail::check_action("FlatKnownModelAgent", action, model_.num_actions());
    if (observation < 0 || observation >= model_.flat().num_observations()) {
      throw InvalidArgument("FlatKnownModelAgent: observation " + std::to_string(observation) +
                            " outside [0, " + std::to_string(model_.flat().num_observations()) +
                            ")");
    }
    const int o = static_cast<int>(observation);
    const auto r = belief_.update(action, FlatPercept{o, reward, terminal}, rng);
    if (!r.ok()) ++stats_.belief_failures;
    planner_.advance(action, o);
    ++step_;
  }
  void end_episode(bn::Rng& rng) override {
    initialize_if_needed(rng);
    for (int& s : belief_.mutable_particles()) s = model_.flat().sample_start(rng);
    belief_.set_uniform_weights();
    belief_.reset_log_likelihood();
    planner_.clear();
    step_ = 0;
  }
  /// The agent's statistics so far.
  [[nodiscard]] AgentStats stats() const override { return stats_; }

  /// Builds the belief now (otherwise the first call does it).
  void initialize(bn::Rng& rng) {
    belief_.initialize(
        options_.particles, [&](int& s, bn::Rng& r) { s = model_.flat().sample_start(r); }, rng);
    initialized_ = true;
    step_ = 0;
  }
  /// Whether the belief has been built.
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }
  /// The belief.
  [[nodiscard]] const Filter& belief() const noexcept { return belief_; }
  /// The result of the last search (empty before the first act).
  [[nodiscard]] const SearchResult& last_search() const noexcept { return last_; }

 private:
  static const AgentOptions& checked(const AgentOptions& options) {
    validate(options);
    return options;
  }
  void initialize_if_needed(bn::Rng& rng) {
    if (!initialized_) initialize(rng);
  }

  AgentOptions options_;
  FlatModel<Flat> model_;
  Filter belief_;
  Pomcp<FlatModel<Flat>, DomainRollout> planner_;
  SearchResult last_;
  AgentStats stats_;
  int step_ = 0;
  bool initialized_ = false;
};

// ---- Factories --------------------------------------------------------------------------
//
// `Domain` is duck-typed like fbrl::domains::FactoredDomain (see bayes_adaptive_spec and
// factored_model_spec); the agents copy what they need and do not refer to the domain later.

/// A FactoredBayesAgent on `domain`'s prior.
template <class Domain>
[[nodiscard]] std::unique_ptr<FactoredBayesAgent> make_factored_bayes_agent(
    const Domain& domain, StructureKnowledge knowledge, bool reinvigorate,
    const AgentOptions& options) {
  auto model = std::make_shared<const inference::BayesAdaptiveModel>(
      bayes_adaptive_spec(domain, knowledge, options.condition_on_reward));
  return std::make_unique<FactoredBayesAgent>(
      std::move(model), domain.reward, domain.terminal, domain.discount,
      knowledge == StructureKnowledge::true_structure ? inference::PriorGraphs::required
                                                      : inference::PriorGraphs::sample,
      reinvigorate, options);
}

/// "fba-pomcp": graphs from the structure prior, importance sampling, reinvigoration.
template <class Domain>
[[nodiscard]] std::unique_ptr<FactoredBayesAgent> make_fba_pomcp_agent(
    const Domain& domain, const AgentOptions& options) {
  return make_factored_bayes_agent(domain, StructureKnowledge::structure_prior, true, options);
}

/// "no-reinvigoration": the same without reinvigoration.
template <class Domain>
[[nodiscard]] std::unique_ptr<FactoredBayesAgent> make_no_reinvigoration_agent(
    const Domain& domain, const AgentOptions& options) {
  return make_factored_bayes_agent(domain, StructureKnowledge::structure_prior, false, options);
}

/// "knows-structure": FBA-POMCP whose structure prior is the true structure (the same prior
/// counts): importance sampling and reinvigoration of the counts and sequences (the graph cannot
/// move). The paper's agent.
template <class Domain>
[[nodiscard]] std::unique_ptr<FactoredBayesAgent> make_knows_structure_agent(
    const Domain& domain, const AgentOptions& options) {
  return make_factored_bayes_agent(domain, StructureKnowledge::true_structure, true, options);
}

/// "knows-structure-is": the same with importance sampling only (never reinvigorating).
template <class Domain>
[[nodiscard]] std::unique_ptr<FactoredBayesAgent> make_knows_structure_is_agent(
    const Domain& domain, const AgentOptions& options) {
  return make_factored_bayes_agent(domain, StructureKnowledge::true_structure, false, options);
}

/// "ba-pomcp": tabular counts over flat states from `prior` (e.g.
/// fbrl::domains::make_tabular_prior(domain)), importance sampling.
template <class Domain, class TabularPrior>
[[nodiscard]] std::unique_ptr<TabularBayesAgent<FactoredFlatRewardTerminal>> make_ba_pomcp_agent(
    const Domain& domain, const TabularPrior& prior, const AgentOptions& options) {
  if (prior.num_states != domain.state_space.size() || prior.num_actions != domain.num_actions ||
      prior.num_observations != domain.observation_space.size()) {
    throw InvalidArgument("make_ba_pomcp_agent: the tabular prior's sizes do not match the domain");
  }
  return std::make_unique<TabularBayesAgent<FactoredFlatRewardTerminal>>(
      tabular_counts_from(prior), std::vector<double>(prior.start.begin(), prior.start.end()),
      FactoredFlatRewardTerminal(domain.state_space, domain.reward, domain.terminal),
      domain.discount, options);
}

/// "pomcp": POMCP on the true model of `domain`.
template <class Domain>
[[nodiscard]] std::unique_ptr<KnownModelAgent> make_known_model_agent(const Domain& domain,
                                                                      const AgentOptions& options) {
  return std::make_unique<KnownModelAgent>(factored_model_spec(domain), options);
}

/// POMCP on a known flat POMDP (e.g. fbrl::domains::read_pomdp(...)).
template <class Flat>
[[nodiscard]] std::unique_ptr<FlatKnownModelAgent<Flat>> make_flat_known_model_agent(
    std::shared_ptr<const Flat> flat, const AgentOptions& options) {
  return std::make_unique<FlatKnownModelAgent<Flat>>(std::move(flat), options);
}

/// The known reward and terminal functions of a flat POMDP on its state indices, for BA-POMCP.
/// `Flat` is duck-typed like fbrl::domains::FlatPomdp: reward(s, a, s', o), terminal(s, a, s')
/// and reward_depends_on_observation(). BA-POMCP's model has rewards R(s, a, s'), so a model
/// whose reward depends on the observation is refused (InvalidArgument).
template <class Flat>
class FlatModelRewardTerminal {
 public:
  /// The known functions of `flat` (not null); InvalidArgument when its rewards depend on the
  /// observation.
  explicit FlatModelRewardTerminal(std::shared_ptr<const Flat> flat) : flat_(std::move(flat)) {
    if (!flat_) throw InvalidArgument("FlatModelRewardTerminal: no model");
    if (flat_->reward_depends_on_observation()) {
      throw InvalidArgument(
          "BA-POMCP needs rewards R(s, a, s') that do not depend on the observation; this "
          "model's rewards do");
    }
  }
  /// R(s, a, s') (the model's reward, which does not depend on the observation).
  [[nodiscard]] double reward(int s, int a, int s_next) const {
    return flat_->reward(s, a, s_next, 0);
  }
  /// Whether (s, a, s') ends the episode.
  [[nodiscard]] bool terminal(int s, int a, int s_next) const {
    return flat_->terminal(s, a, s_next);
  }

 private:
  std::shared_ptr<const Flat> flat_;
};

/// "ba-pomcp" on a flat POMDP: tabular counts from `prior` (e.g.
/// fbrl::domains::make_tabular_prior(mean_model, C)), whose start distribution is the initial
/// belief; the rewards, episode ends and discount are `flat`'s (known). InvalidArgument when the
/// sizes differ or the rewards depend on the observation.
template <class Flat, class TabularPrior>
[[nodiscard]] std::unique_ptr<TabularBayesAgent<FlatModelRewardTerminal<Flat>>>
make_flat_ba_pomcp_agent(std::shared_ptr<const Flat> flat, const TabularPrior& prior,
                         const AgentOptions& options) {
  if (!flat) throw InvalidArgument("make_flat_ba_pomcp_agent: no model");
  if (prior.num_states != flat->num_states() || prior.num_actions != flat->num_actions() ||
      prior.num_observations != flat->num_observations()) {
    throw InvalidArgument(
        "make_flat_ba_pomcp_agent: the prior has " + std::to_string(prior.num_states) +
        " states, " + std::to_string(prior.num_actions) + " actions and " +
        std::to_string(prior.num_observations) + " observations; the model " +
        std::to_string(flat->num_states()) + ", " + std::to_string(flat->num_actions()) + " and " +
        std::to_string(flat->num_observations()));
  }
  const double discount = flat->discount();
  return std::make_unique<TabularBayesAgent<FlatModelRewardTerminal<Flat>>>(
      tabular_counts_from(prior), std::vector<double>(prior.start.begin(), prior.start.end()),
      FlatModelRewardTerminal<Flat>(std::move(flat)), discount, options);
}

/// The names make_agent_by_name accepts: "fba-pomcp", "no-reinvigoration", "knows-structure",
/// "knows-structure-is", "ba-pomcp", "pomcp".
[[nodiscard]] std::span<const std::string_view> agent_names() noexcept;

/// The agent called `name` on `domain`. `make_tabular_prior(domain)` is called only for
/// "ba-pomcp" (pass e.g. `[](const auto& d) { return fbrl::domains::make_tabular_prior(d); }`;
/// planning does not link the domains module). InvalidArgument for an unknown name.
template <class Domain, class MakeTabularPrior>
[[nodiscard]] std::unique_ptr<Agent> make_agent_by_name(std::string_view name, const Domain& domain,
                                                        const AgentOptions& options,
                                                        MakeTabularPrior&& make_tabular_prior) {
  if (name == "fba-pomcp") return make_fba_pomcp_agent(domain, options);
  if (name == "no-reinvigoration") return make_no_reinvigoration_agent(domain, options);
  if (name == "knows-structure") return make_knows_structure_agent(domain, options);
  if (name == "knows-structure-is") return make_knows_structure_is_agent(domain, options);
  if (name == "ba-pomcp") {
    // Refuse before building the (possibly large) flat prior.
    check_tabular_counts_fit(domain.state_space.size(), domain.num_actions,
                             domain.observation_space.size());
    return make_ba_pomcp_agent(domain, make_tabular_prior(domain), options);
  }
  if (name == "pomcp") return make_known_model_agent(domain, options);
  throw InvalidArgument("unknown agent '" + std::string(name) +
                        "' (known: fba-pomcp, no-reinvigoration, knows-structure, "
                        "knows-structure-is, ba-pomcp, pomcp)");
}

}  // namespace fbrl::planning
