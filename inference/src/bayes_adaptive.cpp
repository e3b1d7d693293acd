#include "fbrl/inference/bayes_adaptive.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::inference {

// ---- CountsPool / SharedCounts --------------------------------------------------------

CountsPool::~CountsPool() {
  for (auto& nodes : free_) {
    for (auto* node : nodes) delete node;
  }
}

std::size_t CountsPool::num_free() const {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  for (const auto& nodes : free_) n += nodes.size();
  return n;
}

std::size_t CountsPool::num_created() const {
  std::lock_guard lock(mutex_);
  return created_;
}

namespace {
// The size class of a buffer that must hold `values` doubles: 2^class >= max(values, 8).
std::size_t size_class(std::size_t values) noexcept {
  return static_cast<std::size_t>(std::bit_width(std::max<std::size_t>(values, 8) - 1));
}
}  // namespace

std::size_t CountsPool::class_capacity(std::size_t block_size) noexcept {
  return std::size_t{1} << size_class(block_size);
}

detail::CountsNode* CountsPool::acquire(std::size_t block_size) {
  const std::size_t c = size_class(block_size);
  detail::CountsNode* node = nullptr;
  {
    std::lock_guard lock(mutex_);
    if (free_.size() <= c) free_.resize(c + 1);
    auto& nodes = free_[c];
    if (!nodes.empty()) {
      node = nodes.back();
      nodes.pop_back();
    } else {
      ++created_;
    }
    ++in_use_;
  }
  if (node == nullptr) {
    try {
      node = new detail::CountsNode();
      node->data.reserve(std::size_t{1} << c);
    } catch (...) {
      delete node;
      std::lock_guard lock(mutex_);
      --in_use_;
      --created_;
      throw;
    }
  }
  node->pool = this;
  node->refs.store(1, std::memory_order_relaxed);
  return node;
}

void CountsPool::release(detail::CountsNode* node) noexcept {
  bool last = false;
  {
    std::lock_guard lock(mutex_);
    try {
      // The largest class the buffer can serve (its capacity is at least 2^class).
      const auto c = static_cast<std::size_t>(std::bit_width(node->data.capacity()) - 1);
      if (free_.size() <= c) free_.resize(c + 1);
      free_[c].push_back(node);
    } catch (...) {
      delete node;  // out of memory for the free list: give the node back to the heap instead
    }
    --in_use_;
    last = orphaned_ && in_use_ == 0;
  }
  if (last) delete this;
}

void CountsPool::orphan() noexcept {
  bool last = false;
  {
    std::lock_guard lock(mutex_);
    orphaned_ = true;
    last = in_use_ == 0;
  }
  if (last) delete this;
}

SharedCounts::SharedCounts(std::shared_ptr<const ActionGraph> graph, std::span<const double> counts,
                           const std::shared_ptr<CountsPool>& pool) {
  if (!graph) throw InvalidArgument("SharedCounts: null graph");
  if (counts.size() != graph->block_size()) {
    throw InvalidArgument("SharedCounts: " + std::to_string(counts.size()) +
                          " counts for a block of " + std::to_string(graph->block_size()));
  }
  detail::CountsNode* node = nullptr;
  if (pool) {
    node = pool->acquire(counts.size());
  } else {
    node = new detail::CountsNode();
    node->refs.store(1, std::memory_order_relaxed);
  }
  try {
    node->graph = std::move(graph);
    node->data.assign(counts.begin(), counts.end());
  } catch (...) {
    destroy(node);
    throw;
  }
  node_ = node;
}

void SharedCounts::destroy(detail::CountsNode* node) noexcept {
  CountsPool* pool = std::exchange(node->pool, nullptr);
  node->graph.reset();
  if (pool != nullptr) {
    pool->release(node);  // may delete the pool, with its free nodes, when it was orphaned
  } else {
    delete node;
  }
}

void SharedCounts::reset() noexcept {
  if (node_ != nullptr) {
    if (node_->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) destroy(node_);
    node_ = nullptr;
  }
}

void SharedCounts::clone() {
  detail::CountsNode* fresh = nullptr;
  if (node_->pool) {
    fresh = node_->pool->acquire(node_->data.size());
  } else {
    fresh = new detail::CountsNode();
    fresh->refs.store(1, std::memory_order_relaxed);
  }
  try {
    fresh->graph = node_->graph;
    fresh->data = node_->data;  // copy-assignment: reuses the recycled node's capacity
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
    : spec_(std::move(spec)), pool_(CountsPool::create()) {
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
    plan.known_index.assign(static_cast<std::size_t>(num_outputs()), -1);
    const auto& prior = spec_.structure_prior[a];
    const auto& st = known_[a].structure();
    for (int j = 0; j < n_; ++j) {
      for (int p = n_; p < 2 * n_; ++p) {
        if (prior.edge_probability(p, j) > 0.0) plan.intra_slice = true;
      }
    }
    for (int j = 0; j < num_outputs(); ++j) {
      if (is_learned(a, j)) continue;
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
      auto& list = j < n_ ? plan.known_next : plan.known_obs;
      plan.known_index[j] = static_cast<int>(list.size());
      list.push_back(k);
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
  // The prior is a product over edges restricted to graphs with at most `bound` parents per node
  // and no cycle. The in-degree restriction factorises over nodes, so each node's parent set is
  // drawn exactly from its own restricted product: candidates visited in order, each included
  // with its probability conditioned on the rest still fitting in the remaining budget
  // (fits[i][b] = P(candidates i.. add at most b parents)). Only the acyclicity restriction
  // couples nodes: a cyclic draw is redrawn whole (candidates between inputs and outputs, as in
  // every built-in domain, can never form a cycle).
  const auto& prior = spec_.structure_prior[action];
  const int outputs = num_outputs();
  std::vector<std::vector<int>> parents(static_cast<std::size_t>(outputs));
  std::vector<std::vector<bn::Edge>> candidates(static_cast<std::size_t>(outputs));
  for (const bn::Edge& e : prior.candidates()) candidates[e.child].push_back(e);
  std::vector<int> required(static_cast<std::size_t>(outputs), 0);
  for (const bn::Edge& e : prior.required()) ++required[e.child];
  std::vector<double> fits;
  for (int attempt = 0; attempt < 10000; ++attempt) {
    for (auto& p : parents) p.clear();
    for (const bn::Edge& e : prior.required()) parents[e.child].push_back(e.parent);
    for (int j = 0; j < outputs; ++j) {
      const auto& cand = candidates[j];
      const auto m = static_cast<int>(cand.size());
      const std::int64_t room = static_cast<std::int64_t>(prior.max_in_degree(j)) - required[j];
      if (room < 0) {
        throw InvalidArgument("BayesAdaptiveModel::sample_structure: output " + std::to_string(j) +
                              " of action " + std::to_string(action) +
                              " has more required parents than the in-degree bound " +
                              std::to_string(prior.max_in_degree(j)));
      }
      const int budget = static_cast<int>(std::min<std::int64_t>(room, m));
      if (budget == m) {  // the bound cannot bind: independent edges
        for (const bn::Edge& e : cand) {
          if (rng.uniform() < prior.edge_probability(e.parent, e.child))
            parents[j].push_back(e.parent);
        }
        continue;
      }
      // fits[i * (budget + 1) + b] for i = 0..m, b = 0..budget.
      const auto width = static_cast<std::size_t>(budget + 1);
      fits.assign((static_cast<std::size_t>(m) + 1) * width, 1.0);
      for (int i = m - 1; i >= 0; --i) {
        const double q = prior.edge_probability(cand[i].parent, cand[i].child);
        for (int b = 0; b <= budget; ++b) {
          const double with = b > 0 ? fits[(i + 1) * width + (b - 1)] : 0.0;
          fits[i * width + b] = q * with + (1.0 - q) * fits[(i + 1) * width + b];
        }
      }
      int left = budget;
      for (int i = 0; i < m; ++i) {
        const double here = fits[i * width + left];
        if (left == 0 || !(here > 0.0)) break;
        const double q = prior.edge_probability(cand[i].parent, cand[i].child);
        if (rng.uniform() * here < q * fits[(i + 1) * width + (left - 1)]) {
          parents[j].push_back(cand[i].parent);
          --left;
        }
      }
    }
    bn::TwoSliceStructure s = empty_structure();
    bool acyclic = true;
    for (int j = 0; j < outputs && acyclic; ++j) {
      if (parents[j].empty()) continue;
      std::sort(parents[j].begin(), parents[j].end());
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
      std::to_string(action) + " were all cyclic");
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

void BayesAdaptiveModel::check_network(int action, const bn::TwoSliceStructure& structure) const {
  if (action < 0 || action >= num_actions()) {
    throw InvalidArgument("BayesAdaptiveModel: action " + std::to_string(action) + " outside 0.." +
                          std::to_string(num_actions() - 1));
  }
  const auto& st = structure;
  if (st.num_inputs() != n_ || st.num_outputs() != num_outputs()) {
    throw InvalidArgument("BayesAdaptiveModel: the network of action " + std::to_string(action) +
                          " has " + std::to_string(st.num_inputs()) + " inputs and " +
                          std::to_string(st.num_outputs()) + " outputs; want " +
                          std::to_string(n_) + " and " + std::to_string(num_outputs()));
  }
  const auto& known = known_[action].structure();
  for (int node = 0; node < st.num_nodes(); ++node) {
    if (st.cardinality(node) != known.cardinality(node)) {
      throw InvalidArgument("BayesAdaptiveModel: node " + std::to_string(node) + " of action " +
                            std::to_string(action) + "'s network has cardinality " +
                            std::to_string(st.cardinality(node)) + ", want " +
                            std::to_string(known.cardinality(node)));
    }
  }
  for (int j = 0; j < num_outputs(); ++j) {
    if (is_learned(action, j)) continue;
    const auto a = st.parents(j);
    const auto b = known.parents(j);
    if (!std::equal(a.begin(), a.end(), b.begin(), b.end())) {
      throw InvalidArgument("BayesAdaptiveModel: " + family_name(action, j) +
                            " is not learned, so its parents are fixed, but the network gives "
                            "it different ones");
    }
  }
}

std::shared_ptr<const ActionGraph> BayesAdaptiveModel::action_graph(
    int action, const bn::TwoSliceStructure& structure) const {
  check_network(action, structure);
  std::vector<int> key{action};
  for (int j = 0; j < num_outputs(); ++j) {
    const auto ps = structure.parents(j);
    key.push_back(static_cast<int>(ps.size()));
    key.insert(key.end(), ps.begin(), ps.end());
  }
  {
    std::lock_guard lock(graphs_mutex_);
    auto it = graphs_.find(key);
    if (it != graphs_.end()) {
      if (auto g = it->second.lock()) return g;
    }
  }
  // Build outside the lock (the prior-counts callback may be slow).
  std::shared_ptr<ActionGraph> g(new ActionGraph());
  g->action_ = action;
  g->structure_ = structure;
  g->learned_index_.assign(static_cast<std::size_t>(num_outputs()), -1);
  std::int64_t offset = 0;
  for (int j : learned_[action]) {
    ActionGraph::LearnedOutput l;
    l.output = j;
    l.cardinality = structure.cardinality(structure.output_node(j));
    l.num_configs = structure.num_parent_configs(j);
    l.counts = offset;
    offset += static_cast<std::int64_t>(l.num_configs) * l.cardinality;
    l.totals = offset;
    offset += l.num_configs;
    l.parents_begin = static_cast<int>(g->parents_.size());
    const auto ps = structure.parents(j);
    const auto ss = structure.parent_strides(j);
    g->parents_.insert(g->parents_.end(), ps.begin(), ps.end());
    g->strides_.insert(g->strides_.end(), ss.begin(), ss.end());
    l.parents_end = static_cast<int>(g->parents_.size());
    g->learned_index_[j] = static_cast<int>(g->learned_.size());
    g->learned_.push_back(l);
  }
  g->prior_block_.assign(static_cast<std::size_t>(offset), 0.0);
  bn::CountTable table;
  for (const auto& l : g->learned_) {
    prior_counts(action, l.output, structure.parents(l.output), table);
    for (int c = 0; c < l.num_configs; ++c) {
      const auto row = table.row(c);
      std::copy(row.begin(), row.end(),
                g->prior_block_.begin() + l.counts + static_cast<std::int64_t>(c) * l.cardinality);
      g->prior_block_[static_cast<std::size_t>(l.totals + c)] = table.total(c);
    }
  }
  std::lock_guard lock(graphs_mutex_);
  auto& slot = graphs_[key];
  if (auto existing = slot.lock()) return existing;
  slot = g;
  if (graphs_.size() >= graphs_purge_at_) {
    for (auto it = graphs_.begin(); it != graphs_.end();) {
      it = it->second.expired() ? graphs_.erase(it) : std::next(it);
    }
    graphs_purge_at_ = 2 * graphs_.size() + 64;
  }
  return g;
}

BayesAdaptiveParticle BayesAdaptiveModel::make_particle(
    std::span<const bn::Network> networks) const {
  if (networks.size() != static_cast<std::size_t>(num_actions())) {
    throw InvalidArgument("BayesAdaptiveModel::make_particle: " + std::to_string(networks.size()) +
                          " networks for " + std::to_string(num_actions()) + " actions");
  }
  std::vector<SharedCounts> models;
  models.reserve(networks.size());
  std::vector<double> block;
  for (int a = 0; a < num_actions(); ++a) {
    auto g = action_graph(a, networks[a].structure());
    block.assign(g->block_size(), 0.0);
    for (const auto& l : g->learned()) {
      const bn::CountTable& t = networks[a].table(l.output);
      for (int c = 0; c < l.num_configs; ++c) {
        const auto row = t.row(c);
        std::copy(row.begin(), row.end(),
                  block.begin() + l.counts + static_cast<std::int64_t>(c) * l.cardinality);
        block[static_cast<std::size_t>(l.totals + c)] = t.total(c);
      }
    }
    models.emplace_back(std::move(g), block, pool_);
  }
  return make_particle(std::move(models));
}

BayesAdaptiveParticle BayesAdaptiveModel::make_particle(std::vector<SharedCounts> models) const {
  if (models.size() != static_cast<std::size_t>(num_actions())) {
    throw InvalidArgument("BayesAdaptiveModel::make_particle: " + std::to_string(models.size()) +
                          " models for " + std::to_string(num_actions()) + " actions");
  }
  for (int a = 0; a < num_actions(); ++a) {
    if (!models[a] || models[a].graph().action() != a ||
        models[a].graph().learned().size() != learned_[a].size()) {
      throw InvalidArgument("BayesAdaptiveModel::make_particle: the model of action " +
                            std::to_string(a) + " is empty or belongs to another action");
    }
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
  std::vector<SharedCounts> models;
  models.reserve(graphs.size());
  for (int a = 0; a < num_actions(); ++a) {
    auto g = action_graph(a, graphs[a]);
    const auto prior = g->prior_block();
    models.emplace_back(std::move(g), prior, pool_);
  }
  return make_particle(std::move(models));
}

std::vector<BayesAdaptiveParticle> BayesAdaptiveModel::sample_prior_particles(std::size_t n,
                                                                              PriorGraphs graphs,
                                                                              bn::Rng& rng) const {
  std::vector<BayesAdaptiveParticle> out;
  out.reserve(n);
  // Particles with the same graph share their prior counts (copy-on-write).
  std::map<const ActionGraph*, SharedCounts> shared;
  const auto prior_of = [&](int a, const bn::TwoSliceStructure& s) {
    auto g = action_graph(a, s);
    auto it = shared.find(g.get());
    if (it == shared.end()) {
      const auto prior = g->prior_block();
      const ActionGraph* key = g.get();
      it = shared.emplace(key, SharedCounts(std::move(g), prior, pool_)).first;
    }
    return it->second;
  };
  std::vector<bn::TwoSliceStructure> required;
  for (int a = 0; a < num_actions(); ++a) required.push_back(required_structure(a));
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<SharedCounts> models;
    models.reserve(static_cast<std::size_t>(num_actions()));
    for (int a = 0; a < num_actions(); ++a) {
      const bool fixed =
          graphs == PriorGraphs::required || spec_.structure_prior[a].candidates().empty();
      models.push_back(fixed ? prior_of(a, required[a]) : prior_of(a, sample_structure(a, rng)));
    }
    out.push_back(make_particle(std::move(models)));
    reset_state(out.back(), rng);
  }
  return out;
}

double BayesAdaptiveModel::count(const BayesAdaptiveParticle& x, int action, int output, int config,
                                 int value) const {
  const ActionGraph& g = x.action_graph(action);
  const int li = g.learned_index(output);
  if (li < 0) return known_[action].table(output).count(config, value);
  const auto& l = g.learned()[li];
  return x.counts(action)[static_cast<std::size_t>(
      l.counts + static_cast<std::int64_t>(config) * l.cardinality + value)];
}

double BayesAdaptiveModel::total(const BayesAdaptiveParticle& x, int action, int output,
                                 int config) const {
  const ActionGraph& g = x.action_graph(action);
  const int li = g.learned_index(output);
  if (li < 0) return known_[action].table(output).total(config);
  return x.counts(action)[static_cast<std::size_t>(g.learned()[li].totals + config)];
}

bn::CountTable BayesAdaptiveModel::table(const BayesAdaptiveParticle& x, int action,
                                         int output) const {
  const ActionGraph& g = x.action_graph(action);
  const int li = g.learned_index(output);
  if (li < 0) return known_[action].table(output);
  const auto& l = g.learned()[li];
  bn::CountTable t(l.num_configs, l.cardinality);
  const auto block = x.counts(action);
  for (int c = 0; c < l.num_configs; ++c) {
    t.set_row(c, block.subspan(static_cast<std::size_t>(l.counts + static_cast<std::int64_t>(c) *
                                                                       l.cardinality),
                               static_cast<std::size_t>(l.cardinality)));
  }
  return t;
}

bn::Network BayesAdaptiveModel::network(const BayesAdaptiveParticle& x, int action) const {
  bn::Network net(x.graph(action));
  for (int j = 0; j < num_outputs(); ++j) net.table(j) = table(x, action, j);
  return net;
}

}  // namespace fbrl::inference
