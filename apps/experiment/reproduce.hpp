// `fbrl reproduce`: every experiment of a figure preset into DIR/<domain>/<agent>/, then the
// figure DIR/figure<F>.png with its table DIR/figure<F>.txt.
//
// Always resumable: finished runs are kept and skipped, so running the same command again
// continues (or, when everything is done, only redraws). With a shard i/N each experiment runs
// its share into DIR/<domain>/<agent>/shard-i-of-N/ and no figure is drawn; a later run without
// --shard gathers the shards' runs, runs whatever is missing, and draws the figure.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "params.hpp"
#include "plot.hpp"
#include "runner.hpp"

namespace fbrl::apps::experiment {

struct ReproduceOptions {
  std::string figure = "1";
  std::string preset = "quick";
  fs::path out;
  Overrides overrides;               ///< on top of the preset, where they apply
  std::vector<std::string> domains;  ///< only these domains of the preset (empty: all)
  std::vector<std::string> agents;   ///< only these agents (empty: all)
  std::optional<Shard> shard;
  ExecutionOptions execution;
  std::int64_t moving_average = 0;  ///< of the plotted curves; 0: the preset's
  std::string gnuplot;              ///< see PlotOptions::gnuplot
};

struct ReproduceOutcome {
  BatchOutcome batch;
  std::optional<PlotOutcome> plot;  ///< unless sharded, interrupted or limited
};

/// The experiment folder of (domain, agent) under `out`, for a shard or the whole.
[[nodiscard]] fs::path experiment_folder(const fs::path& out, const std::string& domain,
                                         const std::string& agent,
                                         const std::optional<Shard>& shard);

[[nodiscard]] ReproduceOutcome reproduce(const ReproduceOptions& options);

}  // namespace fbrl::apps::experiment
