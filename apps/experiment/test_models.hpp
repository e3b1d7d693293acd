// Built-in test fixtures of the experiment runner: a tiny environment and two tiny agents, so
// every feature of the runner (parallel runs, seeds, outputs, resume, shards, merge, plots) can
// be exercised without the real agents.
//
// `coin`: each step the agent guesses a coin flip (action 0 = heads, 1 = tails) and observes the
// flip (observation 0 = heads, 1 = tails); reward +1 for a right guess and -1 otherwise; the
// episode ends after `coin_flips` flips. Heads has probability `coin_bias`, which the agent does
// not know.
// `random`: uniform random actions in any domain; never reinvigorates.
// `bayes-coin`: Beta(1, 1) counts of the flips, carried over between episodes; guesses the more
// likely side, exploring with probability 1 / sqrt(1 + flips seen). It counts a "reinvigoration"
// (and resets the sum) each time the log predictive likelihood of the flips since the last one
// drops below `threshold`, so the runner's reinvigoration column has something to show.
#pragma once

#include <memory>

#include "fbrl/planning/agent.hpp"
#include "params.hpp"

namespace fbrl::apps::experiment {

[[nodiscard]] std::unique_ptr<planning::Environment> make_coin_environment(const Params& params);
[[nodiscard]] std::unique_ptr<planning::Agent> make_random_agent(int num_actions);
[[nodiscard]] std::unique_ptr<planning::Agent> make_bayes_coin_agent(const Params& params);

}  // namespace fbrl::apps::experiment
