// The experiment runner: runs of (domain, agent) in parallel, written as they finish, resumable,
// splittable into shards and mergeable.
//
// A run is independent of every other: run i seeds its engines from bn::derive_seed(seed, i) (one
// stream for the environment, one for the agent), starts a fresh agent from the prior, and plays
// `episodes` episodes (the environment resets every episode, the agent's model belief carries
// over). So the results depend on (parameters, seed) only, not on the number of threads, the
// order in which runs finish, or how the runs are split into shards.
//
// Every check that can fail (parameters, the registry constructing the environment and the agent,
// the output folder, a resumed folder's configuration) happens in prepare(), before any run
// starts. SIGINT/SIGTERM during execute() stop it cleanly: runs in progress are dropped, finished
// runs are kept (a second signal kills at once).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "params.hpp"
#include "results.hpp"
#include "stats.hpp"

namespace fbrl::apps::experiment {

/// The shard of a Slurm array task: i = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1 and N =
/// SLURM_ARRAY_TASK_COUNT, or nullopt when they are not set. `getenv` is a parameter for tests.
[[nodiscard]] std::optional<Shard> shard_from_slurm(
    const std::function<const char*(const char*)>& getenv = [](const char* n) {
      return std::getenv(n);
    });

/// The default of ExecutionOptions::max_total_episodes (about 2 GB of episodes.jsonl).
inline constexpr double kDefaultMaxTotalEpisodes = 1e7;

/// Throws fbrl::InvalidArgument when runs x episodes of `params` exceeds `limit`, naming the limit
/// and the flag that raises it (--max-total-episodes).
void check_size(const Params& params, double limit);

/// How to execute (none of this changes the results).
struct ExecutionOptions {
  int threads = 0;               ///< worker threads; 0 = every core
  bool resume = false;           ///< continue a folder that already holds this experiment
  std::int64_t run_limit = 0;    ///< start at most this many runs in this invocation (0: all)
  bool progress = true;          ///< progress line on stderr
  double progress_interval = 0;  ///< seconds between lines (0: 0.5 on a terminal, 10 otherwise)
  std::string command = "run";   ///< recorded in config.json
  /// Refuse an experiment of more than this many episodes (runs x episodes) before anything is
  /// allocated or written: every episode is kept in memory and in episodes.jsonl.
  double max_total_episodes = kDefaultMaxTotalEpisodes;
  /// Refuse an experiment whose runs at once (one per thread) need more than this many bytes
  /// (estimate_memory), before anything large is allocated; 0: kDefaultMemoryFraction of the
  /// machine's physical memory.
  double max_memory = 0.0;
};

/// The part of the physical memory an experiment may use when --max-memory is not given.
inline constexpr double kDefaultMemoryFraction = 0.5;

/// Parses a --max-memory value: bytes, or a number with K, M, G or T (powers of 1024; an optional
/// trailing B, any case), e.g. 512M, 1.5G, 4e9. Throws fbrl::InvalidArgument otherwise.
[[nodiscard]] double parse_memory_size(const std::string& text);
/// "1.5 GB" and the like (powers of 1024), for messages.
[[nodiscard]] std::string memory_text(double bytes);

/// One experiment to run: the resolved parameters, its folder and its shard.
struct ExperimentSpec {
  Params params;
  fs::path out;
  Shard shard;
  /// Other folders whose finished runs of the same experiment are copied in first (used by
  /// `fbrl reproduce` to gather its shards).
  std::vector<fs::path> import_from;
};

/// The state of an experiment after execute().
struct ExperimentOutcome {
  Params params;
  fs::path out;
  Shard shard;
  std::int64_t runs_in_shard = 0;  ///< runs this shard owns
  std::int64_t runs_finished = 0;  ///< of those, finished (before or in this invocation)
  std::int64_t runs_resumed = 0;   ///< found finished at the start
  Interval overall;                ///< overall_return() of the finished runs
  std::string closing_line;
  bool interrupted = false;  ///< merge: stopped by SIGINT/SIGTERM before its config.json
  [[nodiscard]] bool complete() const { return runs_finished == runs_in_shard; }
};

struct BatchOutcome {
  std::vector<ExperimentOutcome> experiments;
  bool interrupted = false;  ///< stopped by a signal
  bool limited = false;      ///< stopped by run_limit with runs left
  double seconds = 0.0;
};

class Batch;

/// Every check prepare() makes, without writing anything: the parameters and their size, the
/// memory estimate, the registry constructing each environment and agent, each output folder
/// writable (or creatable) and, when it holds a finished run, `options.resume` set and
/// check_resumable(). Throws fbrl::InvalidArgument (or fbrl::Error). `--dry-run` calls it.
void check_experiments(const std::vector<ExperimentSpec>& specs, const ExecutionOptions& options);

/// May `spec` continue the experiment its output folder holds? Nothing to check without a
/// config.json. Otherwise the pinned input files must be unchanged, every parameter but `runs`
/// equal, `runs` at least the stored count (a resume may add runs: run i depends only on the
/// parameters and i, so the folder ends as if started with the larger count), and the shard the
/// same. Throws fbrl::InvalidArgument("cannot resume 'DIR': ...") naming the first difference.
void check_resumable(const ExperimentSpec& spec);

/// check_experiments(), then creates the output folders (each under a lock, checked again there)
/// and loads what a resumed folder already holds. Throws before any run starts.
[[nodiscard]] std::unique_ptr<Batch> prepare(std::vector<ExperimentSpec> specs,
                                             const ExecutionOptions& options);

/// Writes config.json, runs what is left in parallel, writing each run as it finishes, and the
/// aggregates at the end.
BatchOutcome execute(Batch& batch);

/// prepare() then execute().
BatchOutcome run_experiments(std::vector<ExperimentSpec> specs, const ExecutionOptions& options);

/// What a resumed experiment takes from its stored configuration (`fbrl run --resume` and the
/// Python runner): the stored domain and agent where `domain` or `agent` is empty, the stored
/// parameters with the given `overrides` on top, the stored shard where `shard` is unset.
void inherit_stored_experiment(const StoredConfig& stored, std::string& domain, std::string& agent,
                               Overrides& overrides, std::optional<Shard>& shard);

/// `limit` raised to the max_total_episodes of a stored configuration's execution record, when
/// it holds one (a resume keeps the budget the experiment was started with).
[[nodiscard]] double inherited_episode_limit(double limit, const StoredConfig& stored);

/// The seeds of the two engines of run `run` of an experiment with root seed `seed`: the
/// environment's and the agent's. Each engine is seeded once, at the start of the run, and used
/// for every episode of the run (the environment's resets and steps, the agent's act, observe and
/// end_episode), so a loop outside the runner that does the same reproduces the run exactly.
struct RunSeeds {
  std::uint64_t environment = 0;
  std::uint64_t agent = 0;
};
[[nodiscard]] RunSeeds run_seeds(std::uint64_t seed, std::int64_t run);

/// One run of an experiment, as the workers play it (exposed for tests). `stop` is polled between
/// steps; nullopt if it was set. `on_episode` is called after each episode.
[[nodiscard]] std::optional<RunResult> play_run(const Params& params, std::int64_t run,
                                                const std::function<bool()>& stop = {},
                                                const std::function<void()>& on_episode = {});

/// Joins the shards 1/N .. N/N of one experiment into `out` and writes the same files as an
/// unsharded run. Refused (fbrl::InvalidArgument naming the shard or folder): a shard missing or
/// given twice, shards of different splits, a shard with runs missing, inputs that differ in a
/// parameter or in the git revision that made them, a run in two inputs. `out` may be empty, hold
/// the same experiment whole (an earlier merge: merging again writes the same files), or what an
/// interrupted merge of it left (its run files, no config.json), nothing else. config.json is
/// written last: a merged folder that has it is complete. SIGINT/SIGTERM stop the merge between
/// two files (interrupted set, no config.json); the same merge then finishes it.
[[nodiscard]] ExperimentOutcome merge_experiments(const std::vector<fs::path>& inputs,
                                                  const fs::path& out);

/// Creates `dir` (and parents) and checks that a file can be created in it; throws
/// fbrl::InvalidArgument("cannot write to the output folder ...") otherwise.
void check_writable_folder(const fs::path& dir);

}  // namespace fbrl::apps::experiment
