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
#include "fbrl/inference/original_sampler.hpp"

#if defined(FBRL_WITH_TBB)
#include <tbb/parallel_for.h>
#endif

namespace fbrl::inference {

ReinvigorationTrigger parse_reinvigoration_trigger(std::string_view text) {
  if (text == "log-likelihood") return ReinvigorationTrigger::log_likelihood;
  if (text == "log-likelihood-per-feature")
    return ReinvigorationTrigger::log_likelihood_per_feature;
  if (text == "lineages") return ReinvigorationTrigger::lineages;
  throw InvalidArgument("--trigger: '" + std::string(text) +
                        "' is not one of log-likelihood, log-likelihood-per-feature, lineages");
}

// ---- reinvigorate -----------------------------------------------------------------------

namespace {

void check_reinvigoration_options(const ReinvigorationOptions& options) {
  if (options.chains < 1 || options.burn_in < 0 || options.thinning < 1 ||
      options.draws_per_iteration < 1 || options.warm_burn_in < 0) {
    throw InvalidArgument(
        "ReinvigorationOptions: need chains >= 1, burn_in >= 0, thinning >= 1, "
        "draws_per_iteration >= 1, warm_burn_in >= 0");
  }
  if (!(options.lineage_fraction > 0.0 && options.lineage_fraction <= 1.0)) {
    throw InvalidArgument("ReinvigorationOptions::lineage_fraction must be in (0, 1], got " +
                          std::to_string(options.lineage_fraction));
  }
  check_options(options.gibbs);
}

// The name of node `node` of the two-slice layout: a state feature, "name'" for its next value,
// or an observation feature.
std::string node_name(const BayesAdaptiveModel& model, int node) {
  const int n = model.num_state_features();
  const auto& states = model.spec().state_space;
  if (node < n) return states.variable(node).name;
  if (node < 2 * n) return states.variable(node - n).name + "'";
  return model.spec().observation_space.variable(node - 2 * n).name;
}

}  // namespace

void Reinvigorator::track_nodes(const BayesAdaptiveModel& model) {
  tracked_.clear();
  for (int a = 0; a < model.num_actions(); ++a) {
    const bn::StructurePrior& prior = model.spec().structure_prior[a];
    for (int output : model.learned_outputs(a)) {
      TrackedNode t;
      t.action = a;
      t.output = output;
      for (const bn::Edge& e : prior.candidates()) {
        if (e.child == output) t.candidates.push_back(e.parent);
      }
      if (!t.candidates.empty() && t.candidates.size() <= 64) tracked_.push_back(std::move(t));
    }
  }
}

void Reinvigorator::record(const BayesAdaptiveGibbs& chain, Trace& trace) const {
  trace.log_likelihood.push_back(chain.log_likelihood());
  for (const TrackedNode& t : tracked_) {
    const bn::TwoSliceStructure& g = chain.graphs()[static_cast<std::size_t>(t.action)];
    std::uint64_t mask = 0;
    for (std::size_t k = 0; k < t.candidates.size(); ++k) {
      if (g.has_edge(t.candidates[k], t.output)) mask |= std::uint64_t{1} << k;
    }
    trace.parent_sets.push_back(mask);
  }
}

void Reinvigorator::fill_diagnostics(const BayesAdaptiveModel& model, const History& history,
                                     std::span<const char> chain_ok, ReinvigorationResult& result) {
  ReinvigorationDiagnostics& d = result.diagnostics;
  d.history_episodes = history.num_episodes();
  d.history_steps = history.num_steps();
  // The chains' common recorded length (they differ by at most one).
  std::size_t length = 0;
  bool first = true;
  for (std::size_t c = 0; c < traces_.size(); ++c) {
    if (!chain_ok[c]) continue;
    length = first ? traces_[c].log_likelihood.size()
                   : std::min(length, traces_[c].log_likelihood.size());
    first = false;
    ++d.chains;
  }
  d.recorded_iterations = static_cast<int>(length);
  // Flat chain-by-chain draws of one scalar per recorded iteration.
  const auto fill = [&](auto&& value) {
    scratch_.clear();
    for (std::size_t c = 0; c < traces_.size(); ++c) {
      if (!chain_ok[c]) continue;
      for (std::size_t i = 0; i < length; ++i) scratch_.push_back(value(traces_[c], i));
    }
    bool finite = true;
    for (double x : scratch_) finite = finite && std::isfinite(x);
    return finite && d.chains > 0;
  };
  if (fill([](const Trace& t, std::size_t i) { return t.log_likelihood[i]; })) {
    d.rhat_log_likelihood = split_rhat(scratch_, d.chains);
    d.ess_log_likelihood = effective_sample_size(scratch_, d.chains);
  }
  const std::size_t num_tracked = tracked_.size();
  const double num_particles = static_cast<double>(result.particles.size());
  for (std::size_t k = 0; k < num_tracked; ++k) {
    const TrackedNode& t = tracked_[k];
    NodeDiagnostics node;
    node.action = t.action;
    node.output = t.output;
    node.name = node_name(model, model.num_state_features() + t.output);
    node.candidates = t.candidates;
    for (int p : t.candidates) node.candidate_names.push_back(node_name(model, p));
    node.edge_share.assign(t.candidates.size(), 0.0);
    // Shares of the new particles per parent set.
    std::vector<std::pair<std::vector<int>, double>> sets;
    for (const BayesAdaptiveParticle& x : result.particles) {
      const bn::TwoSliceStructure& g = x.graph(t.action);
      const std::span<const int> parents = g.parents(t.output);
      for (std::size_t j = 0; j < t.candidates.size(); ++j) {
        if (g.has_edge(t.candidates[j], t.output)) node.edge_share[j] += 1.0;
      }
      auto it = std::find_if(sets.begin(), sets.end(), [&](const auto& s) {
        return std::equal(s.first.begin(), s.first.end(), parents.begin(), parents.end());
      });
      if (it == sets.end()) {
        sets.emplace_back(std::vector<int>(parents.begin(), parents.end()), 1.0);
      } else {
        it->second += 1.0;
      }
    }
    if (num_particles > 0) {
      for (double& e : node.edge_share) e /= num_particles;
    }
    // Most common first, ties by parent set (std::sort: a total order, so deterministic).
    std::sort(sets.begin(), sets.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second > b.second : a.first < b.first;
    });
    for (auto& [parents, count] : sets) {
      ParentSetShare s{std::move(parents), {}, count / num_particles};
      for (int p : s.parents) s.names.push_back(node_name(model, p));
      node.parent_sets.push_back(std::move(s));
    }
    // The most common parent set among the recorded iterations, then its indicator's R-hat.
    std::vector<std::pair<std::uint64_t, int>> masks;
    for (std::size_t c = 0; c < traces_.size(); ++c) {
      if (!chain_ok[c]) continue;
      for (std::size_t i = 0; i < length; ++i) {
        const std::uint64_t m = traces_[c].parent_sets[i * num_tracked + k];
        auto it =
            std::find_if(masks.begin(), masks.end(), [&](const auto& e) { return e.first == m; });
        if (it == masks.end()) {
          masks.emplace_back(m, 1);
        } else {
          ++it->second;
        }
      }
    }
    if (!masks.empty()) {
      const std::uint64_t mode =
          std::max_element(masks.begin(), masks.end(), [](const auto& a, const auto& b) {
            return a.second < b.second;
          })->first;
      if (fill([&](const Trace& tr, std::size_t i) {
            return tr.parent_sets[i * num_tracked + k] == mode ? 1.0 : 0.0;
          })) {
        node.rhat_parent_set = split_rhat(scratch_, d.chains);
        node.ess_parent_set = effective_sample_size(scratch_, d.chains);
      }
    }
    d.nodes.push_back(std::move(node));
  }
}

Reinvigorator::Reinvigorator(ReinvigorationOptions options) : options_(options) {
  check_reinvigoration_options(options_);
}

Reinvigorator::~Reinvigorator() = default;

void Reinvigorator::clear() noexcept {
  chains_.clear();
  model_ = nullptr;
  history_ = nullptr;
}

int Reinvigorator::num_kept_chains() const noexcept {
  int kept = 0;
  for (const auto& c : chains_) kept += c && c->initialized() ? 1 : 0;
  return kept;
}

std::size_t requested_particles(std::span<const BayesAdaptiveParticle> current,
                                std::span<const double> weights,
                                const ReinvigorationOptions& options) {
  if (!weights.empty() && weights.size() != current.size()) {
    throw InvalidArgument("reinvigorate: " + std::to_string(weights.size()) + " weights for " +
                          std::to_string(current.size()) + " particles");
  }
  const std::size_t total = options.num_particles > 0 ? options.num_particles : current.size();
  if (total == 0) {
    throw InvalidArgument(
        "reinvigorate: no particles requested (num_particles = 0 and the current belief is "
        "empty)");
  }
  return total;
}

ReinvigorationResult Reinvigorator::run(const BayesAdaptiveModel& model, const History& history,
                                        std::span<const BayesAdaptiveParticle> current,
                                        std::span<const double> weights, bn::Rng& rng) {
  const ReinvigorationOptions& options = options_;
  if (options.gibbs.variant == McmcVariant::original) {
    clear();  // the original sampler keeps no chains
    return reinvigorate_original(model, history, current, weights, options, rng);
  }
  const std::size_t total = requested_particles(current, weights, options);
  double weight_sum = 0.0;
  for (double w : weights) weight_sum += w;
  const int chains = static_cast<int>(std::min<std::size_t>(options.chains, total));
  const std::uint64_t root = rng();
  if (model_ != &model || history_ != &history || chains_.size() != std::size_t(chains)) {
    clear();
    chains_.resize(static_cast<std::size_t>(chains));
    model_ = &model;
    history_ = &history;
  }

  struct ChainOutput {
    bool ok = false;
    bool warm = false;
    std::vector<BayesAdaptiveParticle> particles;
    MhStatistics stats;
    MhStatistics symmetry;
    std::int64_t iterations = 0;
    std::int64_t episodes = 0;
    std::int64_t failures = 0;
    double ll_sum = 0.0;
  };
  std::vector<ChainOutput> outputs(static_cast<std::size_t>(chains));
  const bool diagnose = options.diagnostics;
  if (diagnose) {
    track_nodes(model);
    traces_.resize(static_cast<std::size_t>(chains));
    for (Trace& t : traces_) t.clear();
  }

  // A cold start of chain c into `chain`: from a current particle (weighted), then the prior.
  const auto cold_start = [&](BayesAdaptiveGibbs& chain, bn::Rng& engine) {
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
    return ok;
  };

  // Phase 1: extend the kept chains (each with its own engine, kept for phase 3).
  std::vector<bn::Rng> engines;
  engines.reserve(static_cast<std::size_t>(chains));
  for (int c = 0; c < chains; ++c) engines.emplace_back(bn::derive_seed(root, std::uint64_t(c)));
  std::vector<double> log_weights(static_cast<std::size_t>(chains), 0.0);
  const auto extend_chain = [&](int c) {
    auto& chain = chains_[static_cast<std::size_t>(c)];
    ChainOutput& out = outputs[static_cast<std::size_t>(c)];
    out.warm = options.persistent && chain && chain->initialized() &&
               chain->extend(engines[static_cast<std::size_t>(c)]);
    if (out.warm) log_weights[static_cast<std::size_t>(c)] = chain->extension_log_weight();
  };
  // Phase 3: start the chains that were not extended, then burn in and record.
  const auto run_chain = [&](int c) {
    bn::Rng& engine = engines[static_cast<std::size_t>(c)];
    auto& chain = chains_[static_cast<std::size_t>(c)];
    ChainOutput& out = outputs[static_cast<std::size_t>(c)];
    if (!out.warm) {
      chain = std::make_unique<BayesAdaptiveGibbs>(model, history, options.gibbs);
      if (!cold_start(*chain, engine)) {
        chain.reset();
        return;
      }
    }
    out.ok = true;
    const MhStatistics stats_before = chain->graph_statistics();
    const MhStatistics symmetry_before = chain->symmetry_statistics();
    const std::int64_t iterations_before = chain->iterations();
    const std::int64_t episodes_before = chain->episodes_drawn();
    const std::int64_t failures_before = chain->ffbs_failures();
    const std::size_t count =
        total / static_cast<std::size_t>(chains) + (static_cast<std::size_t>(c) < total % chains);
    out.particles.reserve(count);
    if (diagnose) {
      Trace& trace = traces_[static_cast<std::size_t>(c)];
      const std::size_t iterations =
          (count + static_cast<std::size_t>(options.draws_per_iteration) - 1) /
          static_cast<std::size_t>(options.draws_per_iteration);
      trace.log_likelihood.reserve(iterations);
      trace.parent_sets.reserve(iterations * tracked_.size());
    }
    const int burn_in = out.warm ? options.warm_burn_in : options.burn_in;
    for (int i = 0; i < burn_in; ++i) chain->iterate(engine);
    while (out.particles.size() < count) {
      for (int t = 1; t < options.thinning; ++t) chain->iterate(engine);
      const std::size_t left = count - out.particles.size();
      const int draws = static_cast<int>(
          std::min<std::size_t>(left, static_cast<std::size_t>(options.draws_per_iteration)));
      chain->iterate_and_draw(engine, draws, out.particles);
      out.ll_sum += draws * chain->log_likelihood();
      if (diagnose) record(*chain, traces_[static_cast<std::size_t>(c)]);
    }
    const MhStatistics& after = chain->graph_statistics();
    out.stats.proposed = after.proposed - stats_before.proposed;
    out.stats.accepted = after.accepted - stats_before.accepted;
    out.stats.rejected = after.rejected - stats_before.rejected;
    out.stats.invalid = after.invalid - stats_before.invalid;
    const MhStatistics& sym = chain->symmetry_statistics();
    out.symmetry.proposed = sym.proposed - symmetry_before.proposed;
    out.symmetry.accepted = sym.accepted - symmetry_before.accepted;
    out.symmetry.rejected = sym.rejected - symmetry_before.rejected;
    out.symmetry.invalid = sym.invalid - symmetry_before.invalid;
    out.iterations = chain->iterations() - iterations_before;
    out.episodes = chain->episodes_drawn() - episodes_before;
    out.failures = chain->ffbs_failures() - failures_before;
  };
  const auto for_each_chain = [&](auto&& f) {
#if defined(FBRL_WITH_TBB)
    if (options.parallel && chains > 1) {
      tbb::parallel_for(0, chains, [&](int c) { f(c); });
      return;
    }
#endif
    for (int c = 0; c < chains; ++c) f(c);
  };

  for_each_chain(extend_chain);
  // Phase 2: resample the extended chains by their extension weights (resample-move), so that
  // a chain the new observations speak against is replaced by a copy of one they favour.
  int resampled = 0;
  std::vector<int> warm;
  for (int c = 0; c < chains; ++c) {
    if (outputs[static_cast<std::size_t>(c)].warm) warm.push_back(c);
  }
  if (options.resample_chains && warm.size() >= 2) {
    double top = kLogZero;
    for (int c : warm) top = std::max(top, log_weights[static_cast<std::size_t>(c)]);
    std::vector<double> w;
    double sum = 0.0, sum2 = 0.0;
    for (int c : warm) {
      const double x = std::exp(log_weights[static_cast<std::size_t>(c)] - top);
      w.push_back(x);
      sum += x;
      sum2 += x * x;
    }
    const auto k = static_cast<double>(warm.size());
    // Resample only when the weights are uneven (effective sample size below half), so that
    // chains that agree with each other keep their own histories.
    if (std::isfinite(top) && sum * sum / sum2 < 0.5 * k) {
      bn::Rng engine(bn::derive_seed(root, static_cast<std::uint64_t>(chains)));
      const double u0 = engine.uniform();
      std::vector<int> ancestor(warm.size());
      double acc = w[0];
      std::size_t j = 0;
      for (std::size_t i = 0; i < warm.size(); ++i) {  // systematic resampling
        const double u = (u0 + static_cast<double>(i)) / k * sum;
        while (j + 1 < warm.size() && u >= acc) acc += w[++j];
        ancestor[i] = warm[j];
      }
      // Copies first (from the chains as they were), then the slots are overwritten.
      std::vector<std::unique_ptr<BayesAdaptiveGibbs>> copies(warm.size());
      for (std::size_t i = 0; i < warm.size(); ++i) {
        if (ancestor[i] == warm[i]) continue;
        copies[i] =
            std::make_unique<BayesAdaptiveGibbs>(*chains_[static_cast<std::size_t>(ancestor[i])]);
      }
      for (std::size_t i = 0; i < warm.size(); ++i) {
        if (!copies[i]) continue;
        chains_[static_cast<std::size_t>(warm[i])] = std::move(copies[i]);
        ++resampled;
      }
    }
  }
  for_each_chain(run_chain);
  if (!options.persistent) clear();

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
    result.symmetry_moves += out.symmetry;
    result.iterations += out.iterations;
    result.episodes_drawn += out.episodes;
    result.ffbs_failures += out.failures;
    result.warm_chains += out.warm ? 1 : 0;
    ll_sum += out.ll_sum;
  }
  result.resampled_chains = resampled;
  result.status = failed == 0        ? ReinvigorationStatus::ok
                  : failed == chains ? ReinvigorationStatus::impossible
                                     : ReinvigorationStatus::partial;
  if (!result.particles.empty()) {
    result.mean_log_likelihood = ll_sum / static_cast<double>(result.particles.size());
  }
  if (diagnose) {
    std::vector<char> ok(outputs.size());
    for (std::size_t c = 0; c < outputs.size(); ++c) ok[c] = outputs[c].ok ? 1 : 0;
    fill_diagnostics(model, history, ok, result);
  }
  return result;
}

ReinvigorationResult reinvigorate(const BayesAdaptiveModel& model, const History& history,
                                  std::span<const BayesAdaptiveParticle> current,
                                  std::span<const double> weights,
                                  const ReinvigorationOptions& options, bn::Rng& rng) {
  ReinvigorationOptions cold = options;
  cold.persistent = false;
  return Reinvigorator(cold).run(model, history, current, weights, rng);
}

// ---- BayesAdaptiveBelief ----------------------------------------------------------------

namespace {
ReinvigorationOptions reinvigoration_options(const BayesAdaptiveBeliefOptions& options) {
  ReinvigorationOptions r = options.reinvigoration;
  if (r.num_particles == 0) r.num_particles = options.num_particles;
  return r;
}
}  // namespace

BayesAdaptiveBelief::BayesAdaptiveBelief(std::shared_ptr<const BayesAdaptiveModel> model,
                                         BayesAdaptiveBeliefOptions options)
    : model_(std::move(model)),
      options_(options),
      filter_(BayesAdaptivePropagator(model_), options.filter),
      history_(model_ ? model_->num_observation_features() : 0),
      reinvigorator_(reinvigoration_options(options)) {
  if (options_.num_particles == 0) {
    throw InvalidArgument("BayesAdaptiveBeliefOptions::num_particles must be >= 1");
  }
  // A state sampler that cannot serve the model is refused now, not at the first trigger.
  if (model_ && options_.reinvigorate &&
      options_.reinvigoration.gibbs.variant == McmcVariant::exact) {
    (void)choose_state_sampler(*model_, options_.reinvigoration.gibbs.state_sampler);
  }
}

void BayesAdaptiveBelief::reset(bn::Rng& rng) {
  filter_.assign(
      model_->sample_prior_particles(options_.num_particles, options_.prior_graphs, rng));
  history_.clear();
  reinvigorator_.clear();
  reinvigorations_ = 0;
  last_reinvigoration_ = ReinvigorationResult{};
}

void BayesAdaptiveBelief::begin_episode(bn::Rng& rng) {
  if (filter_.empty()) reset(rng);
  history_.begin_episode();
  for (auto& x : filter_.mutable_particles()) model_->reset_state(x, rng);
}

ReinvigorationResult BayesAdaptiveBelief::reinvigorate_now(bn::Rng& rng) {
  ReinvigorationResult r =
      reinvigorator_.run(*model_, history_, filter_.particles(), filter_.weights(), rng);
  if (!r.particles.empty()) {
    filter_.assign(std::move(r.particles));
    r.particles.clear();
    ++reinvigorations_;
  } else {
    filter_.reset_log_likelihood();
    filter_.reset_lineages();
  }
  last_reinvigoration_ = r;
  return r;
}

bool BayesAdaptiveBelief::trigger_fired(const UpdateResult& update) const {
  const ReinvigorationOptions& o = options_.reinvigoration;
  switch (o.trigger) {
    case ReinvigorationTrigger::log_likelihood:
      return filter_.log_likelihood() < options_.threshold;
    case ReinvigorationTrigger::log_likelihood_per_feature:
      return filter_.log_likelihood() <
             options_.threshold * std::max(1, model_->num_observation_features());
    case ReinvigorationTrigger::lineages: {
      const double bound = std::max(1.0, o.lineage_fraction * static_cast<double>(filter_.size()));
      return !update.ok() || static_cast<double>(filter_.distinct_lineages()) < bound;
    }
  }
  return false;
}

BeliefUpdateResult BayesAdaptiveBelief::update(int action, const Percept& percept, bn::Rng& rng) {
  if (filter_.empty()) reset(rng);
  history_.add(action, percept);
  BeliefUpdateResult result;
  result.filter = filter_.update(action, percept, rng);
  if (options_.reinvigorate && trigger_fired(result.filter)) {
    const ReinvigorationResult r = reinvigorate_now(rng);
    result.triggered = true;
    result.reinvigorated = r.status != ReinvigorationStatus::impossible;
    result.reinvigoration = r.status;
  }
  return result;
}

}  // namespace fbrl::inference
