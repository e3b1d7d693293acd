// The memory of a BA-POMCP belief: 1000 particles of a 490-state, 4-action, 490-observation model
// (the shape of Gridworld 7x7: x, y in 0..6 and 10 goal candidates) tracked through real steps
// with importance sampling and resampling. Copy-on-write rows keep it far below 1000 table copies.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/tabular_counts.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

constexpr int kN = 7;
constexpr int kGoals = 10;
constexpr int kStates = kN * kN * kGoals;  // 490
constexpr int kActions = 4;                // up, right, down, left
constexpr int kObservations = kStates;     // (x_obs, y_obs, goal): the goal is seen exactly

int encode(int x, int y, int g) { return (x * kN + y) * kGoals + g; }
void decode(int s, int& x, int& y, int& g) {
  g = s % kGoals;
  y = (s / kGoals) % kN;
  x = s / (kGoals * kN);
}
int moved(int s, int a) {
  int x = 0, y = 0, g = 0;
  decode(s, x, y, g);
  if (a == 0) y = std::min(y + 1, kN - 1);
  if (a == 1) x = std::min(x + 1, kN - 1);
  if (a == 2) y = std::max(y - 1, 0);
  if (a == 3) x = std::max(x - 1, 0);
  return encode(x, y, g);
}

// Prior: moves succeed with 0.95 (total count 10); observations of x and y are exact with 0.8
// and off by one with 0.1 each side (clamped), the goal exactly (total count 100).
TabularCounts gridworld_prior() {
  TabularCounts c(kStates, kActions, kObservations);
  std::vector<double> row(kStates);
  for (int s = 0; s < kStates; ++s) {
    for (int a = 0; a < kActions; ++a) {
      std::fill(row.begin(), row.end(), 0.0);
      row[static_cast<std::size_t>(moved(s, a))] += 9.5;
      row[static_cast<std::size_t>(s)] += 0.5;
      c.set_transition_row(s, a, row);
    }
  }
  for (int a = 0; a < kActions; ++a) {
    for (int s = 0; s < kStates; ++s) {
      int x = 0, y = 0, g = 0;
      decode(s, x, y, g);
      std::fill(row.begin(), row.end(), 0.0);
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          const double p = (dx == 0 ? 0.8 : 0.1) * (dy == 0 ? 0.8 : 0.1);
          const int ox = std::clamp(x + dx, 0, kN - 1);
          const int oy = std::clamp(y + dy, 0, kN - 1);
          row[static_cast<std::size_t>(encode(ox, oy, g))] += 100.0 * p;
        }
      }
      c.set_observation_row(a, s, row);
    }
  }
  return c;
}

struct NoReward {
  [[nodiscard]] double reward(int, int, int) const { return 0.0; }
  [[nodiscard]] bool terminal(int, int, int) const { return false; }
};

TEST(BaMemory, ThousandParticlesStayFarBelowThousandTableCopies) {
  const BaPomdp<NoReward> model(kStates, kActions, kObservations, 0.95, NoReward{});
  bn::Rng rng(fbrl::testing::seed(30));
  const TabularCounts prior = gridworld_prior();
  const std::size_t dense = prior.dense_bytes();

  const int k = 1000;
  std::vector<BaParticle> particles;
  particles.reserve(k);
  for (int i = 0; i < k; ++i) {
    particles.push_back({encode(0, 0, static_cast<int>(rng.below(kGoals))), prior});
  }
  auto memory = [&] {
    std::vector<const TabularCounts*> all;
    for (const auto& p : particles) all.push_back(&p.counts);
    return TabularCounts::memory(all);
  };
  EXPECT_LE(memory().bytes, dense + dense / 10);  // all particles share the one prior

  // The real world: the prior's model itself; a random walk, observations drawn from it.
  BaParticle truth{encode(0, 0, 3), prior};
  std::vector<double> weights(k);
  std::vector<double> cumulative(k);
  std::vector<BaParticle> next;
  next.reserve(k);
  std::size_t peak = 0;
  const int steps = 12;
  for (int t = 0; t < steps; ++t) {
    const int a = static_cast<int>(rng.below(kActions));
    // Draw the true next state and observation from the true model (the prior's expectation).
    BaParticle world{truth.state, prior};
    const int s_next = bn::sample_cell(
        world.counts.transitions().row_data(world.counts.transition_row(truth.state, a)), kStates,
        world.counts.transition_total(truth.state, a), rng);
    const auto orow = world.counts.observation_row(a, s_next);
    const int o = bn::sample_cell(world.counts.observations().row_data(orow), kObservations,
                                  world.counts.observations().total(orow), rng);
    truth.state = s_next;

    double total = 0.0;
    for (int i = 0; i < k; ++i) {
      weights[static_cast<std::size_t>(i)] =
          model.propagate(particles[static_cast<std::size_t>(i)], a, o, rng);
      total += weights[static_cast<std::size_t>(i)];
      cumulative[static_cast<std::size_t>(i)] = total;
    }
    peak = std::max(peak, memory().bytes);
    ASSERT_GT(total, 0.0) << "step " << t;
    next.clear();
    for (int i = 0; i < k; ++i) {
      const double u = rng.uniform() * total;
      const auto j = std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin();
      next.push_back(particles[static_cast<std::size_t>(std::min<std::ptrdiff_t>(j, k - 1))]);
    }
    particles.swap(next);  // resampling only shares more: the peak is after the propagation
  }
  next.clear();
  const auto final_memory = memory();
  const double copies = static_cast<double>(peak) / static_cast<double>(dense);
  std::printf(
      "[ memory   ] one dense copy %.2f MB; 1000 copies %.0f MB; peak %.2f MB = %.2f copies "
      "(%.3f%% of 1000); at the end %zu rows, %zu pages, %zu tables\n",
      static_cast<double>(dense) / 1e6, 1000.0 * static_cast<double>(dense) / 1e6,
      static_cast<double>(peak) / 1e6, copies, copies / 10.0, final_memory.rows, final_memory.pages,
      final_memory.tables);
  // Each particle owns at most the 2 rows its last update wrote plus their pages and its tops
  // (~ 2 * 4 KB + 2 * 0.5 KB + 2 * 0.1 KB); ancestors' rows are shared. Far below 1000 copies:
  EXPECT_LT(copies, 20.0);  // < 2% of 1000 copies
}

}  // namespace
}  // namespace fbrl::planning
