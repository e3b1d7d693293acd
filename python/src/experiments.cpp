// fbrl.experiments: the runner of `fbrl run` (same parameters, threads, output folder and
// progress line on stderr), and the seeds it gives each run.
#include "experiment/results.hpp"
#include "experiment/runner.hpp"
#include "objects.hpp"

namespace fbrl::python {
namespace {

py::dict run(const std::string& domain, const std::string& agent, std::int64_t runs,
             std::int64_t episodes, const std::string& out, int threads, bool resume, bool progress,
             const py::dict& kwargs) {
  experiment::Overrides overrides = to_overrides(kwargs);
  overrides["runs"] = std::to_string(runs);
  overrides["episodes"] = std::to_string(episodes);
  experiment::ExperimentSpec spec;
  spec.params = experiment::resolve_params(domain, agent, overrides);
  spec.out = out;
  experiment::ExecutionOptions options;
  options.threads = threads;
  options.resume = resume;
  options.progress = progress;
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
  result["mean_return"] = e.overall.mean;
  result["ci95"] = py::make_tuple(e.overall.low, e.overall.high);
  result["closing_line"] = e.closing_line;
  result["seconds"] = outcome.seconds;
  return result;
}

/// A folder read by the runner's own readers (read_config, load_runs): the config, the finished
/// runs as runs x episodes arrays, and the run files that were left out (with the reason).
py::dict load(const std::string& folder) {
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

void register_experiments(py::module_& m) {
  m.def("run", &run, py::arg("domain"), py::arg("agent"), py::arg("runs"), py::arg("episodes"),
        py::arg("out"), py::arg("threads") = 0, py::arg("resume") = false,
        py::arg("progress") = true, py::arg("params"),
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
