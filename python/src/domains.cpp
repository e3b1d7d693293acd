// fbrl.domains: the domains of `fbrl run` through the runner's registry, as environments in the
// Gymnasium calling convention, with their names and true models.
#include <cctype>
#include <cmath>
#include <sstream>
#include <variant>

#include "experiment/prior_file.hpp"
#include "experiment/registry.hpp"
#include "fbrl/domains/pomdp_reader.hpp"
#include "fbrl/domains/pomdpx.hpp"
#include "network_view.hpp"
#include "objects.hpp"

namespace fbrl::python {

std::string python_names(const std::string& message) {
  // "--name-with-dashes" of a parameter (or of an execution option) -> "name_with_dashes".
  static const char* const kExecution[] = {"threads", "shard",  "run_limit",
                                           "quiet",   "resume", "out",
                                           "domain",  "agent",  "max_total_episodes"};
  std::string out;
  std::size_t i = 0;
  while (i < message.size()) {
    if (message.compare(i, 2, "--") == 0 && i + 2 < message.size() &&
        std::islower(static_cast<unsigned char>(message[i + 2])) != 0) {
      std::size_t j = i + 2;
      while (j < message.size() &&
             (std::isalnum(static_cast<unsigned char>(message[j])) != 0 || message[j] == '-'))
        ++j;
      std::string name = message.substr(i + 2, j - i - 2);
      for (char& c : name)
        if (c == '-') c = '_';
      bool known = experiment::find_param(name) != nullptr;
      for (const char* e : kExecution) known = known || name == e;
      if (known) {
        out += name;
        i = j;
        continue;
      }
    }
    out += message[i++];
  }
  return out;
}

experiment::Overrides to_overrides(const py::dict& kwargs) {
  experiment::Overrides out;
  for (const auto& [key, value] : kwargs) {
    std::string name = key.cast<std::string>();
    for (char& c : name)
      if (c == '-') c = '_';
    // An integer parameter takes integers only: 3.0 is refused rather than read as 3.
    if (const auto* spec = experiment::find_param(name);
        spec != nullptr &&
        (std::holds_alternative<std::int64_t experiment::Params::*>(spec->member) ||
         std::holds_alternative<std::uint64_t experiment::Params::*>(spec->member))) {
      const bool is_float = py::isinstance<py::float_>(value) ||
                            (py::hasattr(value, "dtype") &&
                             py::str(value.attr("dtype").attr("kind")).cast<std::string>() == "f");
      if (is_float)
        throw InvalidArgument(name + ": expected an integer, got " +
                              py::repr(value).cast<std::string>());
    }
    std::string text;
    if (py::isinstance<py::bool_>(value)) {
      text = value.cast<bool>() ? "true" : "false";
    } else if (py::isinstance<py::int_>(value)) {
      text = py::str(value).cast<std::string>();
    } else if (py::isinstance<py::float_>(value)) {
      text = py::repr(value).cast<std::string>();
    } else if (py::isinstance<py::str>(value)) {
      text = value.cast<std::string>();
    } else if (py::hasattr(value, "__fspath__")) {
      text = py::module_::import("os").attr("fspath")(value).cast<std::string>();
    } else {
      // numpy scalars and other numbers: their Python number.
      try {
        const auto obj = py::reinterpret_borrow<py::object>(value);
        text = py::repr(py::float_(obj)).cast<std::string>();
        if (py::hasattr(obj, "dtype") &&
            py::str(obj.attr("dtype").attr("kind")).cast<std::string>() != "f")
          text = py::str(py::int_(obj)).cast<std::string>();
      } catch (const py::error_already_set&) {
        throw InvalidArgument("parameter '" + name + "': cannot use a value of type " +
                              py::str(value.get_type().attr("__name__")).cast<std::string>());
      }
    }
    out[name] = text;
  }
  return out;
}

void check_groups(const experiment::Overrides& overrides,
                  std::initializer_list<std::string_view> groups, const std::string& where) {
  for (const auto& [name, value] : overrides) {
    const experiment::ParamSpec* s = experiment::find_param(name);
    if (s == nullptr) throw InvalidArgument("unknown parameter '" + name + "'");
    bool ok = false;
    for (auto g : groups) ok = ok || s->group == g;
    if (s->name == "runs" || s->name == "episodes" || s->name == "seed") ok = false;
    if (!ok)
      throw InvalidArgument("parameter '" + name + "' (group " + std::string(s->group) +
                            ") is not a parameter of " + where);
  }
}

bn::FactoredSpace node_space(const domains::FactoredDomain& f) {
  std::vector<bn::Variable> vars;
  for (const auto& v : f.state_space.variables()) vars.push_back(v);
  for (const auto& v : f.state_space.variables())
    vars.push_back({v.name + "'", v.cardinality, v.states});
  for (const auto& v : f.observation_space.variables()) vars.push_back(v);
  return bn::FactoredSpace(std::move(vars));
}

namespace {

std::shared_ptr<PyDomain> make_domain(const std::string& name, const py::dict& kwargs) {
  auto d = std::make_shared<PyDomain>();
  d->name = name;
  d->overrides = to_overrides(kwargs);
  check_groups(d->overrides, {"experiment", "domain"},
               "a domain (give belief, reinvigoration and planner parameters to "
               "fbrl.agents.make)");
  if (experiment::is_model_file(name) || experiment::is_pomdpx_file(name)) require_file(name);
  for (const char* file : {"prior", "prior_pomdp"})
    if (auto it = d->overrides.find(file); it != d->overrides.end() && !it->second.empty())
      require_file(it->second);
  d->params = experiment::resolve_params(name, "random", d->overrides);
  d->env = experiment::make_environment(name, d->params);
  if (experiment::is_factored(name)) {
    d->factored = std::make_shared<const domains::FactoredDomain>(
        experiment::make_factored_domain(d->params));
    d->num_observations = d->factored->observation_space.size();
  } else if (experiment::is_model_file(name)) {
    domains::PomdpReadOptions options;
    options.discount = d->params.discount;
    options.discount_overrides_file = true;
    d->flat = std::make_shared<const domains::FlatPomdp>(domains::read_pomdp_file(name, options));
    d->num_observations = d->flat->num_observations();
  } else {
    d->num_observations = 0;  // test domains: unknown
  }
  return d;
}

const domains::FactoredDomain& factored(const PyDomain& d) {
  if (!d.factored) throw InvalidArgument("domain '" + d.name + "' is not a factored domain");
  return *d.factored;
}

std::vector<std::pair<std::string, std::vector<std::string>>> variables_of(
    const bn::FactoredSpace& space) {
  std::vector<std::pair<std::string, std::vector<std::string>>> out;
  for (const auto& v : space.variables()) {
    std::vector<std::string> s;
    for (int k = 0; k < v.cardinality; ++k) s.push_back(v.state_name(k));
    out.emplace_back(v.name, std::move(s));
  }
  return out;
}

py::dict info_of(const PyDomain& d, std::int64_t observation) {
  py::dict info;
  info["steps"] = d.steps;
  if (d.factored && observation >= 0) {
    const auto& space = d.factored->observation_space;
    py::array_t<int> features(space.num_variables());
    space.decode(observation, std::span<int>(features.mutable_data(),
                                             static_cast<std::size_t>(space.num_variables())));
    info["observation_features"] = features;
  }
  return info;
}

/// A factored POMDP from Python's pieces, as PomdpX text (domains::pomdpx_string): `models`
/// per action (inputs s, outputs s' then o), `start` (the state variables), reward[s, a, s'] and
/// terminal[s, a, s'] over the flat state indices.
std::string factored_pomdpx(const std::string& name, const std::vector<std::string>& actions,
                            const std::vector<NetworkView>& models, const NetworkView& start,
                            const py::object& reward_obj, const py::object& terminal_obj,
                            double discount, std::int64_t horizon) {
  if (!(discount > 0.0 && discount <= 1.0))
    throw InvalidArgument("discount must be in (0, 1], got " + std::to_string(discount));
  if (actions.empty() || models.size() != actions.size())
    throw InvalidArgument("actions: " + std::to_string(models.size()) + " models for " +
                          std::to_string(actions.size()) + " actions (at least one)");
  domains::FactoredDomain d;
  d.name = name;
  d.state_space = start.nodes;
  const int n = d.state_space.num_variables();
  if (n == 0 || start.network.structure().num_inputs() != 0)
    throw InvalidArgument("start: a static network over the state variables");
  const auto& first = models.front().nodes;
  std::vector<bn::Variable> obs;
  for (int i = 2 * n; i < first.num_variables(); ++i) obs.push_back(first.variable(i));
  if (obs.empty()) throw InvalidArgument("observations: at least one observation variable");
  d.observation_space = bn::FactoredSpace(std::move(obs));
  d.num_actions = static_cast<int>(actions.size());
  d.action_names = actions;
  d.discount = discount;
  // PomdpX has no horizon; the model's checks want one (the domain's is a `make` parameter).
  d.horizon = static_cast<int>(checked_index(horizon, 1 << 30, "horizon"));
  if (d.horizon < 1) throw InvalidArgument("horizon must be >= 1");
  for (std::size_t a = 0; a < models.size(); ++a) {
    const auto& m = models[a];
    if (m.network.structure().num_inputs() != n ||
        m.nodes.num_variables() != 2 * n + d.observation_space.num_variables())
      throw InvalidArgument("transitions['" + actions[a] +
                            "']: the nodes must be s, s' and o of every action");
    // Every node known, as the PomdpX reader builds a file's domain (the prior is not part of
    // the file; a prior dict makes nodes learned when the file is read back).
    const auto& st = m.network.structure();
    bn::StructurePrior sp(n, st.num_outputs(), 0.0);
    for (int j = 0; j < st.num_outputs(); ++j)
      for (int q : st.parents(j)) sp.require_edge(q, j);
    d.prior_structure.push_back(domains::required_structure(sp, st));
    d.proposal.edges.emplace_back(sp.candidates().begin(), sp.candidates().end());
    d.structure_prior.push_back(std::move(sp));
    d.learned.emplace_back(static_cast<std::size_t>(st.num_outputs()), false);
    d.prior_totals.emplace_back(static_cast<std::size_t>(st.num_outputs()), 1e4);
    d.true_structure.push_back(st);
    d.true_model.push_back(m.network);
    d.prior_model.push_back(m.network);
  }
  d.prior_counts = domains::prior_counts_from_model(d.prior_model, d.prior_totals);
  d.start = start.network;
  const std::int64_t states = d.state_space.size();
  const auto reward = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(
      py::module_::import("numpy").attr("asarray")(reward_obj, "float64"));
  const auto terminal = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(
      py::module_::import("numpy").attr("asarray")(terminal_obj, "bool"));
  const std::vector<py::ssize_t> want{states, d.num_actions, states};
  if (!reward || std::vector<py::ssize_t>(reward.shape(), reward.shape() + reward.ndim()) != want)
    throw InvalidArgument("reward: expected an array of shape (states, actions, states) = (" +
                          std::to_string(states) + ", " + std::to_string(d.num_actions) + ", " +
                          std::to_string(states) + ")");
  if (!terminal ||
      std::vector<py::ssize_t>(terminal.shape(), terminal.shape() + terminal.ndim()) != want)
    throw InvalidArgument("terminal: expected an array of shape (states, actions, states)");
  // The tables are copied: the functions outlive the Python arrays.
  auto r = std::make_shared<std::vector<double>>(reward.data(), reward.data() + reward.size());
  auto t = std::make_shared<std::vector<char>>(terminal.data(), terminal.data() + terminal.size());
  const auto space = d.state_space;
  const int num_actions = d.num_actions;
  auto index = [space, states, num_actions](std::span<const int> s, int a,
                                            std::span<const int> next) {
    return (space.encode(s) * num_actions + a) * states + space.encode(next);
  };
  d.reward = [r, index](std::span<const int> s, int a, std::span<const int> next) {
    return (*r)[static_cast<std::size_t>(index(s, a, next))];
  };
  d.terminal = [t, index](std::span<const int> s, int a, std::span<const int> next) {
    return (*t)[static_cast<std::size_t>(index(s, a, next))] != 0;
  };
  double lo = 0.0, hi = 0.0;
  if (!r->empty()) {
    lo = *std::min_element(r->begin(), r->end());
    hi = *std::max_element(r->begin(), r->end());
  }
  d.reward_range = std::max(0.0, hi - lo);
  return domains::pomdpx_string(d);
}

}  // namespace

void register_domains(py::module_& m) {
  py::class_<PyDomain, std::shared_ptr<PyDomain>>(
      m, "Domain",
      R"(A domain of `fbrl run` as an environment (the Gymnasium calling convention, without
Gymnasium): reset(seed=...) -> (observation, info); step(action) -> (observation, reward,
terminated, truncated, info). An observation is the flat index of the observation features
(feature 0 most significant; info['observation_features'] holds the features of a factored
domain) -- the index agents observe. reset() returns `no_observation` (= num_observations, the
last value of observation_space): an episode starts with nothing heard. An episode is truncated after `horizon` steps. The engine is seeded by reset(seed=s) and
then carries over between episodes (the first reset without a seed uses seed 0).)")
      .def_readonly("name", &PyDomain::name, "The registry name or the .pomdp path.")
      .def_property_readonly(
          "num_actions", [](const PyDomain& d) { return d.env->num_actions(); }, "Actions.")
      .def_property_readonly(
          "num_observations", [](const PyDomain& d) { return d.num_observations; },
          "Size of the observation space (0 when unknown: test domains).")
      .def_property_readonly(
          "horizon", [](const PyDomain& d) { return d.params.horizon; },
          "Steps after which an episode is truncated.")
      .def_property_readonly(
          "discount", [](const PyDomain& d) { return d.env->discount(); }, "The discount gamma.")
      .def_property_readonly(
          "params",
          [](const PyDomain& d) {
            auto j = experiment::to_json(d.params);
            py::dict out;
            for (const auto& s : experiment::param_specs()) {
              if (!experiment::applies_to(s, d.params.domain)) continue;
              if (s.group != "domain" && s.name != "horizon" && s.name != "discount") continue;
              out[py::str(std::string(s.name))] =
                  py::module_::import("json").attr("loads")(j[std::string(s.name)].dump());
            }
            return out;
          },
          "The resolved domain parameters (and horizon, discount), as `fbrl run` records them.")
      .def_property_readonly(
          "action_names",
          [](const PyDomain& d) {
            std::vector<std::string> out;
            if (d.factored) return d.factored->action_names;
            for (int a = 0; a < d.env->num_actions(); ++a)
              out.push_back(d.flat ? d.flat->action_name(a) : std::to_string(a));
            return out;
          },
          "The actions' names.")
      .def_property_readonly(
          "state_variables",
          [](const PyDomain& d) { return variables_of(factored(d).state_space); },
          "[(name, [value names])] of the state features (factored domains).")
      .def_property_readonly(
          "observation_variables",
          [](const PyDomain& d) { return variables_of(factored(d).observation_space); },
          "[(name, [value names])] of the observation features (factored domains).")
      .def_property_readonly(
          "state_names",
          [](const PyDomain& d) {
            if (!d.flat)
              throw InvalidArgument("state_names: domain '" + d.name + "' is not a .pomdp file");
            std::vector<std::string> out;
            for (int s = 0; s < d.flat->num_states(); ++s) out.push_back(d.flat->state_name(s));
            return out;
          },
          "The states' names (.pomdp domains).")
      .def_property_readonly(
          "observation_names",
          [](const PyDomain& d) {
            if (!d.flat)
              throw InvalidArgument("observation_names: domain '" + d.name +
                                    "' is not a .pomdp file");
            std::vector<std::string> out;
            for (int o = 0; o < d.flat->num_observations(); ++o)
              out.push_back(d.flat->observation_name(o));
            return out;
          },
          "The observations' names (.pomdp domains).")
      .def(
          "true_model",
          [](const PyDomain& d, int action) {
            const auto& f = factored(d);
            if (action < 0 || action >= f.num_actions)
              throw InvalidArgument("action " + std::to_string(action) + " outside [0, " +
                                    std::to_string(f.num_actions) + ")");
            return NetworkView{f.name + " / " + f.action_names[static_cast<std::size_t>(action)],
                               node_space(f), f.true_model[static_cast<std::size_t>(action)]};
          },
          py::arg("action"),
          "The true 2-slice network of `action` (factored domains): inputs s, outputs s' "
          "(named with a trailing ') and o; its cpt(node) are read-only arrays.")
      .def(
          "start_model",
          [](const PyDomain& d) {
            const auto& f = factored(d);
            return NetworkView{f.name + " / start", f.state_space, f.start};
          },
          "The start distribution as a static network over the state features.")
      .def(
          "transition_matrix",
          [](const PyDomain& d) {
            if (!d.flat)
              throw InvalidArgument("transition_matrix: domain '" + d.name +
                                    "' is not a .pomdp file");
            const auto& f = *d.flat;
            py::array_t<double> t({f.num_actions(), f.num_states(), f.num_states()});
            auto r = t.mutable_unchecked<3>();
            for (int a = 0; a < f.num_actions(); ++a)
              for (int s = 0; s < f.num_states(); ++s)
                for (int n = 0; n < f.num_states(); ++n)
                  r(a, s, n) = f.transition_probability(s, a, n);
            return read_only(t);
          },
          "T[a, s, s'] of a .pomdp domain (read-only).")
      .def(
          "observation_matrix",
          [](const PyDomain& d) {
            if (!d.flat)
              throw InvalidArgument("observation_matrix: domain '" + d.name +
                                    "' is not a .pomdp file");
            const auto& f = *d.flat;
            py::array_t<double> o({f.num_actions(), f.num_states(), f.num_observations()});
            auto r = o.mutable_unchecked<3>();
            for (int a = 0; a < f.num_actions(); ++a)
              for (int s = 0; s < f.num_states(); ++s)
                for (int k = 0; k < f.num_observations(); ++k)
                  r(a, s, k) = f.observation_probability(a, s, k);
            return read_only(o);
          },
          "O[a, s', o] of a .pomdp domain (read-only).")
      .def(
          "reset",
          [](PyDomain& d, std::optional<std::uint64_t> seed, const py::object& options) {
            if (d.closed) throw InvalidArgument("reset() after close()");
            if (!options.is_none() && !(py::isinstance<py::dict>(options) && py::len(options) == 0))
              throw InvalidArgument("options: no reset option exists (give None)");
            if (seed) {
              d.rng = bn::Rng(*seed);
              d.np_random = py::module_::import("numpy").attr("random").attr("default_rng")(*seed);
            }
            d.env->reset(d.rng);
            d.steps = 0;
            d.started = true;
            d.done = false;
            return py::make_tuple(d.num_observations, info_of(d, -1));
          },
          py::kw_only(), py::arg("seed") = py::none(), py::arg("options") = py::none(),
          "Starts an episode: (no_observation, info). With `seed` the engine (and np_random) is "
          "reseeded first.")
      .def_property_readonly(
          "no_observation", [](const PyDomain& d) { return d.num_observations; },
          "The observation reset() returns: nothing heard yet. It is num_observations, the last "
          "value of observation_space; no step returns it and agents do not take it.")
      .def_property_readonly(
          "np_random",
          [](PyDomain& d) {
            if (!d.np_random || d.np_random.is_none())
              d.np_random = py::module_::import("numpy").attr("random").attr("default_rng")();
            return d.np_random;
          },
          "A numpy Generator for your own draws (e.g. action_space.sample(env.np_random)), "
          "seeded by reset(seed=...); the domain's own draws use fbrl's engine, not this one.")
      .def(
          "close", [](PyDomain& d) { d.closed = true; },
          "Ends the domain's use: reset() and step() raise afterwards. Nothing else to free.")
      .def_property_readonly(
          "closed", [](const PyDomain& d) { return d.closed; }, "Whether close() was called.")
      .def(
          "step",
          [](PyDomain& d, std::int64_t action) {
            if (d.closed) throw InvalidArgument("step() after close()");
            if (!d.started) throw InvalidArgument("step() before reset()");
            if (d.done) throw InvalidArgument("step() after the episode ended: call reset()");
            const planning::EnvironmentStep s =
                d.env->step(checked_index(action, d.env->num_actions(), "action"), d.rng);
            ++d.steps;
            const bool truncated = !s.terminal && d.steps >= d.params.horizon;
            d.done = s.terminal || truncated;
            return py::make_tuple(s.observation, s.reward, s.terminal, truncated,
                                  info_of(d, s.observation));
          },
          py::arg("action"), "One real step: (observation, reward, terminated, truncated, info).")
      .def(py::pickle(
          [](const PyDomain& d) {
            py::dict params;
            for (const auto& [k, v] : d.overrides) params[py::str(k)] = v;
            return py::make_tuple(d.name, params);
          },
          [](const py::tuple& t) {
            if (t.size() != 2) throw InvalidArgument("Domain: a pickle of another version");
            return make_domain(t[0].cast<std::string>(), t[1].cast<py::dict>());
          }))
      .def("__repr__", [](const PyDomain& d) { return "<fbrl.domains.Domain '" + d.name + "'>"; });

  m.def("factored_pomdpx", &factored_pomdpx, py::arg("name"), py::arg("actions"), py::arg("models"),
        py::arg("start"), py::arg("reward"), py::arg("terminal"), py::arg("discount"),
        py::arg("horizon"), "Internal: use fbrl.domains.FactoredModel.");
  m.def(
      "prior_dict",
      [](const PyDomain& d) {
        return py::module_::import("json").attr("loads")(
            experiment::prior_file_json(factored(d)).dump());
      },
      py::arg("domain"),
      "The prior of a factored domain as the content of a JSON prior file (a dict).");
  m.def("make", &make_domain, py::arg("name"), py::arg("params"),
        "Internal: use fbrl.domains.make(name, **params).");
  m.def(
      "names",
      [] {
        std::vector<std::string> out;
        for (const auto& e : experiment::domain_entries())
          if (!e.test_only) out.emplace_back(e.name);
        return out;
      },
      "The built-in domain names (a .pomdp path is accepted too).");
}

}  // namespace fbrl::python
