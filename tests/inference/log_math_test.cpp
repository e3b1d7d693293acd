#include "fbrl/inference/log_math.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace fi = fbrl::inference;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

TEST(LogMath, LogSumExpHandlesZerosAndExtremes) {
  EXPECT_EQ(fi::log_sum_exp({}), -kInf);
  const std::vector<double> zeros{-kInf, -kInf};
  EXPECT_EQ(fi::log_sum_exp(zeros), -kInf);
  const std::vector<double> two{0.0, 0.0};
  EXPECT_NEAR(fi::log_sum_exp(two), std::log(2.0), 1e-15);
  const std::vector<double> tiny{-1000.0, -1000.0, -kInf};
  EXPECT_NEAR(fi::log_sum_exp(tiny), -1000.0 + std::log(2.0), 1e-12);
  const std::vector<double> huge{1000.0, 0.0};
  EXPECT_NEAR(fi::log_sum_exp(huge), 1000.0, 1e-12);
  const std::vector<double> with_inf{0.0, kInf};
  EXPECT_EQ(fi::log_sum_exp(with_inf), kInf);
  const std::vector<double> with_nan{0.0, std::nan("")};
  EXPECT_TRUE(std::isnan(fi::log_sum_exp(with_nan)));
  EXPECT_NEAR(fi::log_mean_exp(two), 0.0, 1e-15);
  EXPECT_EQ(fi::log_mean_exp({}), -kInf);
}

TEST(LogMath, PairwiseAddAndSubtract) {
  EXPECT_EQ(fi::log_add(-kInf, -kInf), -kInf);
  EXPECT_EQ(fi::log_add(-kInf, 1.5), 1.5);
  EXPECT_EQ(fi::log_add(1.5, -kInf), 1.5);
  EXPECT_NEAR(fi::log_add(std::log(0.25), std::log(0.5)), std::log(0.75), 1e-15);
  EXPECT_NEAR(fi::log_add(-800.0, -800.0), -800.0 + std::log(2.0), 1e-12);
  EXPECT_EQ(fi::log_add(kInf, 0.0), kInf);
  EXPECT_EQ(fi::log_subtract(-kInf, -kInf), -kInf);
  EXPECT_EQ(fi::log_subtract(0.3, 0.3), -kInf);
  EXPECT_NEAR(fi::log_subtract(std::log(0.75), std::log(0.5)), std::log(0.25), 1e-15);
  EXPECT_TRUE(std::isnan(fi::log_subtract(0.0, 1.0)));
  EXPECT_EQ(fi::safe_log(0.0), -kInf);
  EXPECT_NEAR(fi::safe_log(2.0), std::log(2.0), 0.0);
}

TEST(LogMath, NormalisationNeverMakesNaN) {
  std::vector<double> lw{std::log(1.0), std::log(3.0), -kInf};
  std::vector<double> w(3);
  EXPECT_NEAR(fi::normalize_log_weights(lw, w), std::log(4.0), 1e-15);
  EXPECT_NEAR(w[0], 0.25, 1e-15);
  EXPECT_NEAR(w[1], 0.75, 1e-15);
  EXPECT_EQ(w[2], 0.0);
  fi::normalize_log_weights(lw, lw);  // in place
  EXPECT_NEAR(lw[1], 0.75, 1e-15);
  std::vector<double> none{-kInf, -kInf};
  std::vector<double> out(2, 7.0);
  EXPECT_EQ(fi::normalize_log_weights(none, out), -kInf);
  EXPECT_EQ(out, (std::vector<double>{0.0, 0.0}));

  std::vector<double> v{1.0, 3.0};
  EXPECT_EQ(fi::normalize_weights(v), 4.0);
  EXPECT_EQ(v, (std::vector<double>{0.25, 0.75}));
  std::vector<double> z{0.0, 0.0};
  EXPECT_EQ(fi::normalize_weights(z), 0.0);
  EXPECT_EQ(z, (std::vector<double>{0.0, 0.0}));
}

TEST(LogMath, EffectiveSampleSize) {
  const std::vector<double> uniform(10, 0.1);
  EXPECT_NEAR(fi::effective_sample_size(uniform), 10.0, 1e-12);
  const std::vector<double> unnormalised(10, 7.0);
  EXPECT_NEAR(fi::effective_sample_size(unnormalised), 10.0, 1e-12);
  const std::vector<double> one{0.0, 5.0, 0.0};
  EXPECT_NEAR(fi::effective_sample_size(one), 1.0, 1e-15);
  const std::vector<double> zero{0.0, 0.0};
  EXPECT_EQ(fi::effective_sample_size(zero), 0.0);
  const std::vector<double> big{1e200, 1e200};
  EXPECT_NEAR(fi::effective_sample_size(big), 2.0, 1e-12);  // no overflow of the squares
}

TEST(LogMath, LogRatioDefinesImpossibleOverImpossible) {
  EXPECT_EQ(fi::log_ratio(-kInf, -kInf), 0.0);
  EXPECT_EQ(fi::log_ratio(0.0, -kInf), kInf);
  EXPECT_EQ(fi::log_ratio(-kInf, 0.0), -kInf);
  EXPECT_EQ(fi::log_ratio(2.0, 0.5), 1.5);
}
