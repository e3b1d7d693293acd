// BA-POMCP's belief as fbrl::inference::ParticleFilter<BaParticle, BaPropagator>: the filter
// tracks the Tiger state through real listens, shares rows between resampled particles, and
// serves POMCP's root sampling through BaParticleSampler.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ba_test_models.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/particle_filter.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/tiger_example.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

using examples::Tiger;
using testing::TigerKnown;
using TigerBa = BaPomdp<TigerKnown>;
using Filter = inference::ParticleFilter<BaParticle, BaPropagator<TigerKnown>>;

static_assert(inference::ParticlePropagator<BaPropagator<TigerKnown>, BaParticle, int, int>);

TEST(BaFilter, TracksTigerAndFeedsTheSearch) {
  const Tiger tiger(0.95, /*continuing=*/false);
  const TigerBa model(2, 3, 2, 0.95, TigerKnown{true});
  const TabularCounts prior = testing::tiger_counts(tiger, 1e4);  // effectively known
  Filter belief(BaPropagator<TigerKnown>{&model});
  bn::Rng rng(fbrl::testing::seed(40));
  const std::size_t k = 2000;
  belief.initialize(
      k,
      [&](BaParticle& p, bn::Rng& r) {
        p = {static_cast<int>(r.below(2)), prior};
      },
      rng);

  // Two "hear left" (0): P(tiger right) = 0.15^2 / (0.15^2 + 0.85^2) = 0.0302.
  for (int t = 0; t < 2; ++t) ASSERT_TRUE(belief.update(Tiger::kListen, 0, rng));
  double right = 0.0;
  const auto particles = belief.particles();
  const auto weights = belief.weights();
  for (std::size_t i = 0; i < k; ++i) right += weights[i] * (particles[i].state == 1 ? 1.0 : 0.0);
  // Multinomial resampling of k particles: 5 sigma = 5 sqrt(p (1 - p) / k) = 0.019, plus the
  // same again for the resampling after the first update.
  EXPECT_NEAR(right, 0.0302, 0.04);

  // Copy-on-write: each update writes 2 rows per particle, everything else stays shared with
  // the prior (12 rows), so at most 12 + 2 * 2 * k distinct rows exist, not 12 * k.
  std::vector<const TabularCounts*> all;
  for (const auto& p : particles) all.push_back(&p.counts);
  const auto memory = TabularCounts::memory(all);
  EXPECT_LE(memory.rows, 12 + 4 * k);

  // Root sampling straight from the filter's particles: open the right door.
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 3;
  options.simulations = 20000;
  Pomcp planner(model, options);
  BaParticleSampler sampler(belief.mutable_particles(),
                            belief.has_uniform_weights() ? std::span<const double>{} : weights);
  EXPECT_EQ(planner.search(sampler, rng).action, Tiger::kOpenRight);
}

}  // namespace
}  // namespace fbrl::planning
