// Bayes-adaptive reinvigoration: replacing a depleted particle belief by fresh samples of the
// posterior of the whole history.
//
// Importance sampling never changes a particle's graph and resampling keeps copying the few
// that explain the data best, so the belief collapses onto one structure (particle depletion).
// Reinvigoration replaces the particles by samples of the exact posterior
//
//     p(G, s-sequences | h, b_0)   over every episode of the history h,
//
// drawn by MH-within-Gibbs chains (BayesAdaptiveGibbs, gibbs_chain.hpp, which states the
// iteration and why it is exact).
//
// A particle made from a chain state is (the last state of the last episode, G, prior(G) +
// counts of the sampled sequences and real observations): the theta-collapsed hyper-state, the
// same object importance sampling maintains. When the last episode is empty (it has just
// begun), the state is a fresh draw from the start distribution.
//
// Chains: `chains` independent chains (in parallel with TBB when fbrl is built with it, serially
// otherwise; chain c uses the engine derive_seed(r, c), r one draw of the caller's engine, so the
// result does not depend on the thread count). Each records a particle every `thinning`
// iterations until it has made its share of the particles.
//   * Cold start: the chain starts from a current particle's graph and counts
//     (ChainStart::particles: theta is first drawn from the particle's counts, then the
//     sequences by FFBS) or from the prior, and runs `burn_in` iterations before recording.
//   * Warm start (Reinvigorator with `persistent`, the belief's default): a chain kept from the
//     previous reinvigoration is extended with the steps since (BayesAdaptiveGibbs::extend),
//     the extended chains are resampled by the likelihood of the new observations when those
//     weights are uneven (`resample_chains`), and each runs `warm_burn_in` iterations before
//     recording. With random-scan blocks
//     (GibbsOptions::episodes_per_iteration) nothing in a warm reinvigoration grows with the
//     history except one pass over an action's rows per graph proposal.
//
// Failure modes:
//   * Slow mixing: the graph moves one edge at a time and the sequences depend strongly on the
//     graph; few iterations leave the particles close to the chains' starting points. Use more
//     burn-in, more chains, or graph_moves_per_iteration > 1 (cheap: one family per move).
//   * A history of probability zero under a chain's starting point (every FFBS fails): the chain
//     tries other particles and then the prior; when nothing works the result has status
//     `impossible` and no particles (the caller keeps or resets its belief). A kept chain whose
//     extension is impossible under its CPTs starts cold.
//   * A Dirichlet draw can underflow to an exact zero for tiny counts, making an FFBS impossible
//     in one iteration: that episode keeps its previous sequence (counted in ffbs_failures).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/gibbs_chain.hpp"
#include "fbrl/inference/mcmc_diagnostics.hpp"
#include "fbrl/inference/metropolis_hastings.hpp"
#include "fbrl/inference/particle_filter.hpp"

namespace fbrl::inference {

// ---- Reinvigoration ---------------------------------------------------------------------

/// Where chains start.
enum class ChainStart {
  particles,       ///< a current particle's graphs and counts (chosen at random per chain)
  prior_sample,    ///< graphs drawn from the structure prior
  prior_required,  ///< the structure priors' required edges only
};

/// When BayesAdaptiveBelief reinvigorates (ReinvigorationOptions::trigger).
enum class ReinvigorationTrigger {
  /// The paper's rule: when the log-likelihood of the observations since the last
  /// reinvigoration falls below the belief's threshold.
  log_likelihood,
  /// The same with the threshold times the number of observation features m. Each noisy signal
  /// costs about its entropy per step even under the true model (0.33 nats for a signal right
  /// with 0.9), so the fixed threshold fires about every 10 / (0.33 m) steps, at every step from
  /// m = 30 on; scaled, it fires after about the same number of steps whatever m.
  log_likelihood_per_feature,
  /// When resampling has left fewer than lineage_fraction * N distinct ancestors among the
  /// particles of the last reinvigoration (ParticleFilter::distinct_lineages): the belief over
  /// graphs and counts has collapsed onto a few particles, which importance sampling cannot undo.
  /// It measures the degeneracy itself, not the surprise of the observations.
  lineages,
};

/// "log-likelihood", "log-likelihood-per-feature" or "lineages" (the names of `--trigger`) as a
/// ReinvigorationTrigger; fbrl::InvalidArgument naming the option otherwise.
[[nodiscard]] ReinvigorationTrigger parse_reinvigoration_trigger(std::string_view text);

/// Options of reinvigorate(). Defaults: one chain per 25 particles is a reasonable trade-off;
/// the figures in docs/inference.md were measured with the defaults.
struct ReinvigorationOptions {
  /// Independent chains (>= 1; at most the number of particles).
  int chains = 4;
  /// Iterations discarded before the first particle of a chain (>= 0).
  int burn_in = 10;
  /// Iterations between two particles of a chain (>= 1).
  int thinning = 1;
  /// Particles to make; 0 = as many as the current belief holds.
  std::size_t num_particles = 0;
  /// Particles per recorded iteration (>= 1): each recorded iteration's FFBS draws this many
  /// sequence sets from one forward pass per episode (BayesAdaptiveGibbs::iterate_and_draw).
  /// 1 is the plain chain. More is cheaper per particle (the graph move, the CPT draw and the
  /// kernel build are most of an iteration's cost) but correlates the particles of one
  /// iteration: they share its graphs and every sequence outside its block. Default 4.
  int draws_per_iteration = 4;
  /// Where cold chains start (see ChainStart).
  ChainStart start = ChainStart::particles;
  /// The options of each chain.
  GibbsOptions gibbs;
  /// Keep the chains between reinvigorations and extend them with the new steps (warm start);
  /// false starts every reinvigoration cold. Only a Reinvigorator (and so the belief) keeps
  /// chains; reinvigorate() always starts cold.
  bool persistent = true;
  /// Iterations discarded after extending a kept chain, before its first particle (>= 0).
  int warm_burn_in = 0;
  /// After extending the kept chains, resample them by their extension weights
  /// (BayesAdaptiveGibbs::extension_log_weight) when the weights' effective sample size is
  /// below half the chains: resample-move, so that a chain the new observations speak against
  /// (e.g. stuck without an edge the data need) is replaced by a copy of one they favour.
  bool resample_chains = true;
  /// Run chains on TBB when fbrl is built with it (the result is the same either way).
  bool parallel = true;
  /// Record each chain's trace at its recorded iterations (log-likelihood, and the parent set of
  /// every learned node with candidate parents) and fill ReinvigorationResult::diagnostics. Costs
  /// a few numbers per recorded iteration and a pass over the new particles; changes no draw.
  bool diagnostics = true;
  /// The trigger of BayesAdaptiveBelief (read there; kept here so that it travels with the
  /// other reinvigoration options). See ReinvigorationTrigger.
  ReinvigorationTrigger trigger = ReinvigorationTrigger::log_likelihood;
  /// ReinvigorationTrigger::lineages: reinvigorate when fewer than this fraction of the particles
  /// (at least 1) descend from distinct particles of the last reinvigoration. In (0, 1].
  double lineage_fraction = 0.1;
};

enum class ReinvigorationStatus {
  ok,          ///< every chain ran
  partial,     ///< some chains found no starting point that fits the history
  impossible,  ///< no chain did: the history has probability zero wherever we looked
};

/// The new particles of a reinvigoration, and what its chains did.
struct ReinvigorationResult {
  /// Whether every chain, some or none found a start that fits the history.
  ReinvigorationStatus status = ReinvigorationStatus::ok;
  /// The new particles, chain by chain (empty when impossible).
  std::vector<BayesAdaptiveParticle> particles;
  /// Graph moves of all chains.
  MhStatistics graph_moves;
  /// Symmetry (relabelling) moves of all chains (zero when the chains propose none).
  MhStatistics symmetry_moves;
  /// Iterations of all chains (burn-in included).
  std::int64_t iterations = 0;
  /// Episode sequences drawn by FFBS (the cost: an iteration draws its block of episodes).
  std::int64_t episodes_drawn = 0;
  /// Episodes whose FFBS failed and kept their previous sequence.
  std::int64_t ffbs_failures = 0;
  /// Chains continued from a kept state (the others started cold).
  int warm_chains = 0;
  /// Kept chains replaced by a copy of another by resampling.
  int resampled_chains = 0;
  /// McmcVariant::original only: particles made from the chain's last state because it
  /// accepted too few graph moves within its iteration cap (original_sampler.hpp).
  std::int64_t padded_particles = 0;
  /// Mean over the recorded states of log p(history | theta, G) (a mixing diagnostic).
  double mean_log_likelihood = 0.0;
  /// R-hat, ESS and parent-set shares (when ReinvigorationOptions::diagnostics; empty otherwise).
  ReinvigorationDiagnostics diagnostics;
};

/// The number of particles a reinvigoration of `current` (with its optional `weights`) makes
/// under `options`; throws fbrl::InvalidArgument when the weights do not match the particles or
/// nothing is requested. Shared by every sampler.
[[nodiscard]] std::size_t requested_particles(std::span<const BayesAdaptiveParticle> current,
                                              std::span<const double> weights,
                                              const ReinvigorationOptions& options);

/// Runs the chains of the file comment and returns new particles for the belief. `current`
/// (and its optional `weights`, used to pick starting particles) may be empty unless
/// options.start == ChainStart::particles and num_particles == 0. Throws fbrl::InvalidArgument
/// on bad options or a history that does not match the model.
[[nodiscard]] ReinvigorationResult reinvigorate(const BayesAdaptiveModel& model,
                                                const History& history,
                                                std::span<const BayesAdaptiveParticle> current,
                                                std::span<const double> weights,
                                                const ReinvigorationOptions& options, bn::Rng& rng);

/// Reinvigoration that keeps its chains (ReinvigorationOptions::persistent): each run()
/// extends the chains of the previous run with the history's new steps and continues them,
/// starting a chain cold only when it has none, when its extension failed, or when the model or
/// the history object changed. Copies and moves start cold (they keep the options only). Not
/// thread-safe.
class Reinvigorator {
 public:
  /// Throws fbrl::InvalidArgument on bad options.
  explicit Reinvigorator(ReinvigorationOptions options = {});
  /// A copy with the same options and no kept chains.
  Reinvigorator(const Reinvigorator& other) : Reinvigorator(other.options_) {}
  /// A reinvigorator with `other`'s options and no kept chains.
  Reinvigorator(Reinvigorator&& other) noexcept : options_(other.options_) {}
  /// Takes `other`'s options and forgets the kept chains.
  Reinvigorator& operator=(const Reinvigorator& other) {
    if (this != &other) {
      options_ = other.options_;
      clear();
    }
    return *this;
  }
  /// Takes `other`'s options and forgets the kept chains.
  Reinvigorator& operator=(Reinvigorator&& other) noexcept {
    options_ = other.options_;
    clear();
    return *this;
  }
  ~Reinvigorator();

  /// New particles for a belief of `history` (see reinvigorate()). The history must be the one
  /// of the previous run grown by appending, or the chains start cold.
  ReinvigorationResult run(const BayesAdaptiveModel& model, const History& history,
                           std::span<const BayesAdaptiveParticle> current,
                           std::span<const double> weights, bn::Rng& rng);
  /// Forgets the kept chains (the next run starts cold).
  void clear() noexcept;
  /// The options.
  [[nodiscard]] const ReinvigorationOptions& options() const noexcept { return options_; }
  /// Chains kept for the next run.
  [[nodiscard]] int num_kept_chains() const noexcept;

 private:
  // A learned node whose parents can change: its candidate parents (at most 64, so that a
  // parent set is a bit mask over them).
  struct TrackedNode {
    int action = 0;
    int output = 0;
    std::vector<int> candidates;
  };
  // One chain's trace at its recorded iterations: the log-likelihood, and per tracked node the
  // mask of its parent set (iteration-major). Buffers are kept between runs.
  struct Trace {
    std::vector<double> log_likelihood;
    std::vector<std::uint64_t> parent_sets;
    void clear() noexcept {
      log_likelihood.clear();
      parent_sets.clear();
    }
  };
  void track_nodes(const BayesAdaptiveModel& model);
  void record(const BayesAdaptiveGibbs& chain, Trace& trace) const;
  void fill_diagnostics(const BayesAdaptiveModel& model, const History& history,
                        std::span<const char> chain_ok, ReinvigorationResult& result);

  ReinvigorationOptions options_;
  const BayesAdaptiveModel* model_ = nullptr;
  const History* history_ = nullptr;
  std::vector<std::unique_ptr<BayesAdaptiveGibbs>> chains_;
  std::vector<TrackedNode> tracked_;
  std::vector<Trace> traces_;
  std::vector<double> scratch_;
};

// ---- The belief an agent keeps ----------------------------------------------------------

/// Options of BayesAdaptiveBelief.
struct BayesAdaptiveBeliefOptions {
  /// The number of particles.
  std::size_t num_particles = 100;
  /// Graphs of the prior particles.
  PriorGraphs prior_graphs = PriorGraphs::sample;
  /// The filter's resampling options.
  ParticleFilterOptions filter{};
  /// Reinvigorate when the trigger (reinvigoration.trigger) fires; an all-zero-weights update
  /// fires every trigger.
  bool reinvigorate = true;
  /// The log-likelihood below which the belief is reinvigorated (< 0; the likelihood triggers).
  double threshold = -10.0;
  /// The reinvigoration's options.
  ReinvigorationOptions reinvigoration{};
};

/// What BayesAdaptiveBelief::update did.
struct BeliefUpdateResult {
  /// What the importance-sampling update did.
  UpdateResult filter;
  /// Whether the particles were replaced by a reinvigoration.
  bool reinvigorated = false;
  /// Whether the trigger fired (a reinvigoration ran, whatever it found; its record is
  /// BayesAdaptiveBelief::last_reinvigoration()).
  bool triggered = false;
  /// The reinvigoration's status, when one ran.
  ReinvigorationStatus reinvigoration = ReinvigorationStatus::ok;
};

/// The belief of an FBA-POMCP agent: an importance-sampling filter of Bayes-adaptive particles,
/// the real history, and the likelihood-triggered reinvigoration.
///
///     auto model = std::make_shared<const BayesAdaptiveModel>(spec);
///     BayesAdaptiveBelief belief(model, {.num_particles = 1000});
///     belief.reset(rng);                      // prior particles, empty history
///     for (each episode) {
///       belief.begin_episode(rng);            // states from the start distribution
///       while (!done) {
///         const auto& root = belief.sample(rng);       // e.g. POMCP root sampling
///         ... act, perceive (o, r, terminal) ...
///         belief.update(action, Percept{o, r, terminal}, rng);
///       }
///     }
///
/// When an update fires the trigger (options.reinvigoration.trigger: by default the accumulated
/// log-likelihood below the threshold), the particles are replaced by its Reinvigorator's run
/// (chains kept from the previous reinvigoration when options.reinvigoration.persistent, else
/// started from the current particles); if that finds nothing, the particles stay and the
/// trigger is reset (the accumulated log-likelihood and the lineages, so it is not retried every
/// step). Not thread-safe.
class BayesAdaptiveBelief {
 public:
  /// A belief of `model` (not null): call reset() before the first update.
  BayesAdaptiveBelief(std::shared_ptr<const BayesAdaptiveModel> model,
                      BayesAdaptiveBeliefOptions options = {});

  /// Prior particles (options.prior_graphs) and an empty history.
  void reset(bn::Rng& rng);
  /// Opens a new episode: every particle's state is redrawn from the start distribution.
  void begin_episode(bn::Rng& rng);
  /// Records the step in the history, runs the importance-sampling update, and reinvigorates
  /// when triggered.
  BeliefUpdateResult update(int action, const Percept& percept, bn::Rng& rng);
  /// Reinvigorates now, replacing the particles when it found any (they are moved into the
  /// filter, so the returned result's `particles` is empty; its status and statistics remain).
  ReinvigorationResult reinvigorate_now(bn::Rng& rng);

  /// A particle drawn by weight (POMCP root sampling).
  [[nodiscard]] const BayesAdaptiveParticle& sample(bn::Rng& rng) const {
    return filter_.sample(rng);
  }
  /// The particle filter.
  [[nodiscard]] const BayesAdaptiveFilter& filter() const noexcept { return filter_; }
  /// The particle filter, writable.
  [[nodiscard]] BayesAdaptiveFilter& filter() noexcept { return filter_; }
  /// The real history so far.
  [[nodiscard]] const History& history() const noexcept { return history_; }
  /// The model.
  [[nodiscard]] const BayesAdaptiveModel& model() const noexcept { return *model_; }
  /// The options.
  [[nodiscard]] const BayesAdaptiveBeliefOptions& options() const noexcept { return options_; }
  /// Reinvigorations so far.
  [[nodiscard]] std::size_t num_reinvigorations() const noexcept { return reinvigorations_; }
  /// The result of the last reinvigoration run (found or not), without its particles: status,
  /// move statistics and diagnostics. Default-constructed before the first.
  [[nodiscard]] const ReinvigorationResult& last_reinvigoration() const noexcept {
    return last_reinvigoration_;
  }

 private:
  [[nodiscard]] bool trigger_fired(const UpdateResult& update) const;

  std::shared_ptr<const BayesAdaptiveModel> model_;
  BayesAdaptiveBeliefOptions options_;
  BayesAdaptiveFilter filter_;
  History history_;
  Reinvigorator reinvigorator_;
  std::size_t reinvigorations_ = 0;
  ReinvigorationResult last_reinvigoration_;
};

}  // namespace fbrl::inference
