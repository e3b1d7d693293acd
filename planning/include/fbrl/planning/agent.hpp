// The run-time seams between an experiment and what it runs: an environment that is stepped for
// real, and an agent that acts in it and learns from what it sees.
//
// Both speak in flat indices (action 0..A-1, observation index of the domain's observation space)
// so that any domain can be paired with any agent at run time. Inside, agents are templates over
// their models; virtual dispatch happens only here, once per real step.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "fbrl/bn/random.hpp"
#include "fbrl/inference/reinvigoration.hpp"

namespace fbrl::planning {

/// What one real step of the environment returned.
struct EnvironmentStep {
  std::int64_t observation = 0;  ///< flat observation index
  /// The reward of the step.
  double reward = 0.0;
  /// Whether the step ended the episode.
  bool terminal = false;
};

/// The true world an agent acts in: reset at the start of every episode, then stepped.
class Environment {
 public:
  virtual ~Environment() = default;
  /// Draws the start state of a new episode.
  virtual void reset(bn::Rng& rng) = 0;
  /// Applies `action` and returns what the agent perceives.
  virtual EnvironmentStep step(int action, bn::Rng& rng) = 0;
  /// The number of actions.
  [[nodiscard]] virtual int num_actions() const = 0;
  /// The discount factor.
  [[nodiscard]] virtual double discount() const = 0;
};

/// Statistics an agent reports about its own work (for the experiment logs).
struct AgentStats {
  std::int64_t reinvigorations = 0;  ///< belief rebuilds from the history, since construction
  std::int64_t belief_failures = 0;  ///< updates in which every particle had weight zero
};

/// One reinvigoration an agent ran, for the run's diagnostics.
struct ReinvigorationRecord {
  /// Real steps taken in the episode when it ran (it follows that step's belief update).
  int step = 0;
  /// Its status, move statistics and diagnostics (no particles).
  inference::ReinvigorationResult result;
};

/// A planning agent: belief + planner + options. The model belief carries over between episodes.
class Agent {
 public:
  virtual ~Agent() = default;
  /// Chooses the next action at the current belief.
  virtual int act(bn::Rng& rng) = 0;
  /// Takes in the real outcome of `action`. `terminal` is true when the environment ended the
  /// episode; an episode cut off by the horizon passes false. end_episode follows either way.
  virtual void observe(int action, std::int64_t observation, double reward, bool terminal,
                       bn::Rng& rng) = 0;
  /// Starts a new episode: the state belief resets to the start distribution.
  virtual void end_episode(bn::Rng& rng) = 0;
  /// What the agent has done so far (see AgentStats).
  [[nodiscard]] virtual AgentStats stats() const = 0;
  /// Appends the records of the reinvigorations run since the last call to `out` and forgets
  /// them. Agents that never reinvigorate have none.
  virtual void take_reinvigorations(std::vector<ReinvigorationRecord>& out) { (void)out; }
};

}  // namespace fbrl::planning
