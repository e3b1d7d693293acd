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
  /// Resolve and check every selected experiment and print it (folder and parameters as JSON,
  /// one line each) instead of running: nothing is run or written.
  bool dry_run = false;
};

struct ReproduceOutcome {
  BatchOutcome batch;
  std::optional<PlotOutcome> plot;  ///< unless sharded, interrupted or limited
};

/// What `fbrl reproduce --slurm` submits (see submit_to_slurm).
struct SlurmOptions {
  std::int64_t array_size = 0;    ///< N array tasks = N shards; 0: the most runs of an experiment
  std::string partition;          ///< sbatch --partition (empty: the cluster's default)
  std::string time;               ///< sbatch --time of each task and of the merge job
  std::string mem;                ///< sbatch --mem of each task and of the merge job
  int cpus_per_task = 1;          ///< sbatch --cpus-per-task; each task runs that many threads
  std::string sbatch = "sbatch";  ///< the sbatch command (a path, for tests)
  fs::path fbrl;                  ///< the fbrl executable the jobs run (empty: this one)
  /// The arguments that select the experiments, as shell words after `fbrl reproduce`: figure,
  /// preset, --out (absolute), --domains, --agents, parameter overrides.
  std::string reproduce_arguments;
};

struct SlurmSubmission {
  fs::path array_script;              ///< OUT/slurm/array.sh
  fs::path merge_script;              ///< OUT/slurm/merge.sh
  std::int64_t shards = 0;            ///< N
  std::vector<std::int64_t> pending;  ///< the shards submitted (those not complete on disk)
  std::string array;                  ///< pending as sbatch --array ranges, e.g. "1-3,5"
  std::string array_job;              ///< its job id, empty when every shard was complete
  std::string merge_job;
};

/// Writes OUT/slurm/array.sh (array task i runs `fbrl reproduce ... --shard i/N`) and
/// OUT/slurm/merge.sh (`fbrl merge` of every experiment's shards, then `fbrl plot`), then submits
/// the array for the shards that are not complete on disk and the merge job after it
/// (--dependency=afterok). Throws fbrl::InvalidArgument for bad options and fbrl::Error when
/// sbatch fails.
[[nodiscard]] SlurmSubmission submit_to_slurm(const ReproduceOptions& options,
                                              const SlurmOptions& slurm);

/// `word` as one shell word: unchanged when it is made of safe characters, else single-quoted.
[[nodiscard]] std::string shell_word(const std::string& word);

/// The experiment folder of (domain, agent) under `out`, for a shard or the whole.
[[nodiscard]] fs::path experiment_folder(const fs::path& out, const std::string& domain,
                                         const std::string& agent,
                                         const std::optional<Shard>& shard);

[[nodiscard]] ReproduceOutcome reproduce(const ReproduceOptions& options);

}  // namespace fbrl::apps::experiment
