// fbrl.experiments: the runner of `fbrl run` (same parameters, threads, output folder and
// progress line on stderr), and the seeds it gives each run.
#include <type_traits>
#include <variant>

#include "experiment/registry.hpp"
#include "experiment/results.hpp"
#include "experiment/runner.hpp"
#include "objects.hpp"

namespace fbrl::python {
namespace {

py::dict run(std::string domain, std::string agent, const py::object& runs,
             const py::object& episodes, const py::object& out_arg, std::int64_t threads,
             bool resume, bool progress, const py::object& shard_arg, std::int64_t run_limit,
             bool quiet, double max_total_episodes, const py::dict& kwargs) {
  // As `fbrl run` (apps/experiment_commands.cpp): the same checks, resume from config.json, the
  // same pinning of model files by their absolute path.
  if (threads < 0) throw InvalidArgument("threads must be >= 0 (0: every core)");
  if (run_limit < 0) throw InvalidArgument("run_limit must be >= 0 (0: no limit)");
  if (!(max_total_episodes >= 1)) throw InvalidArgument("max_total_episodes must be >= 1");
  const std::string out = path_arg(out_arg, "out");
  experiment::Overrides overrides = to_overrides(kwargs);
  if (!runs.is_none()) overrides["runs"] = std::to_string(integer_arg(runs, "runs"));
  if (!episodes.is_none())
    overrides["episodes"] = std::to_string(integer_arg(episodes, "episodes"));
  for (const char* file : {"prior", "prior_pomdp"})
    if (auto it = overrides.find(file); it != overrides.end() && !it->second.empty())
      require_file(it->second);
  if (auto it = overrides.find("prior_pomdp"); it != overrides.end() && !it->second.empty())
    it->second = std::filesystem::absolute(it->second).string();
  if (experiment::is_model_file(domain) || experiment::is_pomdpx_file(domain)) {
    require_file(domain);
    if (experiment::is_model_file(domain)) domain = std::filesystem::absolute(domain).string();
  }
  std::optional<experiment::Shard> shard;
  if (!shard_arg.is_none()) {
    if (py::isinstance<py::tuple>(shard_arg) && py::len(shard_arg) == 2) {
      const auto t = shard_arg.cast<py::tuple>();
      shard = experiment::parse_shard(std::to_string(integer_arg(t[0], "shard")) + "/" +
                                      std::to_string(integer_arg(t[1], "shard")));
    } else if (py::isinstance<py::str>(shard_arg)) {
      shard = experiment::parse_shard(shard_arg.cast<std::string>());
    } else {
      throw InvalidArgument("shard: expected 'i/N' or a tuple (i, N)");
    }
  } else {
    shard = experiment::shard_from_slurm();
  }
  const std::filesystem::path dir(out);
  double limit = max_total_episodes;
  if (resume && std::filesystem::exists(dir / "config.json")) {
    const experiment::StoredConfig stored = experiment::read_config(dir);
    experiment::inherit_stored_experiment(stored, domain, agent, overrides, shard);
    if (max_total_episodes == experiment::kDefaultMaxTotalEpisodes)
      limit = experiment::inherited_episode_limit(limit, stored);
  } else if (resume && domain.empty()) {
    throw InvalidArgument("resume: no experiment in '" + out +
                          "' (no config.json); start one without resume=True");
  }
  if (domain.empty()) throw InvalidArgument("missing domain");
  if (agent.empty()) throw InvalidArgument("missing agent");
  if (overrides.count("runs") == 0) throw InvalidArgument("missing runs");
  if (overrides.count("episodes") == 0) throw InvalidArgument("missing episodes");
  experiment::ExperimentSpec spec;
  spec.params = experiment::resolve_params(domain, agent, overrides);
  spec.out = dir;
  spec.shard = shard.value_or(experiment::Shard{});
  experiment::ExecutionOptions options;
  options.threads = static_cast<int>(std::min<std::int64_t>(threads, 1 << 16));
  options.resume = resume;
  options.progress = progress && !quiet;
  options.run_limit = run_limit;
  options.max_total_episodes = limit;
  options.command = "python";
  std::vector<experiment::ExperimentSpec> specs;
  specs.push_back(std::move(spec));
  experiment::BatchOutcome outcome;
  {
    py::gil_scoped_release release;
    outcome = experiment::run_experiments(std::move(specs), options);
  }
  const auto& e = outcome.experiments.at(0);
  py::dict result;
  result["out"] = e.out.string();
  result["runs_finished"] = e.runs_finished;
  result["runs_resumed"] = e.runs_resumed;
  result["complete"] = e.complete();
  result["interrupted"] = outcome.interrupted;
  result["limited"] = outcome.limited;
  result["shard"] = py::make_tuple(e.shard.index, e.shard.count);
  result["mean_return"] = e.overall.mean;
  result["ci95"] = py::make_tuple(e.overall.low, e.overall.high);
  result["closing_line"] = e.closing_line;
  result["seconds"] = outcome.seconds;
  return result;
}

/// A folder read by the runner's own readers (read_config, load_runs): the config, the finished
/// runs as runs x episodes arrays, and the run files that were left out (with the reason).
py::dict load(const py::object& folder_arg) {
  const std::string folder = path_arg(folder_arg, "folder");
  require_file((std::filesystem::path(folder) / "config.json").string());
  const experiment::StoredConfig config = experiment::read_config(folder);
  const experiment::LoadedRuns loaded = experiment::load_runs(folder, config.params);
  const auto runs = static_cast<py::ssize_t>(loaded.runs.size());
  const auto episodes = static_cast<py::ssize_t>(config.params.episodes);
  py::array_t<std::int64_t> index(runs);
  py::array_t<double> ret({runs, episodes}), seconds({runs, episodes});
  py::array_t<std::int64_t> steps({runs, episodes}), reinv({runs, episodes}),
      failures({runs, episodes});
  py::ssize_t r = 0;
  for (const auto& [run, result] : loaded.runs) {
    index.mutable_at(r) = run;
    for (py::ssize_t e = 0; e < episodes; ++e) {
      const auto& ep = result.episodes.at(static_cast<std::size_t>(e));
      ret.mutable_at(r, e) = ep.ret;
      seconds.mutable_at(r, e) = ep.seconds_per_step;
      steps.mutable_at(r, e) = ep.steps;
      reinv.mutable_at(r, e) = ep.reinvigorations;
      failures.mutable_at(r, e) = ep.belief_failures;
    }
    ++r;
  }
  py::dict out;
  out["config"] = py::module_::import("json").attr("loads")(config.json.dump());
  out["runs"] = index;
  out["returns"] = ret;
  out["steps"] = steps;
  out["seconds_per_step"] = seconds;
  out["reinvigorations"] = reinv;
  out["belief_failures"] = failures;
  out["problems"] = loaded.problems;
  return out;
}

}  // namespace

/// The parameter table of `fbrl run` (experiment::param_specs), one dict per row.
py::list param_table() {
  const experiment::Params defaults;
  py::list out;
  for (const auto& spec : experiment::param_specs()) {
    py::dict row;
    row["name"] = std::string(spec.name);
    row["group"] = std::string(spec.group);
    row["help"] = std::string(spec.help);
    row["flag"] = experiment::flag_of(spec);
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(defaults.*member)>;
          row["default"] = defaults.*member;
          row["type"] = std::is_same_v<T, bool>          ? "bool"
                        : std::is_same_v<T, double>      ? "float"
                        : std::is_same_v<T, std::string> ? "str"
                                                         : "int";
        },
        spec.member);
    row["min"] = spec.min;
    row["max"] = spec.max;
    row["min_open"] = spec.min_open;
    row["max_open"] = spec.max_open;
    std::vector<std::string> choices(spec.choices.begin(), spec.choices.end());
    std::vector<std::string> domains(spec.domains.begin(), spec.domains.end());
    row["choices"] = choices;
    row["domains"] = domains;
    out.append(row);
  }
  return out;
}

void register_experiments(py::module_& m) {
  m.def("param_table", &param_table,
        "The parameter table of `fbrl run` (name, group, help, flag, default, type, min, max, "
        "min_open, max_open, choices, domains per row): what the keyword arguments of "
        "domains.make, agents.make and experiments.run accept.");
  m.def("run", &run, py::arg("domain"), py::arg("agent"), py::arg("runs"), py::arg("episodes"),
        py::arg("out"), py::arg("threads") = 0, py::arg("resume") = false,
        py::arg("progress") = true, py::arg("shard") = py::none(), py::arg("run_limit") = 0,
        py::arg("quiet") = false,
        py::arg("max_total_episodes") = experiment::kDefaultMaxTotalEpisodes, py::arg("params"),
        "Internal: use fbrl.experiments.run(domain, agent, runs, episodes, out, **params).");
  m.def("load", &load, py::arg("folder"), "Internal: use fbrl.experiments.load(folder).");
  m.def(
      "run_seeds",
      [](std::uint64_t seed, std::int64_t run) {
        if (run < 0) throw InvalidArgument("run must be >= 0");
        const auto s = experiment::run_seeds(seed, run);
        return py::make_tuple(s.environment, s.agent);
      },
      py::arg("seed"), py::arg("run"),
      R"((environment_seed, agent_seed) of run `run` of an experiment with root seed `seed`.

`fbrl run` seeds two engines per run, once, and uses them for every episode of the run. So
  env.reset(seed=environment_seed) before the first episode (reset() without a seed after),
  fbrl.agents.make(..., seed=agent_seed)
reproduce run `run` exactly.)");
}

}  // namespace fbrl::python
