// Summary statistics of the experiment runner: the mean over runs with a Student t interval.
//
// Runs are independent (each starts from the prior with its own seed), so per episode index the
// returns of the runs are i.i.d. and mean +/- t_{0.975, n-1} * s / sqrt(n) is an exact 95%
// interval under normality and a good approximation otherwise; episodes within a run are not
// independent, so overall figures first average each run over its episodes, then over runs.
#pragma once

#include <cstdint>
#include <span>

namespace fbrl::apps::experiment {

/// Mean of n values with its standard error and two-sided 95% Student t interval. With n = 0 every
/// field but n is NaN; with n = 1 the standard error and the interval are NaN.
struct Interval {
  std::int64_t n = 0;
  double mean = 0.0;
  double std_error = 0.0;
  double low = 0.0;
  double high = 0.0;
};

/// The 95% Student t interval of `values` (summed in order, so the result is reproducible).
[[nodiscard]] Interval t_interval(std::span<const double> values);

/// The quantile of Student's t distribution with `dof` degrees of freedom (dof > 0, p in (0, 1)).
[[nodiscard]] double student_t_quantile(double p, double dof);

/// The name of the interval, for files and messages.
inline constexpr const char* kIntervalName = "95% Student t interval over runs (n - 1 dof)";

}  // namespace fbrl::apps::experiment
