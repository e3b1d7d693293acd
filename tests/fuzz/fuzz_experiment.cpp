// libFuzzer target: the files of an experiment folder, as `fbrl run --resume` and `fbrl merge`
// read them. The input is config.json, then each run file after a line "#run" (run 0, 1, ...):
// they are written into a folder, which is read back (read_config, load_runs), compared with the
// parameters it declares (first_difference, changed_input), and, when it is a small experiment of
// the built-in test domain, resumed and merged. Every input must end in a typed refusal
// (fbrl::Error) or a recovery (the resumed folder complete and mergeable); anything else, a crash
// or another exception, is a failure.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "experiment/params.hpp"
#include "experiment/results.hpp"
#include "experiment/runner.hpp"
#include "fbrl/bn/error.hpp"

namespace {

namespace fs = std::filesystem;
namespace ex = fbrl::apps::experiment;

const fs::path& scratch() {
  static const fs::path dir =
      fs::temp_directory_path() / ("fbrl-fuzz-experiment-" + std::to_string(::getpid()));
  return dir;
}

// Cheap enough to run once per input: the test domain, a handful of short runs.
bool small(const ex::Params& p) {
  return p.domain == "coin" && (p.agent == "random" || p.agent == "bayes-coin") && p.runs <= 4 &&
         p.episodes <= 4 && p.coin_flips <= 20 && p.horizon <= 20;
}

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string_view> parts;
  constexpr std::string_view kSeparator = "\n#run\n";
  for (std::size_t pos = 0;;) {
    const std::size_t at = text.find(kSeparator, pos);
    // A part keeps its last newline: the separator is the line "#run" after it.
    parts.push_back(text.substr(pos, at == std::string_view::npos ? at : at + 1 - pos));
    if (at == std::string_view::npos || parts.size() > 8) break;
    pos = at + kSeparator.size();
  }
  const fs::path dir = scratch() / "exp";
  const fs::path merged = scratch() / "merged";
  std::error_code ec;
  fs::remove_all(scratch(), ec);
  fs::create_directories(ex::runs_dir(dir));
  fbrl::apps::write_file_atomically(dir / "config.json", parts[0]);
  for (std::size_t k = 1; k < parts.size(); ++k)
    fbrl::apps::write_file_atomically(ex::run_file(dir, static_cast<std::int64_t>(k - 1)),
                                      parts[k]);

  try {
    const ex::StoredConfig stored = ex::read_config(dir);
    const auto& experiment = stored.json["experiment"];
    (void)ex::first_difference(ex::to_json(stored.params), experiment,
                               ex::default_experiment(experiment));
    const auto inputs =
        stored.json.contains("inputs") ? stored.json["inputs"] : nlohmann::ordered_json();
    check(ex::changed_input(inputs, inputs, "").empty());
    const ex::LoadedRuns loaded = ex::load_runs(dir, stored.params);
    for (const auto& [index, run] : loaded.runs)
      check(index >= 0 && index < stored.params.runs &&
            static_cast<std::int64_t>(run.episodes.size()) == stored.params.episodes);
    if (!small(stored.params)) return 0;
    // Resume: the runs that were missing or broken are computed again.
    ex::ExecutionOptions options;
    options.threads = 1;
    options.resume = true;
    options.progress = false;
    ex::ExperimentSpec spec;
    spec.params = stored.params;
    spec.out = dir;
    spec.shard = stored.shard;
    const ex::BatchOutcome outcome = ex::run_experiments({spec}, options);
    check(outcome.experiments.size() == 1 && outcome.experiments[0].complete());
    // Merge: the resumed folder alone (other shards' run files in it count too).
    const ex::ExperimentOutcome m = ex::merge_experiments({dir}, merged);
    check(m.runs_finished >= outcome.experiments[0].runs_finished);
  } catch (const fbrl::Error&) {
    // A clear refusal.
  }
  fs::remove_all(scratch(), ec);
  return 0;
}
