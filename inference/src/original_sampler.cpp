#include "fbrl/inference/original_sampler.hpp"

#include <vector>

namespace fbrl::inference {

ReinvigorationResult reinvigorate_original(const BayesAdaptiveModel& model, const History& history,
                                           std::span<const BayesAdaptiveParticle> current,
                                           std::span<const double> weights,
                                           const ReinvigorationOptions& options, bn::Rng& rng) {
  const std::size_t total = requested_particles(current, weights, options);
  bn::Rng engine(bn::derive_seed(rng(), 0));
  GibbsOptions gibbs = options.gibbs;
  gibbs.parameters = ParameterUpdate::expected_counts;
  gibbs.symmetry_moves_per_iteration = 0;
  BayesAdaptiveGibbs chain(model, history, gibbs);

  // One particle of the current belief, by weight (a few tries), then the prior.
  bool ok = false;
  double weight_sum = 0.0;
  for (double w : weights) weight_sum += w;
  for (int t = 0; t < 8 && !ok && !current.empty(); ++t) {
    std::size_t index = static_cast<std::size_t>(engine.below(current.size()));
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
    }
    ok = chain.initialize(current[index], engine);
  }
  std::vector<bn::TwoSliceStructure> graphs(static_cast<std::size_t>(model.num_actions()));
  for (int t = 0; t < 8 && !ok; ++t) {
    for (int a = 0; a < model.num_actions(); ++a) graphs[a] = model.sample_structure(a, engine);
    ok = chain.initialize(graphs, engine);
  }
  ReinvigorationResult result;
  if (!ok) {
    result.status = ReinvigorationStatus::impossible;
    return result;
  }
  const auto cap = static_cast<std::int64_t>(total) * kOriginalIterationsPerParticle;
  double ll_sum = 0.0;
  std::int64_t i = 0;
  for (; i < cap && result.particles.size() < total; ++i) {
    // The particle (if any) is made before the iteration's FFBS: the likelihood it records is
    // that of the sequences it counts.
    const double ll = chain.log_likelihood();
    if (chain.iterate_original(engine, result.particles)) ll_sum += ll;
  }
  while (result.particles.size() < total) {
    result.particles.push_back(chain.make_particle(engine));
    ll_sum += chain.log_likelihood();
    ++result.padded_particles;
  }
  result.graph_moves = chain.graph_statistics();
  result.iterations = chain.iterations();
  result.episodes_drawn = chain.episodes_drawn();
  result.ffbs_failures = chain.ffbs_failures();
  result.mean_log_likelihood = ll_sum / static_cast<double>(result.particles.size());
  return result;
}

}  // namespace fbrl::inference
