// MH-within-Gibbs reinvigoration of a factored Bayes-adaptive belief from the whole history.
//
// Importance sampling never changes a particle's graph and resampling keeps copying the few
// that explain the data best, so the belief collapses onto one structure (particle depletion).
// Reinvigoration replaces the particles by fresh samples of the exact posterior
//
//     p(G, s-sequences | h, b_0)   over every episode of the history h,
//
// drawn by a Markov chain on (G, theta, sequences). One iteration:
//
//   1. G | sequences. Metropolis-Hastings with the spec's structure proposal (one action, one
//      edge). With theta integrated out the target is p(G) prod_families BD(family), so a move
//      that changes one family (two for a reversal) is accepted with probability
//          min(1, BD(G') p(G') q(G | G') / (BD(G) p(G) q(G' | G))),
//      where BD(family) = prod_e G(a_e)/G(a_e + N_e) prod_v G(a_ev + N_ev)/G(a_ev) with prior
//      counts a from the spec's callback and N counted from the current sequences and the real
//      observations.
//   2. theta | G, sequences. Each learned CPT row ~ Dirichlet(prior(G) + N) (unlearned rows keep
//      their known CPT).
//   3. sequences | theta, G, history. FFBS per episode (DbnHmm over ForwardBackward): each
//      episode starts from the start distribution; the emission of step t is the probability of
//      the REAL observation o_t (and the evidence factor, when enabled).
// The blocked sampler (G, sequences) -> theta -> sequences is an exact Gibbs sampler with an MH
// step inside; its stationary distribution is the posterior. ParameterUpdate::expected_counts
// replaces the Dirichlet draw in step 2 by the expected CPTs (prior + N) / total, as the paper
// describes. That is an approximation: the sequences are then drawn under counts that include
// the sequences themselves, which over-weights self-consistent explanations (the chain's
// stationary distribution is not the posterior; tests/inference measures the bias).
//
// A particle made from a chain state is (the last state of the last episode, G, prior(G) +
// counts of the sampled sequences and real observations): the theta-collapsed hyper-state, the
// same object importance sampling maintains. When the last episode is empty (it has just
// begun), the state is a fresh draw from the start distribution.
//
// Chains: `chains` independent chains (in parallel with TBB when fbrl is built with it, serially
// otherwise; chain c uses the engine derive_seed(r, c), r one draw of the caller's engine, so the
// result does not depend on the thread count). Each runs `burn_in` iterations, then records a
// particle every `thinning` iterations until it has made its share of the particles. Chains
// start from a current particle's graph and counts (ChainStart::particles: theta is first drawn
// from the particle's counts, then the sequences by FFBS) or from the prior.
//
// Failure modes:
//   * Slow mixing: the graph moves one edge at a time and the sequences depend strongly on the
//     graph; few iterations leave the particles close to the chains' starting points. Use more
//     burn-in, more chains, or graph_moves_per_iteration > 1 (cheap: one family per move).
//   * A history of probability zero under a chain's starting point (every FFBS fails): the chain
//     tries other particles and then the prior; when nothing works the result has status
//     `impossible` and no particles (the caller keeps or resets its belief).
//   * A Dirichlet draw can underflow to an exact zero for tiny counts, making an FFBS impossible
//     in one iteration: that episode keeps its previous sequence (counted in ffbs_failures).
//   * Cost: one iteration is one FFBS sweep over the whole history, O(sum_t nnz(K_t) + |S|) plus
//     the counting, so it grows linearly with the history; transitions that reset the state
//     (Tiger's door openings) cost O(|S|), not O(|S|^2).
//
// Zero prior counts. A cell with prior count 0 is a structural zero: data there makes BD = 0
// (the graph is impossible), and the Dirichlet draw keeps it 0. A whole row of zero prior counts
// (an improper Dirichlet) is read in its a -> 0 limit, consistently with CountTable's "an empty
// row predicts uniformly": its marginal likelihood is 1 without data, 1/K when all its data share
// one value and 0 otherwise, and its Dirichlet draw is a uniformly chosen vertex (a deterministic
// row) when it has no data.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/statistics.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/metropolis_hastings.hpp"
#include "fbrl/inference/particle_filter.hpp"

namespace fbrl::inference {

// ---- Building blocks --------------------------------------------------------------------

/// One Dirichlet draw per row of `counts` into `out` (resized to the same shape when needed):
/// bn::dirichlet_variate for rows with a positive total (zero cells stay exactly 0), a
/// uniformly chosen vertex for an all-zero row (the a -> 0 limit).
void sample_dirichlet_rows(const bn::CountTable& counts, bn::Rng& rng, bn::CountTable& out);

// ---- One chain --------------------------------------------------------------------------

/// How step 2 of an iteration sets the CPTs.
enum class ParameterUpdate {
  dirichlet_draw,   ///< theta ~ Dirichlet(prior + N): the exact Gibbs step (default)
  expected_counts,  ///< theta = (prior + N) / total: the paper's variant, an approximation
};

/// Options of one MH-within-Gibbs chain.
struct GibbsOptions {
  ParameterUpdate parameters = ParameterUpdate::dirichlet_draw;
  /// Metropolis-Hastings graph proposals per iteration (each changes one family; >= 0).
  int graph_moves_per_iteration = 1;
};

/// An MH-within-Gibbs chain over (graphs, theta, sequences) given a history (see the file
/// comment). A workspace: construct once per (model, history), initialise, iterate, read the
/// state or turn it into a particle. Keeps pointers to the model and the history, which must
/// outlive it and stay unchanged. Not thread-safe; independent chains may run concurrently.
class BayesAdaptiveGibbs {
 public:
  BayesAdaptiveGibbs(const BayesAdaptiveModel& model, const History& history,
                     GibbsOptions options = {});

  /// Starts from `graphs` (one per action; admitted by the structure priors, InvalidArgument
  /// otherwise): theta ~ Dirichlet(prior(G)) (or its expectation), then the sequences by FFBS.
  /// Retries the theta draw a few times; returns false when no sequence fits the history.
  bool initialize(std::span<const bn::TwoSliceStructure> graphs, bn::Rng& rng);
  /// Starts from a particle: its graphs, theta drawn from its counts, then FFBS. Falls back to
  /// the expected CPTs of its counts and then to prior draws; false when nothing fits.
  bool initialize(const BayesAdaptiveParticle& particle, bn::Rng& rng);
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }

  /// One iteration: graph moves, CPT draw, FFBS (requires initialized()).
  void iterate(bn::Rng& rng);
  /// One iteration whose FFBS step draws `draws` (>= 1) sequence sets from the same forward
  /// passes, and a particle from each: they share the iteration's graphs and CPTs and differ in
  /// their sequences and so their counts. The last set stays the chain's state. Appends `draws`
  /// particles to `out`. With draws = 1 this is iterate() followed by make_particle().
  void iterate_and_draw(bn::Rng& rng, int draws, std::vector<BayesAdaptiveParticle>& out);

  // -- The chain's state -------------------------------------------------------------------

  [[nodiscard]] std::span<const bn::TwoSliceStructure> graphs() const noexcept { return graphs_; }
  /// Flat state indices s_0..s_T of episode e.
  [[nodiscard]] std::span<const int> states(int episode) const;
  /// Action a's counts prior(G) + N(current sequences and real observations).
  [[nodiscard]] const bn::Network& counts(int action) const { return counts_[action]; }
  /// Action a's CPTs used by the last FFBS.
  [[nodiscard]] const bn::Network& parameters(int action) const { return theta_[action]; }
  /// log p(history | theta, G) of the last FFBS sweep.
  [[nodiscard]] double log_likelihood() const noexcept { return log_likelihood_; }
  /// The flat current state (last state of the last episode), or -1 when the history's last
  /// episode is empty (or there is none): the state is then a start draw.
  [[nodiscard]] std::int32_t current_state() const;
  /// Graph-move statistics so far.
  [[nodiscard]] const MhStatistics& graph_statistics() const noexcept { return stats_; }
  /// Episodes whose FFBS failed and kept their previous sequence.
  [[nodiscard]] std::int64_t ffbs_failures() const noexcept { return ffbs_failures_; }
  [[nodiscard]] std::int64_t iterations() const noexcept { return iterations_; }
  [[nodiscard]] const DbnHmm& hmm() const noexcept { return hmm_; }

  /// The current state as a particle (see the file comment); rng draws the start state when the
  /// last episode is empty. Networks of actions without learned outputs are shared between the
  /// particles a chain makes.
  [[nodiscard]] BayesAdaptiveParticle make_particle(bn::Rng& rng);

  /// The log BD score of (action, output) under `parents` on the current sequences (for tests
  /// and diagnostics).
  [[nodiscard]] double family_score(int action, int output, std::span<const int> parents);

 private:
  struct GraphEdit {
    int action = 0;
    bn::EdgeEdit edit;
  };
  struct GraphMove;  // the MhMove over graphs_ (defined in the .cpp)
  friend struct GraphMove;

  const bn::CountTable& prior_table(int action, int output, std::span<const int> parents);
  void count_family(int action, int output, std::span<const int> parents,
                    std::vector<double>& hist) const;
  void add_row(bn::Network& network, int action, std::span<const int> row) const;
  // counts_ and theta_ of `action` for graphs_[action] (theta_ = the prior until redrawn); marks
  // the HMM's kernel / emissions of the action for rebuilding when they changed.
  void rebuild_networks(int action, bool transitions_changed = true,
                        bool observations_changed = true);
  void recount();  // rows_ and counts_ from the current sequences
  void draw_parameters(bn::Rng& rng, bool expected);
  void draw_parameters_from(const BayesAdaptiveParticle& particle, bn::Rng& rng, bool expected);
  // FFBS of every episode into seq_ (and, when extra_draws > 0, as many more sets into
  // extra_seq_ from the same forward passes). An episode whose FFBS fails keeps its sequence
  // (when keep_on_failure; else returns false).
  bool sample_sequences(bn::Rng& rng, bool keep_on_failure, int extra_draws = 0);
  void push_models();
  void update_graphs_and_parameters(bn::Rng& rng);  // steps 1 and 2 of an iteration
  bool start_from(std::span<const bn::TwoSliceStructure> graphs,
                  const BayesAdaptiveParticle* particle, bn::Rng& rng);

  const BayesAdaptiveModel* model_;
  const History* history_;
  GibbsOptions options_;
  DbnHmm hmm_;
  int n_ = 0;
  int m_ = 0;
  int num_actions_ = 0;
  bool initialized_ = false;

  std::vector<bn::TwoSliceStructure> graphs_;
  std::vector<bn::Network> counts_;
  std::vector<bn::Network> theta_;
  std::vector<char> kernel_dirty_;
  std::vector<char> emission_dirty_;
  std::unordered_map<bn::FamilyKey, bn::CountTable, bn::FamilyHash, bn::FamilyEqual> priors_;

  std::vector<std::int64_t> seq_begin_;  // per episode: offset into seq_
  std::vector<int> seq_;                 // flat states of every episode
  std::vector<int> seq_scratch_;
  std::vector<std::vector<int>> extra_seq_;  // further sequence sets of iterate_and_draw
  std::vector<std::span<int>> outputs_;      // one episode's FFBS outputs
  std::vector<std::vector<int>> rows_;       // per action: [s, s', o] of each step
  std::vector<double> hist_;
  std::vector<double> hist2_;
  std::vector<double> row_scratch_;
  std::vector<int> parents_scratch_;
  std::vector<SharedCounts> fixed_;  // per action without learned outputs

  double log_likelihood_ = 0.0;
  MhStatistics stats_;
  std::int64_t ffbs_failures_ = 0;
  std::int64_t iterations_ = 0;
};

// ---- Reinvigoration ---------------------------------------------------------------------

/// Where chains start.
enum class ChainStart {
  particles,       ///< a current particle's graphs and counts (chosen at random per chain)
  prior_sample,    ///< graphs drawn from the structure prior
  prior_required,  ///< the structure priors' required edges only
};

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
  /// 1 is the plain chain. More is cheaper per particle (the forward pass is most of an
  /// iteration's cost) but correlates the particles of one iteration: they share its graphs.
  int draws_per_iteration = 1;
  ChainStart start = ChainStart::particles;
  GibbsOptions gibbs;
  /// Run chains on TBB when fbrl is built with it (the result is the same either way).
  bool parallel = true;
};

enum class ReinvigorationStatus {
  ok,          ///< every chain ran
  partial,     ///< some chains found no starting point that fits the history
  impossible,  ///< no chain did: the history has probability zero wherever we looked
};

struct ReinvigorationResult {
  ReinvigorationStatus status = ReinvigorationStatus::ok;
  /// The new particles, chain by chain (empty when impossible).
  std::vector<BayesAdaptiveParticle> particles;
  /// Graph moves of all chains.
  MhStatistics graph_moves;
  std::int64_t iterations = 0;
  std::int64_t ffbs_failures = 0;
  /// Mean over the recorded states of log p(history | theta, G) (a mixing diagnostic).
  double mean_log_likelihood = 0.0;
};

/// Runs the chains of the file comment and returns new particles for the belief. `current`
/// (and its optional `weights`, used to pick starting particles) may be empty unless
/// options.start == ChainStart::particles and num_particles == 0. Throws fbrl::InvalidArgument
/// on bad options or a history that does not match the model.
[[nodiscard]] ReinvigorationResult reinvigorate(const BayesAdaptiveModel& model,
                                                const History& history,
                                                std::span<const BayesAdaptiveParticle> current,
                                                std::span<const double> weights,
                                                const ReinvigorationOptions& options, bn::Rng& rng);

// ---- The belief an agent keeps ----------------------------------------------------------

/// Options of BayesAdaptiveBelief.
struct BayesAdaptiveBeliefOptions {
  std::size_t num_particles = 100;
  /// Graphs of the prior particles.
  PriorGraphs prior_graphs = PriorGraphs::sample;
  ParticleFilterOptions filter{};
  /// Reinvigorate when the log-likelihood accumulated since the last reinvigoration (or reset)
  /// falls below `threshold` (an all-zero-weights update makes it -inf).
  bool reinvigorate = true;
  double threshold = -10.0;
  ReinvigorationOptions reinvigoration{};
};

/// What BayesAdaptiveBelief::update did.
struct BeliefUpdateResult {
  UpdateResult filter;
  bool reinvigorated = false;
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
/// When an update leaves the accumulated log-likelihood below the threshold, the particles are
/// replaced by reinvigorate() (chains started from the current particles); if that finds
/// nothing, the particles stay and the accumulated log-likelihood is reset (so it is not retried
/// every step). Not thread-safe.
class BayesAdaptiveBelief {
 public:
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

  [[nodiscard]] const BayesAdaptiveParticle& sample(bn::Rng& rng) const {
    return filter_.sample(rng);
  }
  [[nodiscard]] const BayesAdaptiveFilter& filter() const noexcept { return filter_; }
  [[nodiscard]] BayesAdaptiveFilter& filter() noexcept { return filter_; }
  [[nodiscard]] const History& history() const noexcept { return history_; }
  [[nodiscard]] const BayesAdaptiveModel& model() const noexcept { return *model_; }
  [[nodiscard]] const BayesAdaptiveBeliefOptions& options() const noexcept { return options_; }
  [[nodiscard]] std::size_t num_reinvigorations() const noexcept { return reinvigorations_; }

 private:
  std::shared_ptr<const BayesAdaptiveModel> model_;
  BayesAdaptiveBeliefOptions options_;
  BayesAdaptiveFilter filter_;
  History history_;
  std::size_t reinvigorations_ = 0;
};

}  // namespace fbrl::inference
