#include "fbrl/bn/structure_mcmc.hpp"

#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

bool structure_mcmc_step(TwoSliceStructure& s, double& log_posterior, BDScore& score,
                         const StructurePrior& prior, double reverse_probability, Rng& rng) {
  const bool reverse = reverse_probability > 0.0 && rng.uniform() < reverse_probability;
  const Proposal p = reverse ? propose_reverse(s, prior, rng) : propose_toggle(s, prior, rng);
  if (!p.legal) return false;
  const double prior_delta = prior.log_prior_delta(s, p.edit);
  if (prior_delta == -HUGE_VAL) return false;
  const double score_delta = score.delta(s, p.edit);
  const double log_ratio = score_delta + prior_delta + p.log_proposal_ratio;
  if (!metropolis_hastings_accept(log_ratio, rng)) return false;
  apply_edit(s, p.edit);
  log_posterior += score_delta + prior_delta;
  return true;
}

StructureMcmcResult run_structure_mcmc(BDScore& score, const StructurePrior& prior,
                                       TwoSliceStructure start, const StructureMcmcOptions& options,
                                       Rng& rng) {
  if (options.iterations < 0 || options.burn_in < 0 || options.thin < 1) {
    throw InvalidArgument("structure MCMC needs iterations >= 0, burn-in >= 0, thin >= 1");
  }
  if (!(options.reverse_probability >= 0.0 && options.reverse_probability <= 1.0)) {
    throw InvalidArgument("reverse probability must be in [0, 1]");
  }
  if (!prior.admits(start)) {
    throw InvalidArgument("the starting structure is not admitted by the structure prior");
  }
  StructureMcmcResult result;
  result.num_outputs = start.num_outputs();
  result.edge_probability.assign(static_cast<std::size_t>(start.num_nodes()) * start.num_outputs(),
                                 0.0);
  double log_post = score.total(start) + prior.log_prior(start);
  result.best = start;
  result.best_log_posterior = log_post;
  TwoSliceStructure s = std::move(start);
  const std::int64_t total = options.burn_in + options.iterations;
  std::vector<std::int64_t> hits(result.edge_probability.size(), 0);
  for (std::int64_t it = 0; it < total; ++it) {
    ++result.proposed;
    if (structure_mcmc_step(s, log_post, score, prior, options.reverse_probability, rng)) {
      ++result.accepted;
      if (log_post > result.best_log_posterior) {
        result.best_log_posterior = log_post;
        result.best = s;
      }
    }
    if (it >= options.burn_in && (it - options.burn_in) % options.thin == 0) {
      ++result.samples;
      for (int c = 0; c < s.num_outputs(); ++c) {
        for (int p : s.parents(c)) ++hits[static_cast<std::size_t>(p) * s.num_outputs() + c];
      }
    }
  }
  if (result.samples > 0) {
    for (std::size_t i = 0; i < hits.size(); ++i) {
      result.edge_probability[i] =
          static_cast<double>(hits[i]) / static_cast<double>(result.samples);
    }
  }
  result.last = std::move(s);
  return result;
}

std::vector<double> exact_edge_posterior(BDScore& score, const StructurePrior& prior,
                                         const TwoSliceStructure& empty,
                                         std::int64_t* num_structures, int max_candidates) {
  const auto cands = prior.candidates();
  if (static_cast<int>(cands.size()) > max_candidates) {
    throw InvalidArgument("exact enumeration over " + std::to_string(cands.size()) +
                          " candidate edges exceeds the limit of " +
                          std::to_string(max_candidates));
  }
  const int outputs = empty.num_outputs();
  std::vector<double> log_w;
  std::vector<std::vector<char>> present;
  const std::uint64_t n = std::uint64_t{1} << cands.size();
  for (std::uint64_t mask = 0; mask < n; ++mask) {
    std::vector<std::vector<int>> parents(outputs);
    for (const Edge& e : prior.required()) parents[e.child].push_back(e.parent);
    for (std::size_t k = 0; k < cands.size(); ++k) {
      if (mask >> k & 1U) parents[cands[k].child].push_back(cands[k].parent);
    }
    TwoSliceStructure s = empty;
    bool ok = true;
    for (int c = 0; c < outputs && ok; ++c) {
      try {
        s.set_parents(c, parents[c]);
      } catch (const InvalidArgument&) {
        ok = false;  // cyclic
      }
    }
    if (!ok || !prior.admits(s)) continue;
    log_w.push_back(score.total(s) + prior.log_prior(s));
    std::vector<char> edges(static_cast<std::size_t>(s.num_nodes()) * outputs, 0);
    for (int c = 0; c < outputs; ++c) {
      for (int p : s.parents(c)) edges[static_cast<std::size_t>(p) * outputs + c] = 1;
    }
    present.push_back(std::move(edges));
  }
  if (num_structures != nullptr) *num_structures = static_cast<std::int64_t>(log_w.size());
  std::vector<double> post(static_cast<std::size_t>(empty.num_nodes()) * outputs, 0.0);
  if (log_w.empty()) return post;
  double max_w = -HUGE_VAL;
  for (double w : log_w) max_w = std::max(max_w, w);
  if (max_w == -HUGE_VAL) throw NumericalError("every admitted structure has probability zero");
  double z = 0.0;
  for (std::size_t i = 0; i < log_w.size(); ++i) {
    const double w = std::exp(log_w[i] - max_w);
    z += w;
    for (std::size_t k = 0; k < post.size(); ++k) {
      if (present[i][k]) post[k] += w;
    }
  }
  for (double& p : post) p /= z;
  return post;
}

}  // namespace fbrl::bn
