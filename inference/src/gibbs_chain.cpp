#include "fbrl/inference/gibbs_chain.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

#include "fbrl/bn/edit.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/inference/log_math.hpp"

namespace fbrl::inference {

void sample_dirichlet_row(const bn::CountTable& counts, int config, bn::Rng& rng,
                          bn::CountTable& out) {
  if (counts.total(config) > 0.0) {
    counts.sample_dirichlet_row(config, rng, out);
    return;
  }
  const int k = counts.cardinality();
  const int vertex = static_cast<int>(rng.below(static_cast<std::uint64_t>(k)));
  for (int v = 0; v < k; ++v) out.set(config, v, v == vertex ? 1.0 : 0.0);
}

void sample_dirichlet_rows(const bn::CountTable& counts, bn::Rng& rng, bn::CountTable& out) {
  if (out.num_configs() != counts.num_configs() || out.cardinality() != counts.cardinality()) {
    out = bn::CountTable(counts.num_configs(), counts.cardinality());
  }
  for (int e = 0; e < counts.num_configs(); ++e) sample_dirichlet_row(counts, e, rng, out);
}

void check_options(const GibbsOptions& options) {
  if (options.graph_moves_per_iteration < 0) {
    throw InvalidArgument("GibbsOptions::graph_moves_per_iteration must be >= 0");
  }
  if (options.episodes_per_iteration < 0 || options.episodes_per_iteration == 1) {
    throw InvalidArgument(
        "GibbsOptions::episodes_per_iteration must be 0 (every episode) or >= 2 (the last "
        "episode alone would never redraw the others), got " +
        std::to_string(options.episodes_per_iteration));
  }
  if (options.pgas_particles < 2) {
    throw InvalidArgument("--mcmc-pgas-particles must be >= 2 (one is the reference), got " +
                          std::to_string(options.pgas_particles));
  }
  if (options.symmetry_moves_per_iteration < 0) {
    throw InvalidArgument("GibbsOptions::symmetry_moves_per_iteration must be >= 0, got " +
                          std::to_string(options.symmetry_moves_per_iteration));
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
  // with `add` added (add >= 0) and `remove` removed (remove >= 0). The current family's score
  // reads the maintained data counts; the proposed family is counted into `hist` (kept for
  // apply()).
  double family_delta(int action, int output, int add, int remove, std::vector<double>& hist) {
    const auto old_parents = chain->graphs_[action].parents(output);
    auto& fresh = chain->parents_scratch_;
    fresh.clear();
    for (int p : old_parents) {
      if (p != remove) fresh.push_back(p);
    }
    if (add >= 0) fresh.insert(std::upper_bound(fresh.begin(), fresh.end(), add), add);
    const auto& current = chain->data_[action][chain->learned_slot_[action][output]];
    const double before =
        bn::bd_family_score(chain->prior_table(action, output, old_parents), current);
    chain->count_family(action, output, fresh, hist);
    const double after = bn::bd_family_score(chain->prior_table(action, output, fresh), hist);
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
        delta += family_delta(a, e.edit.child, e.edit.parent, -1, chain->hist_);
        break;
      case bn::EditKind::kRemove:
        delta += family_delta(a, e.edit.child, -1, e.edit.parent, chain->hist_);
        break;
      case bn::EditKind::kReverse: {
        // parent -> child becomes child -> parent (both outputs).
        const int n = graph.num_inputs();
        delta += family_delta(a, e.edit.child, -1, e.edit.parent, chain->hist_);
        delta +=
            family_delta(a, e.edit.parent - n, graph.output_node(e.edit.child), -1, chain->hist2_);
        break;
      }
    }
    return delta;
  }

  void apply(BayesAdaptiveGibbs&, const GraphEdit& e) {
    const int n = chain->n_;
    const int a = e.action;
    bool next_state = e.edit.child < n;
    bool observation = e.edit.child >= n;
    // The proposed families' data counts were counted by log_target_delta.
    auto& slots = chain->learned_slot_[a];
    chain->data_[a][slots[e.edit.child]].swap(chain->hist_);
    if (e.edit.kind == bn::EditKind::kReverse) {
      const int other = e.edit.parent - n;  // the parent is an output node
      next_state = next_state || other < n;
      observation = observation || other >= n;
      chain->data_[a][slots[other]].swap(chain->hist2_);
    }
    bn::apply_edit(chain->graphs_[a], e.edit);
    chain->rebuild_networks(a, next_state, observation);
  }
};

// ---- BayesAdaptiveGibbs -----------------------------------------------------------------

BayesAdaptiveGibbs::BayesAdaptiveGibbs(const BayesAdaptiveModel& model, const History& history,
                                       GibbsOptions options)
    : model_(&model),
      history_(&history),
      options_(options),
      n_(model.num_state_features()),
      m_(model.num_observation_features()),
      width_(2 * model.num_state_features() + model.num_observation_features()),
      num_actions_(model.num_actions()) {
  check_options(options);
  // The sampler first: a factored one never builds the joint-state HMM.
  if (options_.variant == McmcVariant::exact) {
    sampler_ = choose_state_sampler(model, options_.state_sampler);
  }
  if (sampler_ == StateSamplerKind::flat) {
    hmm_.emplace(model.state_cardinalities(), model.observation_cardinalities(),
                 model.num_actions(), model.spec().start, history, model.spec().evidence);
  } else {
    stride_ = static_cast<std::size_t>(n_);
    smc_.emplace(model.state_cardinalities(), model.spec().start, history, model.spec().evidence,
                 options_.pgas_particles);
    if (sampler_ == StateSamplerKind::blocked) {
      factored_.emplace<BlockedStateSampler>(model.state_cardinalities(), model.spec().start,
                                             history, model.spec().evidence,
                                             model_state_blocks(model));
    } else {
      factored_.emplace<PgasStateSampler>(model.state_cardinalities(), model.spec().start, history,
                                          model.spec().evidence, options_.pgas_particles);
    }
  }
  const auto actions = static_cast<std::size_t>(num_actions_);
  rows_.assign(actions, {});
  graphs_.resize(actions);
  counts_.resize(actions);
  counts_stale_.assign(actions, 1);
  theta_.resize(actions);
  kernel_dirty_.assign(actions, 1);
  emission_dirty_.assign(actions, 1);
  drawn_.resize(actions);
  theta_complete_.assign(actions, 1);
  restricted_.assign(actions, 0);
  active_.resize(actions);
  if (hmm_) support_ = NetworkHmmBuilder(model.state_cardinalities());
  fixed_.resize(actions);
  layouts_.resize(actions);
  data_.resize(actions);
  learned_slot_.assign(actions, std::vector<int>(static_cast<std::size_t>(n_ + m_), -1));
  for (int a = 0; a < num_actions_; ++a) {
    const auto learned = model.learned_outputs(a);
    data_[a].resize(learned.size());
    drawn_[a].resize(learned.size());
    for (std::size_t i = 0; i < learned.size(); ++i) learned_slot_[a][learned[i]] = int(i);
  }
  grow_layout();
  if (options_.variant == McmcVariant::exact) {
    sampler_ = choose_state_sampler(model, options_.state_sampler);
    if (sampler_ == StateSamplerKind::blocked) {
      factored_.emplace<BlockedStateSampler>(model.state_cardinalities(), model.spec().start,
                                             history, model.spec().evidence,
                                             model_state_blocks(model));
    } else if (sampler_ == StateSamplerKind::pgas) {
      factored_.emplace<PgasStateSampler>(model.state_cardinalities(), model.spec().start, history,
                                          model.spec().evidence, options_.pgas_particles);
    }
  }
  if (options_.symmetry_moves_per_iteration > 0 && options_.variant == McmcVariant::exact) {
    SymmetryFinderOptions finder;
    if (model.spec().evidence) {
      // The history's distinct (reward, terminal) pairs are the evidence probes (up to 32);
      // the acceptance ratio includes the evidence exactly whatever the finder kept.
      for (std::int64_t g = 0; g < history.num_steps() && finder.evidence_probes.size() < 32; ++g) {
        const EvidenceProbe p{history.reward(g), history.terminal(g)};
        const bool seen = std::any_of(finder.evidence_probes.begin(), finder.evidence_probes.end(),
                                      [&](const EvidenceProbe& q) {
                                        return q.reward == p.reward && q.terminal == p.terminal;
                                      });
        if (!seen) finder.evidence_probes.push_back(p);
      }
    }
    symmetries_ = find_symmetries(model, finder);
  }
  sym_graphs_.resize(actions);
  sym_data_.resize(actions);
  state_scratch_.resize(static_cast<std::size_t>(n_));
  state_image_.resize(static_cast<std::size_t>(n_));
}

int BayesAdaptiveGibbs::node_cardinality(int node) const {
  if (node < 2 * n_) return model_->state_cardinalities()[node % n_];
  return model_->observation_cardinalities()[node - 2 * n_];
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
  const int card = node_cardinality(n_ + output);
  int configs = 1;
  for (int p : parents) configs *= node_cardinality(p);
  hist.assign(static_cast<std::size_t>(configs) * card, 0.0);
  const auto& rows = rows_[action];
  const auto width = static_cast<std::size_t>(width_);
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

void BayesAdaptiveGibbs::count_row(int action, const int* row, double amount) {
  const auto& graph = graphs_[action];
  const std::span<const int> values(row, static_cast<std::size_t>(width_));
  auto& data = data_[action];
  const auto learned = model_->learned_outputs(action);
  for (std::size_t i = 0; i < learned.size(); ++i) {
    const int j = learned[i];
    const int card = node_cardinality(n_ + j);
    data[i][static_cast<std::size_t>(graph.parent_config(j, values)) * card + row[n_ + j]] +=
        amount;
  }
  counts_stale_[action] = 1;
}

void BayesAdaptiveGibbs::uncount_episode(int episode) {
  if (!counted_[episode]) return;
  const History& h = *history_;
  // Only the steps laid out so far were counted (the episode may have grown since).
  const std::int64_t end = std::min(h.episode_end(episode), synced_steps_);
  for (std::int64_t g = h.episode_begin(episode); g < end; ++g) {
    const std::int64_t slot = row_slot_[g];
    if (slot < 0) continue;
    const int a = h.action(g);
    count_row(a, rows_[a].data() + slot * width_, -1.0);
  }
  counted_[episode] = 0;
}

void BayesAdaptiveGibbs::count_episode(int episode) {
  const History& h = *history_;
  const std::int64_t g0 = h.episode_begin(episode);
  const std::int64_t steps = h.episode_length(episode);
  const int* seq = seq_.data() + static_cast<std::size_t>(seq_begin_[episode]) * stride_;
  for (std::int64_t i = 0; i < steps; ++i) {
    const std::int64_t g = g0 + i;
    const std::int64_t slot = row_slot_[g];
    if (slot < 0) continue;
    const int a = h.action(g);
    int* row = rows_[a].data() + slot * width_;
    const auto s = values_at(seq, i);
    const auto s_next = values_at(seq, i + 1);
    const auto o = h.observation(g);
    std::copy(s.begin(), s.end(), row);
    std::copy(s_next.begin(), s_next.end(), row + n_);
    std::copy(o.begin(), o.end(), row + 2 * n_);
    count_row(a, row, 1.0);
  }
  counted_[episode] = 1;
}

void BayesAdaptiveGibbs::set_episode(int episode, std::span<const int> states) {
  uncount_episode(episode);
  std::copy(states.begin(), states.end(),
            seq_.begin() + static_cast<std::ptrdiff_t>(
                               static_cast<std::size_t>(seq_begin_[episode]) * stride_));
  count_episode(episode);
}

void BayesAdaptiveGibbs::grow_layout() {
  const History& h = *history_;
  const int episodes = h.num_episodes();
  seq_begin_.resize(static_cast<std::size_t>(episodes));
  counted_.resize(static_cast<std::size_t>(episodes), 0);
  episode_ll_.resize(static_cast<std::size_t>(episodes), 0.0);
  std::int64_t longest = static_cast<std::int64_t>(seq_scratch_.size() / stride_);
  // Only the last episode seen so far can have grown; its states are at the end of seq_.
  for (int e = std::max(synced_episodes_ - 1, 0); e < episodes; ++e) {
    seq_begin_[e] = e == 0 ? 0 : seq_begin_[e - 1] + h.episode_length(e - 1) + 1;
    longest = std::max(longest, h.episode_length(e) + 1);
  }
  const std::int64_t total =
      episodes == 0 ? 0 : seq_begin_[episodes - 1] + h.episode_length(episodes - 1) + 1;
  seq_.resize(static_cast<std::size_t>(total) * stride_, 0);
  seq_scratch_.resize(static_cast<std::size_t>(longest) * stride_, 0);
  for (int e = std::max(synced_episodes_ - 1, 0); e + 1 < episodes; ++e) others_.push_back(e);
  row_slot_.resize(static_cast<std::size_t>(h.num_steps()), -1);
  for (std::int64_t g = synced_steps_; g < h.num_steps(); ++g) {
    const int a = h.action(g);
    if (model_->learned_outputs(a).empty()) continue;
    row_slot_[g] = static_cast<std::int64_t>(rows_[a].size()) / width_;
    rows_[a].resize(rows_[a].size() + static_cast<std::size_t>(width_), 0);
  }
  synced_steps_ = h.num_steps();
  synced_episodes_ = episodes;
}

bool BayesAdaptiveGibbs::behind_history() const noexcept {
  return history_->num_steps() != synced_steps_ || history_->num_episodes() != synced_episodes_;
}

void BayesAdaptiveGibbs::clear_counts() {
  for (int a = 0; a < num_actions_; ++a) {
    for (auto& d : data_[a]) std::fill(d.begin(), d.end(), 0.0);
    counts_stale_[a] = 1;
  }
  std::fill(counted_.begin(), counted_.end(), 0);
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
    const int slot = learned_slot_[action][j];
    if (slot >= 0) {
      data_[action][slot].resize(
          static_cast<std::size_t>(prior.num_configs()) * prior.cardinality(), 0.0);
      drawn_[action][slot].assign(static_cast<std::size_t>(prior.num_configs()), 0);
    }
  }
  // theta_ is the prior until the next draw (which every path makes before the next FFBS).
  theta_complete_[action] = 1;
  counts_stale_[action] = 1;
  layouts_[action].reset();
  if (transitions_changed) kernel_dirty_[action] = 1;
  if (observations_changed) emission_dirty_[action] = 1;
}

void BayesAdaptiveGibbs::materialise_counts(int action) {
  if (!counts_stale_[action]) return;
  const auto& graph = graphs_[action];
  const auto learned = model_->learned_outputs(action);
  for (std::size_t i = 0; i < learned.size(); ++i) {
    const int j = learned[i];
    bn::CountTable& table = counts_[action].table(j);
    table = prior_table(action, j, graph.parents(j));
    const auto& data = data_[action][i];
    const int card = table.cardinality();
    for (int c = 0; c < table.num_configs(); ++c) {
      for (int v = 0; v < card; ++v) {
        const double x = data[static_cast<std::size_t>(c) * card + v];
        if (x != 0.0) table.add(c, v, x);
      }
    }
  }
  counts_stale_[action] = 0;
}

const bn::Network& BayesAdaptiveGibbs::counts(int action) {
  materialise_counts(action);
  return counts_[action];
}

void BayesAdaptiveGibbs::set_parameters(int action, int output, const bn::CountTable& source,
                                        bn::Rng& rng, bool expected) {
  if (expected) {
    theta_[action].table(output) = source;
  } else {
    sample_dirichlet_rows(source, rng, theta_[action].table(output));
  }
  if (output < n_) transition_rows_drawn_ += source.num_configs();
  (output < n_ ? kernel_dirty_ : emission_dirty_)[action] = 1;
}

void BayesAdaptiveGibbs::draw_parameters(bn::Rng& rng, bool expected) {
  for (int a = 0; a < num_actions_; ++a) {
    if (model_->learned_outputs(a).empty()) continue;
    materialise_counts(a);
    for (int j : model_->learned_outputs(a))
      set_parameters(a, j, counts_[a].table(j), rng, expected);
    theta_complete_[a] = 1;
  }
}

bool BayesAdaptiveGibbs::state_independent(int action) const {
  if (model_->spec().evidence) return false;
  const auto& graph = graphs_[action];
  for (int j = 0; j < n_; ++j) {
    for (int p : graph.parents(j)) {
      if (graph.is_input(p)) return false;
    }
  }
  return true;
}

const bn::CountTable& BayesAdaptiveGibbs::transition_table(int action, int output, int config,
                                                           bn::Rng& rng) {
  bn::CountTable& table = theta_[action].table(output);
  const int slot = learned_slot_[action][output];
  if (slot >= 0 && !theta_complete_[action]) {
    std::uint32_t& stamp = drawn_[action][slot][static_cast<std::size_t>(config)];
    if (stamp != generation_) {
      const bn::CountTable& counts = counts_[action].table(output);
      if (options_.parameters == ParameterUpdate::expected_counts) {
        table.set_row(config, counts.row(config));
      } else {
        sample_dirichlet_row(counts, config, rng, table);
      }
      stamp = generation_;
      ++transition_rows_drawn_;
    }
  }
  return table;
}

void BayesAdaptiveGibbs::complete_parameters(int action, bn::Rng& rng) {
  if (theta_complete_[action]) return;
  materialise_counts(action);
  for (int j : model_->learned_outputs(action)) {
    if (j >= n_) continue;
    const int configs = theta_[action].table(j).num_configs();
    for (int c = 0; c < configs; ++c) (void)transition_table(action, j, c, rng);
  }
  theta_complete_[action] = 1;
}

// The support pass. For each episode of the block, the set of states the forward messages can
// be positive on is propagated step by step: the start distribution's support, then the
// successors (under this iteration's CPTs) of the states reached so far, kept where the step's
// emission row is positive. A state reached before a step of action a gets its kernel row in
// a's kernel; the rows of the other states are never read by the block's FFBS, which therefore
// draws exactly what it would with full kernels. Each (action, state) is expanded once per
// generation, drawing the CPT rows it reads on the way: the rows no reachable state reads are
// not drawn (they would be independent Dirichlet draws that nothing uses). Ignoring the
// transition evidence only enlarges the sets. The pass gives up (false) when it would expand
// more than half of the states of the actions it restricts.
bool BayesAdaptiveGibbs::mark_block_support(bn::Rng& rng) {
  const History& h = *history_;
  const auto states = static_cast<std::size_t>(hmm_->num_states());
  const int used = h.num_actions_used();
  std::int64_t budget = 0;
  for (int a = 0; a < used; ++a) {
    if (theta_complete_[a]) continue;
    active_[a].assign(states, 0);
    budget += static_cast<std::int64_t>(states) / 2;
  }
  if (budget == 0) return false;
  const std::size_t keys = states * static_cast<std::size_t>(num_actions_);
  if (expanded_.size() != keys || ++pass_ == 0) {
    expanded_.assign(keys, 0);
    succ_range_.assign(2 * keys, 0);
    pass_ = 1;
  }
  seen_.resize(states, 0);
  succ_.clear();
  succ_prob_.clear();
  const auto start = hmm_->start_distribution();
  for (int e : block_) {
    frontier_.clear();
    for (std::size_t s = 0; s < states; ++s) {
      if (start[s] > 0.0) frontier_.push_back(static_cast<std::int32_t>(s));
    }
    for (std::int64_t g = h.episode_begin(e); g < h.episode_end(e); ++g) {
      const int a = h.action(g);
      const auto emission = hmm_->step_emission(g);
      const auto possible = [&](std::int32_t s) {
        return emission.empty() || emission[static_cast<std::size_t>(s)] > 0.0;
      };
      next_frontier_.clear();
      if (++seen_stamp_ == 0) {
        std::fill(seen_.begin(), seen_.end(), 0);
        seen_stamp_ = 1;
      }
      if (state_independent(a)) {
        for (std::size_t s = 0; s < states; ++s) {
          if (possible(static_cast<std::int32_t>(s))) {
            next_frontier_.push_back(static_cast<std::int32_t>(s));
          }
        }
      } else {
        if (static_cast<std::int64_t>(frontier_.size()) > budget) return false;
        for (std::int32_t s : frontier_) {
          const std::size_t key =
              static_cast<std::size_t>(a) * states + static_cast<std::size_t>(s);
          if (expanded_[key] != pass_) {
            if (--budget < 0) return false;
            succ_range_[2 * key] = static_cast<std::int64_t>(succ_.size());
            support_.enumerate_successors(
                graphs_[a], hmm_->decode(s),
                [&](int output, int config) -> const bn::CountTable& {
                  return transition_table(a, output, config, rng);
                },
                [&](std::int32_t next, double p) {
                  succ_.push_back(next);
                  succ_prob_.push_back(p);
                });
            succ_range_[2 * key + 1] = static_cast<std::int64_t>(succ_.size());
            expanded_[key] = pass_;
          }
          if (!theta_complete_[a]) active_[a][static_cast<std::size_t>(s)] = 1;
          for (auto k = succ_range_[2 * key]; k < succ_range_[2 * key + 1]; ++k) {
            const std::int32_t next = succ_[static_cast<std::size_t>(k)];
            if (seen_[static_cast<std::size_t>(next)] != seen_stamp_ && possible(next)) {
              seen_[static_cast<std::size_t>(next)] = seen_stamp_;
              next_frontier_.push_back(next);
            }
          }
        }
      }
      std::swap(frontier_, next_frontier_);
    }
  }
  return true;
}

void BayesAdaptiveGibbs::draw_parameters_for_block(bn::Rng& rng) {
  const bool expected = options_.parameters == ParameterUpdate::expected_counts;
  const int used = history_->num_actions_used();
  ++generation_;
  for (int a = 0; a < num_actions_; ++a) {
    if (model_->learned_outputs(a).empty()) continue;
    materialise_counts(a);
    bool transitions = false;
    for (int j : model_->learned_outputs(a)) {
      if (j < n_) {
        transitions = true;
      } else {
        set_parameters(a, j, counts_[a].table(j), rng, expected);
      }
    }
    if (!transitions) continue;
    kernel_dirty_[a] = 1;
    theta_complete_[a] = 0;
    // A state-independent transition is a distribution over every state, and an action the
    // HMM has no model for yet gets one in full. (An action the history has not used keeps
    // its rows undrawn until a block that uses it reads them.)
    if (a < used && (!hmm_->has_model(a) || state_independent(a))) complete_parameters(a, rng);
  }
  set_block_models(rng);
}

void BayesAdaptiveGibbs::set_block_models(bn::Rng& rng) {
  const int used = history_->num_actions_used();
  // The emissions first: the support pass reads them.
  for (int a = 0; a < used; ++a) {
    if (!hmm_->has_transitions(a)) kernel_dirty_[a] = 1;
    if (emission_dirty_[a]) {
      hmm_->set_action_model(a, theta_[a], false, true);
    } else if (!hmm_->has_model(a)) {
      hmm_->add_emissions(a, theta_[a]);
    }
    emission_dirty_[a] = 0;
  }
  const bool restrict = mark_block_support(rng);
  for (int a = 0; a < used; ++a) {
    if (!kernel_dirty_[a]) continue;
    if (restrict && !theta_complete_[a]) {
      // The pass enumerated every flagged state's successors after drawing the rows they
      // read, so its lists are the kernel rows a build from theta would enumerate again.
      hmm_->set_transition_rows(a, active_[a], [&](int s, auto&& emit) {
        const std::size_t key = static_cast<std::size_t>(a) * hmm_->num_states() + s;
        for (auto k = succ_range_[2 * key]; k < succ_range_[2 * key + 1]; ++k) {
          emit(succ_[static_cast<std::size_t>(k)], succ_prob_[static_cast<std::size_t>(k)]);
        }
      });
      restricted_[a] = 1;
    } else {
      complete_parameters(a, rng);
      hmm_->set_action_model(a, theta_[a], true, false);
      restricted_[a] = 0;
    }
    kernel_dirty_[a] = 0;
  }
}

void BayesAdaptiveGibbs::draw_parameters_from(const BayesAdaptiveParticle& particle, bn::Rng& rng,
                                              bool expected) {
  for (int a = 0; a < num_actions_; ++a) {
    for (int j : model_->learned_outputs(a)) {
      set_parameters(a, j, model_->table(particle, a, j), rng, expected);
    }
    theta_complete_[a] = 1;
  }
}

void BayesAdaptiveGibbs::mark_all_dirty() {
  std::fill(kernel_dirty_.begin(), kernel_dirty_.end(), 1);
  std::fill(emission_dirty_.begin(), emission_dirty_.end(), 1);
}

void BayesAdaptiveGibbs::push_models() {
  const int used = history_->num_actions_used();
  for (int a = 0; a < used; ++a) {
    // A restricted kernel serves only the block it was built for: rebuilt in full (the callers
    // complete theta first).
    if (restricted_[a]) kernel_dirty_[a] = 1;
    restricted_[a] = 0;
    // Rows of observations the history added since need filling; the others are current
    // unless the observation CPTs changed.
    const bool kernel = kernel_dirty_[a] != 0 || !hmm_->has_transitions(a);
    const bool emission = emission_dirty_[a] != 0;
    if (kernel || emission) hmm_->set_action_model(a, theta_[a], kernel, emission);
    if (!hmm_->has_model(a)) hmm_->add_emissions(a, theta_[a]);
    kernel_dirty_[a] = 0;
    emission_dirty_[a] = 0;
  }
}

void BayesAdaptiveGibbs::draw_block_parameters(bn::Rng& rng) {
  if (sampler_ == StateSamplerKind::flat) {
    draw_parameters_for_block(rng);
    return;
  }
  // The blocked sweeps read any row of the networks: every learned row is drawn (the factored
  // size of the CPTs, no joint state), and no kernel is built.
  draw_parameters(rng, options_.parameters == ParameterUpdate::expected_counts);
}

bool BayesAdaptiveGibbs::sample_block(std::span<const int> block, bn::Rng& rng,
                                      bool keep_on_failure, int extra_draws) {
  return sampler_ == StateSamplerKind::flat
             ? sample_block_flat(block, rng, keep_on_failure, extra_draws)
             : sample_block_factored(block, rng, keep_on_failure, extra_draws);
}

bool BayesAdaptiveGibbs::sample_block_factored(std::span<const int> block, bn::Rng& rng,
                                               bool keep_on_failure, int extra_draws) {
  const History& h = *history_;
  std::size_t total = 0;
  for (int e : block) total += static_cast<std::size_t>(h.episode_length(e) + 1) * stride_;
  if (extra_seq_.size() < static_cast<std::size_t>(extra_draws)) {
    extra_seq_.resize(static_cast<std::size_t>(extra_draws));
  }
  for (int j = 0; j < extra_draws; ++j) extra_seq_[j].resize(total);
  const bool sweep = block.size() == static_cast<std::size_t>(h.num_episodes());
  with_factored([&](auto& sampler) { sampler.set_networks(theta_); });
  std::size_t offset = 0;
  for (int e : block) {
    // The sweep runs on a copy (values_), which then replaces the stored sequence and its
    // counts (set_episode).
    const auto stored = episode_storage(e);
    const std::size_t len = stored.size();
    values_.assign(stored.begin(), stored.end());
    ++episodes_drawn_;
    const auto sweep_once = [&] {
      return with_factored([&](auto& sampler) { return sampler.sweep(e, values_, rng); });
    };
    if (sweep_once()) {
      set_episode(e, values_);
      // The complete-data log-likelihood log p(x, o | theta): a sweep has no marginal one.
      const double ll = with_factored([&](auto& sampler) { return sampler.log_joint(e, values_); });
      log_likelihood_ += ll - episode_ll_[e];
      episode_ll_[e] = ll;
      // Further draws: further sweeps from the chain's new sequence (each marginally a draw of
      // the same conditional once the chain is stationary); the chain keeps the first.
      for (int j = 0; j < extra_draws; ++j) {
        const auto out = std::span<int>(extra_seq_[j]).subspan(offset, len);
        if (!sweep_once()) values_.assign(stored.begin(), stored.end());
        std::copy(values_.begin(), values_.end(), out.begin());
      }
    } else {
      if (!keep_on_failure) return false;
      ++ffbs_failures_;
      for (int j = 0; j < extra_draws; ++j) {
        std::copy(stored.begin(), stored.end(),
                  extra_seq_[j].begin() + static_cast<std::ptrdiff_t>(offset));
      }
    }
    offset += len;
  }
  if (sweep) log_likelihood_ = std::accumulate(episode_ll_.begin(), episode_ll_.end(), 0.0);
  return true;
}

double BayesAdaptiveGibbs::smc_episode(int episode, std::int64_t from, bn::Rng& rng) {
  const auto stored = episode_storage(episode);
  values_.assign(stored.begin(), stored.end());
  smc_->set_networks(theta_);
  const double log_z = smc_->extend(episode, from, values_, rng);
  ++episodes_drawn_;
  if (!(log_z > -std::numeric_limits<double>::infinity())) return log_z;
  set_episode(episode, values_);
  with_factored([&](auto& sampler) { sampler.set_networks(theta_); });
  const double ll =
      with_factored([&](auto& sampler) { return sampler.log_joint(episode, values_); });
  log_likelihood_ += ll - episode_ll_[episode];
  episode_ll_[episode] = ll;
  return log_z;
}

std::span<int> BayesAdaptiveGibbs::episode_storage(int episode) {
  const std::size_t begin = static_cast<std::size_t>(seq_begin_[episode]) * stride_;
  const auto len = static_cast<std::size_t>(history_->episode_length(episode) + 1) * stride_;
  return std::span<int>(seq_).subspan(begin, len);
}

bool BayesAdaptiveGibbs::sample_block_flat(std::span<const int> block, bn::Rng& rng,
                                           bool keep_on_failure, int extra_draws) {
  const History& h = *history_;
  std::size_t total = 0;
  for (int e : block) total += static_cast<std::size_t>(h.episode_length(e) + 1);
  if (extra_seq_.size() < static_cast<std::size_t>(extra_draws)) {
    extra_seq_.resize(static_cast<std::size_t>(extra_draws));
  }
  for (int j = 0; j < extra_draws; ++j) extra_seq_[j].resize(total);
  outputs_.resize(static_cast<std::size_t>(extra_draws) + 1);
  const bool sweep = block.size() == static_cast<std::size_t>(h.num_episodes());
  std::size_t offset = 0;
  for (int e : block) {
    const auto len = static_cast<std::size_t>(h.episode_length(e) + 1);
    outputs_[0] = std::span<int>(seq_scratch_.data(), len);
    for (int j = 0; j < extra_draws; ++j) {
      outputs_[j + 1] = std::span<int>(extra_seq_[j]).subspan(offset, len);
    }
    const HmmResult r = hmm_->sample_many(e, rng, outputs_);
    ++episodes_drawn_;
    if (r.ok()) {
      set_episode(e, outputs_[0]);
      log_likelihood_ += r.log_likelihood - episode_ll_[e];
      episode_ll_[e] = r.log_likelihood;
    } else {
      if (!keep_on_failure) return false;
      ++ffbs_failures_;
      const auto current = states(e);
      for (int j = 0; j < extra_draws; ++j) {
        std::copy(current.begin(), current.end(), outputs_[j + 1].begin());
      }
    }
    offset += len;
  }
  // A full sweep re-adds the terms in order, so the running sum does not drift.
  if (sweep) log_likelihood_ = std::accumulate(episode_ll_.begin(), episode_ll_.end(), 0.0);
  return true;
}

void BayesAdaptiveGibbs::choose_block(bn::Rng& rng) {
  const int episodes = history_->num_episodes();
  const int k = options_.episodes_per_iteration;
  block_.clear();
  if (k <= 0 || k >= episodes) {
    for (int e = 0; e < episodes; ++e) block_.push_back(e);
    return;
  }
  // k - 1 of the earlier episodes, uniformly without replacement (a partial Fisher-Yates
  // shuffle of others_, which stays a permutation of 0..E-2), then the last one.
  const auto others = static_cast<std::uint64_t>(others_.size());
  for (int i = 0; i + 1 < k; ++i) {
    const auto j = static_cast<std::size_t>(i) + static_cast<std::size_t>(rng.below(others - i));
    std::swap(others_[static_cast<std::size_t>(i)], others_[j]);
    block_.push_back(others_[static_cast<std::size_t>(i)]);
  }
  std::sort(block_.begin(), block_.end());
  block_.push_back(episodes - 1);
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
  if (behind_history()) {
    if (hmm_) hmm_->sync_history();
    grow_layout();
  }
  for (int a = 0; a < num_actions_; ++a) {
    graphs_[a] = graphs[a];
    rebuild_networks(a);
  }
  const int episodes = history_->num_episodes();
  block_.resize(static_cast<std::size_t>(episodes));
  std::iota(block_.begin(), block_.end(), 0);
  const bool expected = options_.parameters == ParameterUpdate::expected_counts;
  const auto attempt = [&](auto&& set_parameters) {
    // The parameters come from the prior (or the particle): no sequence is counted yet.
    clear_counts();
    set_parameters();
    if (hmm_) {
      push_models();
      if (!sample_block_flat(block_, rng, false, 0)) return false;
    } else {
      // A factored chain starts from plain SMC draws (no joint state).
      for (int e : block_) {
        if (!(smc_episode(e, 0, rng) > -std::numeric_limits<double>::infinity())) return false;
      }
    }
    // The sequences fit theta, but the chain must start where the collapsed posterior is
    // positive: no datum in a cell of prior count 0 and no mixed data in an all-zero prior row
    // (an expected-CPT fallback reads such a row as uniform).
    for (int a = 0; a < num_actions_; ++a) {
      for (int j : model_->learned_outputs(a)) {
        const auto& prior = prior_table(a, j, graphs_[a].parents(j));
        if (bn::bd_family_score(prior, data_[a][learned_slot_[a][j]]) == kLogZero) return false;
      }
    }
    initialized_ = true;
    return true;
  };
  if (particle != nullptr) {
    if (attempt([&] { draw_parameters_from(*particle, rng, expected); })) return true;
    if (!expected && attempt([&] { draw_parameters_from(*particle, rng, true); })) return true;
  }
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

bool BayesAdaptiveGibbs::extend(bn::Rng& rng) {
  if (!initialized_) throw InvalidArgument("BayesAdaptiveGibbs::extend: not initialised");
  const History& h = *history_;
  if (h.num_steps() < synced_steps_ || h.num_episodes() < synced_episodes_) {
    initialized_ = false;
    return false;
  }
  extension_log_weight_ = 0.0;
  if (!behind_history()) return true;
  // The last episode seen may have grown: it is redrawn whole, with the new episodes. Its part
  // seen so far, under the current CPTs, is what the weight divides out.
  const int first = std::max(synced_episodes_ - 1, 0);
  const bool grown = first < synced_episodes_;
  const std::int64_t seen_steps = grown ? synced_steps_ - h.episode_begin(first) : 0;
  block_.clear();
  for (int e = first; e < h.num_episodes(); ++e) block_.push_back(e);
  if (!hmm_) {
    // A factored chain keeps the grown episode's states seen so far and draws the new steps by
    // plain SMC from its last one (the new episodes from the start), under the current (G,
    // theta) (every row drawn: nothing is left to draw). Weighted by the product of the SMC
    // estimates Z-hat of p(new observations | G, theta, the sequences seen), the extended state
    // is properly weighted for the longer history's posterior (docs/inference.md).
    uncount_episode(first);  // counted again, grown, by smc_episode
    grow_layout();
    double weight = 0.0;
    for (int e : block_) {
      const std::int64_t from = e == first && grown ? seen_steps : 0;
      const double log_z = smc_episode(e, from, rng);
      if (!(log_z > -std::numeric_limits<double>::infinity())) {
        initialized_ = false;
        return false;
      }
      weight += log_z;
    }
    extension_log_weight_ = weight;
    return true;
  }
  hmm_->sync_history();
  // The block may reach states whose transition rows the last iteration left undrawn: the
  // support pass draws the ones it reads, from the counts of the current sequences (`first`
  // still counted), as step 2 would (theta's full conditional). The kernels of the last block
  // hold only its states: rebuilt for this one.
  const int used = h.num_actions_used();
  for (int a = 0; a < num_actions_; ++a) {
    materialise_counts(a);
    if (restricted_[a]) kernel_dirty_[a] = 1;
    restricted_[a] = 0;
    if (a < used && !theta_complete_[a] && state_independent(a)) complete_parameters(a, rng);
  }
  set_block_models(rng);
  double seen = 0.0;
  if (grown) {
    const HmmResult r = hmm_->log_likelihood(first, seen_steps);
    seen = r.ok() ? r.log_likelihood : 0.0;
    uncount_episode(first);
  }
  grow_layout();
  if (!sample_block_flat(block_, rng, false, 0)) {
    initialized_ = false;
    return false;
  }
  double now = 0.0;
  for (int e : block_) now += episode_ll_[e];
  extension_log_weight_ = now - seen;
  return true;
}

void BayesAdaptiveGibbs::update_graphs(bn::Rng& rng) {
  // 1. G | sequences.
  if (!model_->actions_with_candidates().empty()) {
    GraphMove move{this};
    for (int k = 0; k < options_.graph_moves_per_iteration; ++k) {
      metropolis_hastings_step(*this, move, rng, stats_);
    }
  }
  // 1b. (G, sequences) relabelled by a symmetry of the model.
  if (!symmetries_.empty()) {
    for (int k = 0; k < options_.symmetry_moves_per_iteration; ++k) symmetry_move(rng);
  }
}

void BayesAdaptiveGibbs::iterate(bn::Rng& rng) {
  if (!initialized_) throw InvalidArgument("BayesAdaptiveGibbs::iterate: not initialised");
  if (behind_history()) {
    throw InvalidArgument("BayesAdaptiveGibbs::iterate: the history grew; extend() first");
  }
  update_graphs(rng);
  // 2. theta | G, sequences (the rows the block can read), then 3. the block's sequences |
  // theta, G, history.
  choose_block(rng);
  draw_block_parameters(rng);
  sample_block(block_, rng, true);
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
  if (behind_history()) {
    throw InvalidArgument("BayesAdaptiveGibbs::iterate_and_draw: the history grew; extend() first");
  }
  update_graphs(rng);
  choose_block(rng);
  draw_block_parameters(rng);
  sample_block(block_, rng, true, draws - 1);
  out.push_back(make_particle(rng));
  ++iterations_;
  if (draws == 1) return;
  // The further sets: swapped into the block's episodes, turned into a particle, swapped out.
  const History& h = *history_;
  saved_seq_.resize(extra_seq_[0].size());
  std::size_t offset = 0;
  for (int e : block_) {
    const auto s = episode_storage(e);
    std::copy(s.begin(), s.end(), saved_seq_.begin() + static_cast<std::ptrdiff_t>(offset));
    offset += s.size();
  }
  const auto swap_in = [&](const std::vector<int>& sets) {
    std::size_t at = 0;
    for (int e : block_) {
      const auto len = static_cast<std::size_t>(h.episode_length(e) + 1) * stride_;
      set_episode(e, std::span<const int>(sets).subspan(at, len));
      at += len;
    }
  };
  for (int j = 0; j < draws - 1; ++j) {
    swap_in(extra_seq_[j]);
    out.push_back(make_particle(rng));
  }
  swap_in(saved_seq_);
}

// ---- Symmetry moves ---------------------------------------------------------------------
//
// The move maps (G, x) to (T G, T x) for a symmetry T (an involution) chosen uniformly: the
// proposal is its own reverse with the same probability, so the acceptance probability is
// min(1, pi(T G, T x) / pi(G, x)) with pi the theta-collapsed posterior. The start and known
// CPT factors are invariant under T (the finder checked), so the log ratio is the structure
// prior's change, the change of the BD scores of the learned families (each family's data
// counts are a permutation of a current family's counts: no pass over the history) and, with
// evidence, the evidence's change along the history.

MhOutcome BayesAdaptiveGibbs::symmetry_move(bn::Rng& rng) {
  if (!initialized_) throw InvalidArgument("BayesAdaptiveGibbs::symmetry_move: not initialised");
  if (symmetries_.empty()) {
    sym_stats_.record(MhOutcome::invalid);
    return MhOutcome::invalid;
  }
  const StateSymmetry& sym = symmetries_[static_cast<std::size_t>(
      rng.below(static_cast<std::uint64_t>(symmetries_.size())))];
  const auto& spec = model_->spec();
  double delta = 0.0;
  for (int a = 0; a < num_actions_; ++a) {
    const auto learned = model_->learned_outputs(a);
    if (learned.empty()) continue;  // the known graph maps onto itself
    const bn::TwoSliceStructure& graph = graphs_[a];
    sym_graphs_[a] = map_structure(sym, graph, n_);
    const auto& prior = spec.structure_prior[static_cast<std::size_t>(a)];
    delta += log_ratio(prior.log_prior(sym_graphs_[a]), prior.log_prior(graph));
    auto& proposed = sym_data_[a];
    proposed.resize(learned.size());
    for (std::size_t i = 0; i < learned.size(); ++i) {
      const int j = learned[i];
      const auto& data = data_[a][i];
      map_family(sym, n_, n_, graph.cardinalities(), j, graph.parents(j), image_);
      auto& target = proposed[static_cast<std::size_t>(learned_slot_[a][image_.child])];
      target.assign(data.size(), 0.0);
      for (std::size_t cell = 0; cell < data.size(); ++cell) {
        target[static_cast<std::size_t>(image_.cell_map[cell])] = data[cell];
      }
      delta -= bn::bd_family_score(prior_table(a, j, graph.parents(j)), data);
    }
    for (std::size_t i = 0; i < learned.size(); ++i) {
      const int j = learned[i];
      delta += bn::bd_family_score(prior_table(a, j, sym_graphs_[a].parents(j)), proposed[i]);
    }
  }
  if (spec.evidence && delta != kLogZero && !std::isnan(delta)) {
    const History& h = *history_;
    for (int e = 0; e < synced_episodes_ && delta != kLogZero; ++e) {
      const int* seq = seq_.data() + static_cast<std::size_t>(seq_begin_[e]) * stride_;
      const std::int64_t g0 = h.episode_begin(e);
      const std::int64_t steps = std::min(h.episode_end(e), synced_steps_) - g0;
      for (std::int64_t t = 0; t < steps; ++t) {
        const auto s = values_at(seq, t);
        const auto s_next = values_at(seq, t + 1);
        sym.apply(s, state_scratch_);
        sym.apply(s_next, state_image_);
        const std::int64_t g = g0 + t;
        const double now = spec.evidence(s, h.action(g), s_next, h.reward(g), h.terminal(g));
        const double then =
            spec.evidence(state_scratch_, h.action(g), state_image_, h.reward(g), h.terminal(g));
        if (!(then > 0.0)) {
          delta = kLogZero;
          break;
        }
        delta += std::log(then) - std::log(now);
      }
    }
  }
  MhOutcome outcome = MhOutcome::rejected;
  if (std::isnan(delta)) {
    // -inf - -inf: the current state itself has zero collapsed posterior; never move there.
    outcome = MhOutcome::rejected;
  } else if (metropolis_accept(delta, rng)) {
    apply_symmetry(sym);
    outcome = MhOutcome::accepted;
  }
  sym_stats_.record(outcome);
  return outcome;
}

void BayesAdaptiveGibbs::apply_symmetry(const StateSymmetry& sym) {
  for (int a = 0; a < num_actions_; ++a) {
    if (model_->learned_outputs(a).empty()) continue;
    graphs_[a] = sym_graphs_[a];
    rebuild_networks(a);
    for (std::size_t i = 0; i < data_[a].size(); ++i) data_[a][i].swap(sym_data_[a][i]);
    // The rows [s, s', o]: both state parts relabelled, the observation kept.
    auto& rows = rows_[a];
    const auto n = static_cast<std::size_t>(n_);
    for (std::size_t r = 0; r + static_cast<std::size_t>(width_) <= rows.size();
         r += static_cast<std::size_t>(width_)) {
      for (std::size_t part = 0; part < 2; ++part) {
        int* x = rows.data() + r + part * n;
        std::copy(x, x + n, state_scratch_.begin());
        sym.apply(state_scratch_, std::span<int>(x, n));
      }
    }
  }
  if (hmm_) {
    for (int& s : seq_) {
      const auto values = hmm_->decode(s);
      sym.apply(values, state_image_);
      s = hmm_->encode(state_image_);
    }
    return;
  }
  for (std::size_t at = 0; at + stride_ <= seq_.size(); at += stride_) {
    std::copy(seq_.begin() + static_cast<std::ptrdiff_t>(at),
              seq_.begin() + static_cast<std::ptrdiff_t>(at + stride_), state_scratch_.begin());
    sym.apply(state_scratch_, std::span<int>(seq_).subspan(at, stride_));
  }
}

bool BayesAdaptiveGibbs::iterate_original(bn::Rng& rng, std::vector<BayesAdaptiveParticle>& out) {
  if (!initialized_) {
    throw InvalidArgument("BayesAdaptiveGibbs::iterate_original: not initialised");
  }
  if (behind_history()) {
    throw InvalidArgument("BayesAdaptiveGibbs::iterate_original: the history grew; extend() first");
  }
  // The CPTs of this iteration's FFBS: the expected CPTs of prior(G) + N(current sequences).
  // Whole networks: after an accepted move theta_ holds the networks of the graphs before it.
  for (int a = 0; a < num_actions_; ++a) {
    if (model_->learned_outputs(a).empty()) continue;
    materialise_counts(a);
    theta_[a] = counts_[a];
    theta_complete_[a] = 1;
    for (int j : model_->learned_outputs(a)) {
      if (j < n_) transition_rows_drawn_ += theta_[a].table(j).num_configs();
    }
    kernel_dirty_[a] = 1;
    emission_dirty_[a] = 1;
  }
  bool made = false;
  if (!model_->actions_with_candidates().empty()) {
    const std::uint64_t accepted = stats_.accepted;
    std::vector<bn::Network> before;  // the CPTs from before the move (an ablation: allocates)
    before.reserve(static_cast<std::size_t>(num_actions_));
    for (int a = 0; a < num_actions_; ++a) before.push_back(theta_[a]);
    GraphMove move{this};
    metropolis_hastings_step(*this, move, rng, stats_);
    if (stats_.accepted != accepted) {
      out.push_back(make_particle(rng));
      made = true;
      // The next sequences are drawn under the graphs from before the move.
      for (int a = 0; a < num_actions_; ++a) {
        if (model_->learned_outputs(a).empty()) continue;
        theta_[a] = std::move(before[static_cast<std::size_t>(a)]);
        theta_complete_[a] = 1;
        kernel_dirty_[a] = 1;
        emission_dirty_[a] = 1;
      }
    }
  }
  choose_block(rng);
  push_models();
  sample_block(block_, rng, true);
  ++iterations_;
  return made;
}

std::span<const int> BayesAdaptiveGibbs::state_values(int episode) const {
  if (episode < 0 || episode >= synced_episodes_) {
    throw InvalidArgument("BayesAdaptiveGibbs::state_values: episode " + std::to_string(episode) +
                          " out of range");
  }
  const std::int64_t end = episode + 1 < synced_episodes_
                               ? seq_begin_[episode + 1]
                               : static_cast<std::int64_t>(seq_.size() / stride_);
  const auto len = static_cast<std::size_t>(end - seq_begin_[episode]);
  const int* seq = seq_.data() + static_cast<std::size_t>(seq_begin_[episode]) * stride_;
  if (!hmm_) return {seq, len * stride_};
  const auto n = static_cast<std::size_t>(n_);
  flat_scratch_.resize(len * n);
  for (std::size_t t = 0; t < len; ++t) {
    const auto x = hmm_->decode(seq[t]);
    std::copy(x.begin(), x.end(), flat_scratch_.begin() + static_cast<std::ptrdiff_t>(t * n));
  }
  return flat_scratch_;
}

std::span<const int> BayesAdaptiveGibbs::states(int episode) const {
  if (episode < 0 || episode >= synced_episodes_) {
    throw InvalidArgument("BayesAdaptiveGibbs::states: episode " + std::to_string(episode) +
                          " out of range");
  }
  const std::int64_t end = episode + 1 < synced_episodes_
                               ? seq_begin_[episode + 1]
                               : static_cast<std::int64_t>(seq_.size() / stride_);
  const auto len = static_cast<std::size_t>(end - seq_begin_[episode]);
  if (hmm_) return {seq_.data() + seq_begin_[episode], len};
  // Factored storage: encoded on demand, when the flat index exists.
  const auto cards = model_->state_cardinalities();
  double total = 1.0;
  for (int c : cards) total *= c;
  if (total > 2147483647.0) {
    throw InvalidArgument("BayesAdaptiveGibbs::states: " + std::to_string(total) +
                          " joint states exceed the flat index (2^31 - 1); use state_values");
  }
  const int* seq = seq_.data() + static_cast<std::size_t>(seq_begin_[episode]) * stride_;
  flat_scratch_.resize(len);
  for (std::size_t t = 0; t < len; ++t) {
    std::int32_t flat = 0;
    for (std::size_t i = 0; i < stride_; ++i) flat = flat * cards[i] + seq[t * stride_ + i];
    flat_scratch_[t] = flat;
  }
  return flat_scratch_;
}

std::int32_t BayesAdaptiveGibbs::current_state() const {
  if (current_values().empty()) return -1;
  const auto s = states(synced_episodes_ - 1);
  return s.back();
}

std::span<const int> BayesAdaptiveGibbs::current_values() const {
  if (synced_episodes_ == 0) return {};
  const int e = synced_episodes_ - 1;
  const std::int64_t end = static_cast<std::int64_t>(seq_.size() / stride_);
  if (end - seq_begin_[e] <= 1) return {};
  if (hmm_) return hmm_->decode(seq_.back());
  return std::span<const int>(seq_).subspan(seq_.size() - stride_, stride_);
}

const DbnHmm& BayesAdaptiveGibbs::hmm() const {
  if (!hmm_) {
    throw InvalidArgument(
        "BayesAdaptiveGibbs::hmm: a chain with a factored state sampler has no "
        "joint-state HMM");
  }
  return *hmm_;
}

BayesAdaptiveParticle BayesAdaptiveGibbs::make_particle(bn::Rng& rng) {
  if (!initialized_) throw InvalidArgument("BayesAdaptiveGibbs::make_particle: not initialised");
  // Each block is the graph's prior block plus the data counts, added cell by cell in the
  // order materialise_counts adds them, so the block equals the counts networks' bit for bit
  // without building them.
  std::vector<SharedCounts> models;
  models.reserve(static_cast<std::size_t>(num_actions_));
  for (int a = 0; a < num_actions_; ++a) {
    auto& layout = layouts_[a];
    if (!layout) layout = model_->action_graph(a, graphs_[a]);
    if (model_->learned_outputs(a).empty()) {
      // Actions without learned outputs have one graph and no counts: share one handle.
      if (!fixed_[a]) fixed_[a] = SharedCounts(layout, layout->prior_block(), model_->pool());
      models.push_back(fixed_[a]);
      continue;
    }
    SharedCounts& counts = models.emplace_back(layout, layout->prior_block(), model_->pool());
    const std::span<double> block = counts.mutate();  // a fresh node: nothing to clone
    const auto learned = layout->learned();
    for (std::size_t i = 0; i < learned.size(); ++i) {
      const ActionGraph::LearnedOutput& l = learned[i];
      const double* data = data_[a][i].data();
      double* cells = block.data() + l.counts;
      double* totals = block.data() + l.totals;
      for (int c = 0; c < l.num_configs; ++c) {
        double total = totals[c];
        for (int v = 0; v < l.cardinality; ++v) {
          const double x = data[static_cast<std::size_t>(c) * l.cardinality + v];
          if (x != 0.0) {
            cells[static_cast<std::size_t>(c) * l.cardinality + v] += x;
            total += x;
          }
        }
        totals[c] = total;
      }
    }
  }
  BayesAdaptiveParticle x = model_->make_particle(std::move(models));
  const auto values = current_values();
  if (values.empty()) {
    model_->sample_start_state(x.mutable_state(), rng);
  } else {
    std::copy(values.begin(), values.end(), x.mutable_state().begin());
  }
  return x;
}

}  // namespace fbrl::inference
