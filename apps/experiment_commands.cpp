// `fbrl run | merge | plot | reproduce`: the command-line face of the experiment runner
// (apps/experiment/). Every row of the parameter table (experiment/params.cpp) is a flag of `run`
// and `reproduce`. Bad input is thrown as fbrl::InvalidArgument before any work starts, and
// main() turns it into one line on stderr and exit code 2. An interrupted run (SIGINT, SIGTERM)
// keeps every finished run and exits with 130.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "commands.hpp"
#include "experiment/params.hpp"
#include "experiment/plot.hpp"
#include "experiment/presets.hpp"
#include "experiment/prior_file.hpp"
#include "experiment/registry.hpp"
#include "experiment/reproduce.hpp"
#include "experiment/runner.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/domains/pomdpx.hpp"

namespace fbrl::apps {
namespace {

namespace ex = experiment;
namespace fs = std::filesystem;

std::string capitalised(std::string_view s) {
  std::string out(s);
  if (!out.empty() && out[0] >= 'a' && out[0] <= 'z') out[0] = static_cast<char>(out[0] - 32);
  return out;
}

std::string names(std::span<const ex::RegistryEntry> entries) {
  std::string out;
  for (const auto& e : entries) out += (out.empty() ? "" : ", ") + std::string(e.name);
  return out;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  for (char c : text) {
    if (c == ',') {
      if (!item.empty()) out.push_back(item);
      item.clear();
    } else {
      item += c;
    }
  }
  if (!item.empty()) out.push_back(item);
  return out;
}

// The flags of the parameter table on one sub-command; collect() returns those given.
struct ParamFlags {
  std::map<std::string, std::string> values;
  std::vector<std::pair<std::string, CLI::Option*>> options;

  // `domain_only`: the flags that shape a domain (export): its group, the discount and horizon.
  void add_to(CLI::App* sub, bool domain_only = false) {
    for (const auto& spec : ex::param_specs()) {
      if (domain_only && spec.group != "domain" && spec.name != "discount" &&
          spec.name != "horizon")
        continue;
      std::string help(spec.help);
      if (!spec.choices.empty()) {
        help += " {";
        for (std::size_t i = 0; i < spec.choices.size(); ++i)
          help += (i ? "|" : "") + std::string(spec.choices[i]);
        help += "}";
      }
      if (std::holds_alternative<bool ex::Params::*>(spec.member))
        help += " {true|false, or yes|no, on|off, 1|0; any case}";
      if (!spec.domains.empty()) {
        help += " [";
        for (std::size_t i = 0; i < spec.domains.size(); ++i)
          help += (i ? ", " : "") + std::string(spec.domains[i]);
        help += "]";
      }
      const std::string name(spec.name);
      // Defaults that depend on the domain are described in the help text instead.
      if (name != "horizon" && name != "exploration" && name != "search_depth" &&
          name != "tiger_features" && name != "runs" && name != "episodes")
        help += " (default " + ex::value_text(ex::Params{}, spec) + ")";
      auto* opt = sub->add_option(ex::flag_of(spec), values[name], help);
      opt->group(capitalised(spec.group) + " parameters");
      opt->type_name(std::visit(
          [](auto member) -> std::string {
            using T = std::remove_cvref_t<decltype(ex::Params{}.*member)>;
            if constexpr (std::is_same_v<T, bool>)
              return "BOOL";
            else if constexpr (std::is_same_v<T, double>)
              return "NUM";
            else if constexpr (std::is_same_v<T, std::string>)
              return "TEXT";
            else
              return "INT";
          },
          spec.member));
      options.emplace_back(name, opt);
    }
  }

  [[nodiscard]] ex::Overrides collect() const {
    ex::Overrides out;
    for (const auto& [name, opt] : options)
      if (opt->count() > 0) out[name] = values.at(name);
    // A file is pinned by its absolute path, so that a resume from another folder finds it.
    for (const char* file : {"prior_pomdp", "prior"})
      if (auto it = out.find(file); it != out.end() && !it->second.empty())
        it->second = fs::absolute(it->second).string();
    return out;
  }
};

// The options every running command shares.
struct ExecutionFlags {
  int threads = 0;
  std::string shard;
  std::int64_t run_limit = 0;
  bool quiet = false;
  double max_total_episodes = ex::kDefaultMaxTotalEpisodes;
  CLI::Option* max_total_option = nullptr;
  std::string max_memory;

  // A resume keeps the limit the experiment was started with, unless the flag is given again.
  void inherit_limit(const ex::StoredConfig& stored) {
    if (max_total_option->count() > 0) return;
    max_total_episodes = ex::inherited_episode_limit(max_total_episodes, stored);
  }

  void add_to(CLI::App* sub) {
    sub->add_option("--threads", threads, "worker threads (default 0: every core)")
        ->group("Execution");
    sub->add_option("--shard", shard,
                    "run only shard i of N (1-based: the runs with index % N == i - 1); default "
                    "from SLURM_ARRAY_TASK_ID/MIN/COUNT when set")
        ->group("Execution");
    sub->add_option("--run-limit", run_limit,
                    "start at most this many runs now, then stop (resume later); 0: no limit")
        ->group("Execution");
    sub->add_flag("--quiet", quiet, "no progress line on stderr")->group("Execution");
    max_total_option =
        sub->add_option("--max-total-episodes", max_total_episodes,
                        "refuse an experiment of more than this many episodes (runs x episodes; "
                        "default 1e7, about 2 GB of results)")
            ->group("Execution");
    sub->add_option("--max-memory", max_memory,
                    "refuse an experiment whose runs at once (one per thread) would need more "
                    "memory than this, estimated before anything is allocated (bytes, or 512M, "
                    "4G, ...; default half of the machine's physical memory)")
        ->group("Execution");
  }

  [[nodiscard]] std::optional<ex::Shard> shard_option() const {
    if (!shard.empty()) return ex::parse_shard(shard);
    return ex::shard_from_slurm();
  }

  [[nodiscard]] ex::ExecutionOptions options() const {
    if (threads < 0) throw InvalidArgument("--threads must be >= 0 (0: every core)");
    if (run_limit < 0) throw InvalidArgument("--run-limit must be >= 0 (0: no limit)");
    if (!(max_total_episodes >= 1)) throw InvalidArgument("--max-total-episodes must be >= 1");
    ex::ExecutionOptions o;
    o.max_total_episodes = max_total_episodes;
    if (!max_memory.empty()) o.max_memory = ex::parse_memory_size(max_memory);
    o.threads = threads;
    o.run_limit = run_limit;
    o.progress = !quiet;
    return o;
  }
};

// What an incomplete batch says before it exits.
void report_stop(const ex::BatchOutcome& outcome, const std::string& resume_hint) {
  if (outcome.interrupted) {
    std::fflush(stdout);
    std::fprintf(stderr, "fbrl: interrupted: every finished run is kept; continue with %s\n",
                 resume_hint.c_str());
    std::exit(130);
  }
  if (outcome.limited)
    std::fprintf(stderr, "fbrl: stopped at --run-limit; continue with %s\n", resume_hint.c_str());
}

// A --domain or --agent given to a resume must name what the folder holds (a model file: the
// same file, whatever path leads to it); `given` becomes the stored text.
void check_same(const fs::path& dir, const char* what, std::string& given,
                const std::string& stored) {
  if (given.empty() || given == stored) return;
  std::error_code e1;
  std::error_code e2;
  const auto is_file = [](const std::string& d) {
    return ex::is_model_file(d) || ex::is_pomdpx_file(d);
  };
  if (is_file(given) && is_file(stored) && fs::equivalent(given, stored, e1) && !e1 && !e2) {
    given = stored;
    return;
  }
  throw InvalidArgument("cannot resume '" + dir.string() + "': it holds a different experiment: " +
                        what + " '" + stored + "', not '" + given + "'");
}

struct RunCommand {
  std::string domain;
  std::string agent;
  std::string out;
  bool resume = false;
  bool dry_run = false;
  ParamFlags params;
  ExecutionFlags execution;

  void add_to(CLI::App& app) {
    auto* sub = app.add_subcommand(
        "run", "Run an agent on a domain: runs x episodes, in parallel, resumable");
    sub->add_flag("--dry-run", dry_run,
                  "check every flag and print the resolved experiment as JSON; run and write "
                  "nothing");
    sub->add_option("--domain", domain,
                    "domain: " + names(ex::domain_entries()) +
                        ", a PomdpX .pomdpx file, or a model file in Cassandra's format (any "
                        "other existing file; .pomdp in any case)");
    sub->add_option("--agent", agent, "agent: " + names(ex::agent_entries()));
    sub->add_option("--out", out, "output folder (config.json, episodes.jsonl, summary.csv, runs/)")
        ->required();
    sub->add_flag("--resume", resume,
                  "continue the experiment in --out, skipping its finished runs (flags not given "
                  "are taken from its config.json; --runs may add runs)");
    params.add_to(sub);
    execution.add_to(sub);
    sub->callback([this] { execute(); });
  }

  void execute() {
    ex::Overrides overrides = params.collect();
    std::optional<ex::Shard> shard = execution.shard_option();
    const fs::path dir(out);
    // A model file is pinned by its absolute path (config.json), so that a resume from another
    // folder finds it.
    if (ex::is_model_file(domain) || ex::is_pomdpx_file(domain))
      domain = fs::absolute(domain).string();
    if (resume && !fs::exists(dir / "config.json") && domain.empty())
      throw InvalidArgument("run --resume: no experiment in '" + out +
                            "' (no config.json); start one without --resume");
    if (resume && fs::exists(dir / "config.json")) {
      // Start from the stored experiment; the flags given must agree with it (checked later).
      const ex::StoredConfig stored = ex::read_config(dir);
      check_same(dir, "domain", domain, stored.params.domain);
      check_same(dir, "agent", agent, stored.params.agent);
      ex::inherit_stored_experiment(stored, domain, agent, overrides, shard);
      execution.inherit_limit(stored);
    }
    if (domain.empty()) throw InvalidArgument("run: missing --domain");
    if (agent.empty()) throw InvalidArgument("run: missing --agent");
    if (overrides.count("runs") == 0) throw InvalidArgument("run: missing --runs");
    if (overrides.count("episodes") == 0) throw InvalidArgument("run: missing --episodes");
    ex::ExperimentSpec spec;
    spec.params = ex::resolve_params(domain, agent, overrides, ex::Applicability::kStrict);
    spec.out = dir;
    spec.shard = shard.value_or(ex::Shard{});
    ex::ExecutionOptions options = execution.options();
    options.resume = resume;
    if (dry_run) {
      ex::check_experiments({spec}, options);
      std::printf("%s\n", ex::to_json(spec.params).dump(2).c_str());
      return;
    }
    const ex::BatchOutcome outcome = ex::run_experiments({spec}, options);
    std::printf("%s\n", outcome.experiments.front().closing_line.c_str());
    std::fflush(stdout);
    report_stop(outcome, "fbrl run --resume --out " + out);
  }
};

struct MergeCommand {
  std::vector<std::string> inputs;
  std::string out;

  void add_to(CLI::App& app) {
    auto* sub = app.add_subcommand("merge", "Join the shards of one experiment into one folder");
    sub->add_option("inputs", inputs, "the folders of shards 1/N .. N/N, each complete")
        ->required();
    sub->add_option("--out", out, "output folder (empty, or an earlier merge of the same shards)")
        ->required();
    sub->callback([this] { execute(); });
  }

  void execute() {
    std::vector<fs::path> dirs(inputs.begin(), inputs.end());
    const ex::ExperimentOutcome e = ex::merge_experiments(dirs, out);
    if (e.interrupted) {
      std::fprintf(stderr,
                   "fbrl: interrupted: the merge into '%s' is not finished (it has no "
                   "config.json); run the same merge again to finish it\n",
                   out.c_str());
      std::exit(130);
    }
    std::printf("%s\n", e.closing_line.c_str());
  }
};

struct PlotCommand {
  std::vector<std::string> inputs;
  std::string out;
  std::int64_t moving_average = 1;
  std::string title;
  bool diagnostics = false;

  void add_to(CLI::App& app) {
    auto* sub =
        app.add_subcommand("plot", "Learning curves (PNG via gnuplot) and a first/last-10% table");
    sub->add_option("inputs", inputs,
                    "experiment folders, or folders above them (searched for config.json)")
        ->required();
    sub->add_option("--out", out, "the PNG to write (table: same name .txt, script: .gp)")
        ->required();
    sub->add_option("--moving-average", moving_average,
                    "average each run over a trailing window of W episodes (default 1: none)");
    sub->add_option("--title", title, "figure title");
    sub->add_flag("--diagnostics", diagnostics,
                  "plot the posterior edge probabilities of the learned nodes against the episode "
                  "(from reinvigorations.jsonl) instead of the learning curves");
    sub->callback([this] { execute(); });
  }

  void execute() {
    ex::PlotOptions options;
    options.inputs.assign(inputs.begin(), inputs.end());
    options.out = out;
    options.moving_average = moving_average;
    options.title = title;
    if (diagnostics) {
      const ex::DiagnosticsOutcome outcome = ex::plot_diagnostics(options);
      std::printf("%s", outcome.table.c_str());
      std::fprintf(stderr, "fbrl: wrote %s and %s\n", outcome.png.string().c_str(),
                   outcome.table_file.string().c_str());
      return;
    }
    const ex::PlotOutcome outcome = ex::plot_learning_curves(options);
    std::printf("%s", outcome.table.c_str());
    std::fprintf(stderr, "fbrl: wrote %s and %s\n", outcome.png.string().c_str(),
                 outcome.table_file.string().c_str());
  }
};

struct ReproduceCommand {
  std::string figure = "1";
  std::string preset = "quick";
  std::string out;
  std::string domains;
  std::string agents;
  std::int64_t moving_average = 0;
  bool resume = true;
  bool slurm = false;
  bool dry_run = false;
  ex::SlurmOptions slurm_options;
  std::vector<CLI::Option*> slurm_flags;  ///< those that need --slurm
  ParamFlags params;
  ExecutionFlags execution;

  void add_to(CLI::App& app) {
    auto* sub = app.add_subcommand(
        "reproduce", "Run every experiment of a paper figure, then plot it (resumable, shardable)");
    std::string figures;
    for (const auto& p : ex::figure_presets())
      figures += (figures.empty() ? "" : ", ") + p.figure + "/" + p.preset;
    sub->add_option("--figure", figure,
                    "figure to reproduce (default 1; known figure/preset: " + figures + ")");
    sub->add_option("--preset", preset, "quick (minutes) or paper (full scale); default quick");
    sub->add_option("--out", out, "output folder (default results/figure<F>-<preset>)");
    sub->add_option("--domains", domains, "only these domains of the figure (comma-separated)");
    sub->add_option("--agents", agents, "only these agents (comma-separated)");
    sub->add_option("--moving-average", moving_average,
                    "moving average of the plotted curves in episodes (default: the preset's)");
    sub->add_flag("--resume", resume,
                  "continue in --out (reproduce always does: finished runs are kept and skipped)");
    sub->add_flag("--dry-run", dry_run,
                  "check every flag and print each selected experiment (folder, parameters as "
                  "JSON); run, write and submit nothing");
    params.add_to(sub);
    execution.add_to(sub);
    const char* g = "Slurm (with --slurm)";
    sub->add_flag("--slurm", slurm,
                  "submit to Slurm instead of running: a job array (task i runs --shard i/N) and "
                  "a job after it that merges the shards and draws the figure")
        ->group(g);
    slurm_flags = {
        sub->add_option("--array-size", slurm_options.array_size,
                        "N, the array tasks and shards (default: the most runs of an experiment)"),
        sub->add_option("--partition", slurm_options.partition, "sbatch --partition"),
        sub->add_option("--time", slurm_options.time, "sbatch --time of each job (e.g. 24:00:00)"),
        sub->add_option("--cpus-per-task", slurm_options.cpus_per_task,
                        "sbatch --cpus-per-task; each task runs that many threads (default 1)"),
        sub->add_option("--mem", slurm_options.mem, "sbatch --mem of each job (e.g. 4G)"),
        sub->add_option("--sbatch", slurm_options.sbatch, "the sbatch command (default sbatch)")};
    for (auto* flag : slurm_flags) flag->group(g);
    sub->callback([this] { execute(); });
  }

  // `fbrl reproduce` with the arguments that select the experiments (for hints and job scripts).
  std::string selection(const ex::ReproduceOptions& options) const {
    std::string words = "--figure " + figure + " --preset " + preset + " --out " +
                        ex::shell_word(options.out.string());
    if (!domains.empty()) words += " --domains " + ex::shell_word(domains);
    if (!agents.empty()) words += " --agents " + ex::shell_word(agents);
    for (const auto& [name, value] : options.overrides) {
      const ex::ParamSpec* spec = ex::find_param(name);
      words +=
          " " + (spec != nullptr ? ex::flag_of(*spec) : "--" + name) + " " + ex::shell_word(value);
    }
    if (moving_average > 0) words += " --moving-average " + std::to_string(moving_average);
    return words;
  }

  void submit(ex::ReproduceOptions options) {
    if (!execution.shard.empty())
      throw InvalidArgument("--slurm: the array chooses the shards; do not pass --shard");
    if (execution.threads != 0 || execution.run_limit != 0)
      throw InvalidArgument(
          "--slurm: use --cpus-per-task instead of --threads; --run-limit does not apply");
    options.shard.reset();
    options.out = fs::absolute(options.out).lexically_normal();
    slurm_options.reproduce_arguments = selection(options);
    const ex::SlurmSubmission s = ex::submit_to_slurm(options, slurm_options);
    std::printf("fbrl: wrote %s and %s\n", s.array_script.string().c_str(),
                s.merge_script.string().c_str());
    std::string watch = s.merge_job;
    if (!s.array_job.empty()) {
      std::printf("fbrl: submitted array job %s: %zu of %lld shards (tasks %s)\n",
                  s.array_job.c_str(), s.pending.size(), static_cast<long long>(s.shards),
                  s.array.c_str());
      std::printf(
          "fbrl: submitted merge job %s: after every task of %s succeeded, it merges the "
          "shards and draws %s\n",
          s.merge_job.c_str(), s.array_job.c_str(),
          (options.out / ("figure" + figure + ".png")).string().c_str());
      watch = s.array_job + "," + s.merge_job;
    } else {
      std::printf(
          "fbrl: every one of the %lld shards is complete; submitted merge job %s: it "
          "merges them and draws %s\n",
          static_cast<long long>(s.shards), s.merge_job.c_str(),
          (options.out / ("figure" + figure + ".png")).string().c_str());
    }
    std::printf("fbrl: watch with: squeue -j %s   (finished: sacct -j %s)\n", watch.c_str(),
                watch.c_str());
    std::printf(
        "fbrl: logs in %s; if a task fails, run the same fbrl reproduce --slurm again: it "
        "resubmits the incomplete shards and the merge\n",
        (s.array_script.parent_path() / "logs").string().c_str());
  }

  void execute() {
    ex::ReproduceOptions options;
    options.figure = figure;
    options.preset = preset;
    options.out =
        out.empty() ? fs::path("results") / ("figure" + figure + "-" + preset) : fs::path(out);
    options.overrides = params.collect();
    options.domains = split_list(domains);
    options.agents = split_list(agents);
    options.moving_average = moving_average;
    if (dry_run) {
      options.dry_run = true;
      options.shard = execution.shard_option();
      options.execution = execution.options();
      (void)ex::reproduce(options);
      return;
    }
    if (slurm) return submit(std::move(options));
    for (const auto* flag : slurm_flags)
      if (flag->count() > 0) throw InvalidArgument(flag->get_name() + " needs --slurm");
    options.shard = execution.shard_option();
    options.execution = execution.options();
    const ex::ReproduceOutcome outcome = ex::reproduce(options);
    for (const auto& e : outcome.batch.experiments) std::printf("%s\n", e.closing_line.c_str());
    std::fflush(stdout);
    // The command that continues this one: the same figure, selection and overrides.
    std::string hint = "fbrl reproduce " + selection(options);
    if (options.shard) hint += " --shard " + options.shard->text();
    report_stop(outcome.batch, hint);
    if (outcome.plot) {
      std::printf("\n%s", outcome.plot->table.c_str());
      std::fprintf(stderr, "fbrl: wrote %s and %s\n", outcome.plot->png.string().c_str(),
                   outcome.plot->table_file.string().c_str());
    } else if (options.shard) {
      std::fprintf(stderr,
                   "fbrl: shard %s done; when every shard is done, run the same command without "
                   "--shard to gather them and draw the figure\n",
                   options.shard->text().c_str());
    }
  }
};

}  // namespace

// `fbrl export --domain D --format pomdpx`: a built-in factored domain's true model as a file.
struct ExportCommand {
  std::string domain;
  std::string format = "pomdpx";
  std::string out;
  std::string prior_out;
  ParamFlags params;

  void add_to(CLI::App& app) {
    auto* sub = app.add_subcommand(
        "export", "Write the true model of a factored domain as a PomdpX file (docs/domains.md)");
    sub->add_option(
           "--domain", domain,
           "domain: tiger, factored-tiger, collision-avoidance, gridworld, sysadmin, rocksample")
        ->required();
    sub->add_option("--format", format, "file format {pomdpx} (default pomdpx)");
    sub->add_option("--out", out, "output file (default: standard output)");
    sub->add_option("--prior-out", prior_out,
                    "also write the domain's prior (its learned nodes) as a prior file (JSON)");
    params.add_to(sub, /*domain_only=*/true);
    sub->callback([this] { execute(); });
  }

  void execute() {
    if (format != "pomdpx") throw InvalidArgument("export: unknown --format '" + format + "'");
    if (!out.empty() && !prior_out.empty() &&
        fs::weakly_canonical(out) == fs::weakly_canonical(prior_out))
      throw InvalidArgument("export: --out and --prior-out name the same file '" + out + "'");
    const ex::Params p =
        ex::resolve_params(domain, "pomcp", params.collect(), ex::Applicability::kStrict);
    const domains::FactoredDomain d = ex::make_factored_domain(p);
    // Every target is opened (a temporary file beside it) before anything is written, and each
    // one is complete before either is renamed: both files or neither.
    std::optional<AtomicFile> model_file;
    std::optional<AtomicFile> prior_file;
    auto open = [](const std::string& path, std::optional<AtomicFile>& file) {
      try {
        file.emplace(path);
      } catch (const Error& e) {
        throw InvalidArgument(std::string("export: ") + e.what());
      }
    };
    if (!out.empty()) open(out, model_file);
    if (!prior_out.empty()) open(prior_out, prior_file);
    const std::string model_text = domains::pomdpx_string(d);
    if (model_file) {
      model_file->write(model_text);
      model_file->close();
    }
    if (prior_file) {
      prior_file->write(ex::prior_file_json(d).dump(2) + "\n");
      prior_file->close();
    }
    if (model_file) model_file->commit();
    if (prior_file) prior_file->commit();
    if (out.empty()) {
      std::cout << model_text;
      std::cout.flush();
      if (!std::cout) throw Error("export: error writing the model to standard output");
    }
  }
};

// `fbrl nodes --domain D`: per node of a factored domain, the name a prior file uses, the PomdpX
// name (the file's own for a .pomdpx domain, what `fbrl export` writes otherwise), its kind, its
// values and its parents under each action.
struct NodesCommand {
  std::string domain;
  ParamFlags params;

  void add_to(CLI::App& app) {
    auto* sub = app.add_subcommand(
        "nodes",
        "List a factored domain's nodes: prior-file name, PomdpX name, kind, values, parents");
    sub->add_option("--domain", domain,
                    "domain: tiger, factored-tiger, collision-avoidance, gridworld, sysadmin, "
                    "rocksample, or a .pomdpx file")
        ->required();
    params.add_to(sub, /*domain_only=*/true);
    sub->callback([this] { execute(); });
  }

  void execute() const {
    const ex::Params p =
        ex::resolve_params(domain, "pomcp", params.collect(), ex::Applicability::kStrict);
    const domains::FactoredDomain d = ex::make_factored_domain(p);
    const int n = d.num_state_features();
    std::vector<std::string> pomdpx;
    if (ex::is_pomdpx_file(p.domain)) {
      std::ifstream in(p.domain, std::ios::binary);
      const std::string text((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
      if (in.bad()) throw InvalidArgument("nodes: cannot read '" + p.domain + "'");
      pomdpx = domains::pomdpx_node_names(text, p.domain);
    } else {
      // The names `fbrl export` writes: x_0 and x_1 for a state feature x, an observation's own.
      for (const char* slice : {"_0", "_1"})
        for (int i = 0; i < n; ++i) pomdpx.push_back(d.state_space.variable(i).name + slice);
      for (int k = 0; k < d.num_observation_features(); ++k)
        pomdpx.push_back(d.observation_space.variable(k).name);
    }
    if (static_cast<int>(pomdpx.size()) != d.num_nodes())
      throw Error("nodes: the PomdpX names do not match the domain's nodes");
    std::ostringstream out;
    for (int node = 0; node < d.num_nodes(); ++node) {
      const bool state = node < 2 * n;
      const bn::Variable& v =
          state ? d.state_space.variable(node % n) : d.observation_space.variable(node - 2 * n);
      out << ex::prior_node_name(d, node)
          << "\n  pomdpx: " << pomdpx[static_cast<std::size_t>(node)] << "\n  kind: "
          << (node < n ? "state now"
              : state  ? "state next"
                       : "observation")
          << "\n  values:";
      for (int x = 0; x < v.cardinality; ++x) out << ' ' << v.state_name(x);
      out << '\n';
      if (node < n) continue;  // a value now has no parents in the step's network
      // Parents under each action, actions with the same parents on one line.
      std::vector<bool> done(static_cast<std::size_t>(d.num_actions), false);
      for (int a = 0; a < d.num_actions; ++a) {
        if (done[static_cast<std::size_t>(a)]) continue;
        const auto parents = d.true_structure[static_cast<std::size_t>(a)].parents(node - n);
        out << "  parents under ";
        for (int b = a; b < d.num_actions; ++b) {
          const auto other = d.true_structure[static_cast<std::size_t>(b)].parents(node - n);
          if (!std::equal(parents.begin(), parents.end(), other.begin(), other.end())) continue;
          out << (b == a ? "" : ", ") << d.action_names[static_cast<std::size_t>(b)];
          done[static_cast<std::size_t>(b)] = true;
        }
        out << ':';
        if (parents.empty()) out << " (none)";
        for (int q : parents) out << ' ' << ex::prior_node_name(d, q);
        out << '\n';
      }
    }
    std::cout << out.str();
    std::cout.flush();
    if (!std::cout) throw Error("nodes: error writing to standard output");
  }
};

void add_experiment_commands(CLI::App& app) {
  // The commands live as long as the application (main() parses once, then exits).
  static RunCommand run;
  static MergeCommand merge;
  static PlotCommand plot;
  static ReproduceCommand reproduce;
  static ExportCommand export_command;
  static NodesCommand nodes;
  run.add_to(app);
  merge.add_to(app);
  plot.add_to(app);
  reproduce.add_to(app);
  export_command.add_to(app);
  nodes.add_to(app);
}

}  // namespace fbrl::apps
