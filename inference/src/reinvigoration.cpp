#include "fbrl/inference/reinvigoration.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "fbrl/bn/edit.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/inference/log_math.hpp"

#if defined(FBRL_WITH_TBB)
#include <tbb/parallel_for.h>
#endif

namespace fbrl::inference {

// ---- Building blocks --------------------------------------------------------------------

void sample_dirichlet_rows(const bn::CountTable& counts, bn::Rng& rng, bn::CountTable& out) {
  counts.sample_dirichlet(rng, out);
  for (int e = 0; e < counts.num_configs(); ++e) {
    if (counts.total(e) > 0.0) continue;
    const int k = counts.cardinality();
    const int vertex = static_cast<int>(rng.below(static_cast<std::uint64_t>(k)));
    for (int v = 0; v < k; ++v) out.set(e, v, v == vertex ? 1.0 : 0.0);
  }
}

// ---- The graph move ---------------------------------------------------------------------

struct BayesAdaptiveGibbs::GraphMove {
  using edit_type = GraphEdit;
  BayesAdaptiveGibbs* chain;

  MhProposal<GraphEdit> propose(const BayesAdaptiveGibbs&, bn::Rng& rng) {
    const auto actions = chain->model_->actions_with_candidates();
    const int a = actions[static_cast<std::size_t>(rng.below(actions.size()))];
    const auto& spec = chain->model_->spec();
    const auto& prior = spec.structure_prior[a];
    const double p_reverse = spec.proposal.reverse_probability;
    const bool reverse = p_reverse > 0.0 && rng.uniform() < p_reverse;
    const bn::Proposal p = reverse ? bn::propose_reverse(chain->graphs_[a], prior, rng)
                                   : bn::propose_toggle(chain->graphs_[a], prior, rng);
    MhProposal<GraphEdit> out;
    out.edit = GraphEdit{a, p.edit};
    out.log_proposal_ratio = p.log_proposal_ratio;
    out.valid = p.legal;
    return out;
  }

  // One family's BD change when `output`'s parents go from its current set to the current set
  // with `add` added (add >= 0) and `remove` removed (remove >= 0).
  double family_delta(int action, int output, int add, int remove) {
    const auto old_parents = chain->graphs_[action].parents(output);
    auto& fresh = chain->parents_scratch_;
    fresh.clear();
    for (int p : old_parents) {
      if (p != remove) fresh.push_back(p);
    }
    if (add >= 0) fresh.insert(std::upper_bound(fresh.begin(), fresh.end(), add), add);
    const double before = chain->family_score(action, output, old_parents);
    const double after = chain->family_score(action, output, fresh);
    return log_ratio(after, before);
  }

  double log_target_delta(const BayesAdaptiveGibbs&, const GraphEdit& e) {
    const int a = e.action;
    const auto& graph = chain->graphs_[a];
    const double prior_delta =
        chain->model_->spec().structure_prior[a].log_prior_delta(graph, e.edit);
    if (prior_delta == kLogZero) return kLogZero;
    double delta = prior_delta;
    switch (e.edit.kind) {
      case bn::EditKind::kAdd:
        delta += family_delta(a, e.edit.child, e.edit.parent, -1);
        break;
      case bn::EditKind::kRemove:
        delta += family_delta(a, e.edit.child, -1, e.edit.parent);
        break;
      case bn::EditKind::kReverse: {
        // parent -> child becomes child -> parent (both outputs).
        const int n = graph.num_inputs();
        delta += family_delta(a, e.edit.child, -1, e.edit.parent);
        delta += family_delta(a, e.edit.parent - n, graph.output_node(e.edit.child), -1);
        break;
      }
    }
    return delta;
  }

  void apply(BayesAdaptiveGibbs&, const GraphEdit& e) {
    const int n = chain->n_;
    bool next_state = e.edit.child < n;
    bool observation = e.edit.child >= n;
    if (e.edit.kind == bn::EditKind::kReverse) {
      const int other = e.edit.parent - n;  // the parent is an output node
      next_state = next_state || other < n;
      observation = observation || other >= n;
    }
    bn::apply_edit(chain->graphs_[e.action], e.edit);
    chain->rebuild_networks(e.action, next_state, observation);
  }
};

// ---- BayesAdaptiveGibbs -----------------------------------------------------------------

BayesAdaptiveGibbs::BayesAdaptiveGibbs(const BayesAdaptiveModel& model, const History& history,
                                       GibbsOptions options)
    : model_(&model),
      history_(&history),
      options_(options),
      hmm_(model.state_cardinalities(), model.observation_cardinalities(), model.num_actions(),
           model.spec().start, history, model.spec().evidence),
      n_(model.num_state_features()),
      m_(model.num_observation_features()),
      num_actions_(model.num_actions()) {
  if (options.graph_moves_per_iteration < 0) {
    throw InvalidArgument("GibbsOptions::graph_moves_per_iteration must be >= 0");
  }
  const int episodes = history.num_episodes();
  seq_begin_.resize(static_cast<std::size_t>(episodes));
  std::int64_t total = 0;
  std::int64_t longest = 0;
  for (int e = 0; e < episodes; ++e) {
    seq_begin_[e] = total;
    total += history.episode_length(e) + 1;
    longest = std::max(longest, history.episode_length(e) + 1);
  }
  seq_.assign(static_cast<std::size_t>(total), 0);
  seq_scratch_.assign(static_cast<std::size_t>(longest), 0);
  rows_.assign(static_cast<std::size_t>(num_actions_), {});
  graphs_.resize(static_cast<std::size_t>(num_actions_));
  counts_.resize(static_cast<std::size_t>(num_actions_));
  theta_.resize(static_cast<std::size_t>(num_actions_));
  kernel_dirty_.assign(static_cast<std::size_t>(num_actions_), 1);
  emission_dirty_.assign(static_cast<std::size_t>(num_actions_), 1);
  fixed_.resize(static_cast<std::size_t>(num_actions_));
}

const bn::CountTable& BayesAdaptiveGibbs::prior_table(int action, int output,
                                                      std::span<const int> parents) {
  const int key = action * model_->num_outputs() + output;
  auto it = priors_.find(bn::FamilyView{key, parents});
  if (it != priors_.end()) return it->second;
  bn::CountTable table;
  model_->prior_counts(action, output, parents, table);
  auto [pos, inserted] = priors_.emplace(
      bn::FamilyKey{key, std::vector<int>(parents.begin(), parents.end())}, std::move(table));
  return pos->second;
}

void BayesAdaptiveGibbs::count_family(int action, int output, std::span<const int> parents,
                                      std::vector<double>& hist) const {
  const auto node_cardinality = [&](int node) {
    const auto cards = model_->state_cardinalities();
    if (node < 2 * n_) return cards[node % n_];
    return model_->observation_cardinalities()[node - 2 * n_];
  };
  const int card = node_cardinality(n_ + output);
  int configs = 1;
  for (int p : parents) configs *= node_cardinality(p);
  hist.assign(static_cast<std::size_t>(configs) * card, 0.0);
  const auto& rows = rows_[action];
  const std::size_t width = static_cast<std::size_t>(2 * n_ + m_);
  const std::size_t num_parents = parents.size();
  // Mixed-radix strides, first parent most significant (bn's convention).
  int strides[64];
  std::vector<int> big;
  int* stride = strides;
  if (num_parents > 64) {
    big.resize(num_parents);
    stride = big.data();
  }
  int s = 1;
  for (std::size_t k = num_parents; k-- > 0;) {
    stride[k] = s;
    s *= node_cardinality(parents[k]);
  }
  const int node = n_ + output;
  for (std::size_t r = 0; r + width <= rows.size(); r += width) {
    const int* row = rows.data() + r;
    int config = 0;
    for (std::size_t k = 0; k < num_parents; ++k) config += row[parents[k]] * stride[k];
    hist[static_cast<std::size_t>(config) * card + row[node]] += 1.0;
  }
}

double BayesAdaptiveGibbs::family_score(int action, int output, std::span<const int> parents) {
  const bn::CountTable& prior = prior_table(action, output, parents);
  count_family(action, output, parents, hist_);
  return bn::bd_family_score(prior, hist_);
}

void BayesAdaptiveGibbs::add_row(bn::Network& network, int action, std::span<const int> row) const {
  const auto& st = network.structure();
  for (int j : model_->learned_outputs(action)) {
    network.table(j).add(st.parent_config(j, row), row[n_ + j]);
  }
}

void BayesAdaptiveGibbs::rebuild_networks(int action, bool transitions_changed,
                                          bool observations_changed) {
  const bn::TwoSliceStructure& graph = graphs_[action];
  counts_[action] = bn::Network(graph);
  theta_[action] = bn::Network(graph);
  const int outputs = model_->num_outputs();
  for (int j = 0; j < outputs; ++j) {
    const bn::CountTable& prior = prior_table(action, j, graph.parents(j));
    counts_[action].table(j) = prior;
    theta_[action].table(j) = prior;
  }
  const auto& rows = rows_[action];
  const std::size_t width = static_cast<std::size_t>(2 * n_ + m_);
  for (std::size_t r = 0; r + width <= rows.size(); r += width) {
    add_row(counts_[action], action, std::span<const int>(rows.data() + r, width));
  }
  if (transitions_changed) kernel_dirty_[action] = 1;
  if (observations_changed) emission_dirty_[action] = 1;
}

void BayesAdaptiveGibbs::recount() {
  for (auto& r : rows_) r.clear();
  const History& h = *history_;
  for (int e = 0; e < h.num_episodes(); ++e) {
    const std::int64_t g0 = h.episode_begin(e);
    const auto steps = h.episode_length(e);
    const int* seq = seq_.data() + seq_begin_[e];
    for (std::int64_t i = 1; i <= steps; ++i) {
      const std::int64_t g = g0 + i - 1;
      const int a = h.action(g);
      if (model_->learned_outputs(a).empty()) continue;
      auto& rows = rows_[a];
      const auto s = hmm_.decode(seq[i - 1]);
      const auto s_next = hmm_.decode(seq[i]);
      const auto o = h.observation(g);
      rows.insert(rows.end(), s.begin(), s.end());
      rows.insert(rows.end(), s_next.begin(), s_next.end());
      rows.insert(rows.end(), o.begin(), o.end());
    }
  }
  const std::size_t width = static_cast<std::size_t>(2 * n_ + m_);
  for (int a = 0; a < num_actions_; ++a) {
    const auto learned = model_->learned_outputs(a);
    if (learned.empty()) continue;
    const auto& graph = graphs_[a];
    for (int j : learned) counts_[a].table(j) = prior_table(a, j, graph.parents(j));
    const auto& rows = rows_[a];
    for (std::size_t r = 0; r + width <= rows.size(); r += width) {
      add_row(counts_[a], a, std::span<const int>(rows.data() + r, width));
    }
  }
}

void BayesAdaptiveGibbs::draw_parameters(bn::Rng& rng, bool expected) {
  for (int a = 0; a < num_actions_; ++a) {
    for (int j : model_->learned_outputs(a)) {
      if (expected) {
        theta_[a].table(j) = counts_[a].table(j);
      } else {
        sample_dirichlet_rows(counts_[a].table(j), rng, theta_[a].table(j));
      }
      (j < n_ ? kernel_dirty_ : emission_dirty_)[a] = 1;
    }
  }
}

void BayesAdaptiveGibbs::draw_parameters_from(const BayesAdaptiveParticle& particle, bn::Rng& rng,
                                              bool expected) {
  for (int a = 0; a < num_actions_; ++a) {
    for (int j : model_->learned_outputs(a)) {
      const bn::CountTable source = model_->table(particle, a, j);
      if (expected) {
        theta_[a].table(j) = source;
      } else {
        sample_dirichlet_rows(source, rng, theta_[a].table(j));
      }
      (j < n_ ? kernel_dirty_ : emission_dirty_)[a] = 1;
    }
  }
}

void BayesAdaptiveGibbs::push_models() {
  const int used = history_->num_actions_used();
  for (int a = 0; a < used; ++a) {
    if (!kernel_dirty_[a] && !emission_dirty_[a]) continue;
    hmm_.set_action_model(a, theta_[a], kernel_dirty_[a] != 0, emission_dirty_[a] != 0);
    kernel_dirty_[a] = 0;
    emission_dirty_[a] = 0;
  }
}

bool BayesAdaptiveGibbs::sample_sequences(bn::Rng& rng, bool keep_on_failure, int extra_draws) {
  push_models();
  if (extra_seq_.size() < static_cast<std::size_t>(extra_draws)) {
    extra_seq_.resize(static_cast<std::size_t>(extra_draws));
  }
  for (int j = 0; j < extra_draws; ++j) extra_seq_[j].resize(seq_.size());
  outputs_.resize(static_cast<std::size_t>(extra_draws) + 1);
  double ll = 0.0;
  const History& h = *history_;
  for (int e = 0; e < h.num_episodes(); ++e) {
    const auto len = static_cast<std::size_t>(h.episode_length(e) + 1);
    const auto begin = static_cast<std::size_t>(seq_begin_[e]);
    outputs_[0] = std::span<int>(seq_scratch_.data(), len);
    for (int j = 0; j < extra_draws; ++j)
      outputs_[j + 1] = std::span<int>(extra_seq_[j]).subspan(begin, len);
    const HmmResult r = hmm_.sample_many(e, rng, outputs_);
    if (r.ok()) {
      std::copy(outputs_[0].begin(), outputs_[0].end(),
                seq_.begin() + static_cast<std::ptrdiff_t>(begin));
      ll += r.log_likelihood;
    } else {
      if (!keep_on_failure) return false;
      ++ffbs_failures_;
      for (int j = 0; j < extra_draws; ++j) {
        std::copy_n(seq_.begin() + static_cast<std::ptrdiff_t>(begin), len,
                    outputs_[j + 1].begin());
      }
    }
  }
  log_likelihood_ = ll;
  return true;
}

bool BayesAdaptiveGibbs::start_from(std::span<const bn::TwoSliceStructure> graphs,
                                    const BayesAdaptiveParticle* particle, bn::Rng& rng) {
  if (graphs.size() != static_cast<std::size_t>(num_actions_)) {
    throw InvalidArgument("BayesAdaptiveGibbs::initialize: " + std::to_string(graphs.size()) +
                          " graphs for " + std::to_string(num_actions_) + " actions");
  }
  if (model_->log_structure_prior(graphs) == kLogZero) {
    throw InvalidArgument(
        "BayesAdaptiveGibbs::initialize: a graph is not admitted by its structure prior");
  }
  initialized_ = false;
  for (auto& r : rows_) r.clear();
  for (int a = 0; a < num_actions_; ++a) {
    graphs_[a] = graphs[a];
    rebuild_networks(a);
  }
  const bool expected = options_.parameters == ParameterUpdate::expected_counts;
  const auto attempt = [&](auto&& set_parameters) {
    set_parameters();
    if (!sample_sequences(rng, false)) return false;
    recount();
    // The sequences fit theta, but the chain must start where the collapsed posterior is
    // positive: no datum in a cell of prior count 0 and no mixed data in an all-zero prior row
    // (an expected-CPT fallback reads such a row as uniform).
    for (int a = 0; a < num_actions_; ++a) {
      for (int j : model_->learned_outputs(a)) {
        if (family_score(a, j, graphs_[a].parents(j)) == kLogZero) return false;
      }
    }
    initialized_ = true;
    return true;
  };
  if (particle != nullptr) {
    if (attempt([&] { draw_parameters_from(*particle, rng, expected); })) return true;
    if (!expected && attempt([&] { draw_parameters_from(*particle, rng, true); })) return true;
  }
  // counts_ hold the prior here (rows_ are empty until the first successful sweep).
  for (int k = 0; k < 4; ++k) {
    if (attempt([&] { draw_parameters(rng, expected); })) return true;
  }
  return attempt([&] { draw_parameters(rng, true); });
}

bool BayesAdaptiveGibbs::initialize(std::span<const bn::TwoSliceStructure> graphs, bn::Rng& rng) {
  return start_from(graphs, nullptr, rng);
}

bool BayesAdaptiveGibbs::initialize(const BayesAdaptiveParticle& particle, bn::Rng& rng) {
  if (particle.num_actions() != num_actions_) {
    throw InvalidArgument("BayesAdaptiveGibbs::initialize: the particle has " +
                          std::to_string(particle.num_actions()) + " networks for " +
                          std::to_string(num_actions_) + " actions");
  }
  std::vector<bn::TwoSliceStructure> graphs;
  graphs.reserve(static_cast<std::size_t>(num_actions_));
  for (int a = 0; a < num_actions_; ++a) graphs.push_back(particle.graph(a));
  return start_from(graphs, &particle, rng);
}

void BayesAdaptiveGibbs::update_graphs_and_parameters(bn::Rng& rng) {
  // 1. G | sequences.
  if (!model_->actions_with_candidates().empty()) {
    GraphMove move{this};
    for (int k = 0; k < options_.graph_moves_per_iteration; ++k) {
      metropolis_hastings_step(*this, move, rng, stats_);
    }
  }
  // 2. theta | G, sequences.
  draw_parameters(rng, options_.parameters == ParameterUpdate::expected_counts);
}

void BayesAdaptiveGibbs::iterate(bn::Rng& rng) {
  if (!initialized_) throw InvalidArgument("BayesAdaptiveGibbs::iterate: not initialised");
  update_graphs_and_parameters(rng);
  // 3. sequences | theta, G, history.
  sample_sequences(rng, true);
  recount();
  ++iterations_;
}

void BayesAdaptiveGibbs::iterate_and_draw(bn::Rng& rng, int draws,
                                          std::vector<BayesAdaptiveParticle>& out) {
  if (!initialized_) {
    throw InvalidArgument("BayesAdaptiveGibbs::iterate_and_draw: not initialised");
  }
  if (draws < 1) {
    throw InvalidArgument("BayesAdaptiveGibbs::iterate_and_draw: draws must be >= 1, got " +
                          std::to_string(draws));
  }
  update_graphs_and_parameters(rng);
  sample_sequences(rng, true, draws - 1);
  // The extra sets first (each swapped in, counted, turned into a particle), then the chain's own.
  for (int j = 0; j < draws - 1; ++j) {
    seq_.swap(extra_seq_[j]);
    recount();
    out.push_back(make_particle(rng));
    seq_.swap(extra_seq_[j]);
  }
  recount();
  out.push_back(make_particle(rng));
  ++iterations_;
}

std::span<const int> BayesAdaptiveGibbs::states(int episode) const {
  if (episode < 0 || episode >= history_->num_episodes()) {
    throw InvalidArgument("BayesAdaptiveGibbs::states: episode " + std::to_string(episode) +
                          " out of range");
  }
  return {seq_.data() + seq_begin_[episode],
          static_cast<std::size_t>(history_->episode_length(episode) + 1)};
}

std::int32_t BayesAdaptiveGibbs::current_state() const {
  const int episodes = history_->num_episodes();
  if (episodes == 0) return -1;
  const auto steps = history_->episode_length(episodes - 1);
  if (steps == 0) return -1;
  return seq_[static_cast<std::size_t>(seq_begin_[episodes - 1] + steps)];
}

BayesAdaptiveParticle BayesAdaptiveGibbs::make_particle(bn::Rng& rng) {
  if (!initialized_) throw InvalidArgument("BayesAdaptiveGibbs::make_particle: not initialised");
  BayesAdaptiveParticle x = model_->make_particle(counts_);
  for (int a = 0; a < num_actions_; ++a) {
    if (!model_->learned_outputs(a).empty()) continue;
    // Actions without learned outputs have one graph and no counts: share one handle.
    if (!fixed_[a]) fixed_[a] = x.shared_counts(a);
    x.shared_counts(a) = fixed_[a];
  }
  const std::int32_t s = current_state();
  if (s < 0) {
    model_->sample_start_state(x.mutable_state(), rng);
  } else {
    const auto values = hmm_.decode(s);
    std::copy(values.begin(), values.end(), x.mutable_state().begin());
  }
  return x;
}

// ---- reinvigorate -----------------------------------------------------------------------

ReinvigorationResult reinvigorate(const BayesAdaptiveModel& model, const History& history,
                                  std::span<const BayesAdaptiveParticle> current,
                                  std::span<const double> weights,
                                  const ReinvigorationOptions& options, bn::Rng& rng) {
  if (options.chains < 1 || options.burn_in < 0 || options.thinning < 1 ||
      options.draws_per_iteration < 1) {
    throw InvalidArgument(
        "ReinvigorationOptions: need chains >= 1, burn_in >= 0, thinning >= 1, "
        "draws_per_iteration >= 1");
  }
  if (!weights.empty() && weights.size() != current.size()) {
    throw InvalidArgument("reinvigorate: " + std::to_string(weights.size()) + " weights for " +
                          std::to_string(current.size()) + " particles");
  }
  const std::size_t total = options.num_particles > 0 ? options.num_particles : current.size();
  if (total == 0) {
    throw InvalidArgument(
        "reinvigorate: no particles requested (num_particles = 0 and the "
        "current belief is empty)");
  }
  double weight_sum = 0.0;
  for (double w : weights) weight_sum += w;
  const int chains = static_cast<int>(std::min<std::size_t>(options.chains, total));
  const std::uint64_t root = rng();

  struct ChainOutput {
    bool ok = false;
    std::vector<BayesAdaptiveParticle> particles;
    MhStatistics stats;
    std::int64_t iterations = 0;
    std::int64_t failures = 0;
    double ll_sum = 0.0;
  };
  std::vector<ChainOutput> outputs(static_cast<std::size_t>(chains));

  const auto run_chain = [&](int c) {
    bn::Rng engine(bn::derive_seed(root, static_cast<std::uint64_t>(c)));
    BayesAdaptiveGibbs chain(model, history, options.gibbs);
    bool ok = false;
    if (options.start == ChainStart::particles && !current.empty()) {
      const std::size_t tries = std::min<std::size_t>(8, current.size());
      for (std::size_t t = 0; t < tries && !ok; ++t) {
        std::size_t index = 0;
        if (weight_sum > 0.0) {
          double u = engine.uniform() * weight_sum;
          index = current.size() - 1;
          for (std::size_t i = 0; i < current.size(); ++i) {
            if (u < weights[i]) {
              index = i;
              break;
            }
            u -= weights[i];
          }
        } else {
          index = static_cast<std::size_t>(engine.below(current.size()));
        }
        ok = chain.initialize(current[index], engine);
      }
    }
    std::vector<bn::TwoSliceStructure> graphs(static_cast<std::size_t>(model.num_actions()));
    const auto required = [&] {
      for (int a = 0; a < model.num_actions(); ++a) graphs[a] = model.required_structure(a);
      return chain.initialize(graphs, engine);
    };
    if (!ok && options.start == ChainStart::prior_required) ok = required();
    for (int t = 0; t < 8 && !ok; ++t) {
      for (int a = 0; a < model.num_actions(); ++a) graphs[a] = model.sample_structure(a, engine);
      ok = chain.initialize(graphs, engine);
    }
    if (!ok) ok = required();
    ChainOutput& out = outputs[static_cast<std::size_t>(c)];
    if (!ok) return;
    out.ok = true;
    const std::size_t count =
        total / static_cast<std::size_t>(chains) + (static_cast<std::size_t>(c) < total % chains);
    out.particles.reserve(count);
    for (int i = 0; i < options.burn_in; ++i) chain.iterate(engine);
    while (out.particles.size() < count) {
      for (int t = 1; t < options.thinning; ++t) chain.iterate(engine);
      const std::size_t left = count - out.particles.size();
      const int draws = static_cast<int>(
          std::min<std::size_t>(left, static_cast<std::size_t>(options.draws_per_iteration)));
      chain.iterate_and_draw(engine, draws, out.particles);
      out.ll_sum += draws * chain.log_likelihood();
    }
    out.stats = chain.graph_statistics();
    out.iterations = chain.iterations();
    out.failures = chain.ffbs_failures();
  };

#if defined(FBRL_WITH_TBB)
  if (options.parallel && chains > 1) {
    tbb::parallel_for(0, chains, [&](int c) { run_chain(c); });
  } else {
    for (int c = 0; c < chains; ++c) run_chain(c);
  }
#else
  for (int c = 0; c < chains; ++c) run_chain(c);
#endif

  ReinvigorationResult result;
  int failed = 0;
  double ll_sum = 0.0;
  for (auto& out : outputs) {
    if (!out.ok) {
      ++failed;
      continue;
    }
    for (auto& p : out.particles) result.particles.push_back(std::move(p));
    result.graph_moves += out.stats;
    result.iterations += out.iterations;
    result.ffbs_failures += out.failures;
    ll_sum += out.ll_sum;
  }
  result.status = failed == 0        ? ReinvigorationStatus::ok
                  : failed == chains ? ReinvigorationStatus::impossible
                                     : ReinvigorationStatus::partial;
  if (!result.particles.empty()) {
    result.mean_log_likelihood = ll_sum / static_cast<double>(result.particles.size());
    model.prepare_storage(result.particles);
  }
  return result;
}

// ---- BayesAdaptiveBelief ----------------------------------------------------------------

BayesAdaptiveBelief::BayesAdaptiveBelief(std::shared_ptr<const BayesAdaptiveModel> model,
                                         BayesAdaptiveBeliefOptions options)
    : model_(std::move(model)),
      options_(options),
      filter_(BayesAdaptivePropagator(model_), options.filter),
      history_(model_ ? model_->num_observation_features() : 0) {
  if (options_.num_particles == 0) {
    throw InvalidArgument("BayesAdaptiveBeliefOptions::num_particles must be >= 1");
  }
}

void BayesAdaptiveBelief::reset(bn::Rng& rng) {
  filter_.assign(
      model_->sample_prior_particles(options_.num_particles, options_.prior_graphs, rng));
  history_.clear();
  reinvigorations_ = 0;
}

void BayesAdaptiveBelief::begin_episode(bn::Rng& rng) {
  if (filter_.empty()) reset(rng);
  history_.begin_episode();
  for (auto& x : filter_.mutable_particles()) model_->reset_state(x, rng);
}

ReinvigorationResult BayesAdaptiveBelief::reinvigorate_now(bn::Rng& rng) {
  ReinvigorationOptions opts = options_.reinvigoration;
  if (opts.num_particles == 0) opts.num_particles = options_.num_particles;
  ReinvigorationResult r =
      reinvigorate(*model_, history_, filter_.particles(), filter_.weights(), opts, rng);
  if (!r.particles.empty()) {
    filter_.assign(std::move(r.particles));
    r.particles.clear();
    ++reinvigorations_;
  } else {
    filter_.reset_log_likelihood();
  }
  return r;
}

BeliefUpdateResult BayesAdaptiveBelief::update(int action, const Percept& percept, bn::Rng& rng) {
  if (filter_.empty()) reset(rng);
  history_.add(action, percept);
  BeliefUpdateResult result;
  result.filter = filter_.update(action, percept, rng);
  if (options_.reinvigorate && filter_.log_likelihood() < options_.threshold) {
    const ReinvigorationResult r = reinvigorate_now(rng);
    result.reinvigorated = r.status != ReinvigorationStatus::impossible;
    result.reinvigoration = r.status;
  }
  return result;
}

}  // namespace fbrl::inference
