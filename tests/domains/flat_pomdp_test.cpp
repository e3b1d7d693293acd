// FlatPomdp and FlatPomdpBuilder: the built-in flat Tiger, the assignment semantics (wildcards,
// overrides), validation errors, and the sampling of steps against the tables.
#include <gtest/gtest.h>

#include <cmath>
#include <concepts>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl_test.hpp"

namespace {

using fbrl::domains::flat_tiger;
using fbrl::domains::FlatPomdp;
using fbrl::domains::FlatPomdpBuilder;
using fbrl::domains::FlatTigerOptions;
constexpr int kAll = FlatPomdpBuilder::kAll;

// The planning module's generative-model contract. FlatPomdp satisfies it structurally: it has
// the State/Action/Observation types, step(State&, Action, Rng&) returning named fields
// observation/reward/terminal, num_actions() and discount(). planning::GenerativeModel currently
// also demands that step() return exactly planning::StepResult<Observation>, a type the domains
// module cannot name (it must not depend on planning), so the structural requirements are
// checked here, and planning's concept is checked on a thin view that converts the result.
template <class M>
concept StructuralGenerativeModel = fbrl::planning::ActionIndexable<M> &&
    fbrl::planning::IntegralObservation<typename M::Observation> &&
    std::default_initializable<typename M::State> &&
    requires(const M& m, typename M::State& s, const typename M::Action& a, fbrl::bn::Rng& rng) {
  { m.step(s, a, rng).observation } -> std::convertible_to<typename M::Observation>;
  { m.step(s, a, rng).reward } -> std::convertible_to<double>;
  { m.step(s, a, rng).terminal } -> std::convertible_to<bool>;
  { m.num_actions() } -> std::convertible_to<int>;
  { m.discount() } -> std::convertible_to<double>;
  { m.sample_start(rng) } -> std::same_as<typename M::State>;
};
static_assert(StructuralGenerativeModel<FlatPomdp>);
static_assert(fbrl::planning::HasRolloutStep<FlatPomdp>);

/// FlatPomdp seen through planning's exact result type.
struct PlanningView {
  using State = FlatPomdp::State;
  using Action = FlatPomdp::Action;
  using Observation = FlatPomdp::Observation;
  const FlatPomdp* model;
  fbrl::planning::StepResult<Observation> step(State& s, Action a, fbrl::bn::Rng& rng) const {
    const auto r = model->step(s, a, rng);
    return {r.observation, r.reward, r.terminal};
  }
  [[nodiscard]] int num_actions() const { return model->num_actions(); }
  [[nodiscard]] double discount() const { return model->discount(); }
};
static_assert(fbrl::planning::GenerativeModel<PlanningView>);

// --- the flat Tiger ----------------------------------------------------------------------------

TEST(FlatTiger, MatchesTheDefinition) {
  const FlatPomdp m = flat_tiger();
  ASSERT_EQ(m.num_states(), 2);
  ASSERT_EQ(m.num_actions(), 3);
  ASSERT_EQ(m.num_observations(), 2);
  EXPECT_DOUBLE_EQ(m.discount(), 0.95);
  EXPECT_EQ(m.action_name(0), "open-left");
  EXPECT_EQ(m.action_name(1), "open-right");
  EXPECT_EQ(m.action_name(2), "listen");
  EXPECT_EQ(m.find_state("tiger-right"), 1);
  EXPECT_EQ(m.find_action("nope"), -1);
  const int listen = 2;
  for (int s = 0; s < 2; ++s) {
    EXPECT_DOUBLE_EQ(m.start_probability(s), 0.5);
    for (int next = 0; next < 2; ++next) {
      EXPECT_DOUBLE_EQ(m.transition_probability(s, listen, next), s == next ? 1.0 : 0.0);
      EXPECT_DOUBLE_EQ(m.transition_probability(s, 0, next), 0.5);
      EXPECT_DOUBLE_EQ(m.transition_probability(s, 1, next), 0.5);
      for (int o = 0; o < 2; ++o) {
        EXPECT_DOUBLE_EQ(m.reward(s, listen, next, o), -1.0);
        // Open-left (0): -100 when the tiger is left (s = 0), +10 otherwise; mirrored.
        EXPECT_DOUBLE_EQ(m.reward(s, 0, next, o), s == 0 ? -100.0 : 10.0);
        EXPECT_DOUBLE_EQ(m.reward(s, 1, next, o), s == 1 ? -100.0 : 10.0);
      }
      EXPECT_TRUE(m.terminal(s, 0, next));
      EXPECT_TRUE(m.terminal(s, 1, next));
      EXPECT_FALSE(m.terminal(s, listen, next));
    }
    EXPECT_DOUBLE_EQ(m.observation_probability(listen, s, s), 0.85);
    EXPECT_DOUBLE_EQ(m.observation_probability(listen, s, 1 - s), 0.15);
    EXPECT_DOUBLE_EQ(m.observation_probability(0, s, 0), 0.5);
    EXPECT_DOUBLE_EQ(m.expected_reward(s, listen), -1.0);
    EXPECT_DOUBLE_EQ(m.expected_reward(s, 0), s == 0 ? -100.0 : 10.0);
  }
  EXPECT_DOUBLE_EQ(m.min_reward(), -100.0);
  EXPECT_DOUBLE_EQ(m.max_reward(), 10.0);
  EXPECT_FALSE(m.reward_depends_on_observation());
  EXPECT_FALSE(m.is_reset(0, 0));
}

TEST(FlatTiger, ContinuingVariantNeverEnds) {
  const FlatPomdp m = flat_tiger({.episodic = false, .listen_accuracy = 0.7, .discount = 0.9});
  EXPECT_DOUBLE_EQ(m.discount(), 0.9);
  EXPECT_DOUBLE_EQ(m.observation_probability(2, 1, 1), 0.7);
  for (int s = 0; s < 2; ++s) {
    for (int a = 0; a < 3; ++a) {
      for (int next = 0; next < 2; ++next) EXPECT_FALSE(m.terminal(s, a, next));
    }
  }
  EXPECT_THROW((void)flat_tiger({.listen_accuracy = 1.5}), fbrl::InvalidArgument);
}

TEST(FlatTiger, StepFollowsTheModel) {
  const FlatPomdp m = flat_tiger();
  fbrl::bn::Rng rng(fbrl::testing::seed(1));
  for (int k = 0; k < 200; ++k) {
    int s = m.sample_start(rng);
    const int before = s;
    const auto r = m.step(s, 2, rng);
    EXPECT_EQ(s, before);  // listening never moves the tiger
    EXPECT_DOUBLE_EQ(r.reward, -1.0);
    EXPECT_FALSE(r.terminal);
    const auto open = m.step(s, 0, rng);
    EXPECT_TRUE(open.terminal);
    EXPECT_DOUBLE_EQ(open.reward, before == 0 ? -100.0 : 10.0);
  }
}

// --- builder semantics ---------------------------------------------------------------------------

TEST(FlatPomdpBuilder, LaterAssignmentsOverrideEarlierOnes) {
  FlatPomdpBuilder b(3, 2, 2);
  b.set_discount(0.9);
  b.set_transition_uniform(kAll, kAll);  // general rule
  b.set_transition(kAll, 1, kAll, 0.0);  // action 1: clear every row ...
  b.set_transition(kAll, 1, 0, 1.0);     // ... then everything goes to state 0
  b.set_transition_row(2, 1, std::vector<double>{0.0, 0.25, 0.75});  // exception
  b.set_observation(kAll, kAll, kAll, 0.5);
  b.set_observation(0, 2, 0, 0.9).set_observation(0, 2, 1, 0.1);
  const FlatPomdp m = b.build();
  for (int s = 0; s < 3; ++s) {
    for (int next = 0; next < 3; ++next) {
      EXPECT_NEAR(m.transition_probability(s, 0, next), 1.0 / 3, 1e-15);
      const double expected = s == 2 ? (next == 0   ? 0.0
                                        : next == 1 ? 0.25
                                                    : 0.75)
                                     : (next == 0 ? 1.0 : 0.0);
      EXPECT_DOUBLE_EQ(m.transition_probability(s, 1, next), expected) << s << " " << next;
    }
  }
  EXPECT_EQ(m.transitions(0, 1).ids.size(), 1U);  // zeros are not stored
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 2, 0), 0.9);
  EXPECT_DOUBLE_EQ(m.observation_probability(1, 2, 0), 0.5);
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 1, 1), 0.5);
}

TEST(FlatPomdpBuilder, WholeRowAssignmentsResetTheRow) {
  FlatPomdpBuilder b(3, 1, 1);
  b.set_discount(1.0);
  b.set_transition(0, 0, 2, 0.7);
  b.set_transition_identity(kAll, 0);  // overrides the cell above: row 0 is e_0 now
  b.set_transition(1, 0, 2, 0.0);      // a zero cell leaves the identity's 1 in place
  b.set_observation_uniform(kAll, kAll);
  const FlatPomdp m = b.build();
  EXPECT_DOUBLE_EQ(m.transition_probability(0, 0, 0), 1.0);
  EXPECT_DOUBLE_EQ(m.transition_probability(0, 0, 2), 0.0);
  EXPECT_DOUBLE_EQ(m.transition_probability(1, 0, 1), 1.0);
}

TEST(FlatPomdpBuilder, MatricesAndRowsMix) {
  FlatPomdpBuilder b(2, 2, 2);
  b.set_discount(0.5);
  b.set_transition_matrix(kAll, std::vector<double>{0.1, 0.9, 0.6, 0.4});
  b.set_transition_row(1, 1, std::vector<double>{1.0, 0.0});
  b.set_observation_matrix(0, std::vector<double>{1.0, 0.0, 0.3, 0.7});
  b.set_observation_uniform(1, kAll);
  const FlatPomdp m = b.build();
  EXPECT_DOUBLE_EQ(m.transition_probability(0, 0, 1), 0.9);
  EXPECT_DOUBLE_EQ(m.transition_probability(1, 0, 0), 0.6);
  EXPECT_DOUBLE_EQ(m.transition_probability(0, 1, 0), 0.1);
  EXPECT_DOUBLE_EQ(m.transition_probability(1, 1, 0), 1.0);
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 1, 1), 0.7);
  EXPECT_DOUBLE_EQ(m.observation_probability(0, 0, 1), 0.0);
  EXPECT_DOUBLE_EQ(m.observation_probability(1, 0, 1), 0.5);
}

/// The hand-written reward function of the RewardsResolveAllPatterns test.
double expected_reward_value(int s, int a, int next, int o) {
  if (a == 1 && s == 2 && next == 0) return 8.0;               // cell R(2, 1, 0, *), last
  if (a == 1 && o == 1) return 5.0;                            // R(*, 1, *, o1)
  if (a == 0 && s == 0 && next == 1) return o == 0 ? -3 : -4;  // row R(0, 0, 1, .)
  if (a == 0 && s == 1) return 10.0 * next + o;                // matrix R(1, 0, ., .)
  return 1.0;                                                  // R(*, *, *, *)
}

TEST(FlatPomdpBuilder, RewardsResolveAllPatterns) {
  FlatPomdpBuilder b(3, 2, 2);
  b.set_discount(0.9);
  b.set_transition_uniform(kAll, kAll);
  b.set_observation_uniform(kAll, kAll);
  b.set_reward(kAll, kAll, kAll, kAll, 7.0);  // dead: overwritten everywhere by the next
  b.set_reward(kAll, kAll, kAll, kAll, 1.0);
  b.set_reward(kAll, 1, kAll, 1, 5.0);
  b.set_reward_row(0, 0, 1, std::vector<double>{-3.0, -4.0});
  b.set_reward_matrix(1, 0, std::vector<double>{0, 1, 10, 11, 20, 21});
  b.set_reward(2, 1, 0, 1, 99.0);
  b.set_reward(2, 1, 0, kAll, 8.0);
  const FlatPomdp m = b.build();
  EXPECT_TRUE(m.reward_depends_on_observation());
  double lo = 1e9, hi = -1e9;
  for (int s = 0; s < 3; ++s) {
    for (int a = 0; a < 2; ++a) {
      double expected = 0.0;
      for (int next = 0; next < 3; ++next) {
        for (int o = 0; o < 2; ++o) {
          const double r = expected_reward_value(s, a, next, o);
          EXPECT_DOUBLE_EQ(m.reward(s, a, next, o), r) << s << a << next << o;
          expected += r / 6.0;
          lo = std::min(lo, r);
          hi = std::max(hi, r);
        }
      }
      EXPECT_NEAR(m.expected_reward(s, a), expected, 1e-12);
    }
  }
  EXPECT_DOUBLE_EQ(m.min_reward(), lo);
  EXPECT_DOUBLE_EQ(m.max_reward(), hi);
}

TEST(FlatPomdpBuilder, RewardsOfImpossibleTransitionsAreKept) {
  FlatPomdpBuilder b(2, 1, 1);
  b.set_discount(0.9);
  b.set_transition_identity(kAll, kAll);
  b.set_observation_uniform(kAll, kAll);
  b.set_reward(0, 0, 1, 0, 42.0);  // T(1 | 0, 0) = 0, but a learned model may need it
  const FlatPomdp m = b.build();
  EXPECT_DOUBLE_EQ(m.reward(0, 0, 1, 0), 42.0);
  EXPECT_DOUBLE_EQ(m.max_reward(), 0.0);  // the range covers possible steps only
}

TEST(FlatPomdpBuilder, ResetRowsUseTheStartDistribution) {
  for (const bool ends : {true, false}) {
    FlatPomdpBuilder b(3, 2, 1);
    b.set_discount(0.9);
    b.set_start(std::vector<double>{0.25, 0.0, 0.75});
    b.set_transition_identity(kAll, kAll);
    b.set_transition_reset(kAll, 1);
    b.set_transition_reset(2, 0);
    b.set_transition(2, 0, 1, 0.0);  // a later assignment to a reset row clears the mark
    b.set_observation_uniform(kAll, kAll);
    b.set_reset_ends_episode(ends);
    b.set_terminal_state(1);
    const FlatPomdp m = b.build();
    for (int s = 0; s < 3; ++s) {
      EXPECT_TRUE(m.is_reset(s, 1));
      EXPECT_EQ(m.terminal(s, 1, 0), ends);
      EXPECT_DOUBLE_EQ(m.transition_probability(s, 1, 2), 0.75);
      EXPECT_TRUE(m.terminal(s, 0, 1));  // arriving in the terminal state
      EXPECT_FALSE(m.terminal(s, 0, 0));
    }
    EXPECT_FALSE(m.is_reset(2, 0));
    EXPECT_DOUBLE_EQ(m.transition_probability(2, 0, 0), 0.25);
  }
}

// --- validation ------------------------------------------------------------------------------

/// Runs `f`, expecting `Exception` whose message contains `needle`.
template <class Exception, class F>
void expect_error(F f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one containing \"" << needle << "\"";
  } catch (const Exception& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

FlatPomdpBuilder valid_builder() {
  FlatPomdpBuilder b(2, 2, 2);
  b.set_discount(0.9);
  b.set_state_names({"left", "right"});
  b.set_action_names({"stay", "go"});
  b.set_transition_identity(kAll, kAll);
  b.set_observation_uniform(kAll, kAll);
  return b;
}

TEST(FlatPomdpBuilder, RowsMustSumToOne) {
  FlatPomdpBuilder b = valid_builder();
  b.set_transition_row(1, 1, std::vector<double>{0.5, 0.4});
  expect_error<fbrl::InvalidArgument>(
      [&] { (void)b.build(); }, "T: action 'go', state 'right': the probabilities sum to 0.9");
  FlatPomdpBuilder c = valid_builder();
  c.set_observation(0, 1, kAll, 0.0);
  expect_error<fbrl::InvalidArgument>([&] { (void)c.build(); },
                                      "O: action 'stay', state 'right': no probabilities");
  // Within the tolerance the row is accepted and renormalised.
  FlatPomdpBuilder d = valid_builder();
  d.set_transition_row(1, 1, std::vector<double>{0.5, 0.500001});
  const FlatPomdp m = d.build();
  EXPECT_NEAR(m.transition_probability(1, 1, 0) + m.transition_probability(1, 1, 1), 1.0, 1e-15);
}

TEST(FlatPomdpBuilder, BadArgumentsAreRejected) {
  EXPECT_THROW(FlatPomdpBuilder(0, 1, 1), fbrl::InvalidArgument);
  EXPECT_THROW(FlatPomdpBuilder(1000, 1000, 1, 1000), fbrl::InvalidArgument);
  FlatPomdpBuilder b = valid_builder();
  EXPECT_THROW(b.set_transition(2, 0, 0, 1.0), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_transition(0, -2, 0, 1.0), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_transition(0, 0, 0, -0.1), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_transition(0, 0, 0, std::nan("")), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_reward(0, 0, 0, 0, INFINITY), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_transition_row(0, 0, std::vector<double>{1.0}), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_discount(1.5), fbrl::InvalidArgument);
  EXPECT_THROW(b.set_state_names({"a", "a"}), fbrl::InvalidArgument);
  EXPECT_THROW((void)b.set_start(std::vector<double>{0.2, 0.2}).build(), fbrl::InvalidArgument);
  FlatPomdpBuilder no_discount(1, 1, 1);
  no_discount.set_transition_identity(kAll, kAll).set_observation_uniform(kAll, kAll);
  expect_error<fbrl::InvalidArgument>([&] { (void)no_discount.build(); }, "no discount");
  // With a source, failures become ParseErrors at the tagged line.
  FlatPomdpBuilder tagged = valid_builder();
  tagged.set_source("model.pomdp").set_line(17);
  tagged.set_transition(0, 0, 1, 0.5);
  try {
    (void)tagged.build();
    ADD_FAILURE() << "no exception";
  } catch (const fbrl::ParseError& e) {
    EXPECT_EQ(e.line(), 17);
    EXPECT_NE(std::string(e.what()).find("model.pomdp:17: T: action 'stay', state 'left'"),
              std::string::npos)
        << e.what();
  }
}

TEST(FlatPomdpBuilder, SizeLimitBoundsMemory) {
  FlatPomdpBuilder b(100, 10, 1, 2000);
  b.set_discount(0.9);
  b.set_transition_uniform(kAll, kAll);  // 10 x 100 x 100 non-zeros: too many
  b.set_observation_uniform(kAll, kAll);
  expect_error<fbrl::InvalidArgument>([&] { (void)b.build(); }, "size limit");
}

TEST(FlatPomdp, QueriesCheckTheirArguments) {
  const FlatPomdp m = flat_tiger();
  EXPECT_THROW((void)m.transition_probability(2, 0, 0), fbrl::InvalidArgument);
  EXPECT_THROW((void)m.observation_probability(3, 0, 0), fbrl::InvalidArgument);
  EXPECT_THROW((void)m.reward(0, 0, 0, 2), fbrl::InvalidArgument);
  EXPECT_THROW((void)m.state_name(-1), fbrl::InvalidArgument);
}

// --- sampling ----------------------------------------------------------------------------------

/// A model with short rows (scanned) and long rows (bisected), an observation-dependent reward
/// and a terminal state, to test step() against the tables.
FlatPomdp sampling_model() {
  const int S = 12;
  FlatPomdpBuilder b(S, 2, 3);
  b.set_discount(0.95);
  std::vector<double> start(S, 0.0);
  start[1] = 0.5;
  start[4] = 0.3;
  start[11] = 0.2;
  b.set_start(start);
  b.set_transition_uniform(kAll, 0);  // long rows: 12 entries
  for (int s = 0; s < S; ++s) {
    b.set_transition(s, 1, s, 0.6);
    b.set_transition(s, 1, (s + 1) % S, 0.3);
    b.set_transition(s, 1, (s + 5) % S, 0.1);
  }
  for (int next = 0; next < S; ++next) {
    const double p = 0.1 + 0.05 * next;
    b.set_observation_row(0, next, std::vector<double>{p, 0.9 - p, 0.1});
    b.set_observation_row(1, next, std::vector<double>{0.0, 0.25, 0.75});
  }
  b.set_reward(kAll, kAll, kAll, kAll, -1.0);
  b.set_reward(kAll, 0, kAll, 2, 3.0);
  b.set_reward(kAll, 1, 3, kAll, 7.0);
  b.set_terminal_state(7);
  return b.build();
}

TEST(FlatPomdpSampling, StepsMatchTransitionAndObservationTables) {
  const FlatPomdp m = sampling_model();
  fbrl::bn::Rng rng(fbrl::testing::seed(2));
  const int S = m.num_states();
  const int NO = m.num_observations();
  const int n = 20000;
  std::vector<int> counts(static_cast<std::size_t>(S * NO));
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < m.num_actions(); ++a) {
      std::fill(counts.begin(), counts.end(), 0);
      for (int k = 0; k < n; ++k) {
        int state = s;
        const auto r = m.step(state, a, rng);
        ASSERT_GE(state, 0);
        ASSERT_LT(state, S);
        ASSERT_GE(r.observation, 0);
        ASSERT_LT(r.observation, NO);
        ++counts[static_cast<std::size_t>(state * NO + r.observation)];
        ASSERT_EQ(r.reward, m.reward(s, a, state, r.observation));
        ASSERT_EQ(r.terminal, m.terminal(s, a, state));
      }
      // Each cell count is Binomial(n, p) with p = T(s'|s,a) O(o|a,s'). Bound: 5 standard
      // deviations plus 1 (a false alarm has probability below 1e-6 per cell; 288 cells).
      for (int next = 0; next < S; ++next) {
        for (int o = 0; o < NO; ++o) {
          const double p =
              m.transition_probability(s, a, next) * m.observation_probability(a, next, o);
          const double c = counts[static_cast<std::size_t>(next * NO + o)];
          if (p == 0.0) {
            EXPECT_EQ(c, 0) << "s=" << s << " a=" << a << " s'=" << next << " o=" << o;
          } else {
            EXPECT_NEAR(c, n * p, 5.0 * std::sqrt(n * p * (1.0 - p)) + 1.0)
                << "s=" << s << " a=" << a << " s'=" << next << " o=" << o;
          }
        }
      }
    }
  }
}

TEST(FlatPomdpSampling, RolloutStepsMatchTheTables) {
  const FlatPomdp m = sampling_model();
  fbrl::bn::Rng rng(fbrl::testing::seed(6));
  const int S = m.num_states();
  const int n = 20000;
  std::vector<int> counts(static_cast<std::size_t>(S));
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < m.num_actions(); ++a) {
      std::fill(counts.begin(), counts.end(), 0);
      double total = 0.0;
      for (int k = 0; k < n; ++k) {
        int state = s;
        const auto r = m.rollout_step(state, a, rng);
        ++counts[static_cast<std::size_t>(state)];
        total += r.reward;
        ASSERT_EQ(r.terminal, m.terminal(s, a, state));
        bool possible = false;  // the reward of some observation of positive probability
        for (int o = 0; o < m.num_observations(); ++o) {
          possible = possible || (m.observation_probability(a, state, o) > 0.0 &&
                                  r.reward == m.reward(s, a, state, o));
        }
        ASSERT_TRUE(possible) << r.reward;
      }
      // Successor counts: Binomial(n, T(s'|s,a)), 5-sigma bounds plus 1 as above.
      for (int next = 0; next < S; ++next) {
        const double p = m.transition_probability(s, a, next);
        EXPECT_NEAR(counts[static_cast<std::size_t>(next)], n * p,
                    5.0 * std::sqrt(n * p * (1.0 - p)) + 1.0);
      }
      // Mean reward: rewards lie in [min, max], so their standard deviation is at most half the
      // range; 5 standard errors of the mean.
      const double bound = 5.0 * 0.5 * (m.max_reward() - m.min_reward()) / std::sqrt(double{n});
      EXPECT_NEAR(total / n, m.expected_reward(s, a), bound) << "s=" << s << " a=" << a;
    }
  }
}

TEST(FlatPomdpSampling, StartAndSeparateDrawsMatchTheTables) {
  const FlatPomdp m = sampling_model();
  fbrl::bn::Rng rng(fbrl::testing::seed(3));
  const int n = 20000;
  std::vector<int> start(12), next(12), obs(3);
  for (int k = 0; k < n; ++k) {
    ++start[static_cast<std::size_t>(m.sample_start(rng))];
    ++next[static_cast<std::size_t>(m.sample_next_state(5, 1, rng))];
    ++obs[static_cast<std::size_t>(m.sample_observation(0, 8, rng))];
  }
  // Binomial counts, 5-sigma bounds (plus 1) as above.
  auto check = [&](double c, double p) {
    if (p == 0.0) {
      EXPECT_EQ(c, 0);
    } else {
      EXPECT_NEAR(c, n * p, 5.0 * std::sqrt(n * p * (1.0 - p)) + 1.0);
    }
  };
  for (int s = 0; s < 12; ++s) {
    check(start[static_cast<std::size_t>(s)], m.start_probability(s));
    check(next[static_cast<std::size_t>(s)], m.transition_probability(5, 1, s));
  }
  for (int o = 0; o < 3; ++o)
    check(obs[static_cast<std::size_t>(o)], m.observation_probability(0, 8, o));
}

TEST(FlatPomdpSampling, ASeededRunRepeatsExactly) {
  const FlatPomdp m = sampling_model();
  auto run = [&](std::uint64_t seed) {
    fbrl::bn::Rng rng(seed);
    std::vector<double> trace;
    int s = m.sample_start(rng);
    for (int k = 0; k < 100; ++k) {
      const auto r = m.step(s, k % 2, rng);
      trace.push_back(s);
      trace.push_back(r.observation);
      trace.push_back(r.reward);
    }
    return trace;
  };
  const auto seed = fbrl::testing::seed(4);
  EXPECT_EQ(run(seed), run(seed));
}

}  // namespace
