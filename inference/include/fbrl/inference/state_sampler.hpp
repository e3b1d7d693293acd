// Step 3 of the reinvigoration chain (the hidden state sequences given the graphs and CPTs)
// without the joint state: kernels on one episode's sequence x_0..x_T (T + 1 rows of n feature
// values) that leave p(x | o, G, theta [, evidence]) invariant and never index the product of
// the state features' domains.
//
// The model of an episode with steps (a_t, o_t), t = 1..T (dbn_hmm.hpp):
//
//     p(x, o) = prod_j start_j(x_0^j | pa) prod_t [ prod_{next-state j} P_{a_t, j}(x_t^j | pa)
//                                                    prod_{observation k} P_{a_t, k}(o_t^k | pa)
//                                                    ev(x_{t-1}, a_t, x_t, r_t, term_t) ]
//
// where a next-state node's parents are among x_{t-1} and x_t and an observation node's among
// x_t (and o_t).
//
// Blocked Gibbs (BlockedStateSampler; the factorial-HMM sampler of Ghahramani and Jordan). The
// state features are split into blocks B. For one block, given the trajectories x^{-B} of the
// others, the block's trajectory is a Markov chain over the joint values of B (K = the product
// of their cardinalities):
//
//     p(x^B_{0:T} | x^{-B}, o) ∝ phi_0(x^B_0) prod_t psi_t(x^B_{t-1}, x^B_t)
//
// phi_0 is the product of the start CPT entries whose family reads B; psi_t the product of the
// entries of step t whose family reads B (a next-state node of B, a next-state node with a parent
// in B at t - 1 or t, an observation node with a parent in B) and, with evidence, ev at step t.
// Every other factor is constant in x^B. FFBS over K values draws x^B_{0:T} from that conditional
// exactly, so each block update is a Gibbs step; a sweep over every block is a composition of
// Gibbs steps and leaves the posterior invariant. Cost of a block update: T (K^2 f_pair + K
// f_unary) CPT reads, f the factors involved (a family reading B at t - 1 is paired; the others
// depend on x^B_t only), plus K^2 evidence calls per step; a sweep over n one-feature blocks of
// d values is O(T n d^2 fan-in), linear in the number of features. Nothing is allocated in a sweep
// once the buffers have grown to the longest episode.
//
// Irreducibility. One-block-per-feature Gibbs is not irreducible when a CPT row is deterministic
// in several features (x_t^j a function of x_{t-1}^k, or an observation a function of two
// features): the block of one feature cannot change without breaking the constraint. The blocks
// therefore come from derive_state_blocks: the features of every family with a deterministic row
// (one nonzero cell) are merged by union-find. A block of every feature linked that way can
// move them together. Indicator evidence (a reward observed exactly) is such a link too: the
// features the reward function reads are merged (derive_state_blocks' `linked`).
// Conditional SMC with ancestor sampling (PgasStateSampler; particle Gibbs with ancestor
// sampling, Lindsten, Jordan and Schön, JMLR 2014) over the joint state, with the DBN's prior
// transition as the proposal. N particles per episode, one of them the current sequence x' (the
// reference): at t = 0 the others are start draws; at step t each non-reference particle picks an
// ancestor i with probability proportional to w_{t-1}^i and draws x_t from the action's
// next-state CPTs given it; the reference keeps x'_t and draws its ancestor with probability
// proportional to w_{t-1}^i p(x'_t | x_{t-1}^i) ev(x_{t-1}^i, a_t, x'_t); every particle is then
// weighted by w_t = prod_k P(o_t^k | x_t) ev(x_{t-1}, a_t, x_t). At the end one particle is drawn
// by w_T and its ancestry traced back. For any N >= 2 this is a Markov kernel that leaves
// p(x | o, theta) invariant (Lindsten et al., theorem 1; it is a partially collapsed Gibbs sampler
// on the extended space of all particles). The reference always has positive weight, so a
// feasible sequence never fails, and determinism is handled (the proposal is the prior). Cost
// of a sweep: O(T N (n + m) fan-in) CPT reads plus N evidence calls per step; memory N (T + 1)
// (n + 1) ints. Mixing degrades when the observations are sharp relative to the prior (few
// particles survive), which more particles cure.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"

namespace fbrl::inference {

/// Which kernel draws the state sequences of the reinvigoration chain.
enum class StateSamplerKind {
  flat,       ///< FFBS over the joint state (DbnHmm): exact, |S| x successors per action
  blocked,    ///< blocked Gibbs over the features (BlockedStateSampler)
  pgas,       ///< conditional SMC with ancestor sampling over the joint state
  automatic,  ///< flat while its kernels fit kFlatKernelBudget, else blocked, else pgas
};

/// "flat", "blocked", "pgas", "auto".
[[nodiscard]] const char* state_sampler_name(StateSamplerKind kind) noexcept;
/// The inverse of state_sampler_name; fbrl::InvalidArgument naming the option otherwise.
[[nodiscard]] StateSamplerKind parse_state_sampler(std::string_view text);

/// Joint values a block may have (the product of its features' cardinalities): a block update
/// costs K^2 CPT reads per step, so 64 keeps it within a few thousand.
inline constexpr std::int64_t kMaxBlockValues = 64;

/// Kernel nonzeros the flat sampler may hold before `auto` switches to blocked: 2^22, about 120
/// MB per chain at 28 bytes per nonzero (index and probability, with the transposed copy), so
/// four chains stay under half a GiB. SysAdmin's 4^n (1 + n/2) nonzeros fit up to n = 9.
inline constexpr double kFlatKernelBudget = 4194304.0;

/// Kernel nonzeros above which the flat sampler refuses a model (2^23, about 235 MB per chain):
/// SysAdmin's 4^n (1 + n/2) fit up to n = 10, as before; a larger model must use blocked, pgas
/// or auto.
inline constexpr double kFlatKernelLimit = 8388608.0;

/// Features linked by deterministic rows, as blocks (each sorted, blocks ordered by their first
/// feature; every feature in exactly one). `networks` are per-action 2-slice networks (inputs
/// 0..n-1 = x_{t-1}, outputs = x_t then observations) and `start` the start network (no inputs,
/// n outputs); a family with a row that has exactly one nonzero cell merges its child's feature
/// (for a next-state or start node) with the features of its state parents. Rows of total 0 read
/// as uniform and do not count. `linked` features are merged into one block as well: the
/// features an indicator evidence (a known reward or terminal function) reads, which it ties
/// together exactly as a deterministic row does.
[[nodiscard]] std::vector<std::vector<int>> derive_state_blocks(
    int num_state_features, const bn::Network& start, std::span<const bn::Network* const> networks,
    std::span<const int> linked = {});

/// The product of the cardinalities of `block` (saturates at INT64_MAX).
[[nodiscard]] std::int64_t block_values(std::span<const int> cardinalities,
                                        std::span<const int> block);

/// An upper bound on the flat sampler's kernel nonzeros: sum over actions of |S| times the
/// product over next-state nodes of the most values one row of the node gives positive
/// probability (a deterministic node counts 1; a learned row with positive prior counts, all). +inf
/// when |S| exceeds the flat index (2^31 - 1).
[[nodiscard]] double flat_kernel_nonzeros(std::span<const int> cardinalities,
                                          std::span<const bn::Network* const> networks);

/// The blocks of a Bayes-adaptive model: derive_state_blocks over its start network and, per
/// action, known_network (the prior network of the required graph: known CPTs, and the prior counts
/// of the learned ones: a learned row with one nonzero prior count stays deterministic under every
/// Dirichlet draw). With transition evidence every feature is linked (the evidence is a black
/// box: which features it reads is not known), which suits small models only.
[[nodiscard]] std::vector<std::vector<int>> model_state_blocks(const BayesAdaptiveModel& model);

/// The sampler a chain runs for `requested` on `model`: flat, blocked and pgas as asked (blocked
/// checks its blocks: InvalidArgument naming --mcmc-state-sampler and the block's size when one
/// is above kMaxBlockValues; flat refuses a model whose flat state index does not fit or whose
/// kernels would exceed kFlatKernelLimit nonzeros); automatic
/// is flat while flat_kernel_nonzeros of the prior networks stays within kFlatKernelBudget, else
/// blocked where every block fits kMaxBlockValues, else pgas.
[[nodiscard]] StateSamplerKind choose_state_sampler(const BayesAdaptiveModel& model,
                                                    StateSamplerKind requested);

/// Blocked Gibbs over state features (see the file comment). A workspace per chain: construct
/// with the blocks, set_networks() whenever a graph or CPT changed, then sweep() episodes. Keeps
/// pointers to the start network, the history and the networks, which must outlive it (the
/// history may grow). Not thread-safe.
class BlockedStateSampler {
 public:
  /// Throws fbrl::InvalidArgument when the blocks do not partition 0..n-1 or a block has more
  /// than max_block_values joint values (the message names --mcmc-state-sampler and the size).
  BlockedStateSampler(std::span<const int> state_cardinalities, const bn::Network& start,
                      const History& history, TransitionEvidenceFn evidence,
                      std::vector<std::vector<int>> blocks,
                      std::int64_t max_block_values = kMaxBlockValues);

  /// The per-action networks (read through expected CPTs) and the factors of each block under
  /// their graphs. O(actions x nodes x fan-in).
  void set_networks(std::span<const bn::Network> networks);

  /// One sweep over the blocks of `episode`: `values` (row-major (T + 1) x n, T the episode's
  /// length) is the current sequence and becomes the new one. With `random_order` the blocks are
  /// visited in an order drawn from rng, else in their order. Returns false, leaving `values`
  /// where the sweep stopped (still a valid sequence), when a block's conditional has no mass,
  /// which happens only when the current sequence itself has probability 0.
  bool sweep(int episode, std::span<int> values, bn::Rng& rng, bool random_order = false);
  /// log p(x, o [, evidence] | networks) of the episode's sequence `values` (-inf when zero).
  [[nodiscard]] double log_joint(int episode, std::span<const int> values) const;

  /// The blocks of state features, each redrawn jointly, in sweep order.
  [[nodiscard]] std::span<const std::vector<int>> blocks() const noexcept { return blocks_; }
  /// The number of state features n.
  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  /// CPT reads and evidence calls so far (a cost measure independent of the machine).
  [[nodiscard]] std::int64_t factor_evaluations() const noexcept { return evaluations_; }

 private:
  // The factors of one (block, action): node ids (outputs of the 2-slice network, 0..n+m-1) of
  // the families reading the block at t - 1 (paired) and those reading it at t only (unary).
  struct Factors {
    std::vector<int> paired;
    std::vector<int> unary;
  };
  bool update_block(int b, int episode, std::span<int> values, bn::Rng& rng);
  [[nodiscard]] double node_probability(const bn::Network& net, int output) const;

  int n_ = 0;
  int m_ = 0;
  std::vector<int> cards_;
  const bn::Network* start_ = nullptr;
  const History* history_ = nullptr;
  TransitionEvidenceFn evidence_;
  std::vector<std::vector<int>> blocks_;
  std::vector<std::int64_t> block_k_;         // per block: joint values K
  std::vector<std::vector<int>> block_vals_;  // per block: K x |B| feature values
  std::vector<int> block_of_;                 // per feature: its block
  std::span<const bn::Network> networks_;
  std::vector<std::vector<Factors>> factors_;    // [block][action]
  std::vector<std::vector<int>> start_factors_;  // per block: start outputs reading it

  // Scratch (grown, never shrunk).
  mutable std::vector<int> node_;  // [x_{t-1}, x_t, o_t]
  std::vector<double> alpha_;      // (T + 1) x K
  std::vector<double> psi_;        // T x K x K
  std::vector<double> phi_;        // K
  std::vector<double> weights_;    // K
  std::vector<int> order_;
  std::vector<int> stamp_;
  int stamp_value_ = 0;
  std::int64_t evaluations_ = 0;
};

/// Conditional SMC with ancestor sampling over the joint state (see the file comment). A
/// workspace per chain, used as BlockedStateSampler (same pointers kept, same calls).
class PgasStateSampler {
 public:
  /// `particles` >= 2 (fbrl::InvalidArgument naming --mcmc-pgas-particles otherwise).
  PgasStateSampler(std::span<const int> state_cardinalities, const bn::Network& start,
                   const History& history, TransitionEvidenceFn evidence, int particles);

  /// The per-action networks (kept by reference; set again after they change).
  void set_networks(std::span<const bn::Network> networks) noexcept { networks_ = networks; }
  /// One conditional SMC pass over `episode` with `values` ((T + 1) x n) as the reference; the
  /// drawn trajectory replaces it. Returns false (values unchanged) only when the reference has
  /// probability 0.
  bool sweep(int episode, std::span<int> values, bn::Rng& rng);
  /// Plain (unconditional) SMC over the steps after `from` of `episode`: rows 0..from of
  /// `values` are kept (from = 0: x_0 is drawn from the start network too), the rest is the
  /// trajectory of a particle drawn by its final weight. Returns log Z-hat, the logarithm of the
  /// unbiased estimate prod_t (1/N) sum_i w_t^i of p(o_{from+1..T} | x_from, networks) (of
  /// p(o_{1..T}) for from = 0); -inf, leaving the rows after `from` unspecified, when every
  /// particle died. The draw with that weight is properly weighted for the posterior of the
  /// rows after `from` (an SMC estimate times its selected particle has expectation
  /// p(o) E_posterior[h]): the chain's extend() and start use it.
  double extend(int episode, std::int64_t from, std::span<int> values, bn::Rng& rng);
  /// As BlockedStateSampler::log_joint.
  [[nodiscard]] double log_joint(int episode, std::span<const int> values) const;

  /// The particles N per episode (one of them the current sequence).
  [[nodiscard]] int num_particles() const noexcept { return particles_; }
  /// CPT reads and evidence calls so far (a cost measure independent of the machine).
  [[nodiscard]] std::int64_t factor_evaluations() const noexcept { return evaluations_; }

 private:
  int n_ = 0;
  int m_ = 0;
  int particles_ = 0;
  std::vector<int> cards_;
  const bn::Network* start_ = nullptr;
  const History* history_ = nullptr;
  TransitionEvidenceFn evidence_;
  std::span<const bn::Network> networks_;

  // Scratch (grown, never shrunk).
  mutable std::vector<int> node_;  // [x_{t-1}, x_t, o_t]
  std::vector<int> states_;        // (T + 1) x N x n
  std::vector<int> ancestors_;     // (T + 1) x N
  std::vector<double> weights_;    // N, the current step's
  std::vector<double> scratch_;    // N
  std::int64_t evaluations_ = 0;

  // One SMC pass over steps from+1..T; conditional (the reference kept, with ancestor sampling)
  // or not. Returns log Z-hat (-inf when the weights died).
  double pass(int episode, std::int64_t from, std::span<int> values, bn::Rng& rng,
              bool conditional);
};

}  // namespace fbrl::inference
