#include "fbrl/domains/presets.hpp"

#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/tiger.hpp"

namespace fbrl::domains {

std::vector<std::string> preset_names() {
  return {"tiger",     "factored-tiger", "factored-tiger-continuing", "collision-avoidance",
          "gridworld", "gridworld-7"};
}

FactoredDomain make_preset(std::string_view name) {
  if (name == "tiger") return make_tiger();
  if (name == "factored-tiger") return make_factored_tiger();
  if (name == "factored-tiger-continuing") return make_factored_tiger({.k = 7, .episodic = false});
  if (name == "collision-avoidance") return make_collision_avoidance();
  if (name == "gridworld") return make_gridworld();
  if (name == "gridworld-7") return make_gridworld({.size = 7});
  std::string known;
  for (const auto& n : preset_names()) known += (known.empty() ? "" : ", ") + n;
  throw InvalidArgument("unknown domain preset '" + std::string(name) + "' (known: " + known + ")");
}

}  // namespace fbrl::domains
