// The Python-side objects shared by the submodules: a domain (the true world of `fbrl run`,
// stepped in the Gymnasium calling convention) and the parameters it was made with.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "common.hpp"
#include "experiment/params.hpp"
#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/planning/agent.hpp"

namespace fbrl::python {

namespace experiment = fbrl::apps::experiment;

/// Keyword arguments as the runner's overrides: each value as the text `fbrl run` would get on
/// its command line (bool -> true/false, numbers as their shortest round-trip text, str as is).
/// Keys are snake_case or kebab-case parameter names.
experiment::Overrides to_overrides(const py::dict& kwargs);

/// Throws InvalidArgument when an override belongs to none of `groups` (names the parameter, the
/// group it is in and where it goes instead).
void check_groups(const experiment::Overrides& overrides,
                  std::initializer_list<std::string_view> groups, const std::string& where);

/// The node space of a domain's 2-slice networks: s (t), s' (t+1, named with a trailing '),
/// o (t+1) -- the node ids of every network, structure and belief method.
bn::FactoredSpace node_space(const domains::FactoredDomain& f);

/// A domain of `fbrl run`: its resolved parameters, the environment the runner steps, and (for
/// the paper's domains) the factored description, or (for a .pomdp file) the flat model.
struct PyDomain {
  std::string name;
  experiment::Overrides overrides;  ///< what the user gave (domain and experiment groups)
  experiment::Params params;        ///< resolved (agent "random": domain-only)
  std::unique_ptr<planning::Environment> env;
  std::shared_ptr<const domains::FactoredDomain> factored;
  std::shared_ptr<const domains::FlatPomdp> flat;
  std::int64_t num_observations = 0;
  bn::Rng rng{0};
  std::int64_t steps = 0;
  bool started = false;
  bool done = false;
  bool closed = false;
  py::object np_random;  ///< numpy Generator for the user's own draws (seeded by reset(seed))
};

}  // namespace fbrl::python
