// Arithmetic on logarithms of non-negative numbers (probabilities, weights, likelihoods).
//
// Conventions used throughout fbrl::inference:
//  * log(0) is -infinity and is a legal value everywhere: a zero weight, an impossible
//    observation, a state outside the support.
//  * No function here returns NaN for inputs in [-inf, +inf). +inf inputs (an unbounded density)
//    propagate as +inf; NaN inputs propagate as NaN (they are caller bugs, not model corners).
//  * Sums are taken with the maximum factored out ("log-sum-exp"), so values like -1000 do not
//    underflow to an empty sum.
#pragma once

#include <cmath>
#include <limits>
#include <span>

namespace fbrl::inference {

/// -infinity, the logarithm of zero.
inline constexpr double kLogZero = -std::numeric_limits<double>::infinity();

/// log(x) for x >= 0, with log(0) = -inf (std::log already does this; the name says it is meant).
[[nodiscard]] inline double safe_log(double x) noexcept {
  return x > 0.0 ? std::log(x) : (x == 0.0 ? kLogZero : std::log(x));
}

/// log(exp(a) + exp(b)) without overflow or underflow. Either argument may be -inf.
[[nodiscard]] inline double log_add(double a, double b) noexcept {
  if (a < b) {
    const double t = a;
    a = b;
    b = t;
  }
  if (a == kLogZero) return kLogZero;  // both -inf
  if (a == std::numeric_limits<double>::infinity()) return a;
  return a + std::log1p(std::exp(b - a));
}

/// log(exp(a) - exp(b)) for a >= b. Returns -inf when a == b (including both -inf) and NaN when
/// a < b (the difference would be negative).
[[nodiscard]] inline double log_subtract(double a, double b) noexcept {
  if (a == b) return kLogZero;
  if (a < b) return std::numeric_limits<double>::quiet_NaN();
  return a + std::log1p(-std::exp(b - a));
}

/// log(sum_i exp(x_i)). An empty span, or one whose entries are all -inf, gives -inf.
[[nodiscard]] double log_sum_exp(std::span<const double> x) noexcept;

/// log((1/n) sum_i exp(x_i)), n = x.size(). An empty span gives -inf.
[[nodiscard]] double log_mean_exp(std::span<const double> x) noexcept;

/// Turns log-weights into normalised weights: out_i = exp(x_i - log_sum_exp(x)); returns
/// log_sum_exp(x). `out` may alias `x` and must have the same size. When every x_i is -inf the
/// weights cannot be normalised: `out` is filled with 0 and -inf is returned (no NaN).
double normalize_log_weights(std::span<const double> x, std::span<double> out) noexcept;

/// Scales non-negative weights in place so that they sum to one and returns their sum. A zero
/// sum leaves the weights untouched (all zero) and returns 0.
double normalize_weights(std::span<double> w) noexcept;

/// The effective sample size (sum w)^2 / sum w^2 of non-negative weights (normalised or not),
/// between 1 and w.size(); 0 when every weight is zero.
[[nodiscard]] double effective_sample_size(std::span<const double> w) noexcept;

/// The difference of two log-values, log(p_new) - log(p_old), for Metropolis-Hastings ratios.
/// -inf - -inf is defined as 0 (neither state has support, so the ratio carries no preference);
/// finite - -inf is +inf; -inf - finite is -inf. Never NaN for inputs in [-inf, +inf).
[[nodiscard]] inline double log_ratio(double log_new, double log_old) noexcept {
  if (log_new == kLogZero && log_old == kLogZero) return 0.0;
  return log_new - log_old;
}

}  // namespace fbrl::inference
