// The files of an experiment folder, written atomically (a temporary file renamed into place), so
// a reader or an interrupted run never sees half a file:
//
//   config.json          the fully resolved experiment, the shard, fbrl's version and git revision
//   runs/run-<i>.jsonl   one file per finished run (i zero-padded to 6 digits): its episode lines
//   runs/run-<i>.reinvigorations.jsonl
//                        the run's reinvigoration lines (reinvigoration_line), written just before
//                        its run file; absent when the run did not reinvigorate
//   episodes.jsonl       every finished run's lines, by run then episode
//   reinvigorations.jsonl every finished run's reinvigoration lines, by run then time (absent
//                        when there are none)
//   summary.csv          per episode index: runs, mean return, standard error, 95% t interval,
//                        mean steps, mean reinvigorations
//
// runs/ is the record: episodes.jsonl, reinvigorations.jsonl and summary.csv are regenerated from
// it, so a resumed or a merged experiment writes the same bytes as an uninterrupted one (timing
// fields aside). A run interrupted before it finished is dropped, with its reinvigoration lines,
// and played again in full by --resume.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "atomic_file.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "params.hpp"
#include "stats.hpp"

namespace fbrl::apps::experiment {

namespace fs = std::filesystem;

/// What one episode of a run produced.
struct EpisodeResult {
  double ret = 0.0;                  ///< discounted return
  std::int64_t steps = 0;            ///< real steps taken
  double seconds_per_step = 0.0;     ///< wall time of the episode / steps (act + step + observe)
  std::int64_t reinvigorations = 0;  ///< reinvigorations during this episode
  std::int64_t belief_failures = 0;  ///< all-zero-weight belief updates during this episode
};

/// One finished run: its episodes in order.
struct RunResult {
  std::int64_t run = 0;
  std::vector<EpisodeResult> episodes;
  /// Its reinvigoration lines (reinvigoration_line), newline-terminated, while the run is being
  /// written; empty when none.
  std::string reinvigorations;
  /// Where its reinvigoration lines are on disk once written or read back (empty when none). A
  /// stored run keeps the file, not the text: on SysAdmin the records of 30 runs are hundreds of
  /// megabytes, and the aggregates copy them from the files.
  fs::path reinvigorations_file;
};

using RunMap = std::map<std::int64_t, RunResult>;

/// A deterministic subset of the runs: run r belongs to shard i of N iff r % N == i - 1.
struct Shard {
  std::int64_t index = 1;  ///< 1-based
  std::int64_t count = 1;
  [[nodiscard]] bool contains(std::int64_t run) const { return run % count == index - 1; }
  [[nodiscard]] std::string text() const;  ///< "i/N"
  friend bool operator==(const Shard&, const Shard&) = default;
};

/// Parses "i/N" with 1 <= i <= N; throws fbrl::InvalidArgument otherwise.
[[nodiscard]] Shard parse_shard(std::string_view text);

/// fbrl's version and the git revision it was configured from ("unknown" without git).
[[nodiscard]] std::string fbrl_version();
[[nodiscard]] std::string git_revision();

/// The whole file; throws fbrl::Error naming the path if it cannot be read.
[[nodiscard]] std::string read_text_file(const fs::path& path);

[[nodiscard]] fs::path runs_dir(const fs::path& dir);
[[nodiscard]] fs::path run_file(const fs::path& dir, std::int64_t run);
/// runs/run-<i>.reinvigorations.jsonl.
[[nodiscard]] fs::path run_reinvigorations_file(const fs::path& dir, std::int64_t run);
/// Writes a run's reinvigoration file (its text, or a copy of its reinvigorations_file; none when
/// it has neither), then its run file (both atomically and durably), so a run file on disk always
/// has its reinvigorations next to it.
void write_run_files(const fs::path& dir, const Params& params, const RunResult& run);

/// One JSON line (with its newline) describing a reinvigoration at real step `step` of episode
/// `episode` of run `run`; the keys are documented in docs/guide/run.md
/// ("reinvigorations.jsonl").
[[nodiscard]] std::string reinvigoration_line(const Params& params, std::int64_t run,
                                              std::int64_t episode, int step,
                                              const inference::ReinvigorationResult& result);

/// The episode lines of a run: {"run", "episode", "domain", "agent", "return", "steps",
/// "seconds_per_step", "reinvigorations", "belief_failures"}, run and episode from 0.
[[nodiscard]] std::string run_to_jsonl(const Params& params, const RunResult& run);
/// Parses a run file; checks the run index, episode order and count, domain and agent against
/// `params`. Throws fbrl::ParseError(source, line, what).
[[nodiscard]] RunResult run_from_jsonl(std::string_view text, const Params& params,
                                       std::int64_t run, const std::string& source);

/// The finished runs under dir/runs/ (files that do not parse or do not match are listed in
/// `problems` and left out, so they are computed again).
struct LoadedRuns {
  RunMap runs;
  std::vector<std::string> problems;
};
[[nodiscard]] LoadedRuns load_runs(const fs::path& dir, const Params& params);

[[nodiscard]] std::string episodes_jsonl(const Params& params, const RunMap& runs);
[[nodiscard]] std::string summary_csv(const Params& params, const RunMap& runs);
/// Regenerates episodes.jsonl and summary.csv of `dir` from `runs`.
void write_aggregates(const fs::path& dir, const Params& params, const RunMap& runs);

/// Each run's mean return over its episodes, then the mean and 95% t interval over runs.
[[nodiscard]] Interval overall_return(const RunMap& runs);
/// "<domain> / <agent>: mean return ... (95% CI ..., Student t over n runs of E episodes)".
[[nodiscard]] std::string closing_line(const Params& params, const RunMap& runs,
                                       std::int64_t runs_expected);

/// The files an experiment reads (the domain and --prior-pomdp, when they are model files), pinned
/// by their content: {"domain": {"path": ..., "fnv1a64": "<16 hex digits>"}, ...}. Throws
/// fbrl::Error naming a file that cannot be read.
[[nodiscard]] nlohmann::ordered_json input_files(const Params& params);
/// The 64-bit FNV-1a hash of `data` as 16 hex digits.
[[nodiscard]] std::string content_hash(std::string_view data);
/// The first pinned file whose hash differs between two input_files() objects, as "the file 'P'
/// (domain) has changed <since> (content hash ...)", or "" when they agree. A file or hash one
/// side lacks (a folder written before files were pinned) is accepted.
[[nodiscard]] std::string changed_input(const nlohmann::ordered_json& before,
                                        const nlohmann::ordered_json& now,
                                        const std::string& since);

/// config.json of an experiment: format, version, revision, "experiment" (to_json(params)),
/// "shard", "inputs" (input_files()) and `execution` (threads etc., informative only).
[[nodiscard]] nlohmann::ordered_json make_config(const Params& params, const Shard& shard,
                                                 nlohmann::ordered_json execution,
                                                 nlohmann::ordered_json inputs);

/// A config.json read back.
struct StoredConfig {
  nlohmann::ordered_json json;
  Params params;
  Shard shard;
};
/// Reads and checks dir/config.json; throws fbrl::Error naming the file if it is malformed.
[[nodiscard]] StoredConfig read_config(const fs::path& dir);

/// The first experiment parameter that differs between two to_json() objects, as
/// "'key' (a here, b there)", or "" when they are equal. A key that one side lacks (a folder
/// written before the parameter existed) is taken at its value in `defaults` (e.g.
/// default_experiment()), so it matches only the default.
[[nodiscard]] std::string first_difference(const nlohmann::ordered_json& here,
                                           const nlohmann::ordered_json& there,
                                           const nlohmann::ordered_json& defaults = {});

/// to_json() of the default parameters of `experiment`'s domain and agent (its "domain" and
/// "agent" keys, nothing else set), or null when they cannot be resolved.
[[nodiscard]] nlohmann::ordered_json default_experiment(const nlohmann::ordered_json& experiment);

/// A number as the shortest text that reads back to it ("nan" for NaN).
[[nodiscard]] std::string number_text(double x);

}  // namespace fbrl::apps::experiment
