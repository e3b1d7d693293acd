// The registry of the experiment runner: domain and agent names -> the objects that run.
//
// `fbrl run --domain D --agent A` reaches the library only through this header. An experiment asks
// for one environment (the true world) and one agent per run, both behind the run-time seams of
// fbrl/planning/agent.hpp, so any registered agent can be paired with any domain it supports.
//
// Names: domains `tiger`, `factored-tiger`, `collision-avoidance`, `gridworld`, a path ending in
// `.pomdp` (Cassandra's format), and the built-in test domain `coin`; agents `pomcp` (planning on
// the true model), `fba-pomcp`, `no-reinvigoration`, `knows-structure`, `ba-pomcp`, and the
// built-in test agents `random` (uniform actions, any domain) and `bayes-coin` (learns `coin`).
// The paper's domains are built by fbrl::domains (FactoredDomain) from the domain parameters; the
// agents by planning::make_agent_by_name; a `.pomdp` file is read by domains::read_pomdp_file
// (environment and `pomcp`; the Bayes-adaptive agents on a file are not available yet). A known
// name that is not wired throws fbrl::InvalidArgument("... is not available yet ...").
//
// Thread safety: make_environment and make_agent are called concurrently from the worker threads
// (one environment and one agent per run); they must not share mutable state.
#pragma once

#include <memory>
#include <set>
#include <span>
#include <string>
#include <string_view>

#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/planning/agent.hpp"
#include "params.hpp"

namespace fbrl::apps::experiment {

/// A registered name with a one-line description.
struct RegistryEntry {
  std::string_view name;
  std::string_view summary;
  bool test_only = false;  ///< a built-in test fixture, not a paper domain/agent
};

/// The known domains (a `.pomdp` path is accepted too), in the paper's order.
[[nodiscard]] std::span<const RegistryEntry> domain_entries();
/// The known agents, in the paper's order.
[[nodiscard]] std::span<const RegistryEntry> agent_entries();

/// True for the factored domains: the paper's (tiger, factored-tiger, collision-avoidance,
/// gridworld), sysadmin and `.pomdpx` files.
[[nodiscard]] bool is_factored(std::string_view domain);

/// True for a domain given as a Cassandra `.pomdp` file path.
[[nodiscard]] bool is_model_file(std::string_view domain);
/// True for a domain given as a PomdpX `.pomdpx` file path (a factored domain: every agent).
[[nodiscard]] bool is_pomdpx_file(std::string_view domain);

/// Throws fbrl::InvalidArgument for an unknown domain name (listing the known ones) or a `.pomdp`
/// file that cannot be read.
void check_domain(const std::string& domain);
/// Throws fbrl::InvalidArgument for an unknown agent name (listing the known ones).
void check_agent(const std::string& agent);

/// The domain's preset values before any override (e.g. Tiger: k = 0 features, Factored Tiger: 7).
void apply_domain_preset(Params& params);

/// Defaults that follow from other values, for every parameter not in `explicit_names`: the
/// horizon (Collision Avoidance: width - 1), the discount of a `.pomdp` file (the file's), the
/// UCB constant (the domain's reward range) and the search depth (the horizon).
void apply_derived_defaults(Params& params, const std::set<std::string>& explicit_names);

/// The reward range of the domain under `params` (max reward - min reward), the paper's UCB
/// constant. 1 when unknown.
[[nodiscard]] double reward_range(const Params& params);

/// A display name: "Collision Avoidance", "Factored Tiger", ...; a `.pomdp` file's stem.
[[nodiscard]] std::string domain_label(std::string_view domain);
/// A display name: "FBA-POMCP", "knows structure", ...
[[nodiscard]] std::string agent_label(std::string_view agent);

/// The true environment of `domain` configured by `params` (its domain parameters and discount).
/// Throws fbrl::InvalidArgument for an unknown or unavailable domain or bad domain parameters.
[[nodiscard]] std::unique_ptr<planning::Environment> make_environment(const std::string& domain,
                                                                      const Params& params);

/// The factored domain `params.domain` (a built-in one or a `.pomdpx` file with its --prior)
/// configured by `params`: what make_environment steps and make_agent learns. Throws
/// fbrl::InvalidArgument when the domain is not factored.
[[nodiscard]] domains::FactoredDomain make_factored_domain(const Params& params);

/// The memory one run of `params` needs at most, roughly: the world's and the agent's models,
/// the belief's particles and the search tree (not the results, which --max-total-episodes
/// bounds). `largest` names the biggest part and the parameter that sets it.
struct MemoryEstimate {
  double bytes = 0.0;
  double largest_bytes = 0.0;
  std::string largest;
};
/// Computed before anything large is allocated: a built-in domain whose own tables alone would
/// exceed `limit` bytes is not built (the estimate is then its tables only).
[[nodiscard]] MemoryEstimate estimate_memory(const Params& params, double limit);

/// The physical memory of this machine in bytes (0 when unknown).
[[nodiscard]] double physical_memory();

/// A fresh agent (the prior of `domain`, nothing learned) configured by `params` (belief,
/// reinvigoration and planner parameters). Throws fbrl::InvalidArgument for an unknown or
/// unavailable agent, or an agent that does not support `domain`.
[[nodiscard]] std::unique_ptr<planning::Agent> make_agent(const std::string& agent,
                                                          const std::string& domain,
                                                          const Params& params);

}  // namespace fbrl::apps::experiment
