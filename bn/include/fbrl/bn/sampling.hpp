// Elementary random variates drawn from an explicit fbrl::bn::Rng. They are written out here
// (rather than taken from <random>) so that a seed gives the same draws on every standard library.
#pragma once

#include <cmath>
#include <span>

#include "fbrl/bn/random.hpp"

namespace fbrl::bn {

/// A standard normal variate (Marsaglia's polar method; the second variate is discarded so the
/// function keeps no state).
[[nodiscard]] inline double standard_normal(Rng& rng) noexcept {
  for (;;) {
    const double u = 2.0 * rng.uniform() - 1.0;
    const double v = 2.0 * rng.uniform() - 1.0;
    const double s = u * u + v * v;
    if (s > 0.0 && s < 1.0) return u * std::sqrt(-2.0 * std::log(s) / s);
  }
}

/// The logarithm of a Gamma(shape, 1) variate, shape > 0. Marsaglia and Tsang's method for
/// shape >= 1; for shape < 1 it uses Gamma(a) = Gamma(a + 1) * U^(1/a) in log space, so tiny
/// shapes (1e-300) give a finite, very negative log rather than an underflowed 0.
[[nodiscard]] inline double log_gamma_variate(double shape, Rng& rng) noexcept {
  double log_boost = 0.0;
  if (shape < 1.0) {
    double u = rng.uniform();
    while (u <= 0.0) u = rng.uniform();
    log_boost = std::log(u) / shape;
    shape += 1.0;
  }
  const double d = shape - 1.0 / 3.0;
  const double c = 1.0 / std::sqrt(9.0 * d);
  for (;;) {
    double x = 0.0;
    double v = 0.0;
    do {
      x = standard_normal(rng);
      v = 1.0 + c * x;
    } while (v <= 0.0);
    v = v * v * v;
    const double u = rng.uniform();
    if (u < 1.0 - 0.0331 * (x * x) * (x * x)) return std::log(d * v) + log_boost;
    if (u > 0.0 && std::log(u) < 0.5 * x * x + d * (1.0 - v + std::log(v))) {
      return std::log(d * v) + log_boost;
    }
  }
}

/// A Gamma(shape, 1) variate (may underflow to 0 for tiny shapes; use log_gamma_variate then).
[[nodiscard]] inline double gamma_variate(double shape, Rng& rng) noexcept {
  return std::exp(log_gamma_variate(shape, rng));
}

/// One Dirichlet(alpha) draw into `out` (same size as alpha). Cells with alpha == 0 get exactly
/// 0. All arithmetic is in log space, so small parameters do not underflow to an all-zero row.
/// When every alpha is 0 the row is uniform. Allocation-free.
inline void dirichlet_variate(std::span<const double> alpha, Rng& rng,
                              std::span<double> out) noexcept {
  const std::size_t k = alpha.size();
  double max_log = -HUGE_VAL;
  for (std::size_t i = 0; i < k; ++i) {
    if (alpha[i] > 0.0) {
      out[i] = log_gamma_variate(alpha[i], rng);
      if (out[i] > max_log) max_log = out[i];
    }
  }
  if (max_log == -HUGE_VAL) {
    for (std::size_t i = 0; i < k; ++i) out[i] = 1.0 / static_cast<double>(k);
    return;
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < k; ++i) {
    out[i] = alpha[i] > 0.0 ? std::exp(out[i] - max_log) : 0.0;
    sum += out[i];
  }
  for (std::size_t i = 0; i < k; ++i) out[i] /= sum;
}

}  // namespace fbrl::bn
