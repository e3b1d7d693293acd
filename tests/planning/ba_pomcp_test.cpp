// BA-POMCP: the copy-on-write counts, the exact undo of in-place simulation increments, the real
// belief-update step, and BA-POMCP on an effectively known Tiger against the exact optimum.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ba_test_models.hpp"
#include "exact_pomdp.hpp"
#include "fbrl/planning/ba_pomcp.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl/planning/tabular_counts.hpp"
#include "fbrl/planning/tiger_example.hpp"
#include "fbrl_test.hpp"

namespace fbrl::planning {
namespace {

using examples::Tiger;
using testing::TigerKnown;
using TigerBa = BaPomdp<TigerKnown>;

static_assert(GenerativeModel<TigerBa>);
static_assert(HasEndSimulation<TigerBa>);
static_assert(HasRolloutStep<TigerBa>);
static_assert(StateSampler<BaParticleSampler, TigerBa::State>);
static_assert(StateSampler<const BaParticleSampler, TigerBa::State>);
static_assert(KnownRewardTerminal<DenseRewardTerminal>);
static_assert(GenerativeModel<BaPomdp<DenseRewardTerminal>>);

// Every count and row total, as bit patterns (exact comparison, -0.0 and NaN included).
std::vector<std::uint64_t> snapshot(const TabularCounts& c) {
  std::vector<std::uint64_t> out;
  for (const CowRows* t : {&c.transitions(), &c.observations()}) {
    for (std::int64_t r = 0; r < t->num_rows(); ++r) {
      for (double x : t->row(r)) out.push_back(std::bit_cast<std::uint64_t>(x));
      out.push_back(std::bit_cast<std::uint64_t>(t->total(r)));
    }
  }
  return out;
}

TEST(CowRows, CopiesShareAndWritesCloneOnlyThePath) {
  CowRows a(200, 5, 0.5);
  CowRows b = a;
  for (std::int64_t r = 0; r < 200; ++r) EXPECT_TRUE(a.shares_row(b, r));
  b.add(130, 2, 1.0);
  EXPECT_DOUBLE_EQ(a.count(130, 2), 0.5);
  EXPECT_DOUBLE_EQ(b.count(130, 2), 1.5);
  EXPECT_DOUBLE_EQ(b.total(130), 3.5);
  EXPECT_DOUBLE_EQ(a.total(130), 2.5);
  for (std::int64_t r = 0; r < 200; ++r) EXPECT_EQ(a.shares_row(b, r), r != 130) << r;
  // A second write to the same row of the now unique path clones nothing.
  const CowRows* tables[] = {&a, &b};
  const CountMemory before = CowRows::memory(tables);
  b.add(130, 3, 2.0);
  const CountMemory after = CowRows::memory(tables);
  EXPECT_EQ(before.bytes, after.bytes);
  EXPECT_EQ(after.rows, 201u);  // 200 shared + 1 clone
  EXPECT_EQ(after.tables, 2u);
  EXPECT_EQ(after.pages, 7u + 1u);  // ceil(200 / 32) = 7 pages, one cloned
  // Releasing the original leaves b intact.
  a = CowRows();
  EXPECT_DOUBLE_EQ(b.count(130, 3), 2.5);
  EXPECT_DOUBLE_EQ(b.count(0, 0), 0.5);
}

TEST(CowRows, RejectsBadInput) {
  EXPECT_THROW(CowRows(0, 3), InvalidArgument);
  EXPECT_THROW(CowRows(3, 3, -1.0), InvalidArgument);
  CowRows a(3, 2);
  const double bad[] = {1.0, -0.5};
  EXPECT_THROW(a.set_row(1, bad), InvalidArgument);
  const double short_row[] = {1.0};
  EXPECT_THROW(a.set_row(1, short_row), InvalidArgument);
  EXPECT_THROW(a.add(3, 0), InvalidArgument);
  EXPECT_THROW(a.add(0, 2), InvalidArgument);
}

TEST(SampleFromCounts, FollowsCountsAndSkipsZeroCells) {
  bn::Rng rng(fbrl::testing::seed(2));
  const double counts[] = {0.0, 3.0, 0.0, 1.0, 0.0};
  std::vector<int> hits(5, 0);
  const int n = 40000;
  for (int i = 0; i < n; ++i)
    ++hits[static_cast<std::size_t>(bn::sample_cell(counts, 5, 4.0, rng))];
  EXPECT_EQ(hits[0] + hits[2] + hits[4], 0);
  // Binomial(n, 3/4): 5 sigma = 5 * sqrt(n * 0.75 * 0.25) = 433.
  EXPECT_NEAR(hits[1], 0.75 * n, 433.0);
  // A zero total is uniform.
  const double zeros[] = {0.0, 0.0};
  int ones = 0;
  for (int i = 0; i < n; ++i) ones += bn::sample_cell(zeros, 2, 0.0, rng);
  EXPECT_NEAR(ones, 0.5 * n, 5.0 * std::sqrt(n * 0.25));
}

// CowRows::sample starts its scan at the row's first possibly non-zero column; it must draw what
// bn::sample_cell draws on the whole row, with the engine left in the same state: rows of 40
// cells (the early-exit scan) and of 6 (the branch-free one) whose non-zero cells start at
// every column, rows of zeros, rows made by set_row, by add (also below the first non-zero
// column) and by a copy-on-write clone.
TEST(CowRows, SampleDrawsWhatSampleCellDrawsOnTheWholeRow) {
  for (const int length : {40, 6}) {
    CowRows rows(2 * length + 2, length);
    std::vector<double> counts(static_cast<std::size_t>(length));
    for (int first = 0; first < length; ++first) {
      std::fill(counts.begin(), counts.end(), 0.0);
      for (int k = first; k < length; k += 3) counts[static_cast<std::size_t>(k)] = 0.5 + k % 4;
      rows.set_row(first, counts);
    }
    // Row `length`: zeros. Row length + 1: a count at the last column only (set_row), then one
    // added below it, at column 1.
    std::fill(counts.begin(), counts.end(), 0.0);
    counts.back() = 2.0;
    rows.set_row(length + 1, counts);
    rows.add(length + 1, 1, 0.25);
    const CowRows copy = rows;
    CowRows written = rows;
    written.add(0, length - 1, 1.0);  // clones row 0 of `written`
    const CowRows* const tables[] = {&rows, &copy, &written};
    for (const CowRows* table : tables) {
      for (std::int64_t r = 0; r < length + 2; ++r) {
        bn::Rng a(fbrl::testing::seed(static_cast<std::uint64_t>(17 + r)));
        bn::Rng b = a;
        for (int i = 0; i < 500; ++i) {
          const int expected = bn::sample_cell(table->row_data(r), length, table->total(r), a);
          ASSERT_EQ(table->sample(r, b), expected) << "length " << length << " row " << r;
        }
        EXPECT_TRUE(a == b);
      }
    }
  }
}

TEST(BaPomdp, StepIncrementsInPlaceAndEndSimulationRestoresExactly) {
  const Tiger tiger(0.95, true);
  // Fractional counts: x + 1 - 1 != x for these, so only restoring saved values is exact.
  BaParticle p{0, testing::tiger_counts(tiger, 0.7, 0.1)};
  ASSERT_NE((p.counts.transition_count(0, 2, 0) + 1.0) - 1.0, p.counts.transition_count(0, 2, 0));
  const auto before = snapshot(p.counts);
  const TigerBa model(2, 3, 2, 0.95, TigerKnown{false});
  TigerBa::State st;
  st.state = 0;
  st.counts = &p.counts;
  bn::Rng rng(fbrl::testing::seed(3));
  const double listen_before = p.counts.transition_total(0, 2);
  (void)model.step(st, Tiger::kListen, rng);
  EXPECT_DOUBLE_EQ(p.counts.transition_total(0, 2), listen_before + 1.0);
  for (int i = 0; i < 50; ++i) (void)model.step(st, static_cast<int>(rng.below(3)), rng);
  for (int i = 0; i < 50; ++i) (void)model.rollout_step(st, static_cast<int>(rng.below(3)), rng);
  EXPECT_NE(snapshot(p.counts), before);
  model.end_simulation(st);
  EXPECT_TRUE(st.undo.empty());
  EXPECT_EQ(snapshot(p.counts), before);
}

TEST(BaPomcp, SearchLeavesEveryCountExactlyAsBefore) {
  const Tiger tiger(0.95, true);
  std::vector<BaParticle> particles;
  particles.push_back({0, testing::tiger_counts(tiger, 0.7, 0.1)});
  particles.push_back({1, particles[0].counts});  // shares every row with particle 0
  particles.push_back({1, testing::tiger_counts(tiger, 1.0 / 3.0, 0.01)});
  particles[2].counts.add_observation(2, 1, 0, 0.3);
  std::vector<std::vector<std::uint64_t>> before;
  for (const auto& p : particles) before.push_back(snapshot(p.counts));

  const TigerBa model(2, 3, 2, 0.95, TigerKnown{false});
  PomcpOptions options;
  options.exploration = 110.0;
  options.max_depth = 30;
  options.simulations = 3000;
  Pomcp planner(model, options);
  BaParticleSampler belief(particles);
  bn::Rng rng(fbrl::testing::seed(4));
  const auto r = planner.search(belief, rng);
  EXPECT_EQ(r.simulations, 3000);
  for (std::size_t i = 0; i < particles.size(); ++i) {
    EXPECT_EQ(snapshot(particles[i].counts), before[i]) << "particle " << i;
  }
  for (std::int64_t row = 0; row < 6; ++row) {
    EXPECT_TRUE(
        particles[0].counts.transitions().shares_row(particles[1].counts.transitions(), row));
  }
}

TEST(BaPomdp, FrozenCountsNeverChange) {
  const Tiger tiger(0.95, true);
  BaParticle p{1, testing::tiger_counts(tiger, 10.0)};
  const auto before = snapshot(p.counts);
  const TigerBa model(2, 3, 2, 0.95, TigerKnown{false}, BaOptions{false});
  TigerBa::State st;
  st.counts = &p.counts;
  bn::Rng rng(fbrl::testing::seed(5));
  for (int i = 0; i < 100; ++i) (void)model.step(st, static_cast<int>(rng.below(3)), rng);
  EXPECT_TRUE(st.undo.empty());
  EXPECT_EQ(snapshot(p.counts), before);
}

TEST(BaPomdp, PropagateWeightsByCountsBeforeTheUpdateAndWritesCopyOnWrite) {
  const Tiger tiger(0.95, true);
  const TigerBa model(2, 3, 2, 0.95, TigerKnown{false});
  BaParticle a{0, testing::tiger_counts(tiger, 8.0)};
  BaParticle b = a;
  const auto b_before = snapshot(b.counts);
  bn::Rng rng(fbrl::testing::seed(6));
  // Listening keeps the state; "hear left" (0) from the left has expected probability 0.85.
  const double w = model.propagate(a, Tiger::kListen, 0, rng);
  EXPECT_EQ(a.state, 0);
  EXPECT_DOUBLE_EQ(w, 0.85);
  EXPECT_DOUBLE_EQ(a.counts.transition_count(0, 2, 0), 9.0);
  EXPECT_DOUBLE_EQ(a.counts.observation_count(2, 0, 0), 0.85 * 8.0 + 1.0);
  EXPECT_DOUBLE_EQ(a.counts.observation_total(2, 0), 9.0);
  EXPECT_EQ(snapshot(b.counts), b_before);
  for (std::int64_t r = 0; r < 6; ++r) {
    const bool written = r == a.counts.transition_row(0, 2);
    EXPECT_EQ(a.counts.transitions().shares_row(b.counts.transitions(), r), !written) << r;
    const bool written_o = r == a.counts.observation_row(2, 0);
    EXPECT_EQ(a.counts.observations().shares_row(b.counts.observations(), r), !written_o) << r;
  }
  // The second update of the same particle and row weighs with the updated counts: 7.8 / 9.
  const double w2 = model.propagate(a, Tiger::kListen, 0, rng);
  EXPECT_DOUBLE_EQ(w2, (0.85 * 8.0 + 1.0) / 9.0);
  // An impossible observation gets weight 0, not NaN.
  BaParticle c{0, TabularCounts(2, 3, 2)};
  const double row[] = {1.0, 0.0};
  c.counts.set_observation_row(2, 0, row);
  const double transitions[] = {1.0, 0.0};
  c.counts.set_transition_row(0, 2, transitions);
  EXPECT_EQ(model.propagate(c, Tiger::kListen, 1, rng), 0.0);
}

TEST(BaPomdp, PropagateSamplesTheExpectedTransition) {
  const Tiger tiger(0.95, true);
  const TigerBa model(2, 3, 2, 0.95, TigerKnown{false});
  BaParticle prior{0, testing::tiger_counts(tiger, 4.0)};
  const double row[] = {3.0, 1.0};  // P(s' = 0 | s = 0, open left) = 3/4
  prior.counts.set_transition_row(0, 0, row);
  bn::Rng rng(fbrl::testing::seed(7));
  const int n = 20000;
  int left = 0;
  for (int i = 0; i < n; ++i) {
    BaParticle p = prior;
    (void)model.propagate(p, Tiger::kOpenLeft, 0, rng);
    left += p.state == 0 ? 1 : 0;
  }
  // Binomial(n, 3/4): 5 sigma = 5 * sqrt(n * 3/16) = 306.
  EXPECT_NEAR(left, 0.75 * n, 306.0);
}

TEST(BaParticleSampler, DrawsByWeightAndNeverAZeroWeight) {
  std::vector<BaParticle> particles(4, BaParticle{0, TabularCounts(2, 3, 2)});
  const double weights[] = {0.0, 1.0, 0.0, 3.0};
  BaParticleSampler sampler(particles, weights);
  bn::Rng rng(fbrl::testing::seed(8));
  std::vector<int> hits(4, 0);
  const int n = 40000;
  for (int i = 0; i < n; ++i) ++hits[sampler.draw(rng)];
  EXPECT_EQ(hits[0] + hits[2], 0);
  EXPECT_NEAR(hits[3], 0.75 * n, 5.0 * std::sqrt(n * 0.1875));
  const double zero[] = {0.0, 0.0, 0.0, 0.0};
  EXPECT_THROW(BaParticleSampler(particles, zero), InvalidArgument);
  EXPECT_THROW(BaParticleSampler(std::span<BaParticle>{}), InvalidArgument);
}

// BA-POMCP on Tiger with prior counts 1e6 * (true probability): H <= 4 simulated increments move
// any expected probability by at most 4 / 1e6, so the BA model is the known model to within
// 4e-6 per probability and 4e-6 * 110 * 4 ~ 2e-3 in value. BA-POMCP must then behave like POMCP on
// the known model: the optimal action wherever the optimum is not tied (margin 0.5) and its root
// value near the exact one, at the four beliefs of the POMCP test and horizons 2..4 (episodic
// Tiger, c = 110, 3e4 simulations: fewer than the POMCP test, to keep the sanitizer run short).
//   Value tolerance 2.5 = 5 sigma of the mean return (5 * 57 / sqrt(3e4) = 1.65, returns in
//   [-104, 10]) + the UCB1 exploration bias (<= 0.8 at this budget) + the 2e-3 model difference.
TEST(BaPomcp, EffectivelyKnownModelChoosesLikePomcpOnTheKnownModel) {
  const Tiger tiger(0.95, /*continuing=*/false);
  testing::FlatPomdp m;
  m.num_states = 2;
  m.num_actions = 3;
  m.num_observations = 2;
  m.discount = 0.95;
  m.transition = [](int s, int a, int s2) { return Tiger::transition(s, a, s2); };
  m.observation = [tiger](int a, int s2, int o) { return tiger.observation(a, s2, o); };
  m.reward = [](int s, int a, int) { return Tiger::reward(s, a); };
  m.terminal_action = [tiger](int a) { return tiger.terminal(a); };

  const TigerBa model(2, 3, 2, 0.95, TigerKnown{true});
  const TabularCounts known = testing::tiger_counts(tiger, 1e6);
  std::vector<BaParticle> particles{{0, known}, {1, known}};
  bn::Rng rng(fbrl::testing::seed(9));
  int checked = 0;
  double p_right = 0.5;
  for (int k = 0; k < 4; ++k) {
    const double weights[] = {1.0 - p_right, p_right};
    BaParticleSampler belief(particles, weights);
    for (int h = 2; h <= 4; ++h) {
      const double exact = testing::exact_value(m, {1 - p_right, p_right}, h);
      const auto q = testing::exact_q(m, {1 - p_right, p_right}, h);
      PomcpOptions options;
      options.exploration = 110.0;
      options.max_depth = h;
      options.simulations = 30000;
      Pomcp planner(model, options);
      const auto r = planner.search(belief, rng);
      EXPECT_NEAR(r.value, exact, 2.5) << "P(right) " << p_right << " horizon " << h;
      const auto best = std::max_element(q.begin(), q.end()) - q.begin();
      bool tied = false;
      for (std::size_t a = 0; a < q.size(); ++a) {
        if (static_cast<std::ptrdiff_t>(a) != best &&
            q[a] > q[static_cast<std::size_t>(best)] - 0.5)
          tied = true;
      }
      if (!tied) {
        ++checked;
        EXPECT_EQ(r.action, best) << "P(right) " << p_right << " horizon " << h;
      }
    }
    // The next belief: one more "hear left".
    const double r = p_right * 0.15;
    p_right = r / (r + (1 - p_right) * 0.85);
  }
  EXPECT_GE(checked, 9);
  for (const auto& p : particles) EXPECT_EQ(snapshot(p.counts), snapshot(known));
}

}  // namespace
}  // namespace fbrl::planning
