#include "fbrl/planning/agents.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace fbrl::planning {

void validate(const AgentOptions& options) {
  if (options.particles == 0) throw InvalidArgument("AgentOptions.particles must be >= 1");
  if (options.horizon < 0) {
    throw InvalidArgument("AgentOptions.horizon must be >= 0 (0 = none), got " +
                          std::to_string(options.horizon));
  }
  if (std::isnan(options.threshold)) throw InvalidArgument("AgentOptions.threshold is NaN");
}

namespace detail {
void check_action(const char* agent, int action, int num_actions) {
  if (action < 0 || action >= num_actions) {
    throw InvalidArgument(std::string(agent) + ": action " + std::to_string(action) +
                          " outside [0, " + std::to_string(num_actions) + ")");
  }
}
}  // namespace detail

namespace {

const AgentOptions& checked(const AgentOptions& options) {
  validate(options);
  return options;
}

inference::BayesAdaptiveBeliefOptions belief_options(const AgentOptions& options,
                                                     inference::PriorGraphs graphs,
                                                     bool reinvigorate) {
  inference::BayesAdaptiveBeliefOptions b;
  b.num_particles = options.particles;
  b.prior_graphs = graphs;
  b.filter = options.filter;
  b.reinvigorate = reinvigorate;
  b.threshold = options.threshold;
  b.reinvigoration = options.reinvigoration;
  return b;
}

}  // namespace

// ---- FactoredBayesAgent -------------------------------------------------------------------

FactoredBayesAgent::FactoredBayesAgent(std::shared_ptr<const inference::BayesAdaptiveModel> model,
                                       inference::RewardFn reward, inference::TerminalFn terminal,
                                       double discount, inference::PriorGraphs prior_graphs,
                                       bool reinvigorate, const AgentOptions& options)
    : options_(checked(options)),
      model_(model, std::move(reward), std::move(terminal), discount,
             FbaOptions{.counts = options.counts}),
      belief_(model, belief_options(options, prior_graphs, reinvigorate)),
      planner_(model_, options.planner, options.rollout) {
  num_observations_ = model->spec().observation_space.size();
  observation_.assign(static_cast<std::size_t>(model->num_observation_features()), 0);
}

void FactoredBayesAgent::initialize(bn::Rng& rng) {
  belief_.reset(rng);
  planner_.clear();
  initialized_ = true;
  step_ = 0;
}

int FactoredBayesAgent::act(bn::Rng& rng) {
  if (!initialized_) initialize(rng);
  FbaRootSampler sampler(belief_.filter());
  last_ = planner_.search(sampler, rng, detail::search_depth(options_, step_));
  return last_.action;
}

void FactoredBayesAgent::observe(int action, std::int64_t observation, double reward, bool terminal,
                                 bn::Rng& rng) {
  if (!initialized_) initialize(rng);
  detail::check_action("FactoredBayesAgent", action, model_.num_actions());
  if (observation < 0 || observation >= num_observations_) {
    throw InvalidArgument("FactoredBayesAgent: observation " + std::to_string(observation) +
                          " outside [0, " + std::to_string(num_observations_) + ")");
  }
  belief_.model().spec().observation_space.decode(observation, observation_);
  const inference::BeliefUpdateResult r =
      belief_.update(action, inference::Percept{observation_, reward, terminal}, rng);
  if (!r.filter.ok()) ++stats_.belief_failures;
  stats_.reinvigorations = static_cast<std::int64_t>(belief_.num_reinvigorations());
  if (r.triggered && options_.record_reinvigorations)
    reinvigorations_.push_back({step_ + 1, belief_.last_reinvigoration()});
  if (r.reinvigorated) {
    planner_.clear();  // the subtree's statistics were gathered under the old belief
  } else {
    planner_.advance(action, observation);
  }
  ++step_;
}

void FactoredBayesAgent::take_reinvigorations(std::vector<ReinvigorationRecord>& out) {
  for (auto& r : reinvigorations_) out.push_back(std::move(r));
  reinvigorations_.clear();
}

void FactoredBayesAgent::end_episode(bn::Rng& rng) {
  if (!initialized_) initialize(rng);
  belief_.begin_episode(rng);
  planner_.clear();
  step_ = 0;
}

// ---- FactoredFlatRewardTerminal -----------------------------------------------------------

FactoredFlatRewardTerminal::FactoredFlatRewardTerminal(const bn::FactoredSpace& space,
                                                       inference::RewardFn reward,
                                                       inference::TerminalFn terminal)
    : n_(static_cast<std::size_t>(space.num_variables())),
      reward_(std::move(reward)),
      terminal_(std::move(terminal)) {
  if (!reward_ || !terminal_) {
    throw InvalidArgument("FactoredFlatRewardTerminal: reward and terminal must be set");
  }
  const std::int64_t states = space.size();
  if (states > std::numeric_limits<int>::max()) {
    throw InvalidArgument("FactoredFlatRewardTerminal: " + std::to_string(states) +
                          " states do not fit flat int indices");
  }
  features_.resize(static_cast<std::size_t>(states) * n_);
  for (std::int64_t s = 0; s < states; ++s) {
    space.decode(s, std::span<int>(features_.data() + static_cast<std::size_t>(s) * n_, n_));
  }
}

// ---- KnownModelAgent ----------------------------------------------------------------------

KnownModelAgent::KnownModelAgent(FactoredModelSpec spec, const AgentOptions& options)
    : options_(checked(options)),
      model_(std::move(spec)),
      belief_(
          FactoredStatePropagator(model_, options.condition_on_reward
                                              ? inference::reward_terminal_evidence(
                                                    model_.spec().reward, model_.spec().terminal)
                                              : inference::TransitionEvidenceFn{}),
          options.filter),
      planner_(model_, options.planner, options.rollout) {
  observation_.assign(static_cast<std::size_t>(model_.num_observation_features()), 0);
}

void KnownModelAgent::initialize(bn::Rng& rng) {
  belief_.initialize(
      options_.particles,
      [&](FactoredModel::State& x, bn::Rng& r) {
        if (x.values.size() != static_cast<std::size_t>(model_.num_nodes())) {
          x = model_.make_state();
        }
        model_.sample_start(x, r);
      },
      rng);
  planner_.clear();
  initialized_ = true;
  step_ = 0;
}

int KnownModelAgent::act(bn::Rng& rng) {
  if (!initialized_) initialize(rng);
  last_ = planner_.search(belief_, rng, detail::search_depth(options_, step_));
  return last_.action;
}

void KnownModelAgent::observe(int action, std::int64_t observation, double reward, bool terminal,
                              bn::Rng& rng) {
  if (!initialized_) initialize(rng);
  detail::check_action("KnownModelAgent", action, model_.num_actions());
  model_.decode_observation(observation, observation_);
  const auto r = belief_.update(action, inference::Percept{observation_, reward, terminal}, rng);
  if (!r.ok()) ++stats_.belief_failures;
  planner_.advance(action, observation);
  ++step_;
}

void KnownModelAgent::end_episode(bn::Rng& rng) {
  if (!initialized_) initialize(rng);
  for (FactoredModel::State& x : belief_.mutable_particles()) model_.sample_start(x, rng);
  belief_.set_uniform_weights();
  belief_.reset_log_likelihood();
  planner_.clear();
  step_ = 0;
}

// ---- Names --------------------------------------------------------------------------------

std::span<const std::string_view> agent_names() noexcept {
  static constexpr std::string_view kNames[] = {"fba-pomcp",       "no-reinvigoration",
                                                "knows-structure", "knows-structure-is",
                                                "ba-pomcp",        "pomcp"};
  return kNames;
}

}  // namespace fbrl::planning
