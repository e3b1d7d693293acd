#include "fbrl/inference/bayes_adaptive.hpp"

#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::inference {

// ---- NetworkPool / SharedNetwork ------------------------------------------------------

NetworkPool::~NetworkPool() {
  for (auto* node : free_) delete node;
}

std::size_t NetworkPool::num_free() const {
  std::lock_guard lock(mutex_);
  return free_.size();
}

std::size_t NetworkPool::num_created() const {
  std::lock_guard lock(mutex_);
  return created_;
}

detail::SharedNetworkNode* NetworkPool::acquire() {
  detail::SharedNetworkNode* node = nullptr;
  {
    std::lock_guard lock(mutex_);
    if (!free_.empty()) {
      node = free_.back();
      free_.pop_back();
    } else {
      ++created_;
    }
  }
  if (node == nullptr) node = new detail::SharedNetworkNode();
  node->pool = shared_from_this();
  node->refs.store(1, std::memory_order_relaxed);
  return node;
}

void NetworkPool::release(detail::SharedNetworkNode* node) noexcept {
  std::lock_guard lock(mutex_);
  try {
    free_.push_back(node);
  } catch (...) {
    delete node;  // out of memory for the free list: give the node back to the heap instead
  }
}

SharedNetwork::SharedNetwork(bn::Network network, const std::shared_ptr<NetworkPool>& pool) {
  detail::SharedNetworkNode* node = nullptr;
  if (pool) {
    node = pool->acquire();
  } else {
    node = new detail::SharedNetworkNode();
    node->refs.store(1, std::memory_order_relaxed);
  }
  node->network = std::move(network);
  node_ = node;
}

void SharedNetwork::destroy(detail::SharedNetworkNode* node) noexcept {
  std::shared_ptr<NetworkPool> pool = std::move(node->pool);
  if (pool) {
    pool->release(node);
  } else {
    delete node;
  }
  // `pool` may be the last owner of the pool: it is destroyed here, with its free nodes.
}

void SharedNetwork::reset() noexcept {
  if (node_ != nullptr) {
    if (node_->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) destroy(node_);
    node_ = nullptr;
  }
}

void SharedNetwork::clone() {
  detail::SharedNetworkNode* fresh = nullptr;
  if (node_->pool) {
    fresh = node_->pool->acquire();
  } else {
    fresh = new detail::SharedNetworkNode();
    fresh->refs.store(1, std::memory_order_relaxed);
  }
  try {
    fresh->network = node_->network;  // copy-assignment: reuses the recycled node's capacity
  } catch (...) {
    destroy(fresh);
    throw;
  }
  reset();
  node_ = fresh;
}

// ---- BayesAdaptiveModel -----------------------------------------------------------------

namespace {

std::string family_name(int action, int output) {
  return "action " + std::to_string(action) + " output " + std::to_string(output);
}

}  // namespace

BayesAdaptiveModel::BayesAdaptiveModel(BayesAdaptiveSpec spec)
    : spec_(std::move(spec)), pool_(NetworkPool::create()) {
  n_ = spec_.state_space.num_variables();
  m_ = spec_.observation_space.num_variables();
  const int num_actions = spec_.num_actions;
  if (n_ < 1) throw InvalidArgument("BayesAdaptiveSpec: the state space has no features");
  if (num_actions < 1) {
    throw InvalidArgument("BayesAdaptiveSpec: num_actions must be >= 1, got " +
                          std::to_string(num_actions));
  }
  (void)spec_.state_space.size();  // throws when the joint size overflows
  if (!spec_.prior_counts) throw InvalidArgument("BayesAdaptiveSpec: prior_counts is not set");
  if (!(spec_.proposal.reverse_probability >= 0.0 && spec_.proposal.reverse_probability <= 1.0)) {
    throw InvalidArgument("BayesAdaptiveSpec: proposal.reverse_probability must be in [0, 1]");
  }

  // Start network.
  const auto& start = spec_.start.structure();
  if (start.num_inputs() != 0 || start.num_outputs() != n_) {
    throw InvalidArgument("BayesAdaptiveSpec: the start network must have no inputs and " +
                          std::to_string(n_) + " outputs (one per state feature); it has " +
                          std::to_string(start.num_inputs()) + " inputs and " +
                          std::to_string(start.num_outputs()) + " outputs");
  }
  for (int i = 0; i < n_; ++i) {
    if (start.cardinality(i) != spec_.state_space.cardinality(i)) {
      throw InvalidArgument("BayesAdaptiveSpec: start output " + std::to_string(i) +
                            " has cardinality " + std::to_string(start.cardinality(i)) +
                            " but state feature '" + spec_.state_space.variable(i).name + "' has " +
                            std::to_string(spec_.state_space.cardinality(i)));
    }
  }

  // Learned flags.
  const int outputs = num_outputs();
  if (!spec_.learned.empty() && spec_.learned.size() != static_cast<std::size_t>(num_actions)) {
    throw InvalidArgument("BayesAdaptiveSpec: learned has " + std::to_string(spec_.learned.size()) +
                          " rows for " + std::to_string(num_actions) + " actions");
  }
  learned_.assign(static_cast<std::size_t>(num_actions), {});
  learned_flag_.assign(static_cast<std::size_t>(num_actions) * outputs, 0);
  for (int a = 0; a < num_actions; ++a) {
    if (!spec_.learned.empty() && spec_.learned[a].size() != static_cast<std::size_t>(outputs)) {
      throw InvalidArgument("BayesAdaptiveSpec: learned[" + std::to_string(a) + "] has " +
                            std::to_string(spec_.learned[a].size()) + " entries for " +
                            std::to_string(outputs) + " outputs");
    }
    for (int j = 0; j < outputs; ++j) {
      if (spec_.learned.empty() || spec_.learned[a][j]) {
        learned_[a].push_back(j);
        learned_flag_[static_cast<std::size_t>(a) * outputs + j] = 1;
      }
    }
  }

  // Structure priors.
  if (spec_.structure_prior.size() != static_cast<std::size_t>(num_actions)) {
    throw InvalidArgument("BayesAdaptiveSpec: " + std::to_string(spec_.structure_prior.size()) +
                          " structure priors for " + std::to_string(num_actions) + " actions");
  }
  for (int a = 0; a < num_actions; ++a) {
    const auto& prior = spec_.structure_prior[a];
    if (prior.num_inputs() != n_ || prior.num_outputs() != outputs) {
      throw InvalidArgument("BayesAdaptiveSpec: the structure prior of action " +
                            std::to_string(a) + " has " + std::to_string(prior.num_inputs()) +
                            " inputs and " + std::to_string(prior.num_outputs()) +
                            " outputs; want " + std::to_string(n_) + " and " +
                            std::to_string(outputs));
    }
    for (int child = 0; child < outputs; ++child) {
      for (int parent = 0; parent < prior.num_nodes(); ++parent) {
        const double p = prior.edge_probability(parent, child);
        if (!(p > 0.0)) continue;
        const bool obs_into_state = child < n_ && parent >= 2 * n_;
        const bool input_into_obs = child >= n_ && parent < n_;
        if (obs_into_state || input_into_obs) {
          throw InvalidArgument("BayesAdaptiveSpec: the structure prior of action " +
                                std::to_string(a) + " allows the edge " + std::to_string(parent) +
                                " -> output " + std::to_string(child) +
                                (obs_into_state ? " (an observation node into a next-state node)"
                                                : " (a state-at-t node into an observation node)") +
                                "; such edges must have probability 0");
        }
        if (p < 1.0 && !is_learned(a, child)) {
          throw InvalidArgument("BayesAdaptiveSpec: " + family_name(a, child) +
                                " is not learned but has the candidate edge from node " +
                                std::to_string(parent) + " (a known CPT has fixed parents)");
        }
      }
    }
    if (!prior.candidates().empty()) with_candidates_.push_back(a);
    (void)required_structure(a);  // throws when the required edges form a cycle
  }
  build_plans();
}

void BayesAdaptiveModel::build_plans() {
  const int num_actions = spec_.num_actions;
  known_.clear();
  known_.reserve(static_cast<std::size_t>(num_actions));
  for (int a = 0; a < num_actions; ++a) known_.push_back(prior_network(a, required_structure(a)));
  plans_.assign(static_cast<std::size_t>(num_actions), {});
  parents_.clear();
  strides_.clear();
  deterministic_.clear();
  for (int a = 0; a < num_actions; ++a) {
    ActionPlan& plan = plans_[a];
    const auto& prior = spec_.structure_prior[a];
    const auto& st = known_[a].structure();
    for (int j = 0; j < n_; ++j) {
      for (int p = n_; p < 2 * n_; ++p) {
        if (prior.edge_probability(p, j) > 0.0) plan.intra_slice = true;
      }
    }
    for (int j = 0; j < num_outputs(); ++j) {
      if (is_learned(a, j)) {
        (j < n_ ? plan.learned_next : plan.learned_obs).push_back(j);
        continue;
      }
      KnownOutput k;
      k.table = &known_[a].table(j);
      k.output = j;
      k.begin = static_cast<int>(parents_.size());
      const auto ps = st.parents(j);
      const auto ss = st.parent_strides(j);
      parents_.insert(parents_.end(), ps.begin(), ps.end());
      strides_.insert(strides_.end(), ss.begin(), ss.end());
      k.end = static_cast<int>(parents_.size());
      k.det_begin = static_cast<int>(deterministic_.size());
      for (int c = 0; c < k.table->num_configs(); ++c) {
        // The row's only positive value, or -1 (several values, or an empty row: uniform).
        int only = -1;
        int positive = 0;
        for (int v = 0; v < k.table->cardinality(); ++v) {
          if (k.table->count(c, v) > 0.0) {
            only = v;
            ++positive;
          }
        }
        deterministic_.push_back(positive == 1 ? only : -1);
      }
      (j < n_ ? plan.known_next : plan.known_obs).push_back(k);
    }
  }
}

bn::TwoSliceStructure BayesAdaptiveModel::empty_structure() const {
  const auto cards = spec_.state_space.cardinalities();
  const auto obs = spec_.observation_space.cardinalities();
  std::vector<int> inputs(cards.begin(), cards.end());
  std::vector<int> outputs(cards.begin(), cards.end());
  outputs.insert(outputs.end(), obs.begin(), obs.end());
  return bn::TwoSliceStructure(std::move(inputs), std::move(outputs));
}

bn::TwoSliceStructure BayesAdaptiveModel::required_structure(int action) const {
  bn::TwoSliceStructure s = empty_structure();
  spec_.structure_prior[action].add_required_edges(s);
  return s;
}

bn::TwoSliceStructure BayesAdaptiveModel::sample_structure(int action, bn::Rng& rng) const {
  const auto& prior = spec_.structure_prior[action];
  const int outputs = num_outputs();
  std::vector<std::vector<int>> parents(static_cast<std::size_t>(outputs));
  for (int attempt = 0; attempt < 10000; ++attempt) {
    for (auto& p : parents) p.clear();
    for (const bn::Edge& e : prior.required()) parents[e.child].push_back(e.parent);
    for (const bn::Edge& e : prior.candidates()) {
      if (rng.uniform() < prior.edge_probability(e.parent, e.child)) {
        parents[e.child].push_back(e.parent);
      }
    }
    bool within_degree = true;
    for (const auto& p : parents) {
      if (static_cast<int>(p.size()) > prior.max_in_degree()) within_degree = false;
    }
    if (!within_degree) continue;
    bn::TwoSliceStructure s = empty_structure();
    bool acyclic = true;
    for (int j = 0; j < outputs && acyclic; ++j) {
      if (parents[j].empty()) continue;
      try {
        s.set_parents(j, parents[j]);
      } catch (const InvalidArgument&) {
        acyclic = false;
      }
    }
    if (acyclic) return s;
  }
  throw NumericalError(
      "BayesAdaptiveModel::sample_structure: 10000 draws from the structure "
      "prior of action " +
      std::to_string(action) + " were all cyclic or above the in-degree bound");
}

double BayesAdaptiveModel::log_structure_prior(
    std::span<const bn::TwoSliceStructure> graphs) const {
  if (graphs.size() != static_cast<std::size_t>(num_actions())) {
    throw InvalidArgument(
        "BayesAdaptiveModel::log_structure_prior: " + std::to_string(graphs.size()) +
        " graphs for " + std::to_string(num_actions()) + " actions");
  }
  double total = 0.0;
  for (int a = 0; a < num_actions(); ++a) total += spec_.structure_prior[a].log_prior(graphs[a]);
  return total;
}

void BayesAdaptiveModel::prior_counts(int action, int output, std::span<const int> parents,
                                      bn::CountTable& out) const {
  const auto node_cards = [&](int node) {
    if (node < n_) return spec_.state_space.cardinality(node);
    if (node < 2 * n_) return spec_.state_space.cardinality(node - n_);
    return spec_.observation_space.cardinality(node - 2 * n_);
  };
  std::int64_t configs = 1;
  for (int p : parents) {
    if (p < 0 || p >= num_nodes()) {
      throw InvalidArgument("BayesAdaptiveModel::prior_counts: parent node " + std::to_string(p) +
                            " of " + family_name(action, output) + " is out of range");
    }
    configs *= node_cards(p);
    if (configs > (1 << 30)) {
      throw InvalidArgument("BayesAdaptiveModel::prior_counts: " + family_name(action, output) +
                            " has too many parent configurations");
    }
  }
  const int card = node_cards(n_ + output);
  if (out.num_configs() != configs || out.cardinality() != card) {
    out = bn::CountTable(static_cast<int>(configs), card);
  } else {
    out.fill(0.0);
  }
  spec_.prior_counts(action, output, parents, out);
  if (out.num_configs() != configs || out.cardinality() != card) {
    throw InvalidArgument("BayesAdaptiveSpec::prior_counts changed the shape of the table of " +
                          family_name(action, output));
  }
  for (double c : out.data()) {
    if (!(c >= 0.0) || !std::isfinite(c)) {
      throw InvalidArgument("BayesAdaptiveSpec::prior_counts wrote the count " + std::to_string(c) +
                            " for " + family_name(action, output));
    }
  }
}

bn::Network BayesAdaptiveModel::prior_network(int action,
                                              const bn::TwoSliceStructure& graph) const {
  bn::Network network(graph);
  for (int j = 0; j < num_outputs(); ++j) {
    prior_counts(action, j, graph.parents(j), network.table(j));
  }
  return network;
}

void BayesAdaptiveModel::check_network(int action, const bn::Network& network) const {
  const auto& st = network.structure();
  if (st.num_inputs() != n_ || st.num_outputs() != num_outputs()) {
    throw InvalidArgument("BayesAdaptiveModel: the network of action " + std::to_string(action) +
                          " has " + std::to_string(st.num_inputs()) + " inputs and " +
                          std::to_string(st.num_outputs()) + " outputs; want " +
                          std::to_string(n_) + " and " + std::to_string(num_outputs()));
  }
  const bn::TwoSliceStructure empty = empty_structure();
  for (int node = 0; node < st.num_nodes(); ++node) {
    if (st.cardinality(node) != empty.cardinality(node)) {
      throw InvalidArgument("BayesAdaptiveModel: node " + std::to_string(node) + " of action " +
                            std::to_string(action) + "'s network has cardinality " +
                            std::to_string(st.cardinality(node)) + ", want " +
                            std::to_string(empty.cardinality(node)));
    }
  }
}

BayesAdaptiveParticle BayesAdaptiveModel::make_particle(std::vector<bn::Network> models) const {
  if (models.size() != static_cast<std::size_t>(num_actions())) {
    throw InvalidArgument("BayesAdaptiveModel::make_particle: " + std::to_string(models.size()) +
                          " networks for " + std::to_string(num_actions()) + " actions");
  }
  std::vector<SharedNetwork> shared;
  shared.reserve(models.size());
  for (int a = 0; a < num_actions(); ++a) {
    check_network(a, models[a]);
    shared.emplace_back(std::move(models[a]), pool_);
  }
  return make_particle(std::move(shared));
}

BayesAdaptiveParticle BayesAdaptiveModel::make_particle(std::vector<SharedNetwork> models) const {
  if (models.size() != static_cast<std::size_t>(num_actions())) {
    throw InvalidArgument("BayesAdaptiveModel::make_particle: " + std::to_string(models.size()) +
                          " networks for " + std::to_string(num_actions()) + " actions");
  }
  for (int a = 0; a < num_actions(); ++a) {
    if (!models[a]) {
      throw InvalidArgument("BayesAdaptiveModel::make_particle: empty network for action " +
                            std::to_string(a));
    }
    check_network(a, models[a].get());
  }
  BayesAdaptiveParticle x;
  x.n_ = n_;
  x.values_.assign(static_cast<std::size_t>(num_nodes()), 0);
  x.models_ = std::move(models);
  return x;
}

BayesAdaptiveParticle BayesAdaptiveModel::make_prior_particle(
    std::span<const bn::TwoSliceStructure> graphs) const {
  if (graphs.size() != static_cast<std::size_t>(num_actions())) {
    throw InvalidArgument(
        "BayesAdaptiveModel::make_prior_particle: " + std::to_string(graphs.size()) +
        " graphs for " + std::to_string(num_actions()) + " actions");
  }
  std::vector<bn::Network> models;
  models.reserve(graphs.size());
  for (int a = 0; a < num_actions(); ++a) models.push_back(prior_network(a, graphs[a]));
  return make_particle(std::move(models));
}

std::vector<BayesAdaptiveParticle> BayesAdaptiveModel::sample_prior_particles(std::size_t n,
                                                                              PriorGraphs graphs,
                                                                              bn::Rng& rng) const {
  std::vector<BayesAdaptiveParticle> out;
  out.reserve(n);
  // Actions without candidate edges have one possible graph: their prior network is shared by
  // every particle.
  std::vector<SharedNetwork> fixed(static_cast<std::size_t>(num_actions()));
  for (int a = 0; a < num_actions(); ++a) {
    if (graphs == PriorGraphs::required || spec_.structure_prior[a].candidates().empty()) {
      fixed[a] = SharedNetwork(prior_network(a, required_structure(a)), pool_);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<SharedNetwork> models(static_cast<std::size_t>(num_actions()));
    for (int a = 0; a < num_actions(); ++a) {
      models[a] =
          fixed[a] ? fixed[a] : SharedNetwork(prior_network(a, sample_structure(a, rng)), pool_);
    }
    out.push_back(make_particle(std::move(models)));
    reset_state(out.back(), rng);
  }
  return out;
}

}  // namespace fbrl::inference
