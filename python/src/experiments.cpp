// fbrl.experiments: the runner of `fbrl run` (same parameters, threads, output folder and
// progress line on stderr), and the seeds it gives each run.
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

}  // namespace

void register_experiments(py::module_& m) {
  m.def("run", &run, py::arg("domain"), py::arg("agent"), py::arg("runs"), py::arg("episodes"),
        py::arg("out"), py::arg("threads") = 0, py::arg("resume") = false,
        py::arg("progress") = true, py::arg("params"),
        "Internal: use fbrl.experiments.run(domain, agent, runs, episodes, out, **params).");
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
