#include "fbrl/inference/dbn_hmm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include "fbrl/bn/error.hpp"
#include "fbrl/inference/log_math.hpp"

namespace fbrl::inference {

// ---- Evidence ---------------------------------------------------------------------------

TransitionEvidenceFn reward_terminal_evidence(RewardFn reward, TerminalFn terminal,
                                              RewardTerminalEvidenceOptions options) {
  if (!(options.tolerance >= 0.0)) {
    throw InvalidArgument("reward_terminal_evidence: the tolerance must be >= 0, got " +
                          std::to_string(options.tolerance));
  }
  if (!options.use_reward) reward = nullptr;
  if (!options.use_terminal) terminal = nullptr;
  return [reward = std::move(reward), terminal = std::move(terminal), tol = options.tolerance](
             std::span<const int> s, int a, std::span<const int> s_next, double r,
             bool term) -> double {
    if (reward && !(std::abs(reward(s, a, s_next) - r) <= tol)) return 0.0;
    if (terminal && terminal(s, a, s_next) != term) return 0.0;
    return 1.0;
  };
}

// ---- History ----------------------------------------------------------------------------

History::History(int num_observation_features) : m_(num_observation_features) {
  if (num_observation_features < 0) {
    throw InvalidArgument("History: negative number of observation features " +
                          std::to_string(num_observation_features));
  }
}

void History::begin_episode() { starts_.push_back(num_steps()); }

void History::add(int action, const Percept& percept) {
  if (action < 0) throw InvalidArgument("History::add: negative action " + std::to_string(action));
  if (percept.observation.size() != static_cast<std::size_t>(m_)) {
    throw InvalidArgument("History::add: an observation of " +
                          std::to_string(percept.observation.size()) + " values for " +
                          std::to_string(m_) + " observation features");
  }
  if (!std::isfinite(percept.reward)) {
    throw InvalidArgument("History::add: the reward is not finite");
  }
  if (starts_.empty()) starts_.push_back(0);
  actions_.push_back(action);
  observations_.insert(observations_.end(), percept.observation.begin(), percept.observation.end());
  rewards_.push_back(percept.reward);
  terminals_.push_back(percept.terminal ? 1 : 0);
  max_action_ = std::max(max_action_, action);
}

void History::clear() {
  starts_.clear();
  actions_.clear();
  observations_.clear();
  rewards_.clear();
  terminals_.clear();
  max_action_ = -1;
}

// ---- DbnHmm -----------------------------------------------------------------------------

DbnHmm::DbnHmm(std::span<const int> state_cardinalities,
               std::span<const int> observation_cardinalities, int num_actions,
               const bn::Network& start, const History& history, TransitionEvidenceFn evidence)
    : history_(&history),
      n_(static_cast<int>(state_cardinalities.size())),
      m_(static_cast<int>(observation_cardinalities.size())),
      num_actions_(num_actions),
      cards_(state_cardinalities.begin(), state_cardinalities.end()),
      obs_cards_(observation_cardinalities.begin(), observation_cardinalities.end()),
      evidence_(std::move(evidence)) {
  if (num_actions < 1) {
    throw InvalidArgument("DbnHmm: need at least one action, got " + std::to_string(num_actions));
  }
  std::int64_t size = 1;
  strides_.assign(static_cast<std::size_t>(n_), 1);
  for (int i = n_ - 1; i >= 0; --i) {
    if (cards_[i] < 1) {
      throw InvalidArgument("DbnHmm: state feature " + std::to_string(i) + " has cardinality " +
                            std::to_string(cards_[i]));
    }
    strides_[i] = static_cast<std::int32_t>(size);
    size *= cards_[i];
    if (size > std::numeric_limits<std::int32_t>::max()) {
      throw InvalidArgument("DbnHmm: the state space has more than 2^31 - 1 states");
    }
  }
  num_states_ = static_cast<std::int32_t>(size);
  for (int k = 0; k < m_; ++k) {
    if (obs_cards_[k] < 1) {
      throw InvalidArgument("DbnHmm: observation feature " + std::to_string(k) +
                            " has cardinality " + std::to_string(obs_cards_[k]));
    }
  }
  const auto& st = start.structure();
  if (st.num_inputs() != 0 || st.num_outputs() != n_) {
    throw InvalidArgument(
        "DbnHmm: the start network must have no inputs and one output per state "
        "feature (" +
        std::to_string(n_) + "), it has " + std::to_string(st.num_inputs()) + " inputs and " +
        std::to_string(st.num_outputs()) + " outputs");
  }
  for (int i = 0; i < n_; ++i) {
    if (st.cardinality(i) != cards_[i]) {
      throw InvalidArgument("DbnHmm: start output " + std::to_string(i) + " has cardinality " +
                            std::to_string(st.cardinality(i)) + ", the state feature " +
                            std::to_string(cards_[i]));
    }
  }
  if (history.num_observation_features() != m_) {
    throw InvalidArgument("DbnHmm: the history has " +
                          std::to_string(history.num_observation_features()) +
                          " observation features, the model " + std::to_string(m_));
  }
  // Decoded states.
  decoded_.resize(static_cast<std::size_t>(num_states_) * n_);
  for (std::int32_t s = 0; s < num_states_; ++s) {
    std::int32_t rest = s;
    for (int i = 0; i < n_; ++i) {
      decoded_[static_cast<std::size_t>(s) * n_ + i] = rest / strides_[i];
      rest %= strides_[i];
    }
  }

  builder_ = NetworkHmmBuilder(cards_);
  start_.assign(static_cast<std::size_t>(num_states_), 0.0);
  distribution_of_outputs(start, 0, start_);
  initial_.assign(static_cast<std::size_t>(num_states_), 0.0);

  hmm_ = HiddenMarkovModel(num_states_, num_actions, 0);
  reset_dist_.assign(static_cast<std::size_t>(num_actions), {});
  reset_.assign(static_cast<std::size_t>(num_actions), 0);
  has_transition_.assign(static_cast<std::size_t>(num_actions), 0);
  has_observation_.assign(static_cast<std::size_t>(num_actions), m_ == 0 ? 1 : 0);
  folded_of_action_.assign(static_cast<std::size_t>(num_actions), {});
  if (evidence_) base_.resize(static_cast<std::size_t>(num_actions));
  sync_history();
}

void DbnHmm::sync_history() {
  const History& history = *history_;
  const auto seen = static_cast<std::int64_t>(step_kernel_.size());
  const std::int64_t steps = history.num_steps();
  if (steps < seen) {
    throw InvalidArgument("DbnHmm::sync_history: the history has " + std::to_string(steps) +
                          " steps, fewer than the " + std::to_string(seen) +
                          " already read (it was cleared: build a new DbnHmm)");
  }
  if (history.num_actions_used() > num_actions_) {
    throw InvalidArgument("DbnHmm: the history uses action " +
                          std::to_string(history.num_actions_used() - 1) + " but there are only " +
                          std::to_string(num_actions_) + " actions");
  }
  // Kernel and emission ids of the steps not seen yet. A new emission row or folded kernel of
  // action a makes a's model unset until set_action_model fills it.
  step_kernel_.resize(static_cast<std::size_t>(steps));
  step_emission_.resize(static_cast<std::size_t>(steps), -1);
  for (std::int64_t t = seen; t < steps; ++t) {
    const int a = history.action(t);
    const auto obs = history.observation(t);
    for (int k = 0; k < m_; ++k) {
      if (obs[k] < 0 || obs[k] >= obs_cards_[k]) {
        throw InvalidArgument("DbnHmm: step " + std::to_string(t) + " observes value " +
                              std::to_string(obs[k]) + " of observation feature " +
                              std::to_string(k) + " (cardinality " + std::to_string(obs_cards_[k]) +
                              ")");
      }
    }
    if (m_ > 0) {
      auto [it, inserted] = emission_ids_.try_emplace({a, std::vector<int>(obs.begin(), obs.end())},
                                                      static_cast<int>(emission_action_.size()));
      if (inserted) {
        emission_action_.push_back(a);
        emission_step_.push_back(t);
        emission_filled_.push_back(0);
        has_observation_[a] = 0;
      }
      step_emission_[t] = it->second;
    }
    if (!evidence_) {
      step_kernel_[t] = a;
    } else {
      const double r = history.reward(t);
      const char term = history.terminal(t) ? 1 : 0;
      int id = -1;
      for (int k : folded_of_action_[a]) {
        if (folded_reward_[k] == r && folded_terminal_[k] == term) id = k;
      }
      if (id < 0) {
        id = static_cast<int>(folded_action_.size());
        folded_action_.push_back(a);
        folded_reward_.push_back(r);
        folded_terminal_.push_back(term);
        folded_of_action_[a].push_back(id);
        has_transition_[a] = 0;
      }
      step_kernel_[t] = num_actions_ + id;
    }
  }
  hmm_.set_num_kernels(num_actions_ + static_cast<int>(folded_action_.size()));
  hmm_.set_num_emissions(static_cast<int>(emission_action_.size()));
}

void DbnHmm::distribution_of_outputs(const bn::Network& network, int num_inputs,
                                     std::span<double> out) {
  const auto& st = network.structure();
  std::vector<int> order;
  order.reserve(static_cast<std::size_t>(n_));
  for (int j : st.topological_order()) {
    if (j < n_) order.push_back(j);
  }
  FactoredSuccessorEnumerator enumerator(cards_, order);
  dist_values_.assign(static_cast<std::size_t>(st.num_nodes()), 0);
  std::vector<std::size_t> offset(static_cast<std::size_t>(n_) + 1, 0);
  for (int i = 0; i < n_; ++i) offset[i + 1] = offset[i] + static_cast<std::size_t>(cards_[i]);
  dist_rows_.assign(offset[n_], 0.0);
  std::fill(out.begin(), out.end(), 0.0);
  enumerator.enumerate(
      [&](int feature, std::span<const int> next) -> std::span<const double> {
        for (int i = 0; i < n_; ++i) dist_values_[num_inputs + i] = next[i];
        const auto& table = network.table(feature);
        const int config = st.parent_config(feature, dist_values_);
        const double total = table.total(config);
        const auto row = table.row(config);
        double* buf = dist_rows_.data() + offset[feature];
        const int card = cards_[feature];
        for (int v = 0; v < card; ++v) buf[v] = total > 0.0 ? row[v] / total : 1.0 / card;
        return {buf, static_cast<std::size_t>(card)};
      },
      [&](std::int32_t index, double p) { out[index] += p; });
}

void DbnHmm::check_network(int action, const bn::Network& network, const char* where) const {
  if (action < 0 || action >= num_actions_) {
    throw InvalidArgument(std::string("DbnHmm::") + where + ": action " + std::to_string(action) +
                          " outside 0.." + std::to_string(num_actions_ - 1));
  }
  const auto& st = network.structure();
  if (st.num_inputs() != n_ || st.num_outputs() != n_ + m_) {
    throw InvalidArgument(std::string("DbnHmm::") + where + ": action " + std::to_string(action) +
                          "'s network has " + std::to_string(st.num_inputs()) + " inputs and " +
                          std::to_string(st.num_outputs()) + " outputs; want " +
                          std::to_string(n_) + " and " + std::to_string(n_ + m_));
  }
}

void DbnHmm::set_action_model(int action, const bn::Network& network, bool transitions,
                              bool observations, std::span<const char> rows) {
  check_network(action, network, "set_action_model");
  const auto& st = network.structure();
  if (transitions) {
    bool independent = !evidence_;
    for (int j = 0; j < n_ && independent; ++j) {
      for (int p : st.parents(j)) {
        if (st.is_input(p)) independent = false;
      }
    }
    if (independent) {
      // Validate the layout the same way a kernel build would, then keep q(s') only.
      reset_[action] = 1;
      reset_dist_[action].assign(static_cast<std::size_t>(num_states_), 0.0);
      for (int j = 0; j < n_; ++j) {
        for (int p : st.parents(j)) {
          if (p >= 2 * n_) {
            throw InvalidArgument("DbnHmm::set_action_model: next-state output " +
                                  std::to_string(j) + " has the observation node " +
                                  std::to_string(p) + " as a parent");
          }
        }
      }
      distribution_of_outputs(network, n_, reset_dist_[action]);
    } else {
      reset_[action] = 0;
      if (!evidence_) {
        builder_.build_kernel(network, hmm_.kernel(action), rows);
      } else {
        builder_.build_kernel(network, base_[action], rows);
        rebuild_folded(action);
      }
    }
    has_transition_[action] = 1;
  }
  if (observations) fill_emissions(action, network, false);
}

void DbnHmm::add_emissions(int action, const bn::Network& network) {
  check_network(action, network, "add_emissions");
  fill_emissions(action, network, true);
}

void DbnHmm::fill_emissions(int action, const bn::Network& network, bool only_new) {
  if (m_ > 0) {
    for (std::size_t id = 0; id < emission_action_.size(); ++id) {
      if (emission_action_[id] != action || (only_new && emission_filled_[id])) continue;
      builder_.fill_emission(network, history_->observation(emission_step_[id]),
                             hmm_.emission(static_cast<int>(id)));
      emission_filled_[id] = 1;
    }
  }
  has_observation_[action] = 1;
}

void DbnHmm::rebuild_folded(int action) {
  const SparseKernel& base = base_[action];
  for (int k : folded_of_action_[action]) {
    const double r = folded_reward_[k];
    const bool term = folded_terminal_[k] != 0;
    hmm_.kernel(num_actions_ + k).assign(num_states_, [&](int s, auto&& emit) {
      const auto e = base.successors(s);
      for (std::size_t i = 0; i < e.size(); ++i) {
        const std::int32_t s2 = e.states[i];
        const double ev = evidence_(decode(s), action, decode(s2), r, term);
        if (!(ev >= 0.0) || !std::isfinite(ev)) {
          throw NumericalError("DbnHmm: the transition evidence of action " +
                               std::to_string(action) + " returned " + std::to_string(ev) +
                               " (it must be a finite factor >= 0)");
        }
        if (ev > 0.0) emit(s2, e.probabilities[i] * ev);
      }
    });
  }
}

std::size_t DbnHmm::num_kernel_nonzeros() const noexcept {
  std::size_t total = 0;
  for (int k = 0; k < hmm_.num_kernels(); ++k) {
    if (k < num_actions_ && reset_[k]) continue;
    total += hmm_.kernel(k).num_nonzeros();
  }
  return total;
}

template <class Segment>
HmmResult DbnHmm::for_each_segment(int episode, Segment&& segment, std::int64_t max_steps) {
  if (episode < 0 || episode >= history_->num_episodes()) {
    throw InvalidArgument("DbnHmm: episode " + std::to_string(episode) + " outside 0.." +
                          std::to_string(history_->num_episodes() - 1));
  }
  const History& h = *history_;
  const std::int64_t g0 = h.episode_begin(episode);
  const auto steps = static_cast<int>(
      max_steps >= 0 ? std::min(max_steps, h.episode_length(episode)) : h.episode_length(episode));
  if (g0 + steps > static_cast<std::int64_t>(step_kernel_.size())) {
    throw InvalidArgument("DbnHmm: episode " + std::to_string(episode) +
                          " has steps not read yet (call sync_history)");
  }
  for (int i = 0; i < steps; ++i) {
    const int a = h.action(g0 + i);
    if (!has_transition_[a] || !has_observation_[a]) {
      throw InvalidArgument("DbnHmm: episode " + std::to_string(episode) + " uses action " +
                            std::to_string(a) + ", whose model has not been set");
    }
  }
  const std::span<const int> kernels(step_kernel_);
  const std::span<const int> emissions(step_emission_);
  HmmResult total;
  std::span<const double> init = start_;
  int b = 0;
  for (int i = 1; i <= steps + 1; ++i) {
    int a = -1;
    bool split = false;
    if (i <= steps) {
      a = h.action(g0 + i - 1);
      split = reset_[a] != 0;
    }
    if (i <= steps && !split) continue;
    const auto first = static_cast<std::size_t>(g0 + b);
    const auto len = static_cast<std::size_t>(i - 1 - b);
    const EpisodeView view{init, kernels.subspan(first, len), emissions.subspan(first, len)};
    const HmmResult r = segment(view, b, i - 1);
    if (!r.ok()) {
      total.status = HmmStatus::impossible;
      total.log_likelihood = kLogZero;
      total.failed_step = b + std::max<std::int64_t>(r.failed_step, 0);
      return total;
    }
    total.log_likelihood += r.log_likelihood;
    if (split) {
      // The next segment starts at s_i ~ q_a(s_i) e_i(s_i).
      const auto& q = reset_dist_[a];
      const int e = step_emission_[static_cast<std::size_t>(g0 + i - 1)];
      if (e >= 0) {
        const auto row = hmm_.emission(e);
        for (std::size_t s = 0; s < initial_.size(); ++s) initial_[s] = q[s] * row[s];
      } else {
        std::copy(q.begin(), q.end(), initial_.begin());
      }
      init = initial_;
      b = i;
    }
  }
  return total;
}

HmmResult DbnHmm::sample(int episode, bn::Rng& rng, std::span<int> states) {
  const std::span<int> one[] = {states};
  return sample_many(episode, rng, one);
}

HmmResult DbnHmm::sample_many(int episode, bn::Rng& rng, std::span<const std::span<int>> draws) {
  if (draws.empty()) throw InvalidArgument("DbnHmm::sample_many: no output sequence");
  if (episode >= 0 && episode < history_->num_episodes()) {
    const auto len = static_cast<std::size_t>(history_->episode_length(episode) + 1);
    for (const auto& states : draws) {
      if (states.size() != len) {
        throw InvalidArgument("DbnHmm::sample: episode " + std::to_string(episode) + " has " +
                              std::to_string(len) + " states, the output " +
                              std::to_string(states.size()));
      }
    }
  }
  return for_each_segment(episode, [&](const EpisodeView& view, int b, int e) {
    const auto first = static_cast<std::size_t>(b);
    const auto count = static_cast<std::size_t>(e - b + 1);
    const HmmResult r = fb_.sample(hmm_, view, rng, draws[0].subspan(first, count));
    if (r.ok()) {
      for (std::size_t j = 1; j < draws.size(); ++j) {
        fb_.sample_backward(hmm_, view, rng, draws[j].subspan(first, count));
      }
    }
    return r;
  });
}

HmmResult DbnHmm::log_likelihood(int episode, std::int64_t steps) {
  if (steps < -1) {
    throw InvalidArgument("DbnHmm::log_likelihood: steps must be >= 0 (or -1: all), got " +
                          std::to_string(steps));
  }
  return for_each_segment(
      episode, [&](const EpisodeView& view, int, int) { return fb_.forward(hmm_, view); }, steps);
}

HmmResult DbnHmm::smooth(int episode, std::span<double> marginals) {
  const auto s = static_cast<std::size_t>(num_states_);
  if (episode >= 0 && episode < history_->num_episodes() &&
      marginals.size() != static_cast<std::size_t>(history_->episode_length(episode) + 1) * s) {
    throw InvalidArgument("DbnHmm::smooth: the output needs (T + 1) x S entries");
  }
  return for_each_segment(episode, [&](const EpisodeView& view, int b, int e) {
    const HmmResult r = fb_.smooth(hmm_, view);
    if (r.ok()) {
      for (int t = 0; t <= e - b; ++t) {
        const auto row = fb_.smoothed(static_cast<std::size_t>(t));
        std::copy(row.begin(), row.end(),
                  marginals.begin() + static_cast<std::ptrdiff_t>((b + t) * s));
      }
    }
    return r;
  });
}

}  // namespace fbrl::inference
