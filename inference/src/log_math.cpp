#include "fbrl/inference/log_math.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace fbrl::inference {

double log_sum_exp(std::span<const double> x) noexcept {
  double m = kLogZero;
  for (double v : x) m = std::max(m, v);
  if (m == kLogZero || std::isinf(m) || std::isnan(m)) {
    // Empty, all -inf (-> -inf), or a +inf entry (-> +inf). NaN inputs: std::max skips a NaN that
    // is not the first operand, so look for one explicitly.
    for (double v : x) {
      if (std::isnan(v)) return v;
    }
    return m;
  }
  double s = 0.0;
  for (double v : x) s += std::exp(v - m);
  return m + std::log(s);
}

double log_mean_exp(std::span<const double> x) noexcept {
  if (x.empty()) return kLogZero;
  return log_sum_exp(x) - std::log(static_cast<double>(x.size()));
}

double normalize_log_weights(std::span<const double> x, std::span<double> out) noexcept {
  const double z = log_sum_exp(x);
  if (z == kLogZero) {
    std::fill(out.begin(), out.end(), 0.0);
    return z;
  }
  for (std::size_t i = 0; i < x.size(); ++i) out[i] = std::exp(x[i] - z);
  return z;
}

double normalize_weights(std::span<double> w) noexcept {
  double s = 0.0;
  for (double v : w) s += v;
  if (s > 0.0) {
    const double inv = 1.0 / s;
    for (double& v : w) v *= inv;
  }
  return s;
}

double effective_sample_size(std::span<const double> w) noexcept {
  // Scale by the largest weight first so that the squares of huge unnormalised weights do not
  // overflow (and those of tiny ones do not underflow).
  double m = 0.0;
  for (double v : w) m = std::max(m, v);
  if (!(m > 0.0) || !std::isfinite(m)) return 0.0;
  const double inv = 1.0 / m;
  double s = 0.0;
  double s2 = 0.0;
  for (double v : w) {
    const double x = v * inv;
    s += x;
    s2 += x * x;
  }
  return s * s / s2;
}

}  // namespace fbrl::inference
