#include "reproduce.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>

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

namespace {

// The experiments of the figure that the selection keeps, with their folders (for the shard, if
// any); nothing gathered yet.
std::vector<ExperimentSpec> selected_specs(const ReproduceOptions& options,
                                           const FigurePreset& preset) {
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
      specs.push_back(std::move(spec));
    }
  }
  if (specs.empty()) throw InvalidArgument("--domains/--agents select no experiment");
  return specs;
}

std::int64_t plotted_moving_average(const ReproduceOptions& options, const FigurePreset& preset) {
  if (options.moving_average < 0) throw InvalidArgument("--moving-average must be >= 1");
  return options.moving_average > 0 ? options.moving_average : preset.moving_average;
}

}  // namespace

ReproduceOutcome reproduce(const ReproduceOptions& options) {
  const FigurePreset& preset = find_figure_preset(options.figure, options.preset);
  std::vector<ExperimentSpec> specs = selected_specs(options, preset);
  ExecutionOptions execution = options.execution;
  execution.resume = true;
  execution.command = "reproduce --figure " + options.figure + " --preset " + options.preset;
  if (options.dry_run) {
    check_experiments(specs, execution);
    for (const auto& spec : specs)
      std::printf("%s %s\n", spec.out.string().c_str(), to_json(spec.params).dump().c_str());
    return {};
  }
  if (!options.shard) {
    for (auto& spec : specs) {
      // Gather the runs of earlier sharded invocations.
      std::error_code ec;
      if (fs::is_directory(spec.out, ec))
        for (const auto& entry : fs::directory_iterator(spec.out, ec))
          if (entry.is_directory() && entry.path().filename().string().rfind("shard-", 0) == 0)
            spec.import_from.push_back(entry.path());
      std::sort(spec.import_from.begin(), spec.import_from.end());
    }
  }
  PlotOptions plot;
  if (!options.shard) {
    plot.gnuplot = find_gnuplot(options.gnuplot).string();  // fail before the runs, not after
    plot.out = options.out / ("figure" + options.figure + ".png");
    plot.moving_average = plotted_moving_average(options, preset);
    plot.title = "";
    for (const auto& spec : specs) plot.inputs.push_back(spec.out);
  }
  ReproduceOutcome outcome;
  outcome.batch = run_experiments(std::move(specs), execution);
  if (!options.shard && !outcome.batch.interrupted && !outcome.batch.limited)
    outcome.plot = plot_learning_curves(plot);
  return outcome;
}

std::string shell_word(const std::string& word) {
  const bool safe = !word.empty() && std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 ||
           (c != '\0' && std::strchr("-_./,:=+@", c) != nullptr);
  });
  if (safe) return word;
  std::string quoted = "'";
  for (char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

namespace {

// Runs `command` with the shell and returns what it printed on stdout (its stderr goes to ours);
// throws fbrl::Error when it cannot start or exits non-zero.
std::string run_capturing(const std::string& command) {
  std::fflush(stdout);
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) throw Error("cannot run " + command);
  std::string printed;
  char buf[512];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) printed.append(buf, n);
  const int status = ::pclose(pipe);
  if (status != 0)
    throw Error(command + " failed (" +
                (WIFEXITED(status) ? "exit code " + std::to_string(WEXITSTATUS(status))
                                   : std::string("no exit code")) +
                ")");
  return printed;
}

// Is `program` (a path, or a name looked up on PATH like a shell does) an executable file?
bool program_found(const std::string& program) {
  if (program.find('/') != std::string::npos) return ::access(program.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string dir = end > start ? dirs.substr(start, end - start) : ".";
    const fs::path candidate = fs::path(dir) / program;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0) return true;
    start = end + 1;
  }
  return false;
}

// The job id that `sbatch --parsable` printed: "<id>" or "<id>;<cluster>".
std::string job_id(const std::string& printed, const std::string& command) {
  std::string id;
  for (char c : printed) {
    if (c < '0' || c > '9') break;
    id += c;
  }
  if (id.empty()) throw Error(command + " printed no job id but '" + printed + "'");
  return id;
}

// "1-3,5" for {1, 2, 3, 5}.
std::string index_ranges(const std::vector<std::int64_t>& sorted) {
  std::string out;
  for (std::size_t k = 0; k < sorted.size();) {
    std::size_t end = k;
    while (end + 1 < sorted.size() && sorted[end + 1] == sorted[end] + 1) ++end;
    out += (out.empty() ? "" : ",") + std::to_string(sorted[k]);
    if (end > k) out += "-" + std::to_string(sorted[end]);
    k = end + 1;
  }
  return out;
}

// A shard is complete on disk when its folder of every experiment holds config.json and a file
// for each of its runs (run files are written atomically, so one that exists is whole).
bool shard_complete(const std::vector<ExperimentSpec>& specs, const fs::path& out,
                    const Shard& shard) {
  std::error_code ec;
  for (const auto& spec : specs) {
    const fs::path dir = experiment_folder(out, spec.params.domain, spec.params.agent, shard);
    if (!fs::exists(dir / "config.json", ec)) return false;
    for (std::int64_t r = 0; r < spec.params.runs; ++r)
      if (shard.contains(r) && !fs::exists(run_file(dir, r), ec)) return false;
  }
  return true;
}

std::string sbatch_header(const SlurmOptions& slurm, const std::string& name, const fs::path& log,
                          int cpus) {
  std::string h = "#!/bin/bash\n";
  h += "#SBATCH --job-name=" + name + "\n";
  h += "#SBATCH --output=" + log.string() + "\n";
  h += "#SBATCH --cpus-per-task=" + std::to_string(cpus) + "\n";
  if (!slurm.partition.empty()) h += "#SBATCH --partition=" + slurm.partition + "\n";
  if (!slurm.time.empty()) h += "#SBATCH --time=" + slurm.time + "\n";
  if (!slurm.mem.empty()) h += "#SBATCH --mem=" + slurm.mem + "\n";
  return h;
}

}  // namespace

SlurmSubmission submit_to_slurm(const ReproduceOptions& options, const SlurmOptions& slurm) {
  if (options.shard)
    throw InvalidArgument(
        "--slurm: the array chooses the shards; do not pass --shard (nor set "
        "SLURM_ARRAY_TASK_ID)");
  if (slurm.cpus_per_task < 1) throw InvalidArgument("--cpus-per-task must be >= 1");
  if (slurm.array_size < 0)
    throw InvalidArgument("--array-size must be >= 1 (0: the most runs of an experiment)");
  for (const std::string* value : {&slurm.partition, &slurm.time, &slurm.mem})
    if (value->find_first_of(" \t\n'\"\\$`") != std::string::npos)
      throw InvalidArgument("--partition/--time/--mem: '" + *value + "' is not one word");
  const FigurePreset& preset = find_figure_preset(options.figure, options.preset);
  const std::vector<ExperimentSpec> specs = selected_specs(options, preset);
  const std::int64_t moving_average = plotted_moving_average(options, preset);
  std::int64_t most_runs = 1;
  for (const auto& spec : specs) most_runs = std::max(most_runs, spec.params.runs);
  SlurmSubmission sub;
  sub.shards = slurm.array_size > 0 ? slurm.array_size : most_runs;
  const std::int64_t n = sub.shards;
  const fs::path out = fs::absolute(options.out).lexically_normal();
  const fs::path fbrl = slurm.fbrl.empty() ? fs::read_symlink("/proc/self/exe")
                                           : fs::absolute(slurm.fbrl).lexically_normal();
  if (!program_found(slurm.sbatch))
    throw InvalidArgument("--slurm: cannot run '" + slurm.sbatch +
                          "' (not found or not executable; is Slurm installed here? --sbatch "
                          "names the program to submit with)");
  const fs::path dir = out / "slurm";
  check_writable_folder(dir / "logs");
  const std::string name = "fbrl-figure" + options.figure + "-" + options.preset;
  const std::string exe = shell_word(fbrl.string());

  sub.array_script = dir / "array.sh";
  std::string array =
      sbatch_header(slurm, name, dir / "logs" / "array-%A_%a.out", slurm.cpus_per_task);
  array += "# Written by `fbrl reproduce --slurm`. Array task i runs shard i/" + std::to_string(n) +
           " of every experiment into\n# <out>/<domain>/<agent>/shard-i-of-" + std::to_string(n) +
           "/. Submit (or resubmit failed or cancelled tasks) with\n#   sbatch --array=1-" +
           std::to_string(n) + " " + shell_word(sub.array_script.string()) +
           "\n# N is written here rather than read from SLURM_ARRAY_TASK_COUNT, so that a "
           "resubmitted\n# subset of the tasks (--array=2,4) keeps the same shards.\n";
  array += "set -euo pipefail\n";
  array += "exec " + exe + " reproduce " + slurm.reproduce_arguments +
           " --threads \"${SLURM_CPUS_PER_TASK:-1}\" --shard \"${SLURM_ARRAY_TASK_ID}/" +
           std::to_string(n) + "\"\n";

  sub.merge_script = dir / "merge.sh";
  std::string merge = sbatch_header(slurm, name + "-merge", dir / "logs" / "merge-%j.out", 1);
  merge += "# Written by `fbrl reproduce --slurm`: joins the " + std::to_string(n) +
           " shards of every experiment (fbrl merge refuses a\n# missing or incomplete shard), "
           "then draws the figure. Run it after every array task succeeded.\n";
  merge += "set -euo pipefail\n";
  std::string plot_inputs;
  for (const auto& spec : specs) {
    const fs::path whole = experiment_folder(out, spec.params.domain, spec.params.agent, {});
    merge += exe + " merge";
    for (std::int64_t i = 1; i <= n; ++i) {
      merge += ' ';
      const fs::path shard =
          experiment_folder(out, spec.params.domain, spec.params.agent, Shard{i, n});
      merge += shell_word(shard.string());
    }
    merge += " --out " + shell_word(whole.string()) + "\n";
    plot_inputs += ' ';
    plot_inputs += shell_word(whole.string());
  }
  merge += exe + " plot" + plot_inputs + " --out " +
           shell_word((out / ("figure" + options.figure + ".png")).string()) +
           " --moving-average " + std::to_string(moving_average) + "\n";
  write_file_atomically(sub.array_script, array);
  write_file_atomically(sub.merge_script, merge);

  for (std::int64_t i = 1; i <= n; ++i)
    if (!shard_complete(specs, out, Shard{i, n})) sub.pending.push_back(i);
  const std::string sbatch = shell_word(slurm.sbatch) + " --parsable";
  std::string dependency;
  if (!sub.pending.empty()) {
    sub.array = index_ranges(sub.pending);
    const std::string command =
        sbatch + " --array=" + sub.array + " " + shell_word(sub.array_script.string());
    sub.array_job = job_id(run_capturing(command), command);
    // The merge job goes away by itself when a task fails or is cancelled.
    dependency = " --dependency=afterok:" + sub.array_job + " --kill-on-invalid-dep=yes";
  }
  const std::string command = sbatch + dependency + " " + shell_word(sub.merge_script.string());
  sub.merge_job = job_id(run_capturing(command), command);
  return sub;
}

}  // namespace fbrl::apps::experiment
