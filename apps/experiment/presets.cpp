#include "presets.hpp"

#include "fbrl/bn/error.hpp"

namespace fbrl::apps::experiment {
namespace {

// The paper's four agents, and POMCP on the true model as the reference line (nothing to learn).
const std::vector<std::string> kFigure1Agents = {"fba-pomcp", "knows-structure",
                                                 "no-reinvigoration", "ba-pomcp", "pomcp"};

std::vector<FigurePreset> make_presets() {
  return {
      // The paper's Figure 1 at full scale: the episodes of the paper, 30 runs, 1000 simulations
      // and 1000 particles, reinvigoration below log-likelihood -10, UCB constant = the domain's
      // reward range (the default). Meant for a cluster: `--shard i/N`.
      {"1",
       "paper",
       "the paper's Figure 1 at full scale",
       {{"runs", "30"},
        {"simulations", "1000"},
        {"particles", "1000"},
        {"threshold", "-10"},
        {"trigger", "log-likelihood"}},
       {{"collision-avoidance", kFigure1Agents, {{"episodes", "500"}}},
        {"gridworld", kFigure1Agents, {{"episodes", "500"}}},
        {"factored-tiger", kFigure1Agents, {{"episodes", "400"}}}},
       // 30 runs leave the per-episode means noisy (a Collision Avoidance episode returns 0 or
       // about -1000): the curves are drawn as 25-episode moving averages.
       /*moving_average=*/25},
      // The README's main job, sized to about 10 minutes on 2 cores: the paper's planner (1000
      // simulations), runs and episodes, except 100 particles (the same runs as `paper
      // --particles 100`). Measured with the five agents on 2 idle cores: 575 s wall, 1138 s CPU
      // (Collision Avoidance 196 s, Factored Tiger 39 s, Gridworld 902 s).
      {"1",
       "quick",
       "Figure 1 at 100 particles (about 10 minutes on 2 cores)",
       {{"runs", "30"},
        {"simulations", "1000"},
        {"particles", "100"},
        {"threshold", "-10"},
        {"trigger", "log-likelihood"}},
       {{"collision-avoidance", kFigure1Agents, {{"episodes", "500"}}},
        {"gridworld", kFigure1Agents, {{"episodes", "500"}}},
        {"factored-tiger", kFigure1Agents, {{"episodes", "400"}}}},
       /*moving_average=*/25},
      // The runner's own pipeline on the built-in test models (seconds).
      {"selftest",
       "quick",
       "the runner's pipeline on the built-in coin domain",
       {{"runs", "4"}},
       {{"coin", {"random", "bayes-coin"}, {{"episodes", "30"}}}},
       /*moving_average=*/1},
      {"selftest",
       "paper",
       "the runner's pipeline on the built-in coin domain, more runs",
       {{"runs", "30"}},
       {{"coin", {"random", "bayes-coin"}, {{"episodes", "200"}}}},
       /*moving_average=*/5},
  };
}

}  // namespace

std::span<const FigurePreset> figure_presets() {
  static const std::vector<FigurePreset> presets = make_presets();
  return presets;
}

const FigurePreset& find_figure_preset(std::string_view figure, std::string_view preset) {
  std::string known;
  for (const auto& p : figure_presets()) {
    if (p.figure == figure && p.preset == preset) return p;
    known += (known.empty() ? "" : ", ") + ("--figure " + p.figure + " --preset " + p.preset);
  }
  throw InvalidArgument("no preset for --figure " + std::string(figure) + " --preset " +
                        std::string(preset) + " (known: " + known + ")");
}

}  // namespace fbrl::apps::experiment
