// Convergence diagnostics of several Markov chains: split R-hat and the effective sample size,
// and the per-reinvigoration record the Reinvigorator fills with them.
//
// Draws of one scalar from M chains of equal length N are passed flat, chain by chain:
// draws[c * N + i] is draw i of chain c.
//
// Split R-hat (Gelman et al., Bayesian Data Analysis, 3rd ed., section 11.4; the "rank-free"
// split R-hat of Vehtari et al. 2021): every chain is cut into its first and last h = floor(N/2)
// draws (the middle draw of an odd N is dropped), giving m = 2M half-chains of length h. With
// half-chain means mean_j, their grand mean, and their sample variances s_j^2 (divisor h - 1),
//
//     B = h / (m - 1) sum_j (mean_j - mean)^2          (between half-chains)
//     W = 1 / m sum_j s_j^2                            (within half-chains)
//     var+ = (h - 1) / h W + B / h
//     R-hat = sqrt(var+ / W).
//
// It is close to 1 when the half-chains look alike and larger when they sit in different places
// (or drift within a chain). Conventions where the formula divides by zero: fewer than 4 draws per
// chain -> undefined (nullopt); W = 0 and B = 0 (every draw equal) -> 1; W = 0 < B (each
// half-chain constant, at different values: the chains do not move) -> +infinity.
//
// Effective sample size (BDA3 section 11.5 with Geyer's initial monotone sequence, as in Stan),
// on the same half-chains: the lag-t autocorrelation is estimated from the variogram
//
//     V_t = 1 / (m (h - t)) sum_j sum_{i > t} (x_ij - x_{i-t,j})^2,   rho_t = 1 - V_t / (2 var+),
//
// and ESS = m h / tau with tau = -1 + 2 sum_{k=0}^{K} P_k, P_k = rho_{2k} + rho_{2k+1} (rho_0 = 1),
// summed while P_k > 0 and made non-increasing (each P_k at most the one before), over the pairs
// of lags below h; tau is kept at least 1 / log10(m h), so ESS <= m h log10(m h) (Stan's cap for
// antithetic chains; mh >= 10 in that bound). Conventions: undefined (nullopt) below 4 draws per
// chain; every draw equal
// -> m h (nothing varies, every draw agrees); W = 0 < B -> rho_t = 1 at every lag, giving about
// the number of half-chains.
//
// What these mean with few draws. Reinvigoration by default records about 25 / 4 ~ 7 iterations
// per chain (100 particles, 4 chains, 4 particles per iteration), so the split R-hat compares 8
// half-chains of 3 draws. That is a coarse test: it flags chains that sit in different modes
// (R-hat well above 1, or infinite when each chain keeps one graph), but a value near 1 does not
// show convergence; half-chains that short have a sample variance so noisy that R-hat of iid
// draws is itself spread around 1. Read it as "did the chains disagree?", not as "did they mix?".
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fbrl/inference/metropolis_hastings.hpp"

namespace fbrl::inference {

/// Split R-hat of `draws` (chain by chain, `chains` chains of equal length; see the file comment).
/// nullopt when a chain has fewer than 4 draws. Throws fbrl::InvalidArgument when chains < 1, the
/// size is not a multiple of `chains`, or a draw is not finite.
[[nodiscard]] std::optional<double> split_rhat(std::span<const double> draws, int chains);

/// The effective sample size of `draws` (same layout and conditions as split_rhat).
[[nodiscard]] std::optional<double> effective_sample_size(std::span<const double> draws,
                                                          int chains);

/// One parent set of a learned node and the share of the new particles that have it.
struct ParentSetShare {
  std::vector<int> parents;        ///< node ids, sorted (required parents included)
  std::vector<std::string> names;  ///< their names, in the same order
  /// The share of the new particles with this parent set.
  double share = 0.0;
};

/// The structure diagnostics of one learned node whose parents can change (it has candidate
/// edges in its action's structure prior).
struct NodeDiagnostics {
  /// The action whose network holds the node.
  int action = 0;
  int output = 0;  ///< output index in the action's two-slice network
  /// The node's name (a next-state feature is `name'`).
  std::string name;
  /// The candidate parents (node ids, ascending) and their names.
  std::vector<int> candidates;
  /// The candidates' names, in the same order.
  std::vector<std::string> candidate_names;
  /// Per candidate: the share of the new particles with that edge (the posterior edge
  /// probability as the belief holds it).
  std::vector<double> edge_share;
  /// The parent sets the new particles hold, most common first.
  std::vector<ParentSetShare> parent_sets;
  /// Split R-hat and ESS across chains of the indicator "the node's parent set is the most common
  /// one among the recorded iterations" (nullopt: too few recorded iterations).
  std::optional<double> rhat_parent_set;
  /// ESS of the same indicator (nullopt: too few recorded iterations).
  std::optional<double> ess_parent_set;
};

/// What one reinvigoration's chains did, for the run's diagnostics file (see
/// ReinvigorationOptions::diagnostics). Acceptance rates are ReinvigorationResult's statistics.
struct ReinvigorationDiagnostics {
  /// Episodes and steps of the history the chains targeted.
  int history_episodes = 0;
  /// Steps of that history.
  std::int64_t history_steps = 0;
  /// Chains that ran, and the recorded iterations per chain the R-hat and ESS use (the chains'
  /// common length: they differ by at most one).
  int chains = 0;
  /// Recorded iterations per chain.
  int recorded_iterations = 0;
  /// Split R-hat and ESS across chains of log p(history | theta, G) at the recorded iterations.
  std::optional<double> rhat_log_likelihood;
  /// ESS of the same log-likelihood.
  std::optional<double> ess_log_likelihood;
  /// One entry per learned node with candidate parents, by action then output (nodes with more
  /// than 64 candidate parents are left out).
  std::vector<NodeDiagnostics> nodes;
};

}  // namespace fbrl::inference
