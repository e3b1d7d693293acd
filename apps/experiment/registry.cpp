// The registry's tables and factories. This is the one file to edit when a domain or an agent
// becomes available: see "Wiring" below.
#include "registry.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <new>
#include <set>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/collision_avoidance.hpp"
#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/domains/gridworld.hpp"
#include "fbrl/domains/pomdp_reader.hpp"
#include "fbrl/domains/pomdpx.hpp"
#include "fbrl/domains/rocksample.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/domains/sysadmin.hpp"
#include "fbrl/domains/tabular.hpp"
#include "fbrl/domains/tiger.hpp"
#include "fbrl/inference/particle_filter.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "fbrl/inference/resampling.hpp"
#include "fbrl/planning/agents.hpp"
#include "fbrl/planning/fba_pomcp.hpp"
#include "prior_file.hpp"
#include "test_models.hpp"

namespace fbrl::apps::experiment {
namespace {

constexpr RegistryEntry kDomains[] = {
    {"collision-avoidance", "Collision Avoidance (Luo et al.), W x H grid, obstacles"},
    {"gridworld", "Gridworld N x N with goal candidates and trap cells"},
    {"sysadmin", "SysAdmin: n machines on a ring or star, unknown topology"},
    {"rocksample", "RockSample(n, k) (Smith and Simmons), unknown sensor"},
    {"factored-tiger", "Tiger with k = 7 uninformative binary features"},
    {"tiger", "the classic Tiger problem (k = 0)"},
    {"coin", "built-in test domain: guess a biased coin", true},
};

constexpr RegistryEntry kAgents[] = {
    {"fba-pomcp",
     "FBA-POMCP: structure prior, importance sampling, MH-within-Gibbs reinvigoration"},
    {"knows-structure",
     "FBA-POMCP given the true structure (importance sampling, reinvigoration of counts)"},
    {"knows-structure-is", "FBA-POMCP given the true structure, importance sampling only"},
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

// A model file: with `p`, at the experiment's discount (else the file's, which must be > 0). Out
// of memory becomes one line naming the file and its size.
domains::FlatPomdp read_model_file(const std::string& path, const Params* p) {
  domains::PomdpReadOptions options;
  options.require_positive_discount = true;
  if (p != nullptr) {
    options.discount = p->discount;
    options.discount_overrides_file = true;
  }
  try {
    return domains::read_pomdp_file(path, options);
  } catch (const std::bad_alloc&) {
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(path, ec);
    throw Error("out of memory building the model of '" + path + "' (a file of " +
                (ec ? std::string("?") : std::to_string(bytes)) + " bytes)");
  }
}

// Does `name` end in `ext` (lower case), in any case?
bool has_extension(std::string_view name, std::string_view ext) {
  return name.size() > ext.size() &&
         std::equal(
             ext.begin(), ext.end(), name.end() - static_cast<std::ptrdiff_t>(ext.size()),
             [](char a, char b) { return a == std::tolower(static_cast<unsigned char>(b)); });
}

}  // namespace

std::span<const RegistryEntry> domain_entries() { return kDomains; }
std::span<const RegistryEntry> agent_entries() { return kAgents; }

bool is_model_file(std::string_view domain) {
  if (domain.empty() || contains(kDomains, domain) || is_pomdpx_file(domain)) return false;
  // The extension in any case (pomdp-solve's examples end in .POMDP), or any other existing file.
  if (has_extension(domain, ".pomdp")) return true;
  std::error_code ec;
  return std::filesystem::is_regular_file(std::filesystem::path(domain), ec);
}

// A .pomdpx name, or an existing file whose content is an XML document with a <pomdpx> root
// (PomdpX files are often called .xml): read by content, not by name.
bool is_pomdpx_file(std::string_view domain) {
  if (has_extension(domain, ".pomdpx")) return true;
  if (domain.empty() || contains(kDomains, domain)) return false;
  std::error_code ec;
  const std::filesystem::path path{std::string(domain)};
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  // Past a byte-order mark, blanks, the XML declaration, comments and a DOCTYPE: the root.
  std::size_t k = head.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  for (;;) {
    while (k < head.size() && std::isspace(static_cast<unsigned char>(head[k]))) ++k;
    if (head.compare(k, 2, "<?") == 0 || head.compare(k, 2, "<!") == 0) {
      const std::size_t end = head.find(head.compare(k, 4, "<!--") == 0 ? "-->" : ">", k + 2);
      if (end == std::string::npos) return false;
      k = end + 1;
      continue;
    }
    break;
  }
  return head.compare(k, 7, "<pomdpx") == 0 &&
         (k + 7 >= head.size() || !std::isalnum(static_cast<unsigned char>(head[k + 7])));
}

void check_domain(const std::string& domain) {
  if (is_model_file(domain) || is_pomdpx_file(domain)) {
    std::error_code ec;
    if (std::filesystem::is_directory(domain, ec))
      throw InvalidArgument("cannot read the model file '" + domain + "': it is a directory");
    std::ifstream in(domain);
    if (!in) throw InvalidArgument("cannot read the model file '" + domain + "'");
    return;
  }
  if (!contains(kDomains, domain))
    throw InvalidArgument("unknown domain '" + domain + "' (known: " + names_of(kDomains) +
                          ", or a .pomdp or .pomdpx file)");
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
  // RockSample(7, 8) needs about 30 moves to visit the rocks and leave: 50 steps.
  if (p.domain == "rocksample") p.horizon = 50;
}

namespace {
std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}
}  // namespace

void apply_derived_defaults(Params& p, const std::set<std::string>& explicit_names) {
  auto unset = [&](const char* name) { return explicit_names.count(name) == 0; };
  if (unset("horizon")) {
    if (p.domain == "collision-avoidance") p.horizon = std::max<std::int64_t>(1, p.ca_width - 1);
    if (p.domain == "coin") p.horizon = p.coin_flips;
  }
  if (is_model_file(p.domain) && unset("discount")) {
    p.discount = read_model_file(p.domain, nullptr).discount();
  }
  if (is_pomdpx_file(p.domain) && unset("discount")) {
    domains::PomdpxReadOptions options;
    options.tolerance = std::max(p.probability_tolerance, options.tolerance);
    p.discount = domains::read_pomdpx_file(p.domain, options).discount;
  }
  if (unset("exploration")) {
    p.exploration = reward_range(p);
    // The default comes from the domain's rewards: a range no planner can use is the domain's
    // fault, and is named as such (not as a bad --exploration, which was not given).
    if (!(p.exploration >= 0.0 && p.exploration <= 1e300))
      throw InvalidArgument("the rewards of '" + p.domain + "' span " + number_text(p.exploration) +
                            ", too wide for the default exploration constant (the reward range); "
                            "give --exploration, or scale the rewards");
  }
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
  if (p.domain == "sysadmin") return static_cast<double>(p.sa_machines);
  if (p.domain == "rocksample") return 20.0;
  if (p.domain == "coin") return 2.0;
  if (is_pomdpx_file(p.domain)) return make_factored_domain(p).reward_range;
  if (is_model_file(p.domain)) {
    const domains::FlatPomdp model = read_model_file(p.domain, &p);
    return std::max(model.max_reward() - model.min_reward(), 0.0);
  }
  return 1.0;
}

std::string domain_label(std::string_view domain) {
  if (domain == "collision-avoidance") return "Collision Avoidance";
  if (domain == "gridworld") return "Gridworld";
  if (domain == "sysadmin") return "SysAdmin";
  if (domain == "rocksample") return "RockSample";
  if (domain == "factored-tiger") return "Factored Tiger";
  if (domain == "tiger") return "Tiger";
  if (domain == "coin") return "Coin (test domain)";
  if (is_model_file(domain) || is_pomdpx_file(domain))
    return std::filesystem::path(domain).stem().string();
  return std::string(domain);
}

std::string agent_label(std::string_view agent) {
  if (agent == "fba-pomcp") return "FBA-POMCP";
  if (agent == "knows-structure") return "knows structure";
  if (agent == "knows-structure-is") return "knows structure (IS only)";
  if (agent == "no-reinvigoration") return "no reinvigoration";
  if (agent == "ba-pomcp") return "BA-POMCP";
  if (agent == "pomcp") return "POMCP (true model)";
  return std::string(agent);
}

// ---- Wiring ----------------------------------------------------------------------------------
// The paper's domains are fbrl::domains::FactoredDomain objects built from the domain group of
// `params`; the environment steps the true model (domains::DomainEnvironment) and the agents are
// planning::make_agent_by_name over the same domain, configured by the belief, reinvigoration
// and planner groups (agent_options below). A `.pomdp` file is a domains::FlatPomdp: the
// environment steps it, `pomcp` plans on it and `ba-pomcp` learns its T and O (the factored
// agents need a factored domain).

domains::FactoredDomain make_factored_domain(const Params& p) {
  if (is_pomdpx_file(p.domain)) {
    domains::PomdpxReadOptions options;
    options.discount = p.discount;
    options.discount_overrides_file = true;
    options.horizon = static_cast<int>(p.horizon);
    options.known_count = p.known_count;
    options.tolerance = std::max(p.probability_tolerance, options.tolerance);
    std::int64_t renormalised = 0;
    options.renormalised = &renormalised;
    domains::FactoredDomain d = domains::read_pomdpx_file(p.domain, options);
    static std::mutex warned_mutex;
    static std::set<std::string> warned;
    if (renormalised > 0) {
      const std::lock_guard lock(warned_mutex);
      if (warned.insert(p.domain).second)
        std::fprintf(stderr,
                     "fbrl: warning: '%s': %lld rows of probabilities sum to 1 only within "
                     "--probability-tolerance %g; they were renormalised\n",
                     p.domain.c_str(), static_cast<long long>(renormalised),
                     p.probability_tolerance);
    }
    if (!p.prior.empty()) {
      const domains::PriorSpec spec = read_prior_file(p.prior, d);
      try {
        domains::apply_prior_spec(d, spec);
      } catch (const InvalidArgument& e) {
        throw InvalidArgument("prior file '" + p.prior + "': " + e.what());
      }
    }
    return d;
  }
  if (p.domain == "tiger" || p.domain == "factored-tiger") {
    domains::TigerParams t;
    t.k = static_cast<int>(p.tiger_features);
    t.episodic = p.tiger_episodic;
    t.listen_accuracy = p.tiger_listen_accuracy;
    t.listen_reward = p.tiger_listen_reward;
    t.treasure_reward = p.tiger_treasure_reward;
    t.tiger_reward = p.tiger_penalty;
    t.prior_correct = p.tiger_prior_correct;
    t.edge_probability = p.tiger_edge_probability;
    t.prior_total = p.prior_total;
    t.known_count = p.known_count;
    t.discount = p.discount;
    t.horizon = static_cast<int>(p.horizon);
    return domains::make_tiger(t);
  }
  if (p.domain == "collision-avoidance") {
    domains::CollisionAvoidanceParams c;
    c.width = static_cast<int>(p.ca_width);
    c.height = static_cast<int>(p.ca_height);
    c.num_obstacles = static_cast<int>(p.ca_obstacles);
    c.obstacle_stay = p.ca_obstacle_stay;
    c.observation_sd = p.ca_observation_sd;
    c.move_reward = p.ca_move_reward;
    c.collision_reward = p.ca_collision_reward;
    c.prior_stay = p.ca_prior_stay;
    c.prior_total = p.prior_total;
    c.known_count = p.known_count;
    c.discount = p.discount;
    c.horizon = static_cast<int>(p.horizon);
    return domains::make_collision_avoidance(c);
  }
  if (p.domain == "sysadmin") {
    domains::SysAdminParams s;
    s.machines = static_cast<int>(p.sa_machines);
    s.topology = p.sa_topology;
    s.prior_total = p.prior_total;
    s.known_count = p.known_count;
    s.discount = p.discount;
    s.horizon = static_cast<int>(p.horizon);
    return domains::make_sysadmin(s);
  }
  if (p.domain == "rocksample") {
    domains::RockSampleParams r;
    r.size = static_cast<int>(p.rs_size);
    r.rocks = static_cast<int>(p.rs_rocks);
    r.distance_buckets = static_cast<int>(p.rs_distance_buckets);
    r.prior_accuracy = p.rs_prior_accuracy;
    r.prior_total = p.prior_total;
    r.known_count = p.known_count;
    r.discount = p.discount;
    r.horizon = static_cast<int>(p.horizon);
    return domains::make_rocksample(r);
  }
  if (p.domain == "gridworld") {
    domains::GridworldParams g;
    g.size = static_cast<int>(p.grid_size);
    g.success = p.grid_success;
    g.trap_success = p.grid_trap_success;
    g.goal_reward = p.grid_goal_reward;
    g.prior_success = p.grid_prior_success;
    g.prior_total = p.prior_total;
    g.known_count = p.known_count;
    g.discount = p.discount;
    g.horizon = static_cast<int>(p.horizon);
    return domains::make_gridworld(g);
  }
  throw InvalidArgument("domain '" + p.domain + "' is not a factored domain");
}

bool is_factored(std::string_view domain) {
  return domain == "tiger" || domain == "factored-tiger" || domain == "collision-avoidance" ||
         domain == "gridworld" || domain == "sysadmin" || domain == "rocksample" ||
         is_pomdpx_file(domain);
}

namespace {

planning::AgentOptions agent_options(const Params& p) {
  planning::AgentOptions o;
  o.particles = static_cast<std::size_t>(p.particles);
  o.planner.exploration = p.exploration;
  o.planner.max_depth = static_cast<int>(p.search_depth);
  o.planner.simulations = p.simulations;
  o.planner.time_limit_seconds = p.planning_seconds;
  o.planner.cpu_time_limit_seconds = p.planning_cpu_seconds;
  o.planner.reuse_tree = p.tree_reuse;
  o.planner.max_nodes = static_cast<std::size_t>(p.max_nodes);
  o.planner.observation_widening = p.observation_widening;
  o.planner.observation_widening_exponent = p.observation_widening_exponent;
  o.horizon = static_cast<int>(p.horizon);
  o.filter.scheme = inference::parse_resampling_scheme(p.resampling);
  o.filter.when = p.resample_when == "ess-below" ? inference::ResampleWhen::ess_below
                  : p.resample_when == "never"   ? inference::ResampleWhen::never
                                                 : inference::ResampleWhen::every_step;
  o.filter.ess_threshold = p.resample_ess;
  o.filter.parallel_block = static_cast<std::size_t>(p.filter_block);
  o.condition_on_reward = p.condition_on_reward;
  o.threshold = p.threshold;
  o.reinvigoration.chains = static_cast<int>(p.mcmc_chains);
  o.reinvigoration.burn_in = static_cast<int>(p.mcmc_burn_in);
  o.reinvigoration.thinning = static_cast<int>(p.mcmc_thinning);
  o.reinvigoration.draws_per_iteration = static_cast<int>(p.mcmc_draws);
  o.reinvigoration.gibbs.graph_moves_per_iteration = static_cast<int>(p.mcmc_graph_moves);
  o.reinvigoration.gibbs.parameters = p.mcmc_parameters == "expected-counts"
                                          ? inference::ParameterUpdate::expected_counts
                                          : inference::ParameterUpdate::dirichlet_draw;
  o.reinvigoration.start = p.mcmc_start == "prior-sample" ? inference::ChainStart::prior_sample
                           : p.mcmc_start == "prior-required"
                               ? inference::ChainStart::prior_required
                               : inference::ChainStart::particles;
  o.reinvigoration.persistent = p.mcmc_persistent;
  o.reinvigoration.warm_burn_in = static_cast<int>(p.mcmc_warm_burn_in);
  o.reinvigoration.resample_chains = p.mcmc_resample_chains;
  if (p.mcmc_episodes == 1) {
    throw InvalidArgument(
        "--mcmc-episodes 1: a block of the current episode alone never redraws the others; use 0 "
        "(every episode) or at least 2");
  }
  o.reinvigoration.gibbs.episodes_per_iteration = static_cast<int>(p.mcmc_episodes);
  o.reinvigoration.gibbs.symmetry_moves_per_iteration = static_cast<int>(p.mcmc_symmetry_moves);
  o.reinvigoration.gibbs.variant = p.mcmc_variant == "original" ? inference::McmcVariant::original
                                                                : inference::McmcVariant::exact;
  o.reinvigoration.gibbs.state_sampler = inference::parse_state_sampler(p.mcmc_state_sampler);
  o.reinvigoration.gibbs.pgas_particles = static_cast<int>(p.mcmc_pgas_particles);
  o.reinvigoration.trigger = inference::parse_reinvigoration_trigger(p.trigger);
  o.reinvigoration.lineage_fraction = p.lineage_fraction;
  o.counts = planning::parse_fba_counts(p.counts);
  o.record_reinvigorations = true;  // the runner writes them to reinvigorations.jsonl
  return o;
}

// The true world of a factored domain. Owns the domain (DomainEnvironment points into it).
class FactoredEnvironment final : public planning::Environment {
 public:
  explicit FactoredEnvironment(domains::FactoredDomain domain)
      : domain_(std::make_unique<const domains::FactoredDomain>(std::move(domain))),
        env_(*domain_) {}
  void reset(bn::Rng& rng) override { env_.reset(rng); }
  planning::EnvironmentStep step(int action, bn::Rng& rng) override {
    const domains::ObservedStep s = env_.step(action, rng);
    return {s.observation, s.reward, s.terminal};
  }
  [[nodiscard]] int num_actions() const override { return env_.num_actions(); }
  [[nodiscard]] double discount() const override { return env_.discount(); }

 private:
  std::unique_ptr<const domains::FactoredDomain> domain_;
  domains::DomainEnvironment env_;
};

// The true world of a `.pomdp` file.
class FlatEnvironment final : public planning::Environment {
 public:
  explicit FlatEnvironment(std::shared_ptr<const domains::FlatPomdp> model)
      : model_(std::move(model)) {}
  void reset(bn::Rng& rng) override { state_ = model_->sample_start(rng); }
  planning::EnvironmentStep step(int action, bn::Rng& rng) override {
    if (action < 0 || action >= model_->num_actions())
      throw InvalidArgument("action " + std::to_string(action) + " is outside 0.." +
                            std::to_string(model_->num_actions() - 1));
    const auto s = model_->step(state_, action, rng);
    return {s.observation, s.reward, s.terminal};
  }
  [[nodiscard]] int num_actions() const override { return model_->num_actions(); }
  [[nodiscard]] double discount() const override { return model_->discount(); }

 private:
  std::shared_ptr<const domains::FlatPomdp> model_;
  int state_ = 0;
};

}  // namespace

std::unique_ptr<planning::Environment> make_environment(const std::string& domain,
                                                        const Params& params) {
  check_domain(domain);
  if (domain == "coin") return make_coin_environment(params);
  if (is_model_file(domain))
    return std::make_unique<FlatEnvironment>(
        std::make_shared<const domains::FlatPomdp>(read_model_file(domain, &params)));
  if (is_factored(domain))
    return std::make_unique<FactoredEnvironment>(make_factored_domain(params));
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
  if (is_model_file(domain)) {
    // A flat model file has neither preferred actions nor a leaf value.
    const planning::RolloutKind rollout = planning::parse_rollout_kind(params.rollout);
    if (rollout == planning::RolloutKind::preferred) throw planning::no_preferred_actions(domain);
    if (rollout == planning::RolloutKind::value) throw planning::no_leaf_value(domain);
    if (agent == "pomcp")
      return planning::make_flat_known_model_agent(
          std::make_shared<const domains::FlatPomdp>(read_model_file(domain, &params)),
          agent_options(params));
    if (agent == "ba-pomcp") {
      auto truth = std::make_shared<const domains::FlatPomdp>(read_model_file(domain, &params));
      const domains::TabularPrior prior =
          params.prior_pomdp.empty()
              ? domains::make_tabular_prior(*truth, params.prior_total)
              : domains::make_tabular_prior(read_model_file(params.prior_pomdp, &params),
                                            params.prior_total);
      if (prior.num_states != truth->num_states() || prior.num_actions != truth->num_actions() ||
          prior.num_observations != truth->num_observations()) {
        throw InvalidArgument(
            "--prior-pomdp '" + params.prior_pomdp + "' has " + std::to_string(prior.num_states) +
            " states, " + std::to_string(prior.num_actions) + " actions and " +
            std::to_string(prior.num_observations) + " observations; '" + domain + "' has " +
            std::to_string(truth->num_states()) + ", " + std::to_string(truth->num_actions()) +
            " and " + std::to_string(truth->num_observations()));
      }
      return planning::make_flat_ba_pomcp_agent(std::move(truth), prior, agent_options(params));
    }
    throw InvalidArgument("agent '" + agent +
                          "' needs a factored domain (a built-in one or a "
                          ".pomdpx file); '" +
                          domain +
                          "' is a flat model in Cassandra's format "
                          "(agents there: pomcp, ba-pomcp)");
  }
  if (is_factored(domain)) {
    const domains::FactoredDomain model = make_factored_domain(params);
    planning::AgentOptions options = agent_options(params);
    options.rollout =
        planning::DomainRollout::of(planning::parse_rollout_kind(params.rollout), model);
    return planning::make_agent_by_name(
        agent, model, options,
        [](const domains::FactoredDomain& d) { return domains::make_tabular_prior(d); });
  }
  not_available("agent '" + agent + "'");
}

}  // namespace fbrl::apps::experiment

namespace fbrl::apps::experiment {
namespace {

// Bytes of the estimate's parts. A table cell is a double; a particle lives in the belief and in
// the resampling buffer (two copies) plus its weight; a vector costs its three pointers and the
// allocator's header beside its elements.
constexpr double kCell = 8.0;
constexpr double kVector = 24.0 + 16.0;

void add_part(MemoryEstimate& e, double bytes, const std::string& what) {
  e.bytes += bytes;
  if (bytes > e.largest_bytes) {
    e.largest_bytes = bytes;
    e.largest = what;
  }
}

bool learns_structure(const std::string& agent) {
  return agent == "fba-pomcp" || agent == "no-reinvigoration" || agent == "knows-structure" ||
         agent == "knows-structure-is";
}

// The search tree: at most one new node per simulation and step (kept across steps with
// --tree-reuse, bounded by --max-nodes), each with one entry per action.
void add_tree(MemoryEstimate& e, const Params& p, int actions) {
  double nodes = static_cast<double>(p.simulations) + 1.0;
  if (p.tree_reuse) nodes *= 2.0;
  if (p.max_nodes > 0) nodes = std::min(nodes, static_cast<double>(p.max_nodes));
  add_part(e, nodes * (16.0 + 24.0 * actions), "the search tree (--simulations)");
}

// `bytes_each` is copied with the particle; `owned_each` (its own counts) is not.
void add_particles(MemoryEstimate& e, const Params& p, double bytes_each, double owned_each = 0.0,
                   const std::string& what = "the belief's particles (--particles)") {
  add_part(e, static_cast<double>(p.particles) * (2.0 * bytes_each + owned_each + 8.0), what);
}

// The flat model BA-POMCP learns: its dense start distribution over every joint state, and the
// sparse counts of the prior and of the particles' shared copy (at most the tabulation's entry
// limit, 12 bytes an entry with its index); on a factored domain also every joint state's
// decoded features (`features` ints each, for the known reward and terminal functions).
void add_flat_counts(MemoryEstimate& e, double states, double actions, double observations,
                     double features = 0.0) {
  const double entries = std::min(states * actions * (states + observations), 50e6);
  add_part(e, states * (kCell + 4.0 * features) + 2.0 * entries * 12.0,
           "BA-POMCP's flat model (" +
               std::to_string(static_cast<long long>(std::min(states, 9e18))) + " joint states)");
}

double table_cells(const bn::Network& net) {
  double cells = 0.0;
  for (int j = 0; j < net.num_outputs(); ++j)
    cells += static_cast<double>(net.table(j).num_configs()) * net.table(j).cardinality();
  return cells;
}

// The largest tables the agent's learned nodes may need: the required parents and, within the
// node's in-degree bound, the candidates (or prior parents) of the largest cardinalities.
double learned_cells(const domains::FactoredDomain& d) {
  double cells = 0.0;
  for (int a = 0; a < d.num_actions; ++a) {
    const bn::Network& net = d.prior_model[static_cast<std::size_t>(a)];
    const bn::TwoSliceStructure& st = net.structure();
    const auto& prior = d.structure_prior[static_cast<std::size_t>(a)];
    for (int j = 0; j < st.num_outputs(); ++j) {
      if (!d.learned[static_cast<std::size_t>(a)][static_cast<std::size_t>(j)]) continue;
      std::set<int> required;
      for (const auto& edge : prior.required())
        if (edge.child == j) required.insert(edge.parent);
      std::set<int> optional(st.parents(j).begin(), st.parents(j).end());
      for (const auto& edge : prior.candidates())
        if (edge.child == j) optional.insert(edge.parent);
      std::vector<double> sizes;
      for (int q : optional)
        if (required.count(q) == 0) sizes.push_back(st.cardinality(q));
      std::sort(sizes.begin(), sizes.end(), std::greater<>());
      const std::size_t bound = static_cast<std::size_t>(prior.max_in_degree(j));
      const std::size_t room = bound > required.size() ? bound - required.size() : 0;
      double c = st.cardinality(st.num_inputs() + j);
      for (int q : required) c *= st.cardinality(q);
      for (std::size_t k = 0; k < std::min(room, sizes.size()); ++k) c *= sizes[k];
      cells += c;
    }
  }
  return cells;
}

void add_factored(MemoryEstimate& e, const Params& p, const domains::FactoredDomain& d) {
  double cells = 0.0;
  for (const auto& net : d.true_model) cells += table_cells(net);
  for (const auto& net : d.prior_model) cells += table_cells(net);
  // The environment's domain, the agent's, and the one the runner builds to check them.
  add_part(e, 3.0 * cells * kCell, "the domain's tables");
  const int n = d.num_state_features();
  const int m = d.num_observation_features();
  const double values = kVector + 4.0 * (2 * n + m);  // [s, s', o]
  if (p.agent == "ba-pomcp") {
    double states = 1.0;
    for (int c : d.state_space.cardinalities()) states *= c;
    double observations = 1.0;
    for (int c : d.observation_space.cardinalities()) observations *= c;
    add_flat_counts(e, states, d.num_actions, observations, n);
    add_particles(e, p, 48.0);
  } else if (learns_structure(p.agent)) {
    // The counts of the learned nodes: a particle shares them until it is updated, then holds
    // its own copy of the updated action's block (at most every action's, every candidate parent
    // present), and the pool that clones reuse keeps about as much again.
    add_particles(e, p, values + kVector + 16.0 * d.num_actions, 2.0 * learned_cells(d) * kCell,
                  "the belief's particles (--particles) and their learned counts (the domain's "
                  "size)");
  } else {
    add_particles(e, p, values);
  }
  add_tree(e, p, d.num_actions);
}

}  // namespace

double physical_memory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page = ::sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 0.0;
}

MemoryEstimate estimate_memory(const Params& p, double limit) {
  MemoryEstimate e;
  if (p.domain == "coin") return e;
  if (p.domain == "gridworld") {
    // x' and y' given (x, y) have N^3 cells each, per action, in the true and the prior model:
    // counted before they are built. The goals are at most 2N + 2 cells.
    const double size = static_cast<double>(p.grid_size);
    const double goals = 2.0 * size + 2.0;
    const double cells = 4.0 * 2.0 * (2.0 * size * size * size + 2.0 * size * size + 2 * goals);
    if (cells * kCell > limit) {
      add_part(e, cells * kCell, "the domain's tables (--grid-size: N^3 cells per action)");
      return e;
    }
  }
  if (is_model_file(p.domain)) {
    const domains::FlatPomdp model = read_model_file(p.domain, &p);
    const double s = model.num_states();
    const double a = model.num_actions();
    const double o = model.num_observations();
    add_part(e, 3.0 * s * a * (s + o + 1.0) * kCell, "the model's tables");
    if (p.agent == "ba-pomcp") add_flat_counts(e, s, a, o);
    add_particles(e, p, 48.0);
    add_tree(e, p, model.num_actions());
    return e;
  }
  if (is_factored(p.domain)) add_factored(e, p, make_factored_domain(p));
  return e;
}

}  // namespace fbrl::apps::experiment
