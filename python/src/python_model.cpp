// fbrl.agents.PythonModelAgent: POMCP and an importance-sampling particle belief over a
// generative model written in Python, step(state, action, rng) -> (next_state, observation,
// reward, done), for prototyping. The planner and the filter are fbrl's (planning::Pomcp,
// inference::ParticleFilter); every simulated step calls back into Python, so it runs at
// Python's speed and holds the GIL throughout.
#include "fbrl/inference/particle_filter.hpp"
#include "fbrl/planning/pomcp.hpp"
#include "objects.hpp"

namespace fbrl::python {
namespace {

/// The planner's model: states are Python objects, observations integers.
struct PyModel {
  using State = py::object;
  using Action = int;
  using Observation = std::int64_t;

  py::object step_fn;
  int actions = 0;
  double gamma = 0.95;

  planning::StepResult<std::int64_t> step(State& s, const int& a, bn::Rng& rng) const {
    const py::object out = step_fn(s, a, py::cast(&rng, py::return_value_policy::reference));
    if (!py::isinstance<py::tuple>(out) || py::len(out) != 4)
      throw InvalidArgument("step: must return (next_state, observation, reward, done), got " +
                            py::str(out.get_type().attr("__name__")).cast<std::string>());
    const auto t = out.cast<py::tuple>();
    planning::StepResult<std::int64_t> r;
    r.observation = integer_arg(t[1], "step: the observation");
    r.reward = t[2].cast<double>();
    r.terminal = t[3].cast<bool>();
    s = t[0];
    return r;
  }
  [[nodiscard]] int num_actions() const { return actions; }
  [[nodiscard]] double discount() const { return gamma; }
};

/// The belief's propagator: a particle steps through the model; its weight is
/// likelihood(next_state, action, observation), or (without a likelihood) 1 when the simulated
/// observation is the real one and 0 otherwise.
struct PyPropagator {
  const PyModel* model = nullptr;
  py::object likelihood;
  double operator()(py::object& x, const int& a, const std::int64_t& o, bn::Rng& rng) const {
    const auto r = model->step(x, a, rng);
    if (likelihood.is_none()) return r.observation == o ? 1.0 : 0.0;
    return likelihood(x, a, o).cast<double>();
  }
};

using Filter = inference::ParticleFilter<py::object, PyPropagator>;

struct PythonModelAgent {
  PyModel model;
  py::object start_fn;
  std::unique_ptr<planning::Pomcp<PyModel>> planner;
  std::unique_ptr<Filter> belief;
  std::size_t particles = 0;
  int max_depth = 30;
  int steps = 0;
  bn::Rng rng{0};
  planning::SearchResult last;
  std::int64_t belief_failures = 0;

  void refill() {
    belief->initialize(
        particles,
        [this](py::object& x, bn::Rng& r) {
          x = start_fn(py::cast(&r, py::return_value_policy::reference));
        },
        rng);
  }
};

std::shared_ptr<PythonModelAgent> make(const py::object& step, const py::object& start,
                                       std::int64_t num_actions, double discount,
                                       const py::object& likelihood, std::int64_t particles,
                                       std::int64_t simulations, double exploration,
                                       std::int64_t max_depth, std::uint64_t seed) {
  if (!PyCallable_Check(step.ptr())) throw InvalidArgument("step: expected a function");
  if (!PyCallable_Check(start.ptr())) throw InvalidArgument("start: expected a function");
  if (!likelihood.is_none() && !PyCallable_Check(likelihood.ptr()))
    throw InvalidArgument("likelihood: expected a function or None");
  if (num_actions < 1 || num_actions > (1 << 20))
    throw InvalidArgument("num_actions must be in [1, 2^20], got " + std::to_string(num_actions));
  if (!(discount > 0.0 && discount <= 1.0))
    throw InvalidArgument("discount must be in (0, 1], got " + std::to_string(discount));
  if (particles < 1 || particles > (1 << 24))
    throw InvalidArgument("particles must be in [1, 2^24], got " + std::to_string(particles));
  if (simulations < 1) throw InvalidArgument("simulations must be >= 1");
  if (max_depth < 1 || max_depth > (1 << 20))
    throw InvalidArgument("max_depth must be in [1, 2^20], got " + std::to_string(max_depth));
  auto a = std::make_shared<PythonModelAgent>();
  a->model = PyModel{step, static_cast<int>(num_actions), discount};
  a->start_fn = start;
  a->particles = static_cast<std::size_t>(particles);
  a->max_depth = static_cast<int>(max_depth);
  a->rng = bn::Rng(seed);
  planning::PomcpOptions options;
  options.simulations = simulations;
  options.exploration = exploration;
  options.max_depth = a->max_depth;
  a->planner = std::make_unique<planning::Pomcp<PyModel>>(a->model, options);
  a->belief = std::make_unique<Filter>(PyPropagator{&a->model, likelihood});
  a->refill();
  return a;
}

}  // namespace

void register_python_model(py::module_& m) {
  py::class_<PythonModelAgent, std::shared_ptr<PythonModelAgent>>(
      m, "PythonModelAgent",
      R"(POMCP with a particle belief over a generative model written in Python (prototyping:
every simulated step calls your function, so it runs at Python's speed -- orders of magnitude
slower than the C++ models; see docs/python.md).

step(state, action, rng) -> (next_state, observation, reward, done): one step of the model;
  states are any Python objects (copied by reference: return a new object rather than change
  the old one), observations integers, rng an fbrl.bn.Rng for every draw (valid during the
  call only: do not keep it).
start(rng) -> state: a draw of the start distribution.
likelihood(next_state, action, observation) -> float, optional: the observation's probability;
  without it the belief keeps the particles whose simulated observation is the real one.
When no particle explains an observation the belief restarts from start() (counted in
belief_failures).)")
      .def(py::init(&make), py::arg("step"), py::arg("start"), py::arg("num_actions"),
           py::arg("discount") = 0.95, py::arg("likelihood") = py::none(),
           py::arg("particles") = 100, py::arg("simulations") = 1000, py::arg("exploration") = 1.0,
           py::arg("max_depth") = 30, py::arg("seed") = 0)
      .def(
          "act",
          [](PythonModelAgent& a) {
            a.last = a.planner->search(*a.belief, a.rng, std::max(1, a.max_depth - a.steps));
            return a.last.action;
          },
          "Searches from the belief; returns the action.")
      .def(
          "observe",
          [](PythonModelAgent& a, std::int64_t action, std::int64_t observation, double reward,
             bool terminal) {
            (void)reward;
            const int act = checked_index(action, a.model.actions, "action");
            ++a.steps;
            a.planner->clear();
            if (terminal) return;
            const auto result = a.belief->update(act, observation, a.rng);
            if (result.status == inference::UpdateStatus::all_weights_zero) {
              ++a.belief_failures;
              a.refill();
            }
          },
          py::arg("action"), py::arg("observation"), py::arg("reward"), py::arg("terminal"),
          "Takes in the real outcome of `action`.")
      .def(
          "end_episode",
          [](PythonModelAgent& a) {
            a.steps = 0;
            a.planner->clear();
            a.refill();
          },
          "Starts a new episode: the belief restarts from start().")
      .def_property_readonly(
          "belief_failures", [](const PythonModelAgent& a) { return a.belief_failures; },
          "Updates no particle explained (the belief restarted).")
      .def_property_readonly(
          "root_statistics",
          [](const PythonModelAgent& a) {
            if (a.last.visits.empty())
              throw InvalidArgument("root_statistics: no search yet (call act() first)");
            py::dict d;
            d["action"] = a.last.action;
            d["value"] = a.last.value;
            d["simulations"] = a.last.simulations;
            d["root_visits"] = a.last.root_visits;
            d["visits"] = a.last.visits;
            d["values"] = a.last.values;
            return d;
          },
          "What the last act() searched (as Agent.root_statistics).");
}

}  // namespace fbrl::python
