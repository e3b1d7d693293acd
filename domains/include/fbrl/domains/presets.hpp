// The reference domains by name, with the paper's parameters.
//
//   "tiger"                 classic Tiger (k = 0), episodic
//   "factored-tiger"        Factored Tiger, k = 7 (|S| = 256), episodic (the paper's)
//   "factored-tiger-continuing"  the same, doors reset the features instead of ending
//   "collision-avoidance"   7 x 7 grid, one obstacle
//   "gridworld"             N = 5 (|S| = 150)
//   "gridworld-7"           N = 7 (|S| = 490)
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// The names `make_preset` accepts, in the order above.
[[nodiscard]] std::vector<std::string> preset_names();

/// The domain called `name`; throws InvalidArgument listing the known names otherwise.
[[nodiscard]] FactoredDomain make_preset(std::string_view name);

}  // namespace fbrl::domains
