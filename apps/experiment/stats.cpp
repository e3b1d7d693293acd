#include "stats.hpp"

#include <cmath>
#include <limits>

#include <boost/math/distributions/students_t.hpp>

namespace fbrl::apps::experiment {

double student_t_quantile(double p, double dof) {
  return boost::math::quantile(boost::math::students_t_distribution<double>(dof), p);
}

Interval t_interval(std::span<const double> values) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  Interval r;
  r.n = static_cast<std::int64_t>(values.size());
  if (values.empty()) {
    r.mean = r.std_error = r.low = r.high = nan;
    return r;
  }
  double sum = 0.0;
  for (double v : values) sum += v;
  r.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) {
    r.std_error = r.low = r.high = nan;
    return r;
  }
  double squares = 0.0;
  for (double v : values) squares += (v - r.mean) * (v - r.mean);
  const double n = static_cast<double>(values.size());
  r.std_error = std::sqrt(squares / (n - 1.0) / n);
  const double half = student_t_quantile(0.975, n - 1.0) * r.std_error;
  r.low = r.mean - half;
  r.high = r.mean + half;
  return r;
}

}  // namespace fbrl::apps::experiment
