#include "fbrl/inference/resampling.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl_test.hpp"
#include "tiny_hmm.hpp"

namespace fi = fbrl::inference;

namespace {

const fi::ResamplingScheme kSchemes[] = {fi::ResamplingScheme::multinomial,
                                         fi::ResamplingScheme::stratified,
                                         fi::ResamplingScheme::systematic};

// Unnormalised weights with zeros at both ends and in the middle.
const std::vector<double> kWeights{0.0, 2.0, 0.5, 0.0, 3.0, 0.25, 1.25, 0.0};

// Counts copy-assignments.
struct Item {
  int id = 0;
  static inline int assignments = 0;
  Item() = default;
  explicit Item(int i) : id(i) {}
  Item(const Item&) = default;
  Item& operator=(const Item& o) {
    id = o.id;
    ++assignments;
    return *this;
  }
};

}  // namespace

// Unbiasedness: E[c_i] = M w_i / W for every scheme. Over R repetitions the mean count has
// standard deviation sqrt(Var c_i / R), and Var c_i <= max(M p_i (1 - p_i), 1/4) for all three
// schemes (multinomial: equality; stratified: at most the multinomial variance; systematic: c_i is
// floor or ceil of M p_i, variance at most 1/4). The test allows 5 such standard deviations.
TEST(Resampling, EverySchemeIsUnbiased) {
  fbrl::bn::Rng rng(fbrl::testing::seed(11));
  double total = 0.0;
  for (double w : kWeights) total += w;
  const std::size_t n = kWeights.size();
  for (std::size_t m : {std::size_t{8}, std::size_t{5}, std::size_t{13}}) {
    for (auto scheme : kSchemes) {
      SCOPED_TRACE(::testing::Message() << fi::to_string(scheme) << " M=" << m);
      constexpr int kReps = 20000;
      std::vector<std::uint32_t> anc(m), counts(n);
      std::vector<double> mean(n, 0.0);
      for (int r = 0; r < kReps; ++r) {
        fi::resample(scheme, kWeights, anc, rng);
        ASSERT_TRUE(std::is_sorted(anc.begin(), anc.end()));
        fi::offspring_counts(anc, counts);
        for (std::size_t i = 0; i < n; ++i) {
          if (kWeights[i] == 0.0) {
            ASSERT_EQ(counts[i], 0u) << "zero-weight particle selected";
          }
          const double expected = static_cast<double>(m) * kWeights[i] / total;
          if (scheme == fi::ResamplingScheme::systematic) {
            ASSERT_LE(std::abs(static_cast<double>(counts[i]) - expected), 1.0 + 1e-9);
          }
          if (scheme == fi::ResamplingScheme::stratified) {
            ASSERT_LT(std::abs(static_cast<double>(counts[i]) - expected), 2.0);
          }
          mean[i] += static_cast<double>(counts[i]) / kReps;
        }
      }
      for (std::size_t i = 0; i < n; ++i) {
        const double p = kWeights[i] / total;
        const double expected = static_cast<double>(m) * p;
        const double var = std::max(static_cast<double>(m) * p * (1.0 - p), 0.25);
        EXPECT_NEAR(mean[i], expected, 5.0 * std::sqrt(var / kReps)) << "particle " << i;
      }
    }
  }
}

// Multinomial resampling has the multinomial law exactly: compare the joint distribution of the
// count vector for N = M = 3 with the multinomial pmf (iid draws: the bound of tiny_hmm.hpp).
TEST(Resampling, MultinomialCountsFollowTheMultinomialLaw) {
  fbrl::bn::Rng rng(fbrl::testing::seed(12));
  const std::vector<double> w{0.2, 0.5, 0.3};
  std::map<std::vector<std::uint32_t>, double> freq;
  constexpr int kDraws = 60000;
  std::vector<std::uint32_t> anc(3), counts(3);
  for (int r = 0; r < kDraws; ++r) {
    fi::resample(fi::ResamplingScheme::multinomial, w, anc, rng);
    fi::offspring_counts(anc, counts);
    freq[counts] += 1.0 / kDraws;
  }
  std::vector<double> exact, observed;
  for (std::uint32_t a = 0; a <= 3; ++a) {
    for (std::uint32_t b = 0; a + b <= 3; ++b) {
      const std::uint32_t c = 3 - a - b;
      const double fact[] = {1, 1, 2, 6};
      exact.push_back(fact[3] / (fact[a] * fact[b] * fact[c]) * std::pow(w[0], a) *
                      std::pow(w[1], b) * std::pow(w[2], c));
      observed.push_back(freq[{a, b, c}]);
    }
  }
  EXPECT_LT(fbrl::testing::total_variation(observed, exact),
            fbrl::testing::tv_bound(exact, kDraws));
}

TEST(Resampling, UniformWeightsUnderLowVarianceSchemesKeepEveryParticle) {
  fbrl::bn::Rng rng(fbrl::testing::seed(13));
  const std::vector<double> w(6, 1.0);
  std::vector<std::uint32_t> anc(6);
  for (auto scheme : {fi::ResamplingScheme::stratified, fi::ResamplingScheme::systematic}) {
    fi::resample(scheme, w, anc, rng);
    EXPECT_EQ(anc, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5}));
  }
}

TEST(Resampling, WorkspaceOverloadGivesIdenticalDraws) {
  for (auto scheme : kSchemes) {
    fbrl::bn::Rng a(fbrl::testing::seed(14));
    fbrl::bn::Rng b = a;
    std::vector<std::uint32_t> x(11), y(11);
    std::vector<double> ws(12);
    for (int rep = 0; rep < 50; ++rep) {
      fi::resample(scheme, kWeights, x, a);
      fi::resample(scheme, kWeights, y, b, ws);
      ASSERT_EQ(x, y);
      ASSERT_EQ(a, b);  // and the engines end in the same state
    }
    std::vector<double> small(5);
    if (scheme == fi::ResamplingScheme::multinomial) {
      EXPECT_THROW(fi::resample(scheme, kWeights, y, b, small), fbrl::InvalidArgument);
    }
  }
}

TEST(Resampling, BadWeightsAreTypedErrors) {
  fbrl::bn::Rng rng(1);
  std::vector<std::uint32_t> anc(3);
  EXPECT_THROW(fi::resample(fi::ResamplingScheme::systematic, {}, anc, rng), fbrl::InvalidArgument);
  const std::vector<double> zeros(3, 0.0), negative{1.0, -1.0}, nan{1.0, std::nan("")},
      inf{1.0, std::numeric_limits<double>::infinity()};
  for (auto scheme : kSchemes) {
    EXPECT_THROW(fi::resample(scheme, zeros, anc, rng), fbrl::NumericalError);
    EXPECT_THROW(fi::resample(scheme, negative, anc, rng), fbrl::NumericalError);
    EXPECT_THROW(fi::resample(scheme, nan, anc, rng), fbrl::NumericalError);
    EXPECT_THROW(fi::resample(scheme, inf, anc, rng), fbrl::NumericalError);
  }
  // A single positive weight: every ancestor is that particle.
  const std::vector<double> one{0.0, 0.0, 1e-300};
  for (auto scheme : kSchemes) {
    fi::resample(scheme, one, anc, rng);
    EXPECT_EQ(anc, (std::vector<std::uint32_t>{2, 2, 2}));
  }
  EXPECT_EQ(fi::parse_resampling_scheme("stratified"), fi::ResamplingScheme::stratified);
  EXPECT_EQ(fi::to_string(fi::ResamplingScheme::systematic), "systematic");
  EXPECT_THROW((void)fi::parse_resampling_scheme("residual"), fbrl::InvalidArgument);
}

TEST(Resampling, InPlaceRearrangementCopiesOnlyIntoFreeSlots) {
  std::vector<Item> items;
  for (int i = 0; i < 6; ++i) items.emplace_back(i);
  const std::vector<std::uint32_t> anc{0, 0, 0, 2, 4, 4};  // distinct ancestors {0, 2, 4}
  std::vector<std::uint32_t> counts(6), free_slots(6);
  Item::assignments = 0;
  const std::size_t copies = fi::resample_in_place(std::span<Item>(items), anc, counts, free_slots);
  EXPECT_EQ(copies, 3u);
  EXPECT_EQ(Item::assignments, 3);
  std::vector<int> ids;
  for (const auto& it : items) ids.push_back(it.id);
  EXPECT_EQ(ids[0], 0);  // survivors stay in their slots
  EXPECT_EQ(ids[2], 2);
  EXPECT_EQ(ids[4], 4);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, (std::vector<int>{0, 0, 0, 2, 4, 4}));
  const std::vector<std::uint32_t> bad{0, 9, 0, 0, 0, 0};
  EXPECT_THROW(fi::resample_in_place(std::span<Item>(items), bad, counts, free_slots),
               fbrl::InvalidArgument);
}
