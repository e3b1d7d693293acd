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
//   * BayesAdaptiveParticle: the state values plus one bn::Network of counts per action. The
//     per-action networks are shared between copies and cloned only when a shared one is about
//     to be incremented (copy-on-write), from a pool, so copying a particle (resampling) costs a
//     few reference-count updates and an update allocates nothing in steady state.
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
// Thread safety: a BayesAdaptiveModel is immutable after construction and may be used from many
// threads (its callbacks must then be thread-safe). Particles sharing networks may be propagated
// concurrently (the reference counts are atomic and the pool is locked), so
// ParticleFilterOptions::parallel_block works.
#pragma once

#include <atomic>
#include <cassert>
#include <cstdint>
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
  double reverse_probability = 0.0;
};

/// A factored Bayes-adaptive model, in bn terms (see the file comment for the node layout).
struct BayesAdaptiveSpec {
  /// n state features (n >= 1).
  bn::FactoredSpace state_space;
  /// m observation features (m >= 0).
  bn::FactoredSpace observation_space;
  int num_actions = 0;
  /// The start distribution: no inputs, one output per state feature (same cardinalities), read
  /// through expected CPTs. Known: episodes start from it, it is never learned.
  bn::Network start;
  /// Per action, the prior over its graph (num_inputs = n, num_outputs = n + m). Edges from
  /// observation nodes into next-state outputs and from inputs into observation outputs must be
  /// forbidden (probability 0).
  std::vector<bn::StructurePrior> structure_prior;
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
class NetworkPool;

// ---- Shared, copy-on-write networks -----------------------------------------------------

namespace detail {
struct SharedNetworkNode {
  bn::Network network;
  std::atomic<std::uint32_t> refs{0};
  std::shared_ptr<NetworkPool> pool;  // while in use; null for nodes outside a pool
};
}  // namespace detail

/// Recycles the storage of SharedNetwork nodes so that cloning a network copy-assigns into a
/// previously used one (vector capacities are kept) instead of allocating. Nodes return to the
/// pool when their last SharedNetwork goes away; the pool lives as long as any node it handed
/// out. Thread-safe (a mutex around the free list).
class NetworkPool : public std::enable_shared_from_this<NetworkPool> {
 public:
  [[nodiscard]] static std::shared_ptr<NetworkPool> create() {
    return std::shared_ptr<NetworkPool>(new NetworkPool());
  }
  NetworkPool(const NetworkPool&) = delete;
  NetworkPool& operator=(const NetworkPool&) = delete;
  ~NetworkPool();

  /// Nodes waiting for reuse.
  [[nodiscard]] std::size_t num_free() const;
  /// Nodes this pool ever created (in use or free).
  [[nodiscard]] std::size_t num_created() const;

 private:
  friend class SharedNetwork;
  NetworkPool() = default;
  detail::SharedNetworkNode* acquire();
  void release(detail::SharedNetworkNode* node) noexcept;

  mutable std::mutex mutex_;
  std::vector<detail::SharedNetworkNode*> free_;  // owned
  std::size_t created_ = 0;
};

/// A reference-counted handle to a bn::Network with copy-on-write: copies share the network;
/// mutate() clones it (into a pooled node) when it is shared. Copying is noexcept and
/// allocation-free (an atomic increment).
class SharedNetwork {
 public:
  SharedNetwork() noexcept = default;
  /// Takes `network` into a node of `pool` (a plain heap node when pool is null).
  SharedNetwork(bn::Network network, const std::shared_ptr<NetworkPool>& pool);
  SharedNetwork(const SharedNetwork& other) noexcept : node_(other.node_) {
    if (node_) node_->refs.fetch_add(1, std::memory_order_relaxed);
  }
  SharedNetwork(SharedNetwork&& other) noexcept : node_(std::exchange(other.node_, nullptr)) {}
  SharedNetwork& operator=(const SharedNetwork& other) noexcept {
    if (node_ != other.node_) {
      SharedNetwork copy(other);
      std::swap(node_, copy.node_);
    }
    return *this;
  }
  SharedNetwork& operator=(SharedNetwork&& other) noexcept {
    if (this != &other) {
      reset();
      node_ = std::exchange(other.node_, nullptr);
    }
    return *this;
  }
  ~SharedNetwork() { reset(); }

  [[nodiscard]] explicit operator bool() const noexcept { return node_ != nullptr; }
  /// The network (the handle must not be empty).
  [[nodiscard]] const bn::Network& get() const noexcept { return node_->network; }
  /// The network for writing: clones it first when another handle shares it.
  [[nodiscard]] bn::Network& mutate() {
    if (node_->refs.load(std::memory_order_acquire) != 1) clone();
    return node_->network;
  }
  /// The network for writing WITHOUT cloning: every handle sharing it sees the change. For
  /// strictly nested increment-and-undo in one thread (e.g. a planner's simulation that restores
  /// the counts it added); note that x + 1 - 1 == x holds exactly only for counts that are
  /// representable with one more bit (integers, halves, ...), so restore saved values when
  /// prior counts are arbitrary fractions.
  [[nodiscard]] bn::Network& get_unchecked() noexcept { return node_->network; }
  /// How many handles share the network (0 for an empty handle).
  [[nodiscard]] std::uint32_t use_count() const noexcept {
    return node_ ? node_->refs.load(std::memory_order_acquire) : 0;
  }
  /// Do two handles share one network?
  [[nodiscard]] bool shares_with(const SharedNetwork& other) const noexcept {
    return node_ == other.node_;
  }
  void reset() noexcept;

 private:
  void clone();
  static void destroy(detail::SharedNetworkNode* node) noexcept;
  detail::SharedNetworkNode* node_ = nullptr;
};

// ---- The particle -----------------------------------------------------------------------

/// One hyper-state (s, G, chi): the state's feature values and, per action, a network whose
/// structure is the action's graph and whose tables are the Dirichlet counts. Cheap to copy
/// (networks are shared, see SharedNetwork). Made by a BayesAdaptiveModel.
class BayesAdaptiveParticle {
 public:
  BayesAdaptiveParticle() = default;

  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  [[nodiscard]] int num_actions() const noexcept { return static_cast<int>(models_.size()); }
  /// The state s (n values).
  [[nodiscard]] std::span<const int> state() const noexcept {
    return {values_.data(), static_cast<std::size_t>(n_)};
  }
  [[nodiscard]] std::span<int> mutable_state() noexcept {
    return {values_.data(), static_cast<std::size_t>(n_)};
  }
  /// The full node assignment [s, s', o] of the last step (2n + m values): a step's scratch
  /// whose s part is the state. A planner can sample into it with the model's helpers.
  [[nodiscard]] std::span<int> node_values() noexcept { return values_; }
  [[nodiscard]] std::span<const int> node_values() const noexcept { return values_; }

  /// Action a's network (graph = structure(), counts = tables).
  [[nodiscard]] const bn::Network& model(int action) const { return models_[action].get(); }
  /// Action a's network for writing (cloned first when shared with another particle).
  [[nodiscard]] bn::Network& mutable_model(int action) { return models_[action].mutate(); }
  /// Whether action a's network is shared with another particle.
  [[nodiscard]] bool model_is_shared(int action) const { return models_[action].use_count() > 1; }
  /// The handle of action a's network (e.g. for get_unchecked(); see SharedNetwork).
  [[nodiscard]] SharedNetwork& shared_model(int action) { return models_[action]; }
  [[nodiscard]] const SharedNetwork& shared_model(int action) const { return models_[action]; }
  /// The graph of action a.
  [[nodiscard]] const bn::TwoSliceStructure& graph(int action) const {
    return models_[action].get().structure();
  }

 private:
  friend class BayesAdaptiveModel;
  int n_ = 0;
  std::vector<int> values_;            // [s, s', o]
  std::vector<SharedNetwork> models_;  // per action
};

// ---- The model --------------------------------------------------------------------------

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
  /// acyclic, and that prior_counts is set. Throws fbrl::InvalidArgument naming the first
  /// problem.
  explicit BayesAdaptiveModel(BayesAdaptiveSpec spec);
  /// Not copyable or movable (the hot path keeps pointers into it); share it by shared_ptr.
  BayesAdaptiveModel(const BayesAdaptiveModel&) = delete;
  BayesAdaptiveModel& operator=(const BayesAdaptiveModel&) = delete;

  [[nodiscard]] const BayesAdaptiveSpec& spec() const noexcept { return spec_; }
  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  [[nodiscard]] int num_observation_features() const noexcept { return m_; }
  [[nodiscard]] int num_actions() const noexcept { return spec_.num_actions; }
  /// 2n + m: the size of a full node assignment [s, s', o].
  [[nodiscard]] int num_nodes() const noexcept { return 2 * n_ + m_; }
  /// n + m.
  [[nodiscard]] int num_outputs() const noexcept { return n_ + m_; }
  [[nodiscard]] std::span<const int> state_cardinalities() const noexcept {
    return spec_.state_space.cardinalities();
  }
  [[nodiscard]] std::span<const int> observation_cardinalities() const noexcept {
    return spec_.observation_space.cardinalities();
  }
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
  /// The pool new particles' networks come from.
  [[nodiscard]] const std::shared_ptr<NetworkPool>& pool() const noexcept { return pool_; }

  // -- Graphs ------------------------------------------------------------------------------

  /// The edgeless structure of the node layout.
  [[nodiscard]] bn::TwoSliceStructure empty_structure() const;
  /// Action a's required edges only.
  [[nodiscard]] bn::TwoSliceStructure required_structure(int action) const;
  /// A draw from action a's structure prior: required edges plus each candidate independently
  /// with its probability, redrawn while the result is cyclic or above the in-degree bound (so
  /// the draw follows the prior restricted to admitted graphs). Throws fbrl::NumericalError
  /// after 10000 rejected draws.
  [[nodiscard]] bn::TwoSliceStructure sample_structure(int action, bn::Rng& rng) const;
  /// sum over actions of the structure prior's log_prior (-inf when one is not admitted).
  [[nodiscard]] double log_structure_prior(std::span<const bn::TwoSliceStructure> graphs) const;

  // -- Prior counts ------------------------------------------------------------------------

  /// The prior counts of (action, output, sorted parents) into `out` (resized to the family's
  /// shape). Throws fbrl::InvalidArgument when the callback changes the shape or writes a
  /// negative or non-finite count.
  void prior_counts(int action, int output, std::span<const int> parents,
                    bn::CountTable& out) const;
  /// Action a's network of prior counts under `graph`.
  [[nodiscard]] bn::Network prior_network(int action, const bn::TwoSliceStructure& graph) const;

  // -- Particles ---------------------------------------------------------------------------

  /// A particle with the given per-action networks of counts (layout checked: InvalidArgument)
  /// and state 0.
  [[nodiscard]] BayesAdaptiveParticle make_particle(std::vector<bn::Network> models) const;
  /// A particle with the given per-action shared networks (layout checked) and state 0.
  [[nodiscard]] BayesAdaptiveParticle make_particle(std::vector<SharedNetwork> models) const;
  /// A particle with prior counts under `graphs` (one per action) and state 0.
  [[nodiscard]] BayesAdaptiveParticle make_prior_particle(
      std::span<const bn::TwoSliceStructure> graphs) const;
  /// n particles of the prior belief: graphs per `graphs`, prior counts, states from the start
  /// distribution. With PriorGraphs::required all particles share one network per action.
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

  // -- Steps -------------------------------------------------------------------------------

  /// The importance-sampling step (see the file comment): samples s' from the particle's
  /// expected model of `action`, returns P(percept.observation | s', counts before the update)
  /// [x the evidence factor], increments the learned counts with (s, a, s', o) when that weight
  /// is positive, and moves the particle to s'. Throws fbrl::InvalidArgument on an observation
  /// of the wrong size; the action and values are checked in debug builds only. No allocation
  /// unless a shared network must be cloned and the pool is empty.
  double propagate(BayesAdaptiveParticle& particle, int action, const Percept& percept,
                   bn::Rng& rng) const;

  /// Samples the next-state part of `values` ([s, s', o], s filled) from the expected CPTs of
  /// `network`, action `action`'s network of a particle: learned outputs from its counts,
  /// unlearned ones from the model's shared known tables (the same numbers, hot in cache; a
  /// deterministic known row costs no random draw). Next-state outputs only, in an order that
  /// respects intra-slice edges. No allocation.
  void sample_next_state(const bn::Network& network, int action, std::span<int> values,
                         bn::Rng& rng) const {
    const ActionPlan& plan = plans_[action];
    if (!plan.intra_slice) {
      for (const KnownOutput& k : plan.known_next) sample_known(k, values, rng);
      const auto& st = network.structure();
      for (int j : plan.learned_next) {
        values[n_ + j] = network.table(j).sample(st.parent_config(j, values), rng);
      }
      return;
    }
    const auto& st = network.structure();
    const bn::Network& known = known_[action];
    for (int j : st.topological_order()) {
      if (j >= n_) continue;
      const bn::CountTable& t = is_learned(action, j) ? network.table(j) : known.table(j);
      values[n_ + j] = t.sample(st.parent_config(j, values), rng);
    }
  }
  /// Samples the observation part of `values` ([s, s', o], s and s' filled) from `network`
  /// (learned outputs) and the known tables, in topological order. No allocation.
  void sample_observation(const bn::Network& network, int action, std::span<int> values,
                          bn::Rng& rng) const {
    const auto& st = network.structure();
    const bn::Network& known = known_[action];
    for (int j : st.topological_order()) {
      if (j < n_) continue;
      const bn::CountTable& t = is_learned(action, j) ? network.table(j) : known.table(j);
      values[n_ + j] = t.sample(st.parent_config(j, values), rng);
    }
  }
  /// P(o | s') under the expected CPTs of action `action`'s observation outputs (learned ones
  /// from `network`), o and s' read from `values`. No allocation.
  [[nodiscard]] double observation_probability(const bn::Network& network, int action,
                                               std::span<const int> values) const {
    const ActionPlan& plan = plans_[action];
    double p = 1.0;
    for (const KnownOutput& k : plan.known_obs) {
      p *= k.table->expected(known_config(k, values), values[n_ + k.output]);
    }
    const auto& st = network.structure();
    for (int j : plan.learned_obs) {
      p *= network.table(j).expected(st.parent_config(j, values), values[n_ + j]);
    }
    return p;
  }
  /// Adds `amount` to the counts of (s, a, s', o) in `values` on every learned output of
  /// `action` (Algorithm "FBA-POMCP-step"'s count update; amount -1 undoes it). No allocation.
  void add_counts(bn::Network& network, int action, std::span<const int> values,
                  double amount = 1.0) const {
    const auto& st = network.structure();
    for (int j : learned_[action]) {
      network.table(j).add(st.parent_config(j, values), values[n_ + j], amount);
    }
  }
  /// Action a's known tables: the prior network of its required graph (learned outputs hold
  /// their prior counts there too, unused by the steps).
  [[nodiscard]] const bn::Network& known_network(int action) const { return known_[action]; }

 private:
  // An unlearned output's fixed parents and CPT, flattened for the hot path.
  struct KnownOutput {
    const bn::CountTable* table = nullptr;  // in known_ (the model is not movable)
    int output = 0;
    int begin = 0;      // parents and strides in parents_/strides_[begin, end)
    int end = 0;
    int det_begin = 0;  // deterministic_[det_begin + config]: the row's only value, or -1
  };
  struct ActionPlan {
    bool intra_slice = false;  // some next-state output may have a next-state parent
    std::vector<KnownOutput> known_next;
    std::vector<KnownOutput> known_obs;
    std::vector<int> learned_next;
    std::vector<int> learned_obs;
  };
  [[nodiscard]] int known_config(const KnownOutput& k, std::span<const int> values) const {
    int config = 0;
    for (int i = k.begin; i < k.end; ++i) config += values[parents_[i]] * strides_[i];
    return config;
  }
  void sample_known(const KnownOutput& k, std::span<int> values, bn::Rng& rng) const {
    const int config = known_config(k, values);
    const int det = deterministic_[k.det_begin + config];
    values[n_ + k.output] = det >= 0 ? det : k.table->sample(config, rng);
  }
 private:
  void check_network(int action, const bn::Network& network) const;
  void build_plans();

  BayesAdaptiveSpec spec_;
  int n_ = 0;
  int m_ = 0;
  std::vector<std::vector<int>> learned_;  // per action
  std::vector<char> learned_flag_;         // [action * (n + m) + output]
  std::vector<int> with_candidates_;
  std::shared_ptr<NetworkPool> pool_;
  std::vector<bn::Network> known_;  // per action
  std::vector<ActionPlan> plans_;   // per action
  std::vector<int> parents_;
  std::vector<int> strides_;
  std::vector<int> deterministic_;
};

inline double BayesAdaptiveModel::propagate(BayesAdaptiveParticle& particle, int action,
                                            const Percept& percept, bn::Rng& rng) const {
  assert(action >= 0 && action < spec_.num_actions);
  assert(particle.values_.size() == static_cast<std::size_t>(num_nodes()));
  if (percept.observation.size() != static_cast<std::size_t>(m_)) {
    throw InvalidArgument("BayesAdaptiveModel::propagate: an observation of " +
                          std::to_string(percept.observation.size()) + " values for " +
                          std::to_string(m_) + " observation features");
  }
  const std::span<int> values(particle.values_);
  const bn::Network& network = particle.models_[action].get();
  sample_next_state(network, action, values, rng);
  for (int k = 0; k < m_; ++k) values[2 * n_ + k] = percept.observation[k];
  double weight = observation_probability(network, action, values);
  if (weight > 0.0 && spec_.evidence) {
    const std::span<const int> s = values.first(static_cast<std::size_t>(n_));
    const std::span<const int> s_next =
        values.subspan(static_cast<std::size_t>(n_), static_cast<std::size_t>(n_));
    weight *= spec_.evidence(s, action, s_next, percept.reward, percept.terminal);
  }
  if (weight > 0.0 && !learned_[action].empty()) {
    add_counts(particle.models_[action].mutate(), action, values);
  }
  for (int i = 0; i < n_; ++i) values[i] = values[n_ + i];
  return weight;
}

/// The ParticleFilter propagator of a BayesAdaptiveModel: x, a, percept -> model.propagate(...).
/// Holds the model by shared pointer (copies share it).
class BayesAdaptivePropagator {
 public:
  explicit BayesAdaptivePropagator(std::shared_ptr<const BayesAdaptiveModel> model)
      : model_(std::move(model)) {
    if (!model_) throw InvalidArgument("BayesAdaptivePropagator: null model");
  }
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
  [[nodiscard]] const BayesAdaptiveModel& model() const noexcept { return *model_; }
  [[nodiscard]] const std::shared_ptr<const BayesAdaptiveModel>& model_ptr() const noexcept {
    return model_;
  }

 private:
  std::shared_ptr<const BayesAdaptiveModel> model_;
};

/// The importance-sampling filter over Bayes-adaptive particles:
/// `filter.update(action, Percept{observation, reward, terminal}, rng)`.
using BayesAdaptiveFilter = ParticleFilter<BayesAdaptiveParticle, BayesAdaptivePropagator>;

}  // namespace fbrl::inference
