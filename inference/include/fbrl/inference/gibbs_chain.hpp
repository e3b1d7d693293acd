// The MH-within-Gibbs chain of Bayes-adaptive reinvigoration: a Markov chain on (graphs G,
// CPTs theta, hidden state sequences x of every episode) whose stationary distribution is the
// posterior p(G, theta, x | h, b_0) of the whole history h.
//
// One iteration:
//
//   1. G | x. Metropolis-Hastings with the spec's structure proposal (one action, one edge).
//      With theta integrated out the target is p(G) prod_families BD(family), so a move that
//      changes one family (two for a reversal) is accepted with probability
//          min(1, BD(G') p(G') q(G | G') / (BD(G) p(G) q(G' | G))),
//      where BD(family) = prod_e G(a_e)/G(a_e + N_e) prod_v G(a_ev + N_ev)/G(a_ev) with prior
//      counts a from the spec's callback and N counted from the current sequences and the real
//      observations.
//      Then GibbsOptions::symmetry_moves_per_iteration symmetry moves (symmetry.hpp): an
//      involution g of the state values (a value exchange of one feature, or a swap of two
//      equal-size features renamed in the graphs) applied to (G, x) at once, accepted with
//      min(1, pi(gG, gx) / pi(G, x)) on the same theta-collapsed target; docs/inference.md.
//   2. theta | G, x. Each learned CPT row ~ Dirichlet(prior(G) + N) (unlearned rows keep their
//      known CPT).
//   3. x_B | theta, G, h for a block B of episodes. FFBS per episode (DbnHmm over
//      ForwardBackward): each episode starts from the start distribution; the emission of step
//      t is the probability of the REAL observation o_t (and the evidence factor, when enabled).
//      B is every episode (GibbsOptions::episodes_per_iteration = 0, the systematic sweep) or the
//      last episode plus episodes_per_iteration - 1 >= 1 others drawn uniformly without
//      replacement (random scan: every episode is redrawn with positive probability, so the
//      chain stays irreducible).
//
// Why it is exact. Given theta and G the episodes are independent HMMs, so FFBS of any block B
// draws x_B from its full conditional p(x_B | x_rest, theta, G, h) = p(x_B | theta, G, h_B).
// Step 1 with step 2 is a blocked update of (G, theta) given x: MH on the theta-collapsed
// target p(G | x) followed by an exact draw of theta | G, x. Each step leaves the posterior
// invariant, hence so does their composition; the choice of B does not look at the chain's
// state, so the random scan is a mixture of invariant kernels and is invariant too. (The
// current episode is always in B because the particle's state, its last state, matters most.)
//
// Cost. The data counts N are kept per learned family of the current graphs, as exact integer
// counts, and updated incrementally: redrawing episode e subtracts its old rows [s, s', o] and
// adds the new ones, so step 3 costs O(|B| episodes) and not O(history). A graph proposal
// counts only the proposed family (one pass over the rows of that action); the current
// family's score reads the maintained counts. Steps 1-2 and the kernel build of the actions
// whose theta changed are independent of the history's length.
//
// Only the rows the block can read. The block is chosen before step 2, and step 2 draws a
// learned transition row only when a support pass over the block's episodes reads it: from the
// start distribution's support, each step keeps the successors (under this iteration's theta)
// of the states reached so far where the step's emission is positive. The kernel of action a
// then holds only the rows of the states reached before a step of a. The states the pass skips
// have forward probability exactly 0, so the block's FFBS draws what it would draw with full
// kernels; the rows nobody reads are independent Dirichlet draws that nothing depends on, and
// leaving them undrawn changes nothing about the chain's law. extend(), whose episodes may reach
// states the last block did not, runs the same pass over them: the rows it reads that the last
// iteration left undrawn are drawn then, from the counts of the current sequences (before the
// grown episode is taken out): that is theta's full conditional given the chain's state, so the
// composite is still a Gibbs step. In a domain whose known features pin the state down (Collision
// Avoidance's position: 7 of 343 states per step), an iteration on a one-episode history draws
// 26 rows where a full draw takes 7 to 343 per action (336 for three actions on average under
// the structure prior). When the pass would expand more than half of the states it gives up
// and the iteration draws and builds everything.
//
// A growing history (persistent chains). extend() reads the steps and episodes appended to the
// history since the chain last saw it, and draws the sequences of the episodes they belong to
// by FFBS under the chain's current (G, theta); then iterations continue under the posterior of
// the longer history. The extended state is not a draw of the new posterior (it ignores what
// the new observations say about G and theta); the iterations that follow correct that, as any
// MCMC run forgets its starting point. docs/inference.md discusses the approximation.
//
// ParameterUpdate::expected_counts replaces the Dirichlet draw in step 2 by the expected CPTs
// (prior + N) / total, as the paper describes. That is an approximation: the sequences are then
// drawn under counts that include the sequences themselves, which over-weights self-consistent
// explanations (the chain's stationary distribution is not the posterior; tests/inference
// measures the bias).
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
#include <optional>
#include <span>
#include <unordered_map>
#include <variant>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/statistics.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/metropolis_hastings.hpp"
#include "fbrl/inference/network_hmm.hpp"
#include "fbrl/inference/state_sampler.hpp"
#include "fbrl/inference/symmetry.hpp"

namespace fbrl::inference {

/// One Dirichlet draw per row of `counts` into `out` (resized to the same shape when needed):
/// bn::dirichlet_variate for rows with a positive total (zero cells stay exactly 0), a
/// uniformly chosen vertex for an all-zero row (the a -> 0 limit).
void sample_dirichlet_rows(const bn::CountTable& counts, bn::Rng& rng, bn::CountTable& out);
/// Row `config` of sample_dirichlet_rows only (`out` has the shape of `counts`).
void sample_dirichlet_row(const bn::CountTable& counts, int config, bn::Rng& rng,
                          bn::CountTable& out);

/// How step 2 of an iteration sets the CPTs.
enum class ParameterUpdate {
  dirichlet_draw,   ///< theta ~ Dirichlet(prior + N): the exact Gibbs step (default)
  expected_counts,  ///< theta = (prior + N) / total: the paper's variant, an approximation
};

/// Which reinvigoration sampler runs (ReinvigorationOptions::gibbs.variant).
enum class McmcVariant {
  exact,     ///< the MH-within-Gibbs chains of this file (default)
  original,  ///< the published implementation's bookkeeping, an ablation (iterate_original)
};

/// Options of one MH-within-Gibbs chain.
struct GibbsOptions {
  /// The parameter step: a Dirichlet draw of the CPTs (exact) or their expectation (the paper's).
  ParameterUpdate parameters = ParameterUpdate::dirichlet_draw;
  /// Metropolis-Hastings graph proposals per iteration (each changes one family; >= 0).
  int graph_moves_per_iteration = 1;
  /// Episodes whose sequences one iteration redraws: 0 redraws every episode (the systematic
  /// sweep, whose cost grows with the history); k >= 2 redraws the last episode and k - 1 others
  /// chosen uniformly at random (all of them when there are at most k; default 8). 1 is refused:
  /// the last episode alone would never redraw the others, and the chain would not be ergodic.
  int episodes_per_iteration = 8;
  /// Symmetry moves per iteration (>= 0; symmetry.hpp): each relabels the whole state history
  /// (and the graphs) by one of the model's symmetries, chosen uniformly, and is accepted by the
  /// ratio of the theta-collapsed posterior. 0 turns them off; a model without symmetries makes
  /// none whatever the value.
  int symmetry_moves_per_iteration = 1;
  /// The exact sampler, or the published one's bookkeeping (an ablation).
  McmcVariant variant = McmcVariant::exact;
  /// Step 3's kernel (state_sampler.hpp): flat FFBS over the joint state (default), blocked
  /// Gibbs over the features, or automatic (choose_state_sampler). The original variant always
  /// runs flat.
  StateSamplerKind state_sampler = StateSamplerKind::flat;
  /// Particles of the pgas sampler per episode (>= 2; one is the current sequence).
  int pgas_particles = 16;
};

/// Throws fbrl::InvalidArgument naming the first bad option.
void check_options(const GibbsOptions& options);

/// An MH-within-Gibbs chain over (graphs, theta, sequences) given a history (see the file
/// comment). A workspace: construct once per (model, history), initialise, iterate, read the
/// state or turn it into a particle; after the history grew, extend() and go on. Keeps pointers
/// to the model and the history, which must outlive it; the history may only grow. Not
/// thread-safe; independent chains may run concurrently.
class BayesAdaptiveGibbs {
 public:
  /// A chain of `model` over `history` (both must outlive it); call initialize() before iterating.
  BayesAdaptiveGibbs(const BayesAdaptiveModel& model, const History& history,
                     GibbsOptions options = {});

  /// Starts from `graphs` (one per action; admitted by the structure priors, InvalidArgument
  /// otherwise): theta ~ Dirichlet(prior(G)) (or its expectation), then the sequences by FFBS.
  /// Retries the theta draw a few times; returns false when no sequence fits the history.
  bool initialize(std::span<const bn::TwoSliceStructure> graphs, bn::Rng& rng);
  /// Starts from a particle: its graphs, theta drawn from its counts, then FFBS. Falls back to
  /// the expected CPTs of its counts and then to prior draws; false when nothing fits.
  bool initialize(const BayesAdaptiveParticle& particle, bn::Rng& rng);
  /// Whether the chain has a state (a successful initialize() and no failed extend() since).
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }

  /// Takes in the steps and episodes the history gained since the chain last saw it: their
  /// episodes' sequences are drawn by FFBS under the current graphs and CPTs (see the file
  /// comment), O(new steps + the last episode). Returns false, leaving the chain uninitialised,
  /// when the history shrank or a new observation is impossible under the current CPTs: start
  /// the chain again then. Requires initialized().
  bool extend(bn::Rng& rng);
  /// log p(new observations | G, theta, the history seen before) of the last extend(), under
  /// the CPTs it drew the new sequences with (0 when it took in nothing): the importance weight
  /// that turns the extended state into a draw of the longer history's posterior (up to a
  /// constant), which Reinvigorator uses to resample its chains.
  [[nodiscard]] double extension_log_weight() const noexcept { return extension_log_weight_; }
  /// Whether the history gained steps or episodes that extend() has not taken in yet.
  [[nodiscard]] bool behind_history() const noexcept;

  /// One iteration: graph moves, CPT draw, FFBS of a block of episodes (requires initialized()
  /// and a chain that is not behind its history).
  void iterate(bn::Rng& rng);
  /// One iteration whose FFBS step draws `draws` (>= 1) sequence sets of the block from the
  /// same forward passes, and a particle from each: they share the iteration's graphs and CPTs
  /// and differ in their sequences of the block and so their counts. The first set stays the
  /// chain's state. Appends `draws` particles to `out`. With draws = 1 this is iterate()
  /// followed by make_particle().
  void iterate_and_draw(bn::Rng& rng, int draws, std::vector<BayesAdaptiveParticle>& out);

  // -- The chain's state -------------------------------------------------------------------

  /// The history the chain targets.
  [[nodiscard]] const History& history() const noexcept { return *history_; }
  /// The current graphs, one per action.
  [[nodiscard]] std::span<const bn::TwoSliceStructure> graphs() const noexcept { return graphs_; }
  /// Flat state indices s_0..s_T of episode e. Under a factored sampler they are encoded on
  /// demand into a buffer the next call reuses, and InvalidArgument is thrown when the state
  /// space exceeds the flat index (2^31 - 1 states): use state_values() then.
  [[nodiscard]] std::span<const int> states(int episode) const;
  /// The feature values of episode e's states, row-major (T + 1) x n (a buffer the next call
  /// reuses under the flat sampler).
  [[nodiscard]] std::span<const int> state_values(int episode) const;
  /// Action a's counts prior(G) + N(current sequences and real observations).
  [[nodiscard]] const bn::Network& counts(int action);
  /// Action a's CPTs used by the last FFBS. After iterate(), a learned transition row that no
  /// state of the block's episodes could read holds an older draw (see the file comment).
  [[nodiscard]] const bn::Network& parameters(int action) const { return theta_[action]; }
  /// Sum over episodes of log p(episode | theta, G), each term from the episode's last FFBS
  /// (under the CPTs of that iteration).
  [[nodiscard]] double log_likelihood() const noexcept { return log_likelihood_; }
  /// The flat current state (last state of the last episode), or -1 when the history's last
  /// episode is empty (or there is none): the state is then a start draw. Under a factored
  /// sampler, InvalidArgument when the state space exceeds the flat index.
  [[nodiscard]] std::int32_t current_state() const;
  /// The current state's feature values (empty when current_state() would be -1).
  [[nodiscard]] std::span<const int> current_values() const;
  /// Graph-move statistics so far.
  [[nodiscard]] const MhStatistics& graph_statistics() const noexcept { return stats_; }
  /// Symmetry-move statistics so far.
  [[nodiscard]] const MhStatistics& symmetry_statistics() const noexcept { return sym_stats_; }
  /// The symmetries the chain proposes (find_symmetries of the model, with the history's
  /// (reward, terminal) pairs as evidence probes; empty when the moves are off).
  [[nodiscard]] std::span<const StateSymmetry> symmetries() const noexcept { return symmetries_; }

  /// One symmetry move now (nothing when the chain has no symmetries): for tests and callers
  /// that schedule moves themselves. Returns the outcome (invalid when there is none to
  /// propose).
  MhOutcome symmetry_move(bn::Rng& rng);

  /// One iteration of the published sampler's bookkeeping (McmcVariant::original, an ablation;
  /// docs/inference.md says what is biased about it): the CPTs are the expected CPTs of the
  /// chain's counts under its current graphs and current sequences; one graph move is proposed
  /// on the current sequences; when it is accepted a particle (the new graphs, prior + counts
  /// of the current sequences, their last state) is appended to `out`; then every episode's
  /// sequence is redrawn by FFBS under those CPTs, i.e. under the graphs from before the move.
  /// Returns whether a particle was appended. Symmetry moves are not made.
  bool iterate_original(bn::Rng& rng, std::vector<BayesAdaptiveParticle>& out);
  /// Episodes whose FFBS failed and kept their previous sequence.
  [[nodiscard]] std::int64_t ffbs_failures() const noexcept { return ffbs_failures_; }
  /// Iterations run so far.
  [[nodiscard]] std::int64_t iterations() const noexcept { return iterations_; }
  /// Episode sequences drawn by FFBS so far (a cost measure).
  [[nodiscard]] std::int64_t episodes_drawn() const noexcept { return episodes_drawn_; }
  /// Rows of learned next-state CPTs drawn (or set to their expectation) so far: a cost measure
  /// that shows the iterations drawing only the rows their block can read.
  [[nodiscard]] std::int64_t transition_rows_drawn() const noexcept {
    return transition_rows_drawn_;
  }
  /// The flat sampler's HMM (InvalidArgument under a factored sampler, which has none).
  [[nodiscard]] const DbnHmm& hmm() const;
  /// The state sampler step 3 runs (flat, blocked or pgas; never automatic).
  [[nodiscard]] StateSamplerKind state_sampler() const noexcept { return sampler_; }

  /// The current state as a particle; rng draws the start state when the last episode is
  /// empty. Networks of actions without learned outputs are shared between the particles a
  /// chain makes.
  [[nodiscard]] BayesAdaptiveParticle make_particle(bn::Rng& rng);

  /// The log BD score of (action, output) under `parents` on the current sequences (for tests
  /// and diagnostics; counts the family from the rows).
  [[nodiscard]] double family_score(int action, int output, std::span<const int> parents);

 private:
  struct GraphEdit {
    int action = 0;
    bn::EdgeEdit edit;
  };
  struct GraphMove;  // the MhMove over graphs_ (defined in the .cpp)
  friend struct GraphMove;

  [[nodiscard]] int node_cardinality(int node) const;
  const bn::CountTable& prior_table(int action, int output, std::span<const int> parents);
  void count_family(int action, int output, std::span<const int> parents,
                    std::vector<double>& hist) const;
  // Adds `amount` (+1 or -1) of step row `row` ([s, s', o]) to action a's data counts.
  void count_row(int action, const int* row, double amount);
  // Episode e's sequence becomes `states`: its rows and data counts follow (counted episodes
  // only; see counted_).
  void set_episode(int episode, std::span<const int> states);
  void uncount_episode(int episode);
  void count_episode(int episode);
  // Layout of the sequences and rows for the history's current episodes and steps.
  void grow_layout();
  // counts_ and theta_ of `action` for graphs_[action] (theta_ = the prior until redrawn; data
  // counts keep their values when the family's shape is unchanged); marks the HMM's kernel /
  // emissions of the action for rebuilding when they changed.
  void rebuild_networks(int action, bool transitions_changed = true,
                        bool observations_changed = true);
  // No episode counted: every data count 0.
  void clear_counts();
  // counts_[a] = prior(G) + N, materialised when stale.
  void materialise_counts(int action);
  void draw_parameters(bn::Rng& rng, bool expected);
  // Step 2 for the block only, with the kernels pushed (see the file comment's Cost).
  void draw_parameters_for_block(bn::Rng& rng);
  // Step 2 for the state sampler: draw_parameters_for_block (flat), or every learned row and
  // the blocked sampler's networks (blocked).
  void draw_block_parameters(bn::Rng& rng);
  // The emissions of every used action, then the kernels marked dirty for the block: restricted
  // to the support pass's states (drawing the rows it reads that this generation has not drawn)
  // or, when it gives up, complete and in full. The last part of draw_parameters_for_block, and
  // extend()'s.
  void set_block_models(bn::Rng& rng);
  // The support pass of set_block_models; false when it gave up (too many states).
  bool mark_block_support(bn::Rng& rng);
  // theta_[a]'s table of output j, with its row `config` drawn first when this generation has
  // not drawn it.
  const bn::CountTable& transition_table(int action, int output, int config, bn::Rng& rng);
  // theta_[a]'s table of learned output j becomes `source` (expected) or a draw from it.
  void set_parameters(int action, int output, const bn::CountTable& source, bn::Rng& rng,
                      bool expected);
  // Draws the learned transition rows of `action` this generation has not drawn.
  void complete_parameters(int action, bn::Rng& rng);
  // Whether action a's transition ignores the state under graphs_[a] (DbnHmm then splits the
  // episode instead of building a kernel).
  [[nodiscard]] bool state_independent(int action) const;
  void draw_parameters_from(const BayesAdaptiveParticle& particle, bn::Rng& rng, bool expected);
  void push_models();
  // FFBS of the episodes in `block` (extra_draws more sets into extra_seq_, block by block).
  // An episode whose FFBS fails keeps its sequence when keep_on_failure; else returns false.
  bool sample_block(std::span<const int> block, bn::Rng& rng, bool keep_on_failure,
                    int extra_draws = 0);
  // sample_block by flat FFBS (the start and extend() use it whatever the sampler).
  bool sample_block_flat(std::span<const int> block, bn::Rng& rng, bool keep_on_failure,
                         int extra_draws);
  // sample_block by one sweep of the factored sampler per episode (and one more per extra
  // draw, from the last).
  bool sample_block_factored(std::span<const int> block, bn::Rng& rng, bool keep_on_failure,
                             int extra_draws);
  void choose_block(bn::Rng& rng);
  // Episode e's stored sequence (stride_ values per state).
  [[nodiscard]] std::span<int> episode_storage(int episode);
  // The feature values of state t of a stored sequence.
  [[nodiscard]] std::span<const int> values_at(const int* seq, std::int64_t t) const {
    if (hmm_) return hmm_->decode(seq[t]);
    return {seq + static_cast<std::size_t>(t) * stride_, stride_};
  }
  // Factored chains: episode e's states from step `from` on drawn by SMC (the rows before kept,
  // from = 0: all of it) and counted; returns log Z-hat (-inf: no particle survived).
  double smc_episode(int episode, std::int64_t from, bn::Rng& rng);
  // f(the factored sampler) (requires sampler_ to be blocked or pgas).
  template <class F>
  decltype(auto) with_factored(F&& f) {
    if (auto* b = std::get_if<BlockedStateSampler>(&factored_)) return f(*b);
    return f(std::get<PgasStateSampler>(factored_));
  }
  void update_graphs(bn::Rng& rng);  // step 1 of an iteration (graph and symmetry moves)
  bool start_from(std::span<const bn::TwoSliceStructure> graphs,
                  const BayesAdaptiveParticle* particle, bn::Rng& rng);
  void mark_all_dirty();
  // Relabels the sequences, rows and graphs by `sym` with the data counts in sym_data_.
  void apply_symmetry(const StateSymmetry& sym);

  const BayesAdaptiveModel* model_;
  const History* history_;
  GibbsOptions options_;
  // The joint-state HMM: the flat sampler's only (a factored sampler never forms the joint
  // state; its sequences are stored feature by feature, stride_ = n values per state).
  std::optional<DbnHmm> hmm_;
  StateSamplerKind sampler_ = StateSamplerKind::flat;
  std::size_t stride_ = 1;
  // The initial sequences and the extensions of a factored chain (plain SMC).
  std::optional<PgasStateSampler> smc_;
  mutable std::vector<int> flat_scratch_;
  // The factored sampler when sampler_ is blocked or pgas. A copy of the chain copies it: its
  // networks are set from theta_ before every use.
  std::variant<std::monostate, BlockedStateSampler, PgasStateSampler> factored_;
  std::vector<int> values_;  // an episode's sequence, feature by feature
  int n_ = 0;
  int m_ = 0;
  int width_ = 0;  // 2n + m: a step's row [s, s', o]
  int num_actions_ = 0;
  bool initialized_ = false;

  std::vector<bn::TwoSliceStructure> graphs_;
  std::vector<bn::Network> counts_;  // prior + N, materialised on demand
  std::vector<char> counts_stale_;
  std::vector<bn::Network> theta_;
  std::vector<char> kernel_dirty_;
  std::vector<char> emission_dirty_;
  // Lazily drawn transition rows (draw_parameters_for_block). generation_ counts the theta
  // draws; drawn_[a][slot][config] is the generation that last drew the row; theta_complete_[a]
  // says every learned row of action a belongs to the current draw; restricted_[a] that a's
  // kernel holds only the rows of active_[a] (per state: the block can be there before a step
  // of action a).
  std::uint32_t generation_ = 0;
  std::vector<std::vector<std::vector<std::uint32_t>>> drawn_;
  std::vector<char> theta_complete_;
  std::vector<char> restricted_;
  std::vector<std::vector<char>> active_;
  NetworkHmmBuilder support_;
  std::vector<std::uint32_t> expanded_;  // per (action, state): the pass that listed its successors
  std::uint32_t pass_ = 0;               // support passes so far (a pass per block)
  std::vector<std::int64_t> succ_range_;  // per (action, state): [begin, end) in succ_
  std::vector<std::int32_t> succ_;        // the successors and their kernel probabilities
  std::vector<double> succ_prob_;
  std::vector<std::uint32_t> seen_;  // per state: the support pass's step stamp
  std::uint32_t seen_stamp_ = 0;
  std::vector<std::int32_t> frontier_;
  std::vector<std::int32_t> next_frontier_;
  std::unordered_map<bn::FamilyKey, bn::CountTable, bn::FamilyHash, bn::FamilyEqual> priors_;

  // Per action, per learned output (in learned_outputs order): exact data counts N
  // [config][value] under the current parents.
  std::vector<std::vector<std::vector<double>>> data_;
  std::vector<std::vector<int>> learned_slot_;  // per action, per output: index into data_[a]

  // Sequences: episode e's states s_0..s_T at seq_[seq_begin_[e] ...].
  std::vector<std::int64_t> seq_begin_;
  std::vector<int> seq_;
  std::vector<char> counted_;       // per episode: its rows are in data_
  std::vector<double> episode_ll_;  // per episode: log-likelihood of its last FFBS
  std::int64_t synced_steps_ = 0;
  int synced_episodes_ = 0;
  // Rows: per action, one [s, s', o] row per step of that action (learned actions only);
  // row_slot_[g] = the row of global step g in rows_[action(g)], -1 for unlearned actions.
  std::vector<std::vector<int>> rows_;
  std::vector<std::int64_t> row_slot_;

  // Scratch.
  std::vector<int> block_;
  std::vector<int> others_;  // 0..E-2, partially shuffled by choose_block
  std::vector<int> seq_scratch_;
  std::vector<std::vector<int>> extra_seq_;  // per extra draw: the block's sequences, in order
  std::vector<int> saved_seq_;               // the chain's own draw of the block
  std::vector<std::span<int>> outputs_;
  std::vector<double> hist_;
  std::vector<double> hist2_;
  std::vector<int> parents_scratch_;
  std::vector<SharedCounts> fixed_;  // per action without learned outputs
  // Per action: the interned layout of graphs_[a] (null until make_particle needs it; reset by
  // rebuild_networks).
  std::vector<std::shared_ptr<const ActionGraph>> layouts_;

  // Symmetry moves.
  std::vector<StateSymmetry> symmetries_;
  std::vector<bn::TwoSliceStructure> sym_graphs_;           // per action: the proposed graphs
  std::vector<std::vector<std::vector<double>>> sym_data_;  // the proposed data counts
  FamilyImage image_;
  std::vector<int> state_scratch_;
  std::vector<int> state_image_;
  MhStatistics sym_stats_;

  double log_likelihood_ = 0.0;
  double extension_log_weight_ = 0.0;
  MhStatistics stats_;
  std::int64_t ffbs_failures_ = 0;
  std::int64_t iterations_ = 0;
  std::int64_t episodes_drawn_ = 0;
  std::int64_t transition_rows_drawn_ = 0;
};

}  // namespace fbrl::inference
