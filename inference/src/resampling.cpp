#include "fbrl/inference/resampling.hpp"

#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::inference {
namespace {

struct WeightSummary {
  double total = 0.0;
  std::size_t last_positive = 0;
};

WeightSummary summarize(std::span<const double> weights) {
  if (weights.empty()) throw InvalidArgument("resample: the weight vector is empty");
  WeightSummary s;
  bool any = false;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    const double w = weights[i];
    if (!(w >= 0.0) || !std::isfinite(w)) {
      throw NumericalError("resample: weight " + std::to_string(i) + " is " + std::to_string(w) +
                           " (weights must be finite and non-negative)");
    }
    if (w > 0.0) {
      s.last_positive = i;
      any = true;
    }
    s.total += w;
  }
  if (!any) throw NumericalError("resample: every weight is zero; there is nothing to resample");
  if (!std::isfinite(s.total)) throw NumericalError("resample: the weights' sum overflows");
  return s;
}

// Walks sorted positions t_0 <= t_1 <= ... in [0, 1) (given by `position(k)`) against the
// cumulative weights, writing for each k the index i with C_{i-1} <= t_k W < C_i. Indices of
// zero weight are never chosen; rounding at the top end falls back to the last positive weight.
template <class Position>
void merge_sorted(std::span<const double> weights, const WeightSummary& s,
                  std::span<std::uint32_t> ancestors, Position&& position) {
  const std::size_t n = weights.size();
  std::size_t i = 0;
  double cumulative = weights[0];
  for (std::size_t k = 0; k < ancestors.size(); ++k) {
    const double target = position(k) * s.total;
    while (cumulative <= target && i + 1 < n) {
      ++i;
      cumulative += weights[i];
    }
    // Either cumulative > target (i has positive weight), or i == n - 1 after rounding.
    std::size_t chosen = i;
    if (cumulative <= target || weights[chosen] == 0.0) chosen = s.last_positive;
    ancestors[k] = static_cast<std::uint32_t>(chosen);
  }
}

// An Exp(1) variate: -log(1 - U), U in [0, 1); 1 - U is exact and in (0, 1].
inline double exponential(fbrl::bn::Rng& rng) noexcept { return -std::log(1.0 - rng.uniform()); }

}  // namespace

std::string_view to_string(ResamplingScheme scheme) noexcept {
  switch (scheme) {
    case ResamplingScheme::multinomial:
      return "multinomial";
    case ResamplingScheme::stratified:
      return "stratified";
    case ResamplingScheme::systematic:
      return "systematic";
  }
  return "unknown";
}

ResamplingScheme parse_resampling_scheme(std::string_view name) {
  if (name == "multinomial") return ResamplingScheme::multinomial;
  if (name == "stratified") return ResamplingScheme::stratified;
  if (name == "systematic") return ResamplingScheme::systematic;
  throw InvalidArgument("unknown resampling scheme '" + std::string(name) +
                        "' (expected multinomial, stratified or systematic)");
}

void resample(ResamplingScheme scheme, std::span<const double> weights,
              std::span<std::uint32_t> ancestors, fbrl::bn::Rng& rng) {
  resample(scheme, weights, ancestors, rng, {});
}

void resample(ResamplingScheme scheme, std::span<const double> weights,
              std::span<std::uint32_t> ancestors, fbrl::bn::Rng& rng, std::span<double> workspace) {
  const WeightSummary s = summarize(weights);
  if (weights.size() > 0xffffffffULL) throw InvalidArgument("resample: more than 2^32 particles");
  const std::size_t m = ancestors.size();
  if (m == 0) return;
  const double inv_m = 1.0 / static_cast<double>(m);
  switch (scheme) {
    case ResamplingScheme::multinomial: {
      // Sorted uniforms U_(k) = (E_1 + ... + E_k) / (E_1 + ... + E_{M+1}) with E_j ~ Exp(1).
      if (workspace.empty()) {
        // No workspace: compute the normaliser on a copy of the engine, then regenerate the
        // same E_j while merging.
        fbrl::bn::Rng probe = rng;
        double total = 0.0;
        for (std::size_t k = 0; k <= m; ++k) total += exponential(probe);
        const double inv_total = total > 0.0 ? 1.0 / total : 0.0;
        double running = 0.0;
        merge_sorted(weights, s, ancestors, [&](std::size_t) {
          running += exponential(rng);
          return running * inv_total;
        });
        (void)exponential(rng);  // E_{M+1}: leave the engine where the probe left it
      } else {
        if (workspace.size() < m + 1) {
          throw InvalidArgument("resample: the workspace needs " + std::to_string(m + 1) +
                                " doubles, got " + std::to_string(workspace.size()));
        }
        double total = 0.0;
        for (std::size_t k = 0; k <= m; ++k) {
          total += exponential(rng);
          workspace[k] = total;  // partial sums
        }
        const double inv_total = total > 0.0 ? 1.0 / total : 0.0;
        merge_sorted(weights, s, ancestors,
                     [&](std::size_t k) { return workspace[k] * inv_total; });
      }
      break;
    }
    case ResamplingScheme::stratified:
      merge_sorted(weights, s, ancestors,
                   [&](std::size_t k) { return (static_cast<double>(k) + rng.uniform()) * inv_m; });
      break;
    case ResamplingScheme::systematic: {
      const double u = rng.uniform();
      merge_sorted(weights, s, ancestors,
                   [&](std::size_t k) { return (static_cast<double>(k) + u) * inv_m; });
      break;
    }
  }
}

void offspring_counts(std::span<const std::uint32_t> ancestors, std::span<std::uint32_t> counts) {
  for (auto& c : counts) c = 0;
  for (std::uint32_t a : ancestors) {
    if (a >= counts.size()) {
      throw InvalidArgument("offspring_counts: ancestor " + std::to_string(a) + " is outside the " +
                            std::to_string(counts.size()) + " particles");
    }
    ++counts[a];
  }
}

}  // namespace fbrl::inference
