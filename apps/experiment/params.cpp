#include "params.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <set>
#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/sysadmin.hpp"
#include "registry.hpp"

namespace fbrl::apps::experiment {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The paper's domains: the parameters of their priors apply to all of them.
const std::vector<std::string_view> kPaperDomains = {"tiger", "factored-tiger",
                                                     "collision-avoidance", "gridworld"};
const std::vector<std::string_view> kTiger = {"tiger", "factored-tiger"};
const std::vector<std::string_view> kCollision = {"collision-avoidance"};
const std::vector<std::string_view> kGrid = {"gridworld"};
const std::vector<std::string_view> kSysAdmin = {"sysadmin"};
const std::vector<std::string_view> kRockSample = {"rocksample"};
const std::vector<std::string_view> kCoin = {"coin"};
// A domains entry that stands for every `.pomdp` file.
constexpr std::string_view kModelFiles = "*.pomdp";
// A domains entry that stands for every `.pomdpx` file.
constexpr std::string_view kPomdpxFiles = "*.pomdpx";
const std::vector<std::string_view> kKnownCountDomains = {
    "tiger",    "factored-tiger", "collision-avoidance", "gridworld",
    "sysadmin", "rocksample",     kPomdpxFiles};
const std::vector<std::string_view> kPriorDomains = {
    "tiger",      "factored-tiger", "collision-avoidance", "gridworld", "sysadmin",
    "rocksample", kModelFiles};

ParamSpec row(std::string_view name, std::string_view group, std::string_view help,
              ParamMember member, double min, double max, bool min_open = false,
              bool max_open = false, std::vector<std::string_view> domains = {}) {
  ParamSpec s;
  s.name = name;
  s.group = group;
  s.help = help;
  s.member = member;
  s.min = min;
  s.max = max;
  s.min_open = min_open;
  s.max_open = max_open;
  s.domains = std::move(domains);
  return s;
}

ParamSpec text_row(std::string_view name, std::string_view group, std::string_view help,
                   std::string Params::*member, std::vector<std::string_view> choices,
                   std::vector<std::string_view> domains = {}) {
  ParamSpec s;
  s.name = name;
  s.group = group;
  s.help = help;
  s.member = member;
  s.choices = std::move(choices);
  s.domains = std::move(domains);
  return s;
}

ParamSpec bool_row(std::string_view name, std::string_view group, std::string_view help,
                   bool Params::*member, std::vector<std::string_view> domains = {}) {
  ParamSpec s;
  s.name = name;
  s.group = group;
  s.help = help;
  s.member = member;
  s.domains = std::move(domains);
  return s;
}

// THE table. Add a parameter here and as a member of Params; nothing else has to change.
std::vector<ParamSpec> make_specs() {
  using P = Params;
  const double big = 1e300;
  return {
      // experiment
      row("runs", "experiment", "independent runs, each starting from the prior", &P::runs, 1, big),
      row("episodes", "experiment", "episodes per run (the model belief carries over)",
          &P::episodes, 1, big),
      row("seed", "experiment", "root seed; run i uses derive_seed(seed, i)", &P::seed, 0, kInf),
      row("horizon", "experiment",
          "maximum real steps per episode (default 30; Collision Avoidance: width - 1)",
          &P::horizon, 1, big),
      row("discount", "experiment", "discount factor gamma, in (0, 1]", &P::discount, 0, 1, true),
      // domain
      row("tiger_features", "domain", "uninformative binary features k (tiger: 0, factored: 7)",
          &P::tiger_features, 0, 30, false, false, kTiger),
      row("tiger_listen_accuracy", "domain", "P(observation = tiger side | listen)",
          &P::tiger_listen_accuracy, 0, 1, false, false, kTiger),
      bool_row("tiger_episodic", "domain", "opening a door ends the episode (else: reset)",
               &P::tiger_episodic, kTiger),
      row("tiger_listen_reward", "domain", "reward of listening", &P::tiger_listen_reward, -big,
          big, false, false, kTiger),
      row("tiger_treasure_reward", "domain", "reward of opening the door without the tiger",
          &P::tiger_treasure_reward, -big, big, false, false, kTiger),
      row("tiger_penalty", "domain", "reward of opening the tiger's door", &P::tiger_penalty, -big,
          big, false, false, kTiger),
      row("tiger_prior_correct", "domain", "p0: prior fraction of correct counts of o | listen",
          &P::tiger_prior_correct, 0, 1, false, false, kTiger),
      row("tiger_edge_probability", "domain",
          "structure prior: probability of each edge feature -> o | listen (the paper: 1/2)",
          &P::tiger_edge_probability, 0, 1, true, true, kTiger),
      row("ca_width", "domain", "Collision Avoidance grid width W", &P::ca_width, 2, 1000, false,
          false, kCollision),
      row("ca_height", "domain", "Collision Avoidance grid height H (odd)", &P::ca_height, 1, 1000,
          false, false, kCollision),
      row("ca_obstacles", "domain", "obstacles (obstacle i lives in column i)", &P::ca_obstacles, 1,
          1000, false, false, kCollision),
      row("ca_obstacle_stay", "domain", "true probability that an obstacle stays",
          &P::ca_obstacle_stay, 0, 1, false, false, kCollision),
      row("ca_observation_sd", "domain", "standard deviation of the obstacle observation noise",
          &P::ca_observation_sd, 0, big, true, false, kCollision),
      row("ca_move_reward", "domain", "reward of moving up or down", &P::ca_move_reward, -big, big,
          false, false, kCollision),
      row("ca_collision_reward", "domain", "reward of a collision", &P::ca_collision_reward, -big,
          big, false, false, kCollision),
      row("ca_prior_stay", "domain", "prior probability that an obstacle stays", &P::ca_prior_stay,
          0, 1, false, false, kCollision),
      row("sa_machines", "domain", "SysAdmin: number of machines", &P::sa_machines, 2,
          domains::kSysAdminMaxMachines, false, false, kSysAdmin),
      text_row("sa_topology", "domain", "SysAdmin: network topology", &P::sa_topology,
               {"ring", "star"}, kSysAdmin),
      row("rs_size", "domain", "RockSample: grid size n", &P::rs_size, 2, 30, false, false,
          kRockSample),
      row("rs_rocks", "domain", "RockSample: number of rocks k", &P::rs_rocks, 1, 16, false, false,
          kRockSample),
      row("rs_distance_buckets", "domain",
          "RockSample: buckets of the distance to the checked rock (the sensor's parent)",
          &P::rs_distance_buckets, 1, 16, false, false, kRockSample),
      row("rs_prior_accuracy", "domain",
          "RockSample: the prior's probability that the sensor reads a rock correctly",
          &P::rs_prior_accuracy, 0, 1, false, false, kRockSample),
      row("grid_size", "domain", "Gridworld size N", &P::grid_size, 3, 1000, false, false, kGrid),
      row("grid_success", "domain", "true probability that a move succeeds off the traps",
          &P::grid_success, 0, 1, false, false, kGrid),
      row("grid_trap_success", "domain", "true probability that a move succeeds on a trap",
          &P::grid_trap_success, 0, 1, false, false, kGrid),
      row("grid_goal_reward", "domain", "reward on the goal", &P::grid_goal_reward, -big, big,
          false, false, kGrid),
      row("grid_prior_success", "domain", "prior success probability of a move (every cell)",
          &P::grid_prior_success, 0, 1, false, false, kGrid),
      row("prior_total", "domain", "total prior count C of each learned CPT row", &P::prior_total,
          0, big, true, false, kPriorDomains),
      text_row("prior_pomdp", "domain",
               "ba-pomcp on a .pomdp file: the file whose T and O are the prior's means (default: "
               "the domain file itself)",
               &P::prior_pomdp, {}, {kModelFiles}),
      text_row("prior", "domain",
               "a .pomdpx domain: the prior file (JSON, see docs/domains.md) naming the learned "
               "nodes (default: none, every node known)",
               &P::prior, {}, {kPomdpxFiles}),
      row("known_count", "domain", "prior count of the CPTs the agent knows", &P::known_count, 0,
          big, true, false, kKnownCountDomains),
      row("probability_tolerance", "domain",
          "a .pomdpx domain: how far a row of probabilities may sum from 1; rows off by more "
          "than 1e-5 but within it are renormalised, with a warning",
          &P::probability_tolerance, 0, 0.5, true, false, {kPomdpxFiles}),
      row("coin_bias", "domain", "built-in test domain: probability of heads", &P::coin_bias, 0, 1,
          false, false, kCoin),
      row("coin_flips", "domain", "built-in test domain: flips per episode", &P::coin_flips, 1, big,
          false, false, kCoin),
      // belief
      row("particles", "belief", "particles of the belief", &P::particles, 1, big),
      text_row("resampling", "belief", "resampling scheme", &P::resampling,
               {"multinomial", "stratified", "systematic"}),
      text_row("resample_when", "belief", "when to resample", &P::resample_when,
               {"every-step", "ess-below", "never"}),
      row("resample_ess", "belief", "ess-below: resample when ESS < this fraction of particles",
          &P::resample_ess, 0, 1),
      row("filter_block", "belief",
          "particles per parallel block of a belief update (0: serial; the result depends on it, "
          "not on threads)",
          &P::filter_block, 0, big),
      bool_row("condition_on_reward", "belief", "use the observed reward as evidence",
               &P::condition_on_reward),
      // reinvigoration
      row("threshold", "reinvigoration",
          "reinvigorate when the log-likelihood since the last one drops below this (< 0)",
          &P::threshold, -kInf, 0, true, true),
      text_row(
          "trigger", "reinvigoration",
          "when to reinvigorate: log-likelihood (the paper's, and the Figure 1 presets': log L "
          "since the last one below --threshold), log-likelihood-per-feature (the threshold "
          "times the number of observation features: as often with 50 noisy signals as with "
          "one), lineages (fewer than --lineage-fraction of the particles "
          "descend from distinct particles of the last one)",
          &P::trigger, {"log-likelihood", "log-likelihood-per-feature", "lineages"}),
      row("lineage_fraction", "reinvigoration",
          "--trigger lineages: reinvigorate when fewer than this fraction of the particles "
          "descend from distinct particles of the last reinvigoration",
          &P::lineage_fraction, 0, 1, true, false),
      row("mcmc_chains", "reinvigoration", "MH-within-Gibbs chains per reinvigoration",
          &P::mcmc_chains, 1, big),
      row("mcmc_burn_in", "reinvigoration", "iterations discarded at the start of each chain",
          &P::mcmc_burn_in, 0, big),
      row("mcmc_thinning", "reinvigoration", "iterations between two particles of a chain",
          &P::mcmc_thinning, 1, big),
      row("mcmc_draws", "reinvigoration",
          "particles per recorded iteration: sequence sets drawn from one forward pass (1: plain "
          "chain; more: cheaper, correlated)",
          &P::mcmc_draws, 1, 1e6),
      row("mcmc_graph_moves", "reinvigoration", "MH graph proposals per Gibbs iteration",
          &P::mcmc_graph_moves, 0, big),
      text_row("mcmc_parameters", "reinvigoration",
               "CPTs of a Gibbs step: a Dirichlet draw (exact) or the expected counts (paper)",
               &P::mcmc_parameters, {"dirichlet-draw", "expected-counts"}),
      text_row("mcmc_start", "reinvigoration", "where chains start", &P::mcmc_start,
               {"particles", "prior-sample", "prior-required"}),
      bool_row("mcmc_persistent", "reinvigoration",
               "keep the chains between reinvigorations and extend them with the new steps (false: "
               "every reinvigoration starts cold)",
               &P::mcmc_persistent),
      row("mcmc_warm_burn_in", "reinvigoration",
          "iterations discarded after extending a kept chain, before its first particle",
          &P::mcmc_warm_burn_in, 0, big),
      bool_row("mcmc_resample_chains", "reinvigoration",
               "resample the kept chains by the likelihood of the new observations when it is "
               "uneven (resample-move)",
               &P::mcmc_resample_chains),
      row("mcmc_episodes", "reinvigoration",
          "episodes whose sequences one Gibbs iteration redraws: the current one and k - 1 drawn "
          "at random (0: every episode; 1 is refused)",
          &P::mcmc_episodes, 0, big),
      row("mcmc_symmetry_moves", "reinvigoration",
          "exact symmetry moves per Gibbs iteration: relabel a hidden feature's values or swap two "
          "features in every episode (0: off; none are made where the model has no symmetry)",
          &P::mcmc_symmetry_moves, 0, big),
      text_row("mcmc_variant", "reinvigoration",
               "the reinvigoration sampler: exact MH-within-Gibbs chains, or the published "
               "sampler's bookkeeping (original: one chain, a particle per accepted graph move)",
               &P::mcmc_variant, {"exact", "original"}),
      text_row("mcmc_state_sampler", "reinvigoration",
               "how a Gibbs iteration redraws the hidden state sequences: flat FFBS over the joint "
               "state, blocked Gibbs over the state features, pgas (conditional SMC with ancestor "
               "sampling; neither forms the joint state), or auto (flat while its kernels stay "
               "under 2^22 nonzeros, else blocked, else pgas)",
               &P::mcmc_state_sampler, {"flat", "blocked", "pgas", "auto"}),
      row("mcmc_pgas_particles", "reinvigoration",
          "particles per episode of --mcmc-state-sampler pgas (one is the current sequence)",
          &P::mcmc_pgas_particles, 2, big),
      // planner
      row("simulations", "planner", "POMCP simulations per real step", &P::simulations, 1, big),
      row("planning_seconds", "planner", "wall-clock budget per step in seconds (0: none)",
          &P::planning_seconds, 0, big),
      row("planning_cpu_seconds", "planner",
          "budget per step in the planning thread's CPU time, in seconds (0: none); with "
          "several budgets the first reached stops the search",
          &P::planning_cpu_seconds, 0, big),
      row("exploration", "planner", "UCB exploration constant c (default: the reward range)",
          &P::exploration, 0, big),
      row("search_depth", "planner", "depth limit of a simulation (default: the horizon)",
          &P::search_depth, 1, big),
      text_row("rollout", "planner",
               "rollout policy: uniform over the legal actions, preferred (the domain's "
               "preferred actions of the simulated state: rocksample, gridworld), or value (no "
               "rollout: the domain's value of the leaf's state: rocksample)",
               &P::rollout, {"uniform", "preferred", "value"}),
      bool_row("tree_reuse", "planner", "keep the search subtree after the real step",
               &P::tree_reuse),
      row("max_nodes", "planner", "cap on search-tree nodes (0: none)", &P::max_nodes, 0, big),
      row("observation_widening", "planner",
          "observation widening k: an action node takes a new observation child only while its "
          "children number at most k N^alpha, else the simulation follows an existing one (0: "
          "off, every observation its own child)",
          &P::observation_widening, 0, big),
      row("observation_widening_exponent", "planner", "the alpha of --observation-widening",
          &P::observation_widening_exponent, 0, 1),
      text_row("counts", "planner",
               "counts in a simulation: incremental (Algorithm 2), frozen, root-sample", &P::counts,
               {"incremental", "frozen", "root-sample"}),
  };
}

std::string shortest(double x) {
  std::array<char, 64> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  (void)ec;
  return std::string(buf.data(), end);
}

std::string snake(std::string_view name) {
  std::string s(name);
  std::replace(s.begin(), s.end(), '-', '_');
  return s;
}

std::string range_text(const ParamSpec& s) {
  auto end_text = [](double v) {
    if (v <= -1e300) return std::string("-inf");
    if (v >= 1e300) return std::string("inf");
    return shortest(v);
  };
  return std::string(s.min_open ? "(" : "[") + end_text(s.min) + ", " + end_text(s.max) +
         (s.max_open || s.max >= 1e300 ? ")" : "]");
}

[[noreturn]] void bad_value(const ParamSpec& s, std::string_view value, std::string_view what) {
  throw InvalidArgument(flag_of(s) + ": " + std::string(what) + ", got '" + std::string(value) +
                        "'");
}

void check_range(const ParamSpec& s, double v, std::string_view text) {
  if (!std::isfinite(v)) bad_value(s, text, "expected a finite number");
  const bool low = s.min_open ? v <= s.min : v < s.min;
  const bool high = s.max_open ? v >= s.max : v > s.max;
  if (low || high) bad_value(s, text, "must be in " + range_text(s));
}

template <class T>
T parse_integer(const ParamSpec& s, std::string_view text) {
  T v{};
  const char* first = text.data();
  const char* last = first + text.size();
  auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec == std::errc() && ptr == last && !text.empty()) return v;
  // Not a plain integer of this type: accept an integral number such as 1e3, else say why.
  double d = 0;
  auto [p2, ec2] = std::from_chars(first, last, d);
  if (ec2 != std::errc() || p2 != last || text.empty() || d != std::floor(d))
    bad_value(s, text, "expected an integer");
  check_range(s, d, text);
  if (std::fabs(d) >= 9.2e18) bad_value(s, text, "out of range");
  return static_cast<T>(d);
}

double parse_double(const ParamSpec& s, std::string_view text) {
  double v = 0;
  const char* first = text.data();
  const char* last = first + text.size();
  if (!text.empty() && *first == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec != std::errc() || ptr != last || text.empty()) bad_value(s, text, "expected a number");
  if (std::isnan(v)) bad_value(s, text, "expected a number");
  return v;
}

bool parse_bool(const ParamSpec& s, std::string_view text) {
  std::string lower(text);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (std::string_view word : kTrueWords)
    if (lower == word) return true;
  for (std::string_view word : kFalseWords)
    if (lower == word) return false;
  bad_value(s, text, "expected true or false (or yes/no, on/off, 1/0; any case)");
}

void set_from_text(Params& p, const ParamSpec& s, std::string_view text) {
  std::visit(
      [&](auto member) {
        using T = std::remove_cvref_t<decltype(p.*member)>;
        if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint64_t>) {
          const T v = parse_integer<T>(s, text);
          check_range(s, static_cast<double>(v), text);
          p.*member = v;
        } else if constexpr (std::is_same_v<T, double>) {
          const double v = parse_double(s, text);
          check_range(s, v, text);
          p.*member = v;
        } else if constexpr (std::is_same_v<T, bool>) {
          p.*member = parse_bool(s, text);
        } else {
          p.*member = std::string(text);
        }
      },
      s.member);
}

void check_value(const Params& p, const ParamSpec& s) {
  std::visit(
      [&](auto member) {
        using T = std::remove_cvref_t<decltype(p.*member)>;
        if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint64_t> ||
                      std::is_same_v<T, double>) {
          check_range(s, static_cast<double>(p.*member), value_text(p, s));
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (!s.choices.empty() &&
              std::find(s.choices.begin(), s.choices.end(), p.*member) == s.choices.end()) {
            std::string list;
            for (auto c : s.choices) list += (list.empty() ? "" : ", ") + std::string(c);
            bad_value(s, p.*member, "must be one of " + list);
          }
        }
      },
      s.member);
}

}  // namespace

std::span<const ParamSpec> param_specs() {
  static const std::vector<ParamSpec> specs = make_specs();
  return specs;
}

const ParamSpec* find_param(std::string_view name) {
  const std::string key = snake(name);
  for (const auto& s : param_specs())
    if (s.name == key) return &s;
  return nullptr;
}

std::string flag_of(const ParamSpec& spec) {
  std::string f = "--" + std::string(spec.name);
  std::replace(f.begin(), f.end(), '_', '-');
  return f;
}

bool applies_to(const ParamSpec& spec, std::string_view domain) {
  if (spec.domains.empty()) return true;
  const std::string_view key = is_model_file(domain)    ? kModelFiles
                               : is_pomdpx_file(domain) ? kPomdpxFiles
                                                        : domain;
  return std::find(spec.domains.begin(), spec.domains.end(), key) != spec.domains.end();
}

std::string value_text(const Params& params, const ParamSpec& spec) {
  return std::visit(
      [&](auto member) -> std::string {
        using T = std::remove_cvref_t<decltype(params.*member)>;
        if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint64_t>) {
          return std::to_string(params.*member);
        } else if constexpr (std::is_same_v<T, double>) {
          return shortest(params.*member);
        } else if constexpr (std::is_same_v<T, bool>) {
          return params.*member ? "true" : "false";
        } else {
          return params.*member;
        }
      },
      spec.member);
}

Params resolve_params(const std::string& domain, const std::string& agent,
                      const Overrides& overrides, Applicability applicability) {
  check_domain(domain);
  check_agent(agent);
  Params p;
  p.domain = domain;
  p.agent = agent;
  apply_domain_preset(p);
  std::set<std::string> explicit_names;
  for (const auto& [name, value] : overrides) {
    const ParamSpec* s = find_param(name);
    if (s == nullptr) throw InvalidArgument("unknown parameter '" + name + "'");
    if (!applies_to(*s, domain)) {
      if (applicability == Applicability::kIgnore) continue;
      throw InvalidArgument(flag_of(*s) + " does not apply to domain '" + domain + "'");
    }
    set_from_text(p, *s, value);
    explicit_names.insert(std::string(s->name));
  }
  apply_derived_defaults(p, explicit_names);
  validate(p);
  return p;
}

void validate(const Params& params) {
  for (const auto& s : param_specs())
    if (applies_to(s, params.domain)) check_value(params, s);
}

nlohmann::ordered_json to_json(const Params& params) {
  nlohmann::ordered_json j;
  j["domain"] = params.domain;
  j["agent"] = params.agent;
  for (const auto& s : param_specs()) {
    if (!applies_to(s, params.domain)) continue;
    std::visit([&](auto member) { j[std::string(s.name)] = params.*member; }, s.member);
  }
  return j;
}

namespace {
// The trigger's parameter before `trigger` replaced it ("none" | "observation-features"); still
// read, so that experiments written then resume and plot.
constexpr std::string_view kLegacyThresholdScale = "threshold_scale";
}  // namespace

Params params_from_json(const nlohmann::ordered_json& json) {
  if (!json.is_object()) throw InvalidArgument("experiment parameters: expected a JSON object");
  Params p;
  for (const auto& item : json.items()) {
    // Named references, not a structured binding: lambdas below capture them (clang 14 cannot
    // capture structured bindings).
    const std::string& key = item.key();
    const nlohmann::ordered_json& value = item.value();
    auto wrong = [&](const char* what) {
      throw InvalidArgument("experiment parameter '" + key + "': expected " + what + ", got " +
                            value.dump());
    };
    if (key == "domain" || key == "agent") {
      if (!value.is_string()) wrong("a string");
      (key == "domain" ? p.domain : p.agent) = value.get<std::string>();
      continue;
    }
    if (key == kLegacyThresholdScale) {  // configs written before --trigger
      if (!value.is_string() || (value != "none" && value != "observation-features")) {
        wrong("\"none\" or \"observation-features\"");
      }
      p.trigger = value == "none" ? "log-likelihood" : "log-likelihood-per-feature";
      continue;
    }
    const ParamSpec* s = find_param(key);
    if (s == nullptr) throw InvalidArgument("unknown experiment parameter '" + key + "'");
    std::visit(
        [&](auto member) {
          using T = std::remove_cvref_t<decltype(p.*member)>;
          if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint64_t>) {
            if (!value.is_number_integer()) wrong("an integer");
            p.*member = value.get<T>();
          } else if constexpr (std::is_same_v<T, double>) {
            if (!value.is_number()) wrong("a number");
            p.*member = value.get<double>();
          } else if constexpr (std::is_same_v<T, bool>) {
            if (!value.is_boolean()) wrong("true or false");
            p.*member = value.get<bool>();
          } else {
            if (!value.is_string()) wrong("a string");
            p.*member = value.get<std::string>();
          }
        },
        s->member);
  }
  return p;
}

Overrides overrides_from_json(const nlohmann::ordered_json& json) {
  const Params p = params_from_json(json);
  Overrides o;
  for (const auto& [key, value] : json.items()) {
    if (key == "domain" || key == "agent") continue;
    const std::string_view name =
        key == kLegacyThresholdScale ? std::string_view("trigger") : std::string_view(key);
    o[snake(name)] = value_text(p, *find_param(name));
  }
  return o;
}

}  // namespace fbrl::apps::experiment
