// The Metropolis-Hastings kernel against its exact transition law on a small discrete target.
#include "fbrl/inference/metropolis_hastings.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl_test.hpp"
#include "tiny_hmm.hpp"

namespace fi = fbrl::inference;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int K = 6;
// Target on a ring of 6 states; state 2 has probability zero.
constexpr std::array<double, K> kTarget{1.0, 2.0, 0.0, 4.0, 3.0, 0.5};
// Asymmetric proposal: +1 w.p. 0.6, -1 w.p. 0.25, +3 (= -3) w.p. 0.15.
constexpr std::array<int, 3> kSteps{1, K - 1, 3};
constexpr std::array<double, 3> kStepProb{0.6, 0.25, 0.15};

double q(int from, int to) {
  double p = 0.0;
  for (int k = 0; k < 3; ++k) {
    if ((from + kSteps[k]) % K == to) p += kStepProb[k];
  }
  return p;
}

double log_target(int x) { return kTarget[x] > 0 ? std::log(kTarget[x]) : -kInf; }

// An edit-based move: the edit is the proposed state; counts target evaluations.
struct RingMove {
  using edit_type = int;
  int evaluations = 0;
  fi::MhProposal<int> propose(const int& x, fbrl::bn::Rng& rng) {
    const double u = rng.uniform();
    const int k = u < kStepProb[0] ? 0 : (u < kStepProb[0] + kStepProb[1] ? 1 : 2);
    const int y = (x + kSteps[k]) % K;
    return {y, std::log(q(y, x)) - std::log(q(x, y)), true};
  }
  double log_target_delta(const int& x, const int& y) {
    ++evaluations;
    return fi::log_ratio(log_target(y), log_target(x));
  }
  void apply(int& x, const int& y) { x = y; }
};

// The exact MH transition matrix P(x, y) from the definitions (the oracle of the kernel's law).
std::array<std::array<double, K>, K> exact_kernel() {
  std::array<std::array<double, K>, K> p{};
  for (int x = 0; x < K; ++x) {
    double stay = 1.0;
    for (int y = 0; y < K; ++y) {
      if (y == x || q(x, y) == 0.0) continue;
      double alpha = 0.0;
      if (kTarget[x] == 0.0) {
        alpha = kTarget[y] > 0.0 ? 1.0 : 1.0 * q(y, x) / q(x, y);  // log_ratio(-inf,-inf) = 0
        alpha = std::min(1.0, alpha);
      } else {
        alpha = std::min(1.0, kTarget[y] * q(y, x) / (kTarget[x] * q(x, y)));
      }
      p[x][y] = q(x, y) * alpha;
      stay -= p[x][y];
    }
    p[x][x] = stay;
  }
  return p;
}

}  // namespace

// R independent chains of B steps from x0 = 2 (a state of probability zero): their end states
// are iid draws from P^B(x0, .), computed exactly from the kernel matrix. P^B(x0, .) is within
// 1e-6 of the target (checked), so the samples match the target too.
TEST(MetropolisHastings, ChainLawMatchesTheExactKernelAndTheTarget) {
  const auto P = exact_kernel();
  constexpr int kChainLength = 60;
  std::vector<double> row(K, 0.0);
  row[2] = 1.0;
  for (int b = 0; b < kChainLength; ++b) {
    std::vector<double> next(K, 0.0);
    for (int x = 0; x < K; ++x) {
      for (int y = 0; y < K; ++y) next[y] += row[x] * P[x][y];
    }
    row = next;
  }
  std::vector<double> target(kTarget.begin(), kTarget.end());
  double z = 0.0;
  for (double v : target) z += v;
  for (double& v : target) v /= z;
  ASSERT_LT(fbrl::testing::total_variation(row, target), 1e-6);

  fbrl::bn::Rng rng(fbrl::testing::seed(41));
  constexpr int kChains = 30000;
  std::vector<double> freq(K, 0.0);
  fi::MhStatistics stats;
  RingMove move;
  for (int c = 0; c < kChains; ++c) {
    int x = 2;
    fi::metropolis_hastings_run(x, move, kChainLength, rng, stats);
    freq[x] += 1.0 / kChains;
  }
  EXPECT_EQ(freq[2], 0.0);  // once left, the impossible state is never re-entered
  EXPECT_LT(fbrl::testing::total_variation(freq, row), fbrl::testing::tv_bound(row, kChains));
  EXPECT_LT(fbrl::testing::total_variation(freq, target),
            fbrl::testing::tv_bound(target, kChains) + 1e-6);
  EXPECT_EQ(stats.proposed, static_cast<std::uint64_t>(kChains) * kChainLength);
  EXPECT_EQ(stats.accepted + stats.rejected + stats.invalid, stats.proposed);
  EXPECT_EQ(stats.invalid, 0u);
  EXPECT_EQ(static_cast<std::uint64_t>(move.evaluations), stats.proposed);
  // Long-run acceptance rate: sum_x pi(x) (1 - P(x, x)) with 5 sigma of a Bernoulli mean (an
  // overestimate of precision for a correlated chain would make this flaky, so use a single
  // long chain only loosely: 0.02).
  double exact_rate = 0.0;
  for (int x = 0; x < K; ++x) exact_rate += target[x] * (1.0 - P[x][x]);
  fi::MhStatistics long_stats;
  int x = 0;
  fi::metropolis_hastings_run(x, move, 200000, rng, long_stats);
  EXPECT_NEAR(long_stats.acceptance_rate(), exact_rate, 0.02);
}

TEST(MetropolisHastings, InvalidProposalsAreRejectionsWithoutTargetEvaluation) {
  struct Move {
    using edit_type = int;
    int evaluations = 0;
    fi::MhProposal<int> propose(const int& x, fbrl::bn::Rng& rng) {
      const int y = x + (rng.uniform() < 0.5 ? 1 : -1);
      return {y, 0.0, y >= 0 && y < 3};  // the edges of {0, 1, 2} propose outside: invalid
    }
    double log_target_delta(const int&, const int&) {
      ++evaluations;
      return 0.0;
    }
    void apply(int& x, const int& y) { x = y; }
  } move;
  fbrl::bn::Rng rng(fbrl::testing::seed(42));
  fi::MhStatistics stats;
  std::vector<double> freq(3, 0.0);
  int x = 1;
  for (int i = 0; i < 90000; ++i) {
    fi::metropolis_hastings_step(x, move, rng, stats);
    ASSERT_GE(x, 0);
    ASSERT_LT(x, 3);
    freq[x] += 1.0 / 90000;
  }
  EXPECT_GT(stats.invalid, 0u);
  EXPECT_EQ(stats.rejected, 0u);  // a flat target accepts every valid proposal
  EXPECT_EQ(static_cast<std::uint64_t>(move.evaluations), stats.proposed - stats.invalid);
  EXPECT_EQ(stats.valid_acceptance_rate(), 1.0);
  // Uniform stationary law (the invalid proposals count as q-mass staying put): a correlated
  // chain, so only a loose check.
  for (double f : freq) EXPECT_NEAR(f, 1.0 / 3.0, 0.03);
}

TEST(MetropolisHastings, AcceptTestHandlesInfinitiesAndRejectsNaN) {
  fbrl::bn::Rng rng(fbrl::testing::seed(43));
  for (int i = 0; i < 100; ++i) {
    EXPECT_FALSE(fi::metropolis_accept(-kInf, rng));
    EXPECT_TRUE(fi::metropolis_accept(kInf, rng));
    EXPECT_TRUE(fi::metropolis_accept(0.0, rng));
  }
  EXPECT_THROW((void)fi::metropolis_accept(std::nan(""), rng), fbrl::NumericalError);
  // P(accept) = 0.25 for log(0.25): 5 sigma of a binomial proportion.
  constexpr int kDraws = 40000;
  int accepted = 0;
  for (int i = 0; i < kDraws; ++i) accepted += fi::metropolis_accept(std::log(0.25), rng) ? 1 : 0;
  EXPECT_NEAR(accepted / static_cast<double>(kDraws), 0.25, 5.0 * std::sqrt(0.25 * 0.75 / kDraws));
  // A step whose log-alpha is +inf + -inf is a bug in the move: NumericalError.
  struct Broken {
    using edit_type = int;
    fi::MhProposal<int> propose(const int&, fbrl::bn::Rng&) { return {1, -kInf, true}; }
    double log_target_delta(const int&, const int&) { return kInf; }
    void apply(int& x, const int& y) { x = y; }
  } broken;
  int x = 0;
  fi::MhStatistics stats;
  EXPECT_THROW(fi::metropolis_hastings_step(x, broken, rng, stats), fbrl::NumericalError);
}

TEST(MetropolisHastings, StateProposalMoveCachesTheCurrentTarget) {
  int target_calls = 0;
  auto propose = [](const int& x, int& y, fbrl::bn::Rng& rng) {
    y = (x + (rng.uniform() < 0.5 ? 1 : K - 1)) % K;
    return 0.0;  // symmetric
  };
  auto lt = [&](const int& x) {
    ++target_calls;
    return log_target(x);
  };
  fi::StateProposalMove<int, decltype(propose), decltype(lt)> move(propose, lt);
  fbrl::bn::Rng rng(fbrl::testing::seed(44));
  fi::MhStatistics stats;
  int x = 0;
  fi::metropolis_hastings_run(x, move, 1000, rng, stats);
  EXPECT_EQ(target_calls, 1001);  // once for the start, once per proposal
  EXPECT_NE(x, 2);
  EXPECT_GT(stats.accepted, 0u);
  EXPECT_GT(stats.rejected, 0u);
  fi::MhStatistics sum;
  sum += stats;
  sum += stats;
  EXPECT_EQ(sum.proposed, 2000u);
  sum.reset();
  EXPECT_EQ(sum.proposed, 0u);
  EXPECT_EQ(sum.acceptance_rate(), 0.0);
}
