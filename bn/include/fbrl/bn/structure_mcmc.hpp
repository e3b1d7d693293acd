// Structure MCMC: Metropolis-Hastings over DAGs with toggle and reverse proposals.
//
// The target is P(G | D) ∝ exp(BD score(G) + log StructurePrior(G)). Each iteration picks the
// reverse proposal with probability `reverse_probability` (toggle otherwise), and accepts with
// probability min(1, exp(score delta + prior delta + log proposal ratio)). After `burn_in`
// iterations every `thin`-th state is recorded for the edge posteriors.
//
// metropolis_hastings_accept is the reusable accept step (it will move to the inference module's
// generic MH kernel).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"

namespace fbrl::bn {

/// Accepts with probability min(1, exp(log_ratio)). A NaN or -inf ratio rejects; +inf accepts.
/// Draws one uniform only when 0 > log_ratio > -inf.
[[nodiscard]] inline bool metropolis_hastings_accept(double log_ratio, Rng& rng) noexcept {
  if (!(log_ratio < 0.0)) return log_ratio >= 0.0;  // NaN -> false, >= 0 (or +inf) -> true
  if (log_ratio == -HUGE_VAL) return false;
  double u = rng.uniform();
  while (u <= 0.0) u = rng.uniform();
  return std::log(u) < log_ratio;
}

/// Settings of structure_mcmc: the edge chain and what it records.
struct StructureMcmcOptions {
  std::int64_t iterations = 10000;   ///< recorded-phase iterations (after burn-in)
  std::int64_t burn_in = 1000;       ///< iterations discarded first
  std::int64_t thin = 1;             ///< record every thin-th state (>= 1)
  double reverse_probability = 0.2;  ///< chance of a reverse proposal per iteration
};

/// What structure_mcmc recorded: edge posteriors, the best and the last graph, the acceptance.
struct StructureMcmcResult {
  /// Posterior inclusion frequency of edge parent -> child: [parent * num_outputs + child].
  std::vector<double> edge_probability;
  /// The number of outputs (the stride of edge_probability).
  int num_outputs = 0;
  TwoSliceStructure best;           ///< highest log posterior seen (burn-in included)
  double best_log_posterior = 0.0;  ///< its score + log prior
  TwoSliceStructure last;           ///< the chain's final state
  std::int64_t proposed = 0;        ///< proposals made (burn-in included)
  std::int64_t accepted = 0;        ///< proposals accepted
  std::int64_t samples = 0;         ///< states recorded
  /// P(parent -> output child), the share of the recorded states holding the edge.
  [[nodiscard]] double edge(int parent, int child) const {
    return edge_probability[static_cast<std::size_t>(parent) * num_outputs + child];
  }
  /// accepted / proposed (0 when nothing was proposed).
  [[nodiscard]] double acceptance_rate() const {
    return proposed == 0 ? 0.0 : static_cast<double>(accepted) / static_cast<double>(proposed);
  }
};

/// One MH step from `s` (modified in place). `log_posterior` is kept up to date. Returns whether
/// the proposal was accepted.
bool structure_mcmc_step(TwoSliceStructure& s, double& log_posterior, BDScore& score,
                         const StructurePrior& prior, double reverse_probability, Rng& rng);

/// Runs a chain from `start` (which must be admitted by the prior: InvalidArgument otherwise).
[[nodiscard]] StructureMcmcResult run_structure_mcmc(BDScore& score, const StructurePrior& prior,
                                                     TwoSliceStructure start,
                                                     const StructureMcmcOptions& options, Rng& rng);

/// Exact edge posteriors by enumerating every admitted structure (2^candidates of them, at most
/// 2^max_candidates; InvalidArgument beyond). `empty` gives the node cardinalities. Also returns
/// the number of admitted DAGs through `num_structures` when non-null.
[[nodiscard]] std::vector<double> exact_edge_posterior(BDScore& score, const StructurePrior& prior,
                                                       const TwoSliceStructure& empty,
                                                       std::int64_t* num_structures = nullptr,
                                                       int max_candidates = 20);

}  // namespace fbrl::bn
