// The rejection-sampling belief (classic POMCP update) against the exact one-step posterior.
#include "fbrl/inference/rejection_sampling.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl_test.hpp"
#include "tiny_hmm.hpp"

namespace fi = fbrl::inference;
using fbrl::testing::TinyHmm;

namespace {

struct Simulate {
  const TinyHmm* model;
  int operator()(int& s, const int& a, fbrl::bn::Rng& rng) const {
    s = model->sample_next(a, s, rng);
    return model->sample_observation(a, s, rng);
  }
};

}  // namespace

// Given the current particles (an empirical belief b), accepted particles are independent draws
// from b'(s') proportional to sum_s b(s) K_a(s, s') p(o | a, s'). Compare their histogram with
// that exact distribution by the iid total-variation bound of tiny_hmm.hpp.
TEST(RejectionBelief, AcceptedParticlesAreExactPosteriorDraws) {
  const TinyHmm m(3);
  fbrl::bn::Rng rng(fbrl::testing::seed(31));
  std::vector<int> source;
  for (int i = 0; i < 40; ++i) source.push_back(static_cast<int>(rng.below(8)));
  std::vector<double> b(8, 0.0);
  for (int s : source) b[s] += 1.0 / 40;
  for (int a = 0; a < 2; ++a) {
    for (int o = 0; o < 2; ++o) {
      std::vector<double> exact(8, 0.0);
      double z = 0.0;
      for (int s = 0; s < 8; ++s) {
        for (int n = 0; n < 8; ++n) {
          const double p = b[s] * m.transition(a, s, n) * m.emission(a, o, n);
          exact[n] += p;
          z += p;
        }
      }
      for (double& v : exact) v /= z;
      fi::RejectionOptions opt;
      opt.num_particles = 20000;
      fi::RejectionBelief<int, Simulate> belief(Simulate{&m}, opt);
      belief.assign(source);
      const auto r = belief.update(a, o, rng);
      ASSERT_TRUE(r.ok()) << "a=" << a << " o=" << o;
      EXPECT_EQ(r.accepted, 20000u);
      EXPECT_EQ(belief.size(), 20000u);
      std::vector<double> freq(8, 0.0);
      for (int s : belief.particles()) freq[s] += 1.0 / 20000;
      EXPECT_LT(fbrl::testing::total_variation(freq, exact), fbrl::testing::tv_bound(exact, 20000))
          << "a=" << a << " o=" << o;
      // The acceptance rate estimates p(o | b, a) = z: the number of attempts before the 20000th
      // acceptance is negative binomial; 5 sigma of its relative error is 5 sqrt((1 - z) / 20000).
      EXPECT_NEAR(r.log_likelihood, std::log(z), 5.0 * std::sqrt((1.0 - z) / 20000) + 1e-3);
    }
  }
}

TEST(RejectionBelief, ImpossibleObservationFailsAndKeepsTheBelief) {
  const TinyHmm m(3);
  fi::RejectionOptions opt;
  opt.max_attempts_per_particle = 5;
  fi::RejectionBelief<int, Simulate> belief(Simulate{&m}, opt);
  belief.assign(std::vector<int>(10, 0));  // absorbing under action 0, o = 1 impossible
  fbrl::bn::Rng rng(fbrl::testing::seed(32));
  const auto r = belief.update(0, 1, rng);
  EXPECT_EQ(r.status, fi::RejectionStatus::failed);
  EXPECT_FALSE(r);
  EXPECT_EQ(r.accepted, 0u);
  EXPECT_EQ(r.attempts, 50u);
  EXPECT_EQ(r.log_likelihood, -std::numeric_limits<double>::infinity());
  ASSERT_EQ(belief.size(), 10u);
  for (int s : belief.particles()) EXPECT_EQ(s, 0);
}

TEST(RejectionBelief, PartialUpdatesShrinkThenRefill) {
  // Observation = the particle's value after a step that keeps it; "1" is observed for odd
  // particles only.
  auto sim = [](int& x, const int&, fbrl::bn::Rng&) { return x % 2; };
  fi::RejectionOptions opt;
  opt.max_attempts_per_particle = 1;  // budget = target = 8 attempts
  fi::RejectionBelief<int, decltype(sim)> belief(sim, opt);
  belief.assign({0, 2, 4, 6, 8, 10, 12, 1});
  fbrl::bn::Rng rng(fbrl::testing::seed(33));
  // Expected acceptances 1 per 8 attempts; repeat until a partial outcome happens (the
  // probability that 8 attempts give 0 or 8 acceptances in all 30 tries is negligible).
  fi::RejectionResult r;
  for (int i = 0; i < 30; ++i) {
    belief.assign({0, 2, 4, 6, 8, 10, 12, 1});
    r = belief.update(0, 1, rng);
    if (r.status == fi::RejectionStatus::partial) break;
  }
  ASSERT_EQ(r.status, fi::RejectionStatus::partial);
  EXPECT_EQ(belief.size(), r.accepted);
  for (int s : belief.particles()) EXPECT_EQ(s, 1);
  EXPECT_EQ(belief.target_size(), 8u);
  // Now every particle is odd: the next update accepts everything and refills to 8.
  const auto r2 = belief.update(0, 1, rng);
  EXPECT_TRUE(r2.ok());
  EXPECT_EQ(belief.size(), 8u);
  EXPECT_EQ(r2.log_likelihood, 0.0);
  int out = -1;
  belief.sample(out, rng);
  EXPECT_EQ(out, 1);
}

TEST(RejectionBelief, ArgumentsAreChecked) {
  auto sim = [](int& x, const int&, fbrl::bn::Rng&) { return x; };
  fi::RejectionOptions bad;
  bad.max_attempts_per_particle = 0;
  using Belief = fi::RejectionBelief<int, decltype(sim)>;
  EXPECT_THROW(Belief(sim, bad), fbrl::InvalidArgument);
  Belief empty(sim);
  fbrl::bn::Rng rng(1);
  EXPECT_THROW(empty.update(0, 0, rng), fbrl::InvalidArgument);
  EXPECT_THROW((void)empty.sample(rng), fbrl::InvalidArgument);
}
