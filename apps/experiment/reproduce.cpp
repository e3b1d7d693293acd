#include "reproduce.hpp"

#include <algorithm>

#include "fbrl/bn/error.hpp"
#include "presets.hpp"

namespace fbrl::apps::experiment {
namespace {

bool selected(const std::vector<std::string>& filter, const std::string& name) {
  return filter.empty() || std::find(filter.begin(), filter.end(), name) != filter.end();
}

}  // namespace

fs::path experiment_folder(const fs::path& out, const std::string& domain, const std::string& agent,
                           const std::optional<Shard>& shard) {
  fs::path dir = out / domain / agent;
  if (shard) dir /= "shard-" + std::to_string(shard->index) + "-of-" + std::to_string(shard->count);
  return dir;
}

ReproduceOutcome reproduce(const ReproduceOptions& options) {
  const FigurePreset& preset = find_figure_preset(options.figure, options.preset);
  for (const auto& d : options.domains) {
    const bool known = std::any_of(preset.experiments.begin(), preset.experiments.end(),
                                   [&](const PresetExperiment& e) { return e.domain == d; });
    if (!known)
      throw InvalidArgument("--domains: figure " + options.figure + " has no domain '" + d + "'");
  }
  for (const auto& a : options.agents) {
    const bool known = std::any_of(
        preset.experiments.begin(), preset.experiments.end(), [&](const PresetExperiment& e) {
          return std::find(e.agents.begin(), e.agents.end(), a) != e.agents.end();
        });
    if (!known)
      throw InvalidArgument("--agents: figure " + options.figure + " has no agent '" + a + "'");
  }
  std::vector<ExperimentSpec> specs;
  for (const auto& experiment : preset.experiments) {
    if (!selected(options.domains, experiment.domain)) continue;
    for (const auto& agent : experiment.agents) {
      if (!selected(options.agents, agent)) continue;
      Overrides overrides = preset.common;
      for (const auto& [k, v] : experiment.overrides) overrides[k] = v;
      for (const auto& [k, v] : options.overrides) overrides[k] = v;
      ExperimentSpec spec;
      spec.params = resolve_params(experiment.domain, agent, overrides, Applicability::kIgnore);
      spec.out = experiment_folder(options.out, experiment.domain, agent, options.shard);
      spec.shard = options.shard.value_or(Shard{});
      if (!options.shard) {
        // Gather the runs of earlier sharded invocations.
        const fs::path base = experiment_folder(options.out, experiment.domain, agent, {});
        std::error_code ec;
        if (fs::is_directory(base, ec))
          for (const auto& entry : fs::directory_iterator(base, ec))
            if (entry.is_directory() && entry.path().filename().string().rfind("shard-", 0) == 0)
              spec.import_from.push_back(entry.path());
        std::sort(spec.import_from.begin(), spec.import_from.end());
      }
      specs.push_back(std::move(spec));
    }
  }
  if (specs.empty()) throw InvalidArgument("--domains/--agents select no experiment");
  PlotOptions plot;
  if (!options.shard) {
    plot.gnuplot = find_gnuplot(options.gnuplot).string();  // fail before the runs, not after
    plot.out = options.out / ("figure" + options.figure + ".png");
    plot.moving_average =
        options.moving_average > 0 ? options.moving_average : preset.moving_average;
    plot.title = "";
    for (const auto& spec : specs) plot.inputs.push_back(spec.out);
    if (options.moving_average < 0) throw InvalidArgument("--moving-average must be >= 1");
  }
  ExecutionOptions execution = options.execution;
  execution.resume = true;
  execution.command = "reproduce --figure " + options.figure + " --preset " + options.preset;
  ReproduceOutcome outcome;
  outcome.batch = run_experiments(std::move(specs), execution);
  if (!options.shard && !outcome.batch.interrupted && !outcome.batch.limited)
    outcome.plot = plot_learning_curves(plot);
  return outcome;
}

}  // namespace fbrl::apps::experiment
