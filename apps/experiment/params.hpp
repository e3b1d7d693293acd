// The parameters of one experiment: which domain and agent, how many runs and episodes, and every
// setting of the domain, the belief, reinvigoration and the planner.
//
// One plain struct (`Params`) holds the values; one table (`param_specs()`) describes each of them
// once: its name (the JSON key; the command-line flag is the same with '-' for '_'), its group,
// its help text, its valid range and the domains it applies to. The command line, config.json and
// the validation are all generated from the table, so adding a parameter is one struct member
// plus one table row (params.cpp).
//
// Resolution order: the struct's defaults, then the domain's preset (registry.cpp, e.g. Tiger has
// k = 0 features, Factored Tiger 7), then the explicit overrides (flags or a figure preset), then
// the derived defaults of whatever was not set explicitly (registry.cpp: horizon, the UCB
// constant = the domain's reward range computed from its rewards, search_depth = horizon).
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace fbrl::apps::experiment {

/// Every setting of one experiment. Defaults are the paper's where it states them (see
/// docs/guide/run.md); domain presets and overrides are applied by resolve_params().
struct Params {
  // --- experiment -------------------------------------------------------------------------
  std::string domain;             ///< registry name, or a path ending in ".pomdp"
  std::string agent;              ///< registry name
  std::int64_t runs = 1;          ///< independent runs, each from the prior (`run` requires it)
  std::int64_t episodes = 1;      ///< episodes per run, the model belief carrying over (required)
  std::uint64_t seed = 20190513;  ///< root seed; run i uses bn::derive_seed(seed, i)
  std::int64_t horizon = 30;      ///< at most this many real steps per episode (domain preset)
  double discount = 0.95;         ///< gamma, in (0, 1]

  // --- domain -----------------------------------------------------------------------------
  std::int64_t tiger_features = 7;       ///< k uninformative binary features (0 = classic Tiger)
  double tiger_listen_accuracy = 0.85;   ///< P(hear the tiger's side | listen)
  bool tiger_episodic = true;            ///< opening a door ends the episode
  double tiger_listen_reward = -1.0;     ///< reward of listening
  double tiger_treasure_reward = 10.0;   ///< opening the door without the tiger
  double tiger_penalty = -100.0;         ///< opening the tiger's door
  double tiger_prior_correct = 0.6;      ///< p0 of the prior counts of o | listen
  double tiger_edge_probability = 0.5;   ///< structure prior: P(feature -> o | listen)
  std::int64_t ca_width = 7;             ///< Collision Avoidance grid width
  std::int64_t ca_height = 7;            ///< Collision Avoidance grid height (odd)
  std::int64_t ca_obstacles = 1;         ///< obstacles, obstacle i in column i
  double ca_obstacle_stay = 0.5;         ///< true P(obstacle stays) away from the edges
  double ca_observation_sd = 1.0;        ///< standard deviation of the observation noise
  double ca_move_reward = -1.0;          ///< reward of moving up or down
  double ca_collision_reward = -1000.0;  ///< reward of a collision (ends the episode)
  double ca_prior_stay = 0.9;            ///< prior belief that the obstacle stays
  std::int64_t sa_machines = 8;          ///< SysAdmin: machines
  std::string sa_topology = "ring";      ///< SysAdmin: ring or star
  std::int64_t rs_size = 7;              ///< RockSample: grid size n
  std::int64_t rs_rocks = 8;             ///< RockSample: rocks k
  std::int64_t rs_distance_buckets = 4;  ///< RockSample: buckets of the sensor's distance parent
  double rs_prior_accuracy = 0.75;       ///< RockSample: the prior's P(the sensor reads right)
  std::int64_t grid_size = 5;            ///< Gridworld N
  double grid_success = 0.95;            ///< true P(move succeeds) off the trap cells
  double grid_trap_success = 0.15;       ///< true P(move succeeds) on a trap cell
  double grid_goal_reward = 1.0;         ///< reward on the goal (ends the episode)
  double grid_prior_success = 0.95;      ///< prior success probability of a move, every cell
  double prior_total = 10.0;             ///< total prior count C of each learned CPT row
  std::string prior_pomdp;               ///< .pomdp domains: the prior's mean model (empty: itself)
  std::string prior;         ///< .pomdpx domains: the prior file (JSON; empty: every node known)
  double known_count = 1e4;  ///< prior count of the parts the agent knows
  /// .pomdpx domains: how far a probability row may sum from 1 (beyond 1e-5: renormalised)
  double probability_tolerance = 1e-5;
  double coin_bias = 0.8;        ///< built-in test domain: P(heads)
  std::int64_t coin_flips = 10;  ///< built-in test domain: flips per episode

  // --- belief ---------------------------------------------------------------------------
  std::int64_t particles = 1000;             ///< particles of the belief
  std::string resampling = "multinomial";    ///< multinomial | stratified | systematic
  std::string resample_when = "every-step";  ///< every-step | ess-below | never
  double resample_ess = 0.5;                 ///< ess-below: resample when ESS < this * particles
  std::int64_t filter_block = 0;     ///< particles per parallel block of an update (0: serial)
  bool condition_on_reward = false;  ///< use the observed reward as evidence

  // --- reinvigoration ---------------------------------------------------------------------
  double threshold = -10.0;           ///< reinvigorate when log L since the last one < this
  std::int64_t mcmc_chains = 4;       ///< MH-within-Gibbs chains per reinvigoration
  std::int64_t mcmc_burn_in = 10;     ///< iterations discarded per chain
  std::int64_t mcmc_thinning = 1;     ///< iterations between two particles of a chain
  std::int64_t mcmc_draws = 4;        ///< particles per recorded iteration (one forward pass)
  std::int64_t mcmc_graph_moves = 1;  ///< MH graph proposals per iteration
  std::string mcmc_parameters = "dirichlet-draw";  ///< dirichlet-draw (exact) | expected-counts
  std::string mcmc_start = "particles";            ///< particles | prior-sample | prior-required
  bool mcmc_persistent = true;         ///< keep the chains between reinvigorations (warm start)
  std::int64_t mcmc_warm_burn_in = 0;  ///< iterations discarded after extending a kept chain
  bool mcmc_resample_chains = true;    ///< resample kept chains by the new observations' likelihood
  std::int64_t mcmc_episodes = 8;      ///< episodes redrawn per iteration (0: all; else >= 2)
  std::int64_t mcmc_symmetry_moves = 1;  ///< symmetry moves per iteration (0: off)
  std::string mcmc_variant = "exact";    ///< exact | original (the published sampler, ablation)
  /// log-likelihood (the paper's; the Figure 1 presets) | log-likelihood-per-feature | lineages
  std::string trigger = "log-likelihood-per-feature";
  double lineage_fraction = 0.1;            ///< lineages: fire below this fraction of particles
  std::string mcmc_state_sampler = "auto";  ///< flat | blocked | pgas | auto (step 3's kernel)
  std::int64_t mcmc_pgas_particles = 16;    ///< particles per episode of the pgas sampler (>= 2)

  // --- planner ----------------------------------------------------------------------------
  std::int64_t simulations = 1000;    ///< POMCP simulations per real step
  double planning_seconds = 0.0;      ///< wall-clock budget per step, 0 = simulations only
  double planning_cpu_seconds = 0.0;  ///< thread CPU-time budget per step, 0 = none
  double exploration = 1.0;           ///< UCB constant c (default: the domain's reward range)
  std::int64_t search_depth = 30;     ///< depth limit of a simulation (default: horizon)
  std::string rollout = "uniform";    ///< rollout policy: uniform | preferred | value
  bool tree_reuse = false;            ///< keep the subtree after the real (a, o)
  std::int64_t max_nodes = 0;         ///< cap on search-tree nodes (0: none)
  double observation_widening = 0.0;  ///< observation widening k (0: off)
  double observation_widening_exponent = 0.5;  ///< observation widening alpha, in [0, 1]
  std::string counts = "incremental";          ///< incremental | frozen | root-sample
};

/// The words a boolean parameter accepts, in any case: true/yes/on/1 and false/no/off/0.
inline constexpr std::string_view kTrueWords[] = {"true", "yes", "on", "1"};
inline constexpr std::string_view kFalseWords[] = {"false", "no", "off", "0"};

/// Pointer to the member a table row describes.
using ParamMember = std::variant<std::int64_t Params::*, std::uint64_t Params::*, double Params::*,
                                 bool Params::*, std::string Params::*>;

/// One row of the parameter table.
struct ParamSpec {
  std::string_view name;   ///< JSON key; the flag is "--" + name with '-' for '_'
  std::string_view group;  ///< experiment | domain | belief | reinvigoration | planner
  std::string_view help;
  ParamMember member;
  double min = -1e300;  ///< numeric range [min, max], ends excluded when *_open
  double max = 1e300;
  bool min_open = false;
  bool max_open = false;
  std::vector<std::string_view> choices;  ///< allowed values of a string parameter (empty: any)
  std::vector<std::string_view> domains;  ///< domains it applies to (empty: every domain)
};

/// The table: every parameter except domain and agent, in a stable order (groups in order).
[[nodiscard]] std::span<const ParamSpec> param_specs();

/// The row named `name` (snake_case or kebab-case), or nullptr.
[[nodiscard]] const ParamSpec* find_param(std::string_view name);

/// The command-line flag of a row: "--" + name with '-' for '_'.
[[nodiscard]] std::string flag_of(const ParamSpec& spec);

/// Whether `spec` applies to `domain` (".pomdp" files take the domain-independent ones and those
/// whose domains list "*.pomdp").
[[nodiscard]] bool applies_to(const ParamSpec& spec, std::string_view domain);

/// Explicit settings by parameter name (snake_case), as text (what the user typed).
using Overrides = std::map<std::string, std::string>;

/// How resolve_params() treats an override of a parameter that does not apply to the domain.
enum class Applicability {
  kStrict,  ///< an error (a flag the user gave for nothing)
  kIgnore,  ///< skipped (a preset or a global override shared by several domains)
};

/// Defaults, then the domain preset, then `overrides`, then derived defaults; checks every value.
/// Throws fbrl::InvalidArgument naming the flag, the value and the valid range, for an unknown
/// domain/agent/parameter, a malformed number or a value out of range.
[[nodiscard]] Params resolve_params(const std::string& domain, const std::string& agent,
                                    const Overrides& overrides,
                                    Applicability applicability = Applicability::kStrict);

/// Checks the ranges of every parameter of `params` and the required ones (runs, episodes).
void validate(const Params& params);

/// The fully resolved experiment as JSON: domain, agent, then every parameter that applies to the
/// domain, in table order. Two experiments are the same iff these objects are equal.
[[nodiscard]] nlohmann::ordered_json to_json(const Params& params);

/// The inverse of to_json (missing keys keep their defaults). Throws fbrl::InvalidArgument for a
/// key of the wrong type.
[[nodiscard]] Params params_from_json(const nlohmann::ordered_json& json);

/// Overrides that reproduce `json` exactly (every key of to_json except domain and agent).
[[nodiscard]] Overrides overrides_from_json(const nlohmann::ordered_json& json);

/// The value of the row `spec` in `params`, as text (for messages and tables).
[[nodiscard]] std::string value_text(const Params& params, const ParamSpec& spec);

}  // namespace fbrl::apps::experiment
