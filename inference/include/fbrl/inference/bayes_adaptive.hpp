// Factored Bayes-adaptive beliefs: the model spec, the particle (state, graph, Dirichlet counts)
// and the importance-sampling step of the paper's belief update.
//
// The hyper-state of a factored Bayes-adaptive POMDP is (s, G, chi): a state of the factored
// state space, a graph per action (a 2-slice network structure) and Dirichlet counts per CPT
// row of each graph. Its dynamics, for action a:
//
//     s', o ~ D_chi(s, a, ., .) = prod over output nodes x of E[theta^{x | pa(x)}] = chi / total
//     chi'  = chi + one count per learned output node for (s, a, s', o)
//     G'    = G
//
// Everything is in fbrl::bn terms; nothing here knows about a particular domain:
//   * BayesAdaptiveSpec: the state and observation spaces, the number of actions, the start
//     distribution (a bn::Network without inputs), per action a bn::StructurePrior and the
//     structure proposal, a prior-counts callback for any (action, output, parent set), which
//     outputs are learned, and optional transition evidence (a known reward / terminal function
//     of (s, a, s'), default off).
//   * BayesAdaptiveParticle: the state values plus, per action, the graph and the counts of
//     that action's LEARNED outputs (unlearned outputs have known CPTs that live once in the
//     model). Per action the particle holds one SharedCounts handle: an immutable, interned
//     ActionGraph (the structure and the layout of its learned tables) and one contiguous block
//     of counts. Copies share the block; it is cloned (one memcpy into a pooled buffer) only
//     when a shared block is about to be incremented. So copying a particle (resampling) costs
//     a few reference-count updates, and an update allocates nothing in steady state. A
//     bn::Network view of a particle's action model is materialised on demand
//     (BayesAdaptiveModel::network).
//   * BayesAdaptiveModel: the validated spec plus the operations: prior particles, start-state
//     resets, and propagate(), the importance-sampling proposal of the paper's Algorithm
//     "Importance Sampling" with the original implementation's defect fixed:
//
//       1. s' ~ the particle's expected model, next-state nodes only (in topological order);
//       2. weight = P(real o | s', counts BEFORE the update) [x ev(s, a, s', r, term)];
//       3. counts += (s, a, s', real o) on every learned output of action a
//          (the original incremented with a simulated observation, so observation counts never
//          learned from data);
//       4. s <- s'.
//     Because the weight uses the counts before the update and the counts then absorb the real
//     observation, the product of the weights along a history is the Dirichlet-multinomial
//     marginal likelihood of that history given the particle's sequence: the filter targets the
//     exact posterior over (s, G, chi). A zero weight leaves the counts untouched (the particle
//     is dead; no clone is made for it).
//   * BayesAdaptivePropagator: the callable fbrl::inference::ParticleFilter needs; and
//     BayesAdaptiveFilter, the filter type.
//
// Node layout (shared with fbrl::domains and NetworkHmmBuilder). With n state features and m
// observation features every per-action network has inputs 0..n-1 (s), outputs 0..n-1 (s', node
// ids n..2n-1) and outputs n..n+m-1 (o, node ids 2n..2n+m-1). A particle keeps the full node
// assignment [s, s', o] (2n + m values) so a step needs no scratch. Next-state outputs may not
// have observation parents; observation outputs may not have input parents (the spec's
// structure priors must forbid those edges).
//
// "Learned" outputs. An output that is not learned has a known CPT: its prior counts' expected
// CPT, fixed for ever. Its counts are never incremented, its parents never change (the structure
// prior may not have candidate edges into it) and reinvigoration does not resample it. This is
// how a domain says "everything but o | listen is known" without paying for it.
//
// Thread safety: a BayesAdaptiveModel is immutable after construction apart from its internal,
// locked graph cache, and may be used from many threads (its callbacks must then be
// thread-safe). Particles sharing counts may be propagated concurrently (the reference counts
// are atomic and the pool is locked), so ParticleFilterOptions::parallel_block works.
#pragma once

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/particle_filter.hpp"

namespace fbrl::inference {

// ---- The spec ---------------------------------------------------------------------------

/// The Metropolis-Hastings structure proposal over all actions' graphs: pick an action uniformly
/// among those whose structure prior has candidate edges, then (with probability
/// reverse_probability) reverse one of its reversible output -> output edges, otherwise toggle
/// one of its candidate edges uniformly (bn::propose_toggle / bn::propose_reverse). The action
/// choice does not depend on the graph, so the proposal ratio is bn's.
struct StructureProposalSpec {
  /// The probability of a reverse move (the rest are toggles), in [0, 1].
  double reverse_probability = 0.0;
};

/// A factored Bayes-adaptive model, in bn terms (see the file comment for the node layout).
struct BayesAdaptiveSpec {
  /// n state features (n >= 1).
  bn::FactoredSpace state_space;
  /// m observation features (m >= 0).
  bn::FactoredSpace observation_space;
  /// The number of actions (>= 1): one network and one structure prior each.
  int num_actions = 0;
  /// The start distribution: no inputs, one output per state feature (same cardinalities), read
  /// through expected CPTs. Known: episodes start from it, it is never learned.
  bn::Network start;
  /// Per action, the prior over its graph (num_inputs = n, num_outputs = n + m). Edges from
  /// observation nodes into next-state outputs and from inputs into observation outputs must be
  /// forbidden (probability 0).
  std::vector<bn::StructurePrior> structure_prior;
  /// The structure proposal of the chains.
  StructureProposalSpec proposal;
  /// Prior Dirichlet counts of (action, output, sorted parent node ids): fills `out`, which
  /// arrives sized num_parent_configs x cardinality and zeroed. Any parent set the structure
  /// prior admits may be asked for. Must be thread-safe (reinvigoration chains run in parallel).
  bn::IndexedPriorCountsFn prior_counts;
  /// learned[action][output]: whether the CPT is learned (see the file comment). Empty means
  /// every output of every action is learned.
  std::vector<std::vector<bool>> learned;
  /// Optional transition evidence (e.g. reward_terminal_evidence(reward, terminal)); empty =
  /// off, the paper's setting. When set, the filter's weight and the reinvigoration's sequences
  /// are conditioned on each step's observed reward and terminal flag.
  TransitionEvidenceFn evidence;
};

class BayesAdaptiveModel;
class CountsPool;

// ---- An action's graph ------------------------------------------------------------------

/// The graph of one action's network and the layout of its learned tables in a counts block.
/// Immutable; made (and interned, so particles with the same graph share one) by
/// BayesAdaptiveModel::action_graph.
///
/// Block layout: for each learned output, in ascending output order, its counts
/// [config][value] (num_configs x cardinality doubles) followed by its row totals (num_configs
/// doubles). Configurations are bn's mixed radix (first parent most significant).
class ActionGraph {
 public:
  /// Where one learned output's counts sit in a counts block.
  struct LearnedOutput {
    /// The output index.
    int output = 0;
    /// The number of values of the output.
    int cardinality = 0;
    /// The number of configurations of its parents (rows).
    int num_configs = 0;
    std::int64_t counts = 0;  ///< offset of the counts in the block
    std::int64_t totals = 0;  ///< offset of the row totals in the block
    int parents_begin = 0;    ///< [parents_begin, parents_end) in parents()/strides()
    /// End of its parents in parents()/strides() (see parents_begin).
    int parents_end = 0;
  };

  /// The action whose graph this is.
  [[nodiscard]] int action() const noexcept { return action_; }
  /// The graph.
  [[nodiscard]] const bn::TwoSliceStructure& structure() const noexcept { return structure_; }
  /// The learned outputs, ascending.
  [[nodiscard]] std::span<const LearnedOutput> learned() const noexcept { return learned_; }
  /// Position of `output` in learned(), or -1 when it is not learned.
  [[nodiscard]] int learned_index(int output) const { return learned_index_[output]; }
  /// Size of a counts block, in doubles.
  [[nodiscard]] std::size_t block_size() const noexcept { return prior_block_.size(); }
  /// The block of prior counts of this graph.
  [[nodiscard]] std::span<const double> prior_block() const noexcept { return prior_block_; }
  /// The parent configuration of a learned output in a full node assignment.
  [[nodiscard]] int config(const LearnedOutput& l, std::span<const int> values) const noexcept {
    int c = 0;
    for (int i = l.parents_begin; i < l.parents_end; ++i) c += values[parents_[i]] * strides_[i];
    return c;
  }
  /// Row `config` of learned output `l` in a block (cardinality counts).
  [[nodiscard]] static std::span<const double> row(std::span<const double> block,
                                                   const LearnedOutput& l, int config) noexcept {
    return block.subspan(
        static_cast<std::size_t>(l.counts + static_cast<std::int64_t>(config) * l.cardinality),
        static_cast<std::size_t>(l.cardinality));
  }
  /// The row total of `config` of learned output `l` in a block.
  [[nodiscard]] static double total(std::span<const double> block, const LearnedOutput& l,
                                    int config) noexcept {
    return block[static_cast<std::size_t>(l.totals + config)];
  }

 private:
  friend class BayesAdaptiveModel;
  ActionGraph() = default;

  int action_ = 0;
  bn::TwoSliceStructure structure_;
  std::vector<LearnedOutput> learned_;
  std::vector<int> learned_index_;
  std::vector<int> parents_;
  std::vector<int> strides_;
  std::vector<double> prior_block_;
};

// ---- Shared, copy-on-write counts -------------------------------------------------------

namespace detail {
struct CountsNode {
  std::atomic<std::uint32_t> refs{0};
  CountsPool* pool = nullptr;  // while in use; null for nodes outside a pool
  std::shared_ptr<const ActionGraph> graph;
  std::vector<double> data;
};
}  // namespace detail

/// Recycles counts buffers so that a clone copy-assigns into a previously used one instead of
/// allocating. Buffers come in size classes (a power of two of doubles, at least 8): a block of
/// b values gets a buffer of the smallest class that holds it, so blocks of one size sit close
/// together in memory and a warm pool hands out every class without allocating. Nodes return to
/// their class when their last SharedCounts goes away; the pool lives as long as any node it handed
/// out: the shared_ptr create() returns owns it together with the nodes in use (a count kept under
/// the pool's mutex, so handing out and returning a node touches no reference count but the node's
/// own). Thread-safe (a mutex around the free list).
class CountsPool {
 public:
  /// A new, empty pool (see the class comment for its lifetime).
  [[nodiscard]] static std::shared_ptr<CountsPool> create() {
    return std::shared_ptr<CountsPool>(new CountsPool(), [](CountsPool* p) { p->orphan(); });
  }
  CountsPool(const CountsPool&) = delete;
  CountsPool& operator=(const CountsPool&) = delete;

  /// Nodes waiting for reuse (all classes).
  [[nodiscard]] std::size_t num_free() const;
  /// Nodes this pool ever created (in use or free).
  [[nodiscard]] std::size_t num_created() const;
  /// The buffer capacity handed out for a block of `block_size` values.
  [[nodiscard]] static std::size_t class_capacity(std::size_t block_size) noexcept;

 private:
  friend class SharedCounts;
  CountsPool() = default;
  ~CountsPool();
  // A node with refs = 1 whose buffer holds class_capacity(block_size) values.
  detail::CountsNode* acquire(std::size_t block_size);
  // Takes a node back; deletes the pool when it was the last node out of an orphaned pool.
  void release(detail::CountsNode* node) noexcept;
  // The last shared_ptr went away: deletes the pool now, or when its last node comes back.
  void orphan() noexcept;

  mutable std::mutex mutex_;
  std::vector<std::vector<detail::CountsNode*>> free_;  // per size class; owned
  std::size_t in_use_ = 0;                              // nodes handed out and not yet returned
  bool orphaned_ = false;
  std::size_t created_ = 0;
};

/// A reference-counted handle to (ActionGraph, counts block) with copy-on-write: copies share
/// the block; mutate() clones it (into a pooled node) when it is shared. Copying is noexcept and
/// allocation-free (an atomic increment).
class SharedCounts {
 public:
  SharedCounts() noexcept = default;
  /// A node of `pool` (a plain heap node when pool is null) holding `graph` and `counts`
  /// (graph->block_size() values; InvalidArgument otherwise).
  SharedCounts(std::shared_ptr<const ActionGraph> graph, std::span<const double> counts,
               const std::shared_ptr<CountsPool>& pool);
  /// Shares `other`'s block.
  SharedCounts(const SharedCounts& other) noexcept : node_(other.node_) {
    if (node_) node_->refs.fetch_add(1, std::memory_order_relaxed);
  }
  /// Takes over `other`'s block; `other` becomes empty.
  SharedCounts(SharedCounts&& other) noexcept : node_(std::exchange(other.node_, nullptr)) {}
  /// Shares `other`'s block, releasing this handle's.
  SharedCounts& operator=(const SharedCounts& other) noexcept {
    if (node_ != other.node_) {
      SharedCounts copy(other);
      std::swap(node_, copy.node_);
    }
    return *this;
  }
  /// Takes over `other`'s block, releasing this handle's; `other` becomes empty.
  SharedCounts& operator=(SharedCounts&& other) noexcept {
    if (this != &other) {
      reset();
      node_ = std::exchange(other.node_, nullptr);
    }
    return *this;
  }
  ~SharedCounts() { reset(); }

  /// Whether the handle holds a block.
  [[nodiscard]] explicit operator bool() const noexcept { return node_ != nullptr; }
  /// The graph (the handle must not be empty).
  [[nodiscard]] const ActionGraph& graph() const noexcept { return *node_->graph; }
  /// The graph, shared (the handle must not be empty).
  [[nodiscard]] const std::shared_ptr<const ActionGraph>& graph_ptr() const noexcept {
    return node_->graph;
  }
  /// The counts block.
  [[nodiscard]] std::span<const double> counts() const noexcept { return node_->data; }
  /// The counts for writing: cloned first when another handle shares them.
  [[nodiscard]] std::span<double> mutate() {
    if (node_->refs.load(std::memory_order_acquire) != 1) clone();
    return node_->data;
  }
  /// The counts for writing WITHOUT cloning: every handle sharing them sees the change. For
  /// strictly nested increment-and-undo in one thread (e.g. a planner's simulation that removes
  /// the counts it added). x + 1 - 1 == x holds exactly for counts with a few fractional bits
  /// (integers, halves, tenths of integers up to 2^40 are fine as long as the sum stays exact);
  /// restore saved values when prior counts are arbitrary fractions.
  [[nodiscard]] std::span<double> get_unchecked() noexcept { return node_->data; }
  /// How many handles share the block (0 for an empty handle).
  [[nodiscard]] std::uint32_t use_count() const noexcept {
    return node_ ? node_->refs.load(std::memory_order_acquire) : 0;
  }
  /// Do two handles share one block?
  [[nodiscard]] bool shares_with(const SharedCounts& other) const noexcept {
    return node_ == other.node_;
  }
  /// The shared block's identity (null for an empty handle): equal for handles that share.
  [[nodiscard]] const void* id() const noexcept { return node_; }
  /// Releases the block; the handle becomes empty.
  void reset() noexcept;

 private:
  void clone();
  static void destroy(detail::CountsNode* node) noexcept;
  detail::CountsNode* node_ = nullptr;
};

/// What one importance-sampling update remembers about its clones, so that resampled copies of
/// one particle that make the same step share one new counts block instead of cloning one each
/// (BayesAdaptiveModel::propagate with a memo). Within one update every particle is propagated
/// once, so a block that a not yet propagated particle holds stays alive and unchanged (it is
/// shared, hence never written in place) until that particle's turn: a block's address read
/// there names the same counts as when it was remembered, and the remembered handle (an earlier
/// particle's, not touched again in this update) holds exactly those counts plus that step's
/// increment. Valid for one update and one thread: begin() forgets everything. Reuses its
/// storage, so a warm memo allocates nothing.
class PropagateMemo {
 public:
  /// Forgets every entry; `stride` is the number of node values of the model to come.
  void begin(std::size_t stride) {
    if (++generation_ == 0 || stride != stride_) {
      for (Entry& e : entries_) e.generation = 0;
      generation_ = 1;
      stride_ = stride;
      values_.assign(entries_.size() * stride_, 0);
    }
    size_ = 0;
  }
  /// The handle remembered for `block` after the same step `values`, or null.
  [[nodiscard]] const SharedCounts* find(const void* block, std::span<const int> values) const {
    if (size_ == 0) return nullptr;
    const std::size_t mask = entries_.size() - 1;
    for (std::size_t i = slot(block) & mask;; i = (i + 1) & mask) {
      const Entry& e = entries_[i];
      if (e.generation != generation_) return nullptr;
      if (e.block == block) {
        const int* v = values_.data() + i * stride_;
        return std::equal(values.begin(), values.end(), v) ? e.result : nullptr;
      }
    }
  }
  /// Remembers that `block` became `*result` after the step `values` (one entry per block: a
  /// later copy that made another step clones for itself).
  void insert(const void* block, const SharedCounts* result, std::span<const int> values) {
    assert(values.size() == stride_);
    if (2 * (size_ + 1) > entries_.size()) grow();
    const std::size_t mask = entries_.size() - 1;
    std::size_t i = slot(block) & mask;
    while (entries_[i].generation == generation_) {
      if (entries_[i].block == block) return;
      i = (i + 1) & mask;
    }
    entries_[i] = Entry{block, result, generation_};
    std::copy(values.begin(), values.end(),
              values_.begin() + static_cast<std::ptrdiff_t>(i * stride_));
    ++size_;
  }

 private:
  struct Entry {
    const void* block = nullptr;
    const SharedCounts* result = nullptr;
    std::uint32_t generation = 0;  // live when equal to the memo's
  };
  static std::size_t slot(const void* block) noexcept {
    // Blocks are at least 16-byte aligned: drop the low bits, then mix (Fibonacci hashing).
    const auto k = static_cast<std::uint64_t>(reinterpret_cast<std::uintptr_t>(block) >> 4);
    return static_cast<std::size_t>((k * 0x9E3779B97F4A7C15ULL) >> 17);
  }
  void grow() {
    std::vector<Entry> old = std::move(entries_);
    std::vector<int> old_values = std::move(values_);
    entries_.assign(old.empty() ? 64 : 2 * old.size(), Entry{});
    values_.assign(entries_.size() * stride_, 0);
    const std::size_t live = size_;
    size_ = 0;
    for (std::size_t i = 0; i < old.size() && size_ < live; ++i) {
      if (old[i].generation != generation_) continue;
      insert(old[i].block, old[i].result,
             std::span<const int>(old_values.data() + i * stride_, stride_));
    }
  }
  std::vector<Entry> entries_;  // open addressing, a power of two of slots, at most half full
  std::vector<int> values_;     // entries_.size() x stride_: each entry's step
  std::size_t stride_ = 0;
  std::size_t size_ = 0;
  std::uint32_t generation_ = 0;
};

// ---- The particle -----------------------------------------------------------------------

/// One hyper-state (s, G, chi): the state's feature values and, per action, the graph and the
/// counts of its learned outputs (see the file comment). Cheap to copy. Made by a
/// BayesAdaptiveModel; read its counts with the model's helpers (count(), expected(),
/// learned_table(), network()).
class BayesAdaptiveParticle {
 public:
  BayesAdaptiveParticle() = default;

  /// The number n of state features.
  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  /// The number of actions (one graph and counts block each).
  [[nodiscard]] int num_actions() const noexcept { return static_cast<int>(models_.size()); }
  /// The state s (n values).
  [[nodiscard]] std::span<const int> state() const noexcept {
    return {values_.data(), static_cast<std::size_t>(n_)};
  }
  /// The state s, writable.
  [[nodiscard]] std::span<int> mutable_state() noexcept {
    return {values_.data(), static_cast<std::size_t>(n_)};
  }
  /// The full node assignment [s, s', o] of the last step (2n + m values): a step's scratch
  /// whose s part is the state. A planner can sample into it with the model's helpers.
  [[nodiscard]] std::span<int> node_values() noexcept { return values_; }
  /// The full node assignment [s, s', o] of the last step, read-only.
  [[nodiscard]] std::span<const int> node_values() const noexcept { return values_; }

  /// Action a's graph and counts layout.
  [[nodiscard]] const ActionGraph& action_graph(int action) const {
    return models_[action].graph();
  }
  /// Action a's graph.
  [[nodiscard]] const bn::TwoSliceStructure& graph(int action) const {
    return models_[action].graph().structure();
  }
  /// Action a's counts block (layout: action_graph(a)).
  [[nodiscard]] std::span<const double> counts(int action) const {
    return models_[action].counts();
  }
  /// Action a's counts for writing (cloned first when shared with another particle).
  [[nodiscard]] std::span<double> mutable_counts(int action) { return models_[action].mutate(); }
  /// Whether action a's counts are shared with another particle.
  [[nodiscard]] bool counts_are_shared(int action) const { return models_[action].use_count() > 1; }
  /// The handle of action a (e.g. for get_unchecked(); see SharedCounts).
  [[nodiscard]] SharedCounts& shared_counts(int action) { return models_[action]; }
  /// The handle of action a, read-only.
  [[nodiscard]] const SharedCounts& shared_counts(int action) const { return models_[action]; }

 private:
  friend class BayesAdaptiveModel;
  int n_ = 0;
  std::vector<int> values_;           // [s, s', o]
  std::vector<SharedCounts> models_;  // per action
};

// ---- The model --------------------------------------------------------------------------

/// One overwritten cell and row total of a counts block (BayesAdaptiveModel::sample_counted),
/// so that undo_counts can restore the block bit for bit.
struct CountsUndo {
  /// The overwritten cell.
  double* cell = nullptr;
  /// Its value before.
  double cell_value = 0.0;
  /// The overwritten row total.
  double* total = nullptr;
  /// Its value before.
  double total_value = 0.0;
};

/// How prior particles get their graphs.
enum class PriorGraphs {
  sample,    ///< a draw from each action's structure prior (the Bayesian prior belief)
  required,  ///< only the required edges (the "prior structure" a search starts from)
};

/// A validated BayesAdaptiveSpec and the operations on its particles (see the file comment).
class BayesAdaptiveModel {
 public:
  /// Validates the spec: sizes, node layout, cardinalities of the start network, the forbidden
  /// edge classes, that unlearned outputs have no candidate edges, that the required edges are
  /// acyclic, that prior_counts is set and fills well-shaped non-negative tables. Throws
  /// fbrl::InvalidArgument naming the first problem.
  explicit BayesAdaptiveModel(BayesAdaptiveSpec spec);
  /// Not copyable or movable (the hot path keeps pointers into it); share it by shared_ptr.
  BayesAdaptiveModel(const BayesAdaptiveModel&) = delete;
  BayesAdaptiveModel& operator=(const BayesAdaptiveModel&) = delete;

  /// The validated spec.
  [[nodiscard]] const BayesAdaptiveSpec& spec() const noexcept { return spec_; }
  /// The number n of state features.
  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  /// The number m of observation features.
  [[nodiscard]] int num_observation_features() const noexcept { return m_; }
  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return spec_.num_actions; }
  /// 2n + m: the size of a full node assignment [s, s', o].
  [[nodiscard]] int num_nodes() const noexcept { return 2 * n_ + m_; }
  /// n + m.
  [[nodiscard]] int num_outputs() const noexcept { return n_ + m_; }
  /// The cardinalities of the state features.
  [[nodiscard]] std::span<const int> state_cardinalities() const noexcept {
    return spec_.state_space.cardinalities();
  }
  /// The cardinalities of the observation features.
  [[nodiscard]] std::span<const int> observation_cardinalities() const noexcept {
    return spec_.observation_space.cardinalities();
  }
  /// Whether output `output` of action `action` is learned.
  [[nodiscard]] bool is_learned(int action, int output) const {
    return learned_flag_[static_cast<std::size_t>(action) * num_outputs() + output] != 0;
  }
  /// The learned outputs of action a, ascending.
  [[nodiscard]] std::span<const int> learned_outputs(int action) const { return learned_[action]; }
  /// Actions whose structure prior has at least one candidate edge (the proposal picks among
  /// these), ascending.
  [[nodiscard]] std::span<const int> actions_with_candidates() const noexcept {
    return with_candidates_;
  }
  /// The pool new particles' counts come from.
  [[nodiscard]] const std::shared_ptr<CountsPool>& pool() const noexcept { return pool_; }

  // -- Graphs ------------------------------------------------------------------------------

  /// The edgeless structure of the node layout.
  [[nodiscard]] bn::TwoSliceStructure empty_structure() const;
  /// Action a's required edges only.
  [[nodiscard]] bn::TwoSliceStructure required_structure(int action) const;
  /// A draw from action a's structure prior restricted to admitted graphs: required edges plus
  /// the candidates, each node's parent set drawn exactly from the edge product restricted to
  /// the in-degree bound (per node, no rejection: any number of candidates works), the whole
  /// graph redrawn while it is cyclic. Without a binding bound this is each candidate
  /// independently with its probability, one uniform each in (child, parent) order. Throws
  /// fbrl::NumericalError after 10000 cyclic draws, InvalidArgument when a node's required
  /// parents exceed the bound.
  [[nodiscard]] bn::TwoSliceStructure sample_structure(int action, bn::Rng& rng) const;
  /// sum over actions of the structure prior's log_prior (-inf when one is not admitted).
  [[nodiscard]] double log_structure_prior(std::span<const bn::TwoSliceStructure> graphs) const;
  /// The interned ActionGraph of `structure` for `action` (made on first use; thread-safe).
  /// Throws fbrl::InvalidArgument when the structure's layout or the fixed parents of an
  /// unlearned output differ from the model's.
  [[nodiscard]] std::shared_ptr<const ActionGraph> action_graph(
      int action, const bn::TwoSliceStructure& structure) const;

  // -- Prior counts ------------------------------------------------------------------------

  /// The prior counts of (action, output, sorted parents) into `out` (resized to the family's
  /// shape). Throws fbrl::InvalidArgument when the callback changes the shape or writes a
  /// negative or non-finite count.
  void prior_counts(int action, int output, std::span<const int> parents,
                    bn::CountTable& out) const;
  /// Action a's network of prior counts under `graph`.
  [[nodiscard]] bn::Network prior_network(int action, const bn::TwoSliceStructure& graph) const;
  /// Action a's known tables: the prior network of its required graph (only the unlearned
  /// outputs' tables are used by the steps).
  [[nodiscard]] const bn::Network& known_network(int action) const { return known_[action]; }

  // -- Particles ---------------------------------------------------------------------------

  /// A particle whose action-a graph and learned counts are those of networks[a] (one network
  /// per action; its unlearned tables are ignored: they are the model's). State 0. Throws
  /// fbrl::InvalidArgument on a layout mismatch.
  [[nodiscard]] BayesAdaptiveParticle make_particle(std::span<const bn::Network> networks) const;
  /// A particle from per-action counts handles (their graphs must be this model's). State 0.
  [[nodiscard]] BayesAdaptiveParticle make_particle(std::vector<SharedCounts> models) const;
  /// A particle with prior counts under `graphs` (one per action). State 0.
  [[nodiscard]] BayesAdaptiveParticle make_prior_particle(
      std::span<const bn::TwoSliceStructure> graphs) const;
  /// n particles of the prior belief: graphs per `graphs`, prior counts, states from the start
  /// distribution. Particles with the same graph share their (prior) counts until updated.
  [[nodiscard]] std::vector<BayesAdaptiveParticle> sample_prior_particles(std::size_t n,
                                                                          PriorGraphs graphs,
                                                                          bn::Rng& rng) const;
  /// Draws a start state (n values) from the start network. No allocation.
  void sample_start_state(std::span<int> state, bn::Rng& rng) const {
    spec_.start.sample_outputs(state, rng);
  }
  /// Episode start: redraws the particle's state from the start distribution; the model (graph
  /// and counts) carries over.
  void reset_state(BayesAdaptiveParticle& particle, bn::Rng& rng) const {
    sample_start_state(particle.mutable_state(), rng);
  }

  // -- Reading a particle's model ----------------------------------------------------------

  /// The count of (output, config, value) in the particle's model of `action` (learned outputs
  /// from its counts, unlearned ones from the known tables).
  [[nodiscard]] double count(const BayesAdaptiveParticle& x, int action, int output, int config,
                             int value) const;
  /// The row total of (output, config).
  [[nodiscard]] double total(const BayesAdaptiveParticle& x, int action, int output,
                             int config) const;
  /// The table of counts of one output of the particle's model of `action`.
  [[nodiscard]] bn::CountTable table(const BayesAdaptiveParticle& x, int action, int output) const;
  /// The particle's model of `action` as a bn::Network of counts (allocates).
  [[nodiscard]] bn::Network network(const BayesAdaptiveParticle& x, int action) const;

  // -- Steps -------------------------------------------------------------------------------

  /// The importance-sampling step (see the file comment): samples s' from the particle's
  /// expected model of `action`, returns P(percept.observation | s', counts before the update)
  /// [x the evidence factor], increments the learned counts with (s, a, s', o) when that weight
  /// is positive, and moves the particle to s'. Throws fbrl::InvalidArgument on an observation
  /// of the wrong size; the action and values are checked in debug builds only. No allocation
  /// unless shared counts must be cloned and the pool is empty. With a memo (one per update and
  /// thread, see PropagateMemo), a particle whose counts another particle of this update cloned
  /// after the same step takes that clone instead of making its own: the same counts, one block
  /// fewer.
  double propagate(BayesAdaptiveParticle& particle, int action, const Percept& percept,
                   bn::Rng& rng, PropagateMemo* memo = nullptr) const;

  /// Samples the next-state part of `values` ([s, s', o], s filled) from the particle's
  /// expected model of `action` (learned outputs from its counts, unlearned ones from the
  /// model's known tables; a deterministic known row costs no random draw), in an order that
  /// respects intra-slice edges. `values` may be the particle's own node_values(). No
  /// allocation.
  void sample_next_state(const BayesAdaptiveParticle& x, int action, std::span<int> values,
                         bn::Rng& rng) const {
    const SharedCounts& h = x.models_[action];
    sample_next_state(h.graph(), h.counts().data(), action, values, rng, kNoCount);
  }
  /// Samples the observation part of `values` ([s, s', o], s and s' filled). No allocation.
  void sample_observation(const BayesAdaptiveParticle& x, int action, std::span<int> values,
                          bn::Rng& rng) const {
    const SharedCounts& h = x.models_[action];
    sample_observation(h.graph(), h.counts().data(), action, values, rng, kNoCount);
  }
  /// P(o | s') under the particle's expected model of `action`, o and s' read from `values`.
  /// No allocation.
  [[nodiscard]] double observation_probability(const BayesAdaptiveParticle& x, int action,
                                               std::span<const int> values) const {
    const SharedCounts& h = x.models_[action];
    return observation_probability(h.graph(), h.counts().data(), action, values);
  }
  /// Samples the next-state part of `values` as sample_next_state does, and the observation part
  /// too when `observation` (as sample_observation), drawing exactly the same values, and adds 1
  /// to the cell each learned output drew (and to its row total) in `x`'s counts block of
  /// `action`, as soon as it is drawn: no output of a step reads another output's rows, so the
  /// draws are those of sampling first and counting after. Each overwritten cell and row total
  /// is first appended to `log`. Planners increment during a simulation and undo_counts at its
  /// end; restoring saved values (not subtracting 1) keeps fractional counts exact. The block is
  /// written in place even when other particles share it (see FbaModel for why a planner may).
  /// Allocation-free once `log` has grown.
  void sample_counted(BayesAdaptiveParticle& x, int action, std::span<int> values, bn::Rng& rng,
                      bool observation, std::vector<CountsUndo>& log) const {
    SharedCounts& h = x.models_[action];
    const ActionGraph& g = h.graph();
    double* block = h.get_unchecked().data();
    const auto count = [&](const ActionGraph::LearnedOutput& l, int config, int value) {
      double* cell = block + l.counts + static_cast<std::int64_t>(config) * l.cardinality + value;
      double* row_total = block + l.totals + config;
      log.push_back(CountsUndo{cell, *cell, row_total, *row_total});
      *cell += 1.0;
      *row_total += 1.0;
    };
    sample_next_state(g, block, action, values, rng, count);
    if (observation) sample_observation(g, block, action, values, rng, count);
  }
  /// Restores every logged cell, newest first, and clears the log.
  static void undo_counts(std::vector<CountsUndo>& log) noexcept {
    for (auto it = log.rbegin(); it != log.rend(); ++it) {
      *it->cell = it->cell_value;
      *it->total = it->total_value;
    }
    log.clear();
  }
  /// Adds `amount` to the counts of (s, a, s', o) in `values` on every learned output of
  /// `action` of `counts` (a block of x.action_graph(action)'s layout: x.mutable_counts(a), or
  /// x.shared_counts(a).get_unchecked() for in-place increment-and-undo). Algorithm
  /// "FBA-POMCP-step"'s count update; amount -1 undoes it. No allocation.
  void add_counts(const ActionGraph& graph, std::span<double> counts, std::span<const int> values,
                  double amount = 1.0) const {
    double* block = counts.data();
    for (const auto& l : graph.learned()) {
      const int c = graph.config(l, values);
      block[l.counts + static_cast<std::int64_t>(c) * l.cardinality + values[n_ + l.output]] +=
          amount;
      block[l.totals + c] += amount;
    }
  }

 private:
  // An unlearned output's fixed parents and CPT, flattened for the hot path.
  struct KnownOutput {
    const bn::CountTable* table = nullptr;  // in known_ (the model is not movable)
    int output = 0;
    int begin = 0;  // parents and strides in parents_/strides_[begin, end)
    int end = 0;
    int det_begin = 0;  // deterministic_[det_begin + config]: the row's only value, or -1
  };
  struct ActionPlan {
    bool intra_slice = false;  // some next-state output may have a next-state parent
    std::vector<KnownOutput> known_next;
    std::vector<KnownOutput> known_obs;
    std::vector<int> known_index;  // per output: index into known_next/known_obs, or -1
  };

  [[nodiscard]] int known_config(const KnownOutput& k, std::span<const int> values) const {
    int config = 0;
    for (int i = k.begin; i < k.end; ++i) config += values[parents_[i]] * strides_[i];
    return config;
  }
  [[nodiscard]] int sample_known(const KnownOutput& k, std::span<const int> values,
                                 bn::Rng& rng) const {
    const int config = known_config(k, values);
    const int det = deterministic_[k.det_begin + config];
    return det >= 0 ? det : k.table->sample(config, rng);
  }
  // The value of learned output l from its block row; drawn(l, config, value) is told of it.
  template <class Drawn>
  [[nodiscard]] static int sample_learned(const ActionGraph& g, const ActionGraph::LearnedOutput& l,
                                          const double* block, std::span<const int> values,
                                          bn::Rng& rng, Drawn& drawn) {
    const int c = g.config(l, values);
    const int v = bn::sample_cell(block + l.counts + static_cast<std::int64_t>(c) * l.cardinality,
                                  l.cardinality, block[l.totals + c], rng);
    drawn(l, c, v);
    return v;
  }
  static constexpr auto kNoCount = [](const ActionGraph::LearnedOutput&, int, int) {};
  template <class Drawn>
  void sample_next_state(const ActionGraph& g, const double* block, int action,
                         std::span<int> values, bn::Rng& rng, Drawn drawn) const {
    const ActionPlan& plan = plans_[action];
    if (!plan.intra_slice) {
      for (const KnownOutput& k : plan.known_next)
        values[n_ + k.output] = sample_known(k, values, rng);
      for (const auto& l : g.learned()) {
        if (l.output >= n_) break;  // learned() is ascending: the rest are observations
        values[n_ + l.output] = sample_learned(g, l, block, values, rng, drawn);
      }
      return;
    }
    for (int j : g.structure().topological_order()) {
      if (j >= n_) continue;
      const int li = g.learned_index(j);
      values[n_ + j] = li >= 0 ? sample_learned(g, g.learned()[li], block, values, rng, drawn)
                               : sample_known(plan.known_next[plan.known_index[j]], values, rng);
    }
  }
  template <class Drawn>
  void sample_observation(const ActionGraph& g, const double* block, int action,
                          std::span<int> values, bn::Rng& rng, Drawn drawn) const {
    const ActionPlan& plan = plans_[action];
    for (int j : g.structure().topological_order()) {
      if (j < n_) continue;
      const int li = g.learned_index(j);
      values[n_ + j] = li >= 0 ? sample_learned(g, g.learned()[li], block, values, rng, drawn)
                               : sample_known(plan.known_obs[plan.known_index[j]], values, rng);
    }
  }
  [[nodiscard]] double observation_probability(const ActionGraph& g, const double* block,
                                               int action, std::span<const int> values) const {
    double p = 1.0;
    for (const KnownOutput& k : plans_[action].known_obs) {
      p *= k.table->expected(known_config(k, values), values[n_ + k.output]);
    }
    for (const auto& l : g.learned()) {
      if (l.output < n_) continue;
      const int c = g.config(l, values);
      const double t = block[l.totals + c];
      const double cell =
          block[l.counts + static_cast<std::int64_t>(c) * l.cardinality + values[n_ + l.output]];
      p *= t > 0.0 ? cell / t : 1.0 / l.cardinality;
    }
    return p;
  }
  void check_network(int action, const bn::TwoSliceStructure& structure) const;
  void build_plans();

  BayesAdaptiveSpec spec_;
  int n_ = 0;
  int m_ = 0;
  std::vector<std::vector<int>> learned_;  // per action
  std::vector<char> learned_flag_;         // [action * (n + m) + output]
  std::vector<int> with_candidates_;
  std::shared_ptr<CountsPool> pool_;
  std::vector<bn::Network> known_;  // per action
  std::vector<ActionPlan> plans_;   // per action
  std::vector<int> parents_;
  std::vector<int> strides_;
  std::vector<int> deterministic_;

  // Interned graphs: (action, parent lists) -> graph.
  mutable std::mutex graphs_mutex_;
  mutable std::map<std::vector<int>, std::weak_ptr<const ActionGraph>> graphs_;
  mutable std::size_t graphs_purge_at_ = 64;
};

inline double BayesAdaptiveModel::propagate(BayesAdaptiveParticle& particle, int action,
                                            const Percept& percept, bn::Rng& rng,
                                            PropagateMemo* memo) const {
  assert(action >= 0 && action < spec_.num_actions);
  assert(particle.values_.size() == static_cast<std::size_t>(num_nodes()));
  if (percept.observation.size() != static_cast<std::size_t>(m_)) {
    throw InvalidArgument("BayesAdaptiveModel::propagate: an observation of " +
                          std::to_string(percept.observation.size()) + " values for " +
                          std::to_string(m_) + " observation features");
  }
  const std::span<int> values(particle.values_);
  SharedCounts& handle = particle.models_[action];
  const ActionGraph& graph = handle.graph();
  sample_next_state(graph, handle.counts().data(), action, values, rng, kNoCount);
  for (int k = 0; k < m_; ++k) values[2 * n_ + k] = percept.observation[k];
  double weight = observation_probability(graph, handle.counts().data(), action, values);
  if (weight > 0.0 && spec_.evidence) {
    const std::span<const int> s = values.first(static_cast<std::size_t>(n_));
    const std::span<const int> s_next =
        values.subspan(static_cast<std::size_t>(n_), static_cast<std::size_t>(n_));
    weight *= spec_.evidence(s, action, s_next, percept.reward, percept.terminal);
  }
  if (weight > 0.0 && !graph.learned().empty()) {
    // The memo first: the last copy of a cloned block holds it alone and would otherwise write
    // it in place, keeping two blocks with the same counts.
    const SharedCounts* same = memo != nullptr ? memo->find(handle.id(), values) : nullptr;
    if (same != nullptr) {
      handle = *same;  // `graph` may be gone from here on
    } else if (memo == nullptr || handle.use_count() == 1) {
      add_counts(graph, handle.mutate(), values);
    } else {
      const void* before = handle.id();
      add_counts(graph, handle.mutate(), values);
      memo->insert(before, &handle, values);
    }
  }
  for (int i = 0; i < n_; ++i) values[i] = values[n_ + i];
  return weight;
}

/// The ParticleFilter propagator of a BayesAdaptiveModel: x, a, percept -> model.propagate(...).
/// Holds the model by shared pointer (copies share it).
class BayesAdaptivePropagator {
 public:
  /// A propagator of `model` (not null; InvalidArgument otherwise).
  explicit BayesAdaptivePropagator(std::shared_ptr<const BayesAdaptiveModel> model)
      : model_(std::move(model)) {
    if (!model_) throw InvalidArgument("BayesAdaptivePropagator: null model");
  }
  /// One importance-sampling step of `x` with the real percept: model.propagate(...).
  double operator()(BayesAdaptiveParticle& x, const int& action, const Percept& percept,
                    bn::Rng& rng) const {
    return model_->propagate(x, action, percept, rng);
  }
  /// An observation without reward or terminal information (evidence, if enabled, sees reward 0
  /// and terminal false).
  double operator()(BayesAdaptiveParticle& x, const int& action,
                    const std::vector<int>& observation, bn::Rng& rng) const {
    return model_->propagate(x, action, Percept{observation, 0.0, false}, rng);
  }
  /// The model.
  [[nodiscard]] const BayesAdaptiveModel& model() const noexcept { return *model_; }
  /// The model, shared.
  [[nodiscard]] const std::shared_ptr<const BayesAdaptiveModel>& model_ptr() const noexcept {
    return model_;
  }

  /// The propagator for one block of one filter update (see SessionPropagator): when the
  /// particles may hold copies, the same steps with a memo, so that copies that make the same
  /// step keep sharing one counts block. Otherwise (no resampling since the last update) each
  /// shared block is cloned once by each holder and then written in place, as without a session:
  /// a memo would keep a group of copies sharing, and pay one clone per update for as long as it
  /// lasts. The memo is the calling thread's and is reused; a session started while another is
  /// alive on the thread runs without one.
  class Session {
   public:
    /// A session of `model`; with a memo when `copies` (the particles may hold copies).
    Session(const BayesAdaptiveModel& model, bool copies) : model_(&model) {
      static thread_local PropagateMemo memo;
      static thread_local bool busy = false;
      if (copies && !busy) {
        busy = true;
        busy_ = &busy;
        memo_ = &memo;
        memo_->begin(static_cast<std::size_t>(model.num_nodes()));
      }
    }
    Session(const Session&) = delete;
    Session& operator=(const Session&) = delete;
    ~Session() {
      if (busy_ != nullptr) *busy_ = false;
    }
    /// One importance-sampling step of `x`, with the session's memo if it has one.
    double operator()(BayesAdaptiveParticle& x, const int& action, const Percept& percept,
                      bn::Rng& rng) const {
      return model_->propagate(x, action, percept, rng, memo_);
    }
    /// The same for an observation without reward or terminal information.
    double operator()(BayesAdaptiveParticle& x, const int& action,
                      const std::vector<int>& observation, bn::Rng& rng) const {
      return model_->propagate(x, action, Percept{observation, 0.0, false}, rng, memo_);
    }

   private:
    const BayesAdaptiveModel* model_;
    PropagateMemo* memo_ = nullptr;
    bool* busy_ = nullptr;
  };
  /// A session for one block of one update (see Session).
  [[nodiscard]] Session session(bool copies) const { return Session(*model_, copies); }

 private:
  std::shared_ptr<const BayesAdaptiveModel> model_;
};

/// The importance-sampling filter over Bayes-adaptive particles:
/// `filter.update(action, Percept{observation, reward, terminal}, rng)`.
using BayesAdaptiveFilter = ParticleFilter<BayesAdaptiveParticle, BayesAdaptivePropagator>;

}  // namespace fbrl::inference
