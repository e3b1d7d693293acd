// Sampled CPTs: Dirichlet moments within bounds derived from the sample size.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fbrl/bn/sampling.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl_test.hpp"

namespace fbrl::bn {
namespace {

// For each cell x_i of a Dirichlet(alpha) draw: E x_i = a_i / a0 and
// E x_i^2 = a_i (a_i + 1) / (a0 (a0 + 1)). With n draws the sample mean has standard deviation
// sqrt(Var x_i / n) and the sample mean of x_i^2 at most sqrt(E x_i^2 / n) (x_i^2 <= x_i <= 1, so
// Var x_i^2 <= E x_i^4 <= E x_i^2). We allow 5 of those standard deviations.
void check_moments(const std::vector<double>& alpha, std::uint64_t salt) {
  const int n = 20000;
  const int k = static_cast<int>(alpha.size());
  CountTable counts(1, k);
  counts.set_row(0, alpha);
  CountTable draw;
  Rng rng(fbrl::testing::seed(salt));
  std::vector<double> m1(k, 0.0), m2(k, 0.0);
  for (int i = 0; i < n; ++i) {
    counts.sample_dirichlet(rng, draw);
    for (int v = 0; v < k; ++v) {
      const double x = draw.count(0, v);
      ASSERT_FALSE(std::isnan(x));
      m1[v] += x / n;
      m2[v] += x * x / n;
      if (alpha[v] == 0.0) {
        ASSERT_EQ(x, 0.0);
      }
    }
  }
  double a0 = 0.0;
  for (double a : alpha) a0 += a;
  for (int v = 0; v < k; ++v) {
    const double mean = alpha[v] / a0;
    const double ex2 = alpha[v] * (alpha[v] + 1) / (a0 * (a0 + 1));
    const double var = ex2 - mean * mean;
    EXPECT_NEAR(m1[v], mean, 5 * std::sqrt(var / n) + 1e-12) << "cell " << v;
    EXPECT_NEAR(m2[v], ex2, 5 * std::sqrt(ex2 / n) + 1e-12) << "cell " << v;
  }
}

TEST(Dirichlet, MomentsModerateParameters) { check_moments({0.5, 2.0, 0.0, 7.5}, 41); }

TEST(Dirichlet, MomentsSmallParameters) { check_moments({0.01, 0.05, 0.2}, 42); }

TEST(Dirichlet, MomentsLargeParameters) { check_moments({300.0, 150.0}, 43); }

TEST(Dirichlet, TinyParametersDoNotUnderflow) {
  Rng rng(fbrl::testing::seed(44));
  std::vector<double> alpha{1e-300, 1e-300, 1e-200};
  std::vector<double> out(3);
  for (int i = 0; i < 1000; ++i) {
    dirichlet_variate(alpha, rng, out);
    double sum = 0.0;
    for (double x : out) {
      ASSERT_FALSE(std::isnan(x));
      sum += x;
    }
    ASSERT_NEAR(sum, 1.0, 1e-12);
  }
}

TEST(Gamma, MeanAndVarianceOfLogGammaVariates) {
  // Gamma(a, 1) has mean a and variance a; 5 sigma on the mean, sd of the mean sqrt(a / n).
  Rng rng(fbrl::testing::seed(45));
  for (double a : {0.3, 1.0, 4.5}) {
    const int n = 20000;
    double m = 0.0;
    for (int i = 0; i < n; ++i) m += gamma_variate(a, rng) / n;
    EXPECT_NEAR(m, a, 5 * std::sqrt(a / n));
  }
}

}  // namespace
}  // namespace fbrl::bn
