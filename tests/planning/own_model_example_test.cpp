// "Plug in your own model": the minimal example of docs/planning.md, compiled as a test.
//
// A corridor of 5 cells with a key in one of them. The agent starts in cell 0 and does not know
// where the key is; each step it moves left or right (reward -1) or searches its cell: +10 and
// the episode ends if the key is there, else -1. It sees a glint (true) when it stands on the
// key with probability 0.9 (and falsely with probability 0.02 elsewhere).
#include <gtest/gtest.h>

#include "fbrl/bn/random.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "fbrl_test.hpp"

namespace example {

namespace planning = fbrl::planning;

struct Corridor {
  struct State {
    int agent = 0;
    int key = 0;
  };
  enum class Action { kLeft, kRight, kSearch };  // indexed 0, 1, 2 by static_cast
  using Observation = bool;                      // integral: the planner keys on it directly

  static constexpr int kCells = 5;

  [[nodiscard]] int num_actions() const { return 3; }
  [[nodiscard]] double discount() const { return 0.95; }

  planning::StepResult<bool> step(State& s, Action a, fbrl::bn::Rng& rng) const {
    double reward = -1.0;
    bool terminal = false;
    if (a == Action::kLeft && s.agent > 0) --s.agent;
    if (a == Action::kRight && s.agent < kCells - 1) ++s.agent;
    if (a == Action::kSearch && s.agent == s.key) {
      reward = 10.0;
      terminal = true;
    }
    const bool glint = rng.uniform() < (s.agent == s.key ? 0.9 : 0.02);
    return {glint, reward, terminal};
  }
};

// The belief: the agent is in cell 0, the key is uniform over the cells (or known).
struct KeyBelief {
  int known_key = -1;  // -1: unknown
  void sample(Corridor::State& out, fbrl::bn::Rng& rng) const {
    out.agent = 0;
    out.key = known_key >= 0 ? known_key : static_cast<int>(rng.below(Corridor::kCells));
  }
};

static_assert(planning::GenerativeModel<Corridor>);
static_assert(planning::StateSampler<KeyBelief, Corridor::State>);

}  // namespace example

TEST(OwnModelExample, PlansInACustomModel) {
  const example::Corridor corridor;
  fbrl::planning::PomcpOptions options;
  options.exploration = 10.0;  // of the order of the return range
  options.max_depth = 20;
  options.simulations = 5000;
  fbrl::planning::Pomcp planner(corridor, options);
  fbrl::bn::Rng rng(fbrl::testing::seed(20));

  // Key known to be under the agent: search at once (10 versus at most 0.95 * 10 - 1 otherwise).
  example::KeyBelief here{0};
  EXPECT_EQ(planner.search(here, rng).action, static_cast<int>(example::Corridor::Action::kSearch));

  // Key known to be at the far end: walk right (left is a wall, searching here is wasted).
  planner.clear();
  example::KeyBelief far{4};
  const auto r = planner.search(far, rng);
  EXPECT_EQ(r.action, static_cast<int>(example::Corridor::Action::kRight));
}
