// The registry's tables and factories. This is the one file to edit when a domain or an agent
// becomes available: see "Wiring" below.
#include "registry.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "fbrl/bn/error.hpp"
#include "test_models.hpp"

namespace fbrl::apps::experiment {
namespace {

constexpr RegistryEntry kDomains[] = {
    {"collision-avoidance", "Collision Avoidance (Luo et al.), W x H grid, obstacles"},
    {"gridworld", "Gridworld N x N with goal candidates and trap cells"},
    {"factored-tiger", "Tiger with k = 7 uninformative binary features"},
    {"tiger", "the classic Tiger problem (k = 0)"},
    {"coin", "built-in test domain: guess a biased coin", true},
};

constexpr RegistryEntry kAgents[] = {
    {"fba-pomcp",
     "FBA-POMCP: structure prior, importance sampling, MH-within-Gibbs reinvigoration"},
    {"knows-structure", "FBA-POMCP given the true structure (importance sampling)"},
    {"no-reinvigoration", "FBA-POMCP without reinvigoration"},
    {"ba-pomcp", "BA-POMCP: tabular counts over flat states (importance sampling)"},
    {"pomcp", "POMCP on the true model (a reference, nothing to learn)"},
    {"random", "built-in test agent: uniform random actions", true},
    {"bayes-coin", "built-in test agent: learns the coin domain", true},
};

template <std::size_t N>
std::string names_of(const RegistryEntry (&entries)[N]) {
  std::string out;
  for (const auto& e : entries) out += (out.empty() ? "" : ", ") + std::string(e.name);
  return out;
}

template <std::size_t N>
bool contains(const RegistryEntry (&entries)[N], std::string_view name) {
  return std::any_of(std::begin(entries), std::end(entries),
                     [&](const RegistryEntry& e) { return e.name == name; });
}

[[noreturn]] void not_available(const std::string& what) {
  throw InvalidArgument(what + " is not available yet in this build of fbrl");
}

}  // namespace

std::span<const RegistryEntry> domain_entries() { return kDomains; }
std::span<const RegistryEntry> agent_entries() { return kAgents; }

bool is_model_file(std::string_view domain) {
  return domain.size() > 6 && domain.substr(domain.size() - 6) == ".pomdp";
}

void check_domain(const std::string& domain) {
  if (is_model_file(domain)) {
    std::ifstream in(domain);
    if (!in) throw InvalidArgument("cannot read the model file '" + domain + "'");
    return;
  }
  if (!contains(kDomains, domain))
    throw InvalidArgument("unknown domain '" + domain + "' (known: " + names_of(kDomains) +
                          ", or a .pomdp file)");
}

void check_agent(const std::string& agent) {
  if (!contains(kAgents, agent))
    throw InvalidArgument("unknown agent '" + agent + "' (known: " + names_of(kAgents) + ")");
}

void apply_domain_preset(Params& p) {
  if (p.domain == "tiger") p.tiger_features = 0;
  if (p.domain == "factored-tiger") p.tiger_features = 7;
  // Horizons are presets, not from the paper: 30 steps for Tiger and Gridworld; Collision
  // Avoidance always ends after width - 1 steps (derived below).
  p.horizon = 30;
}

void apply_derived_defaults(Params& p, const std::set<std::string>& explicit_names) {
  auto unset = [&](const char* name) { return explicit_names.count(name) == 0; };
  if (unset("horizon")) {
    if (p.domain == "collision-avoidance") p.horizon = std::max<std::int64_t>(1, p.ca_width - 1);
    if (p.domain == "coin") p.horizon = p.coin_flips;
  }
  if (unset("exploration")) p.exploration = reward_range(p);
  if (unset("search_depth")) p.search_depth = p.horizon;
}

double reward_range(const Params& p) {
  auto range = [](std::initializer_list<double> rewards) {
    return std::max(rewards) - std::min(rewards);
  };
  if (p.domain == "tiger" || p.domain == "factored-tiger")
    return range({p.tiger_listen_reward, p.tiger_treasure_reward, p.tiger_penalty});
  if (p.domain == "collision-avoidance")
    return range({0.0, p.ca_move_reward, p.ca_collision_reward});
  if (p.domain == "gridworld") return range({0.0, p.grid_goal_reward});
  if (p.domain == "coin") return 2.0;
  return 1.0;  // .pomdp: WIRING: compute max R - min R from the file once the reader exists
}

std::string domain_label(std::string_view domain) {
  if (domain == "collision-avoidance") return "Collision Avoidance";
  if (domain == "gridworld") return "Gridworld";
  if (domain == "factored-tiger") return "Factored Tiger";
  if (domain == "tiger") return "Tiger";
  if (domain == "coin") return "Coin (test domain)";
  if (is_model_file(domain)) return std::filesystem::path(domain).stem().string();
  return std::string(domain);
}

std::string agent_label(std::string_view agent) {
  if (agent == "fba-pomcp") return "FBA-POMCP";
  if (agent == "knows-structure") return "knows structure";
  if (agent == "no-reinvigoration") return "no reinvigoration";
  if (agent == "ba-pomcp") return "BA-POMCP";
  if (agent == "pomcp") return "POMCP (true model)";
  return std::string(agent);
}

// ---- Wiring ----------------------------------------------------------------------------------
// To make a domain available: build the fbrl::domains object from `params` (its domain group:
// tiger_*, ca_*, grid_*, prior_total, known_count, discount and horizon) and return an
// adapter implementing planning::Environment over its true model. To make an agent available:
// build it from the same domain object and the belief/reinvigoration/planner groups of `params`
// (particles, resampling, resample_when, resample_ess, filter_block, condition_on_reward,
// threshold, mcmc_*, simulations, planning_seconds, exploration, search_depth, rollout,
// tree_reuse, max_nodes, counts, and horizon). The four agents of
// Figure 1 differ only in their configuration:
//   fba-pomcp          structure prior, importance sampling, reinvigoration below `threshold`
//   no-reinvigoration  the same, never reinvigorating
//   knows-structure    the true structure with the same prior counts, importance sampling
//   ba-pomcp           tabular counts over flat states, importance sampling
//   pomcp              POMCP on the true model (particle belief over states only)

std::unique_ptr<planning::Environment> make_environment(const std::string& domain,
                                                        const Params& params) {
  check_domain(domain);
  if (domain == "coin") return make_coin_environment(params);
  if (is_model_file(domain)) not_available("the .pomdp reader (domain '" + domain + "')");
  // WIRING: "tiger", "factored-tiger", "collision-avoidance", "gridworld".
  not_available("domain '" + domain + "'");
}

std::unique_ptr<planning::Agent> make_agent(const std::string& agent, const std::string& domain,
                                            const Params& params) {
  check_agent(agent);
  check_domain(domain);
  if (agent == "random") return make_random_agent(make_environment(domain, params)->num_actions());
  if (agent == "bayes-coin") {
    if (domain != "coin")
      throw InvalidArgument("agent 'bayes-coin' supports only the domain 'coin', not '" + domain +
                            "'");
    return make_bayes_coin_agent(params);
  }
  if (domain == "coin")
    throw InvalidArgument("agent '" + agent + "' does not support the test domain 'coin'");
  // WIRING: "pomcp", "fba-pomcp", "no-reinvigoration", "knows-structure", "ba-pomcp".
  not_available("agent '" + agent + "'");
}

}  // namespace fbrl::apps::experiment
