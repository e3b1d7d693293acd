// The hidden Markov model of an action-observation history under a set of per-action 2-slice
// Bayes nets: the "sequences | parameters" half of Bayes-adaptive reinvigoration, usable on its
// own by anyone who wants forward-backward or FFBS over a DBN-driven HMM.
//
// The pieces:
//   * `History`: episodes of real steps. Step t of an episode records the action a_t taken and
//     the percept that followed: the observation o_t (values of the observation features) and,
//     for evidence, the reward r_t and whether the step ended the episode.
//   * a start network (no inputs; outputs = the state features): every episode's s_0 ~ start.
//   * per action a, a network with inputs = state features at t, outputs = next-state features
//     (same order) then observation features, read through its expected CPTs (so the same code
//     serves Dirichlet counts, expected models and sampled CPTs). Next-state outputs have
//     parents among the inputs and earlier next-state outputs; observation outputs among the
//     next-state (and other observation) outputs, never the inputs.
//
// The HMM of one episode with steps (a_1, o_1) .. (a_T, o_T) and hidden states s_0 .. s_T:
//
//     p(s_0..s_T, o_1..o_T) = start(s_0) prod_t T_{a_t}(s_t | s_{t-1}) E_{a_t}(o_t | s_t)
//                                         [x ev(s_{t-1}, a_t, s_t, r_t, term_t) with evidence]
//
// with T_a(s' | s) = prod over next-state nodes of their CPT entries (DBN product) and
// E_a(o | s') = prod over observation nodes. Episodes are independent sequences.
//
// How it is computed (no |S| x |S| table is ever built for a sparse DBN):
//   * each action's transition is a SparseKernel whose successors are enumerated as the product
//     of every next-state node's nonzero support (NetworkHmmBuilder);
//   * each distinct (action, observation) pair of the history gets one emission row over S;
//   * a transition that does not depend on the current state at all (every next-state node of
//     the action has no input parent, e.g. Tiger's "open a door, everything is redrawn") is not
//     stored as a kernel: it splits the episode into independent segments, and the segment after
//     it starts from the action's next-state distribution times the step's emission. This turns
//     an O(|S|^2) step into O(|S|) and is exact, because p(s_t | s_{t-1}) = q(s_t) makes the
//     states before and after t conditionally independent;
//   * with transition evidence (a known reward or terminal function of (s, a, s')), the
//     evidence is folded into one kernel per distinct (action, reward, terminal) triple:
//     K'(s, s') = K(s, s') ev(s, a, s', r, term). No segment splitting then (the evidence
//     couples s and s').
// Forward-backward and FFBS are fbrl::inference::ForwardBackward (scaled messages).
//
// Failure modes: a history of probability zero under the model (an observation impossible
// after every state sequence, evidence that no transition satisfies) is HmmStatus::impossible
// with log-likelihood -inf, never NaN. Sizes and ids out of range throw fbrl::InvalidArgument.
// Cost: building is O(nnz) per action kernel and O(|S|) per emission row; one FFBS sweep is
// O(sum over steps of nnz(K_t) + |S|).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/forward_backward.hpp"
#include "fbrl/inference/network_hmm.hpp"

namespace fbrl::inference {

/// What the agent perceives after a real step: the observation features' values and, for
/// optional evidence, the reward and whether the step ended the episode. A view: `observation`
/// must stay valid for the call it is passed to.
struct Percept {
  /// The values of the observation features.
  std::span<const int> observation;
  /// The reward of the step (used only by transition evidence).
  double reward = 0.0;
  /// Whether the step ended the episode (used only by transition evidence).
  bool terminal = false;
};

/// A known likelihood factor of a transition given what was perceived: ev(s, a, s', r, term) >= 0
/// (typically 1 when the known reward function gives r and the known terminal function gives
/// term for (s, a, s'), else 0). Must be safe to call concurrently (reinvigoration chains run in
/// parallel).
using TransitionEvidenceFn =
    std::function<double(std::span<const int> state, int action, std::span<const int> next_state,
                         double reward, bool terminal)>;

/// A known reward function r(s, a, s').
using RewardFn =
    std::function<double(std::span<const int> state, int action, std::span<const int> next_state)>;
/// A known terminal condition: true when (s, a, s') ends the episode.
using TerminalFn =
    std::function<bool(std::span<const int> state, int action, std::span<const int> next_state)>;

/// Which parts of a percept reward_terminal_evidence checks.
struct RewardTerminalEvidenceOptions {
  bool use_reward = true;    ///< require |reward(s, a, s') - r| <= tolerance
  bool use_terminal = true;  ///< require terminal(s, a, s') == term
  /// The largest |reward(s, a, s') - r| that still counts as the same reward.
  double tolerance = 1e-9;
};

/// The indicator evidence 1[reward(s, a, s') ~= r and terminal(s, a, s') == term]. A null
/// function disables its check. Throws fbrl::InvalidArgument on a negative tolerance.
[[nodiscard]] TransitionEvidenceFn reward_terminal_evidence(
    RewardFn reward, TerminalFn terminal, RewardTerminalEvidenceOptions options = {});

/// The real history: episodes of (action, percept) steps, stored flat.
///
/// Steps are numbered globally 0..num_steps()-1; episode e holds [episode_begin(e),
/// episode_end(e)). add() appends to the last episode (starting episode 0 when there is none);
/// begin_episode() opens a new, empty one. An empty episode is legal (its start state is drawn
/// from the start distribution, nothing else is known about it).
class History {
 public:
  History() = default;
  /// A history whose percepts have `num_observation_features` values each (>= 0).
  explicit History(int num_observation_features);

  /// Opens a new, empty episode.
  void begin_episode();
  /// Appends a step to the current episode. Throws fbrl::InvalidArgument on a negative action,
  /// an observation of the wrong size, or a non-finite reward.
  void add(int action, const Percept& percept);
  /// Removes every episode.
  void clear();

  /// The number m of observation features of every step.
  [[nodiscard]] int num_observation_features() const noexcept { return m_; }
  /// The number of episodes (the last one may be empty).
  [[nodiscard]] int num_episodes() const noexcept { return static_cast<int>(starts_.size()); }
  /// The number of steps over all episodes.
  [[nodiscard]] std::int64_t num_steps() const noexcept {
    return static_cast<std::int64_t>(actions_.size());
  }
  /// The index of episode e's first step.
  [[nodiscard]] std::int64_t episode_begin(int e) const { return starts_[e]; }
  /// One past the index of episode e's last step.
  [[nodiscard]] std::int64_t episode_end(int e) const {
    return e + 1 < num_episodes() ? starts_[e + 1] : num_steps();
  }
  /// The number of steps of episode e.
  [[nodiscard]] std::int64_t episode_length(int e) const {
    return episode_end(e) - episode_begin(e);
  }
  /// The largest action id recorded plus one (0 when empty).
  [[nodiscard]] int num_actions_used() const noexcept { return max_action_ + 1; }

  /// The action of step t.
  [[nodiscard]] int action(std::int64_t t) const { return actions_[t]; }
  /// The observation of step t (num_observation_features() values).
  [[nodiscard]] std::span<const int> observation(std::int64_t t) const {
    return {observations_.data() + static_cast<std::size_t>(t) * m_, static_cast<std::size_t>(m_)};
  }
  /// The reward of step t.
  [[nodiscard]] double reward(std::int64_t t) const { return rewards_[t]; }
  /// Whether step t ended its episode.
  [[nodiscard]] bool terminal(std::int64_t t) const { return terminals_[t] != 0; }
  /// The percept of step t.
  [[nodiscard]] Percept percept(std::int64_t t) const {
    return {observation(t), reward(t), terminal(t)};
  }

 private:
  int m_ = 0;
  int max_action_ = -1;
  std::vector<std::int64_t> starts_;
  std::vector<int> actions_;
  std::vector<int> observations_;
  std::vector<double> rewards_;
  std::vector<char> terminals_;
};

/// The HMM of a History under per-action networks (see the file comment). A workspace: set the
/// action models (again after they change), then run forward-backward or FFBS per episode.
/// Keeps a pointer to the history, which must outlive it. The history may grow (steps and
/// episodes appended): call sync_history() after it did, then set the models of the actions
/// whose model it unset. Not thread-safe: one per thread or chain.
class DbnHmm {
 public:
  /// `state_cardinalities` (feature 0 most significant), the observation features'
  /// cardinalities, the number of actions, the start network (no inputs; outputs = the state
  /// features; read as expected CPTs) and the history (observations of the right size, actions
  /// below num_actions). `evidence` may be empty (no transition evidence). Throws
  /// fbrl::InvalidArgument on inconsistent sizes or more than 2^31 - 1 states.
  DbnHmm(std::span<const int> state_cardinalities, std::span<const int> observation_cardinalities,
         int num_actions, const bn::Network& start, const History& history,
         TransitionEvidenceFn evidence = {});

  /// The number of flat states.
  [[nodiscard]] std::int32_t num_states() const noexcept { return num_states_; }
  /// The number n of state features.
  [[nodiscard]] int num_state_features() const noexcept { return n_; }
  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return num_actions_; }
  /// The history this HMM reads.
  [[nodiscard]] const History& history() const noexcept { return *history_; }
  /// Reads the steps appended to the history since construction or the last sync (O(new steps)).
  /// A step with an (action, observation) pair, or with evidence an (action, reward, terminal)
  /// triple, not seen before unsets that action's model: has_model(a) is then false until
  /// set_action_model fills the new row. Throws fbrl::InvalidArgument when the history shrank
  /// (was cleared) or uses an action or observation value out of range.
  void sync_history();
  /// Whether action a's transition and observation models are set for every step read so far.
  [[nodiscard]] bool has_model(int action) const {
    return has_transition_[action] != 0 && has_observation_[action] != 0;
  }
  /// Whether action a's transition model is set for every step read so far.
  [[nodiscard]] bool has_transitions(int action) const { return has_transition_[action] != 0; }

  /// Sets action a's transition (when `transitions`) and observation (when `observations`)
  /// model from `network` (layout of the file comment; read through expected CPTs). Rebuilding
  /// reuses storage. Throws fbrl::InvalidArgument on a bad action or layout.
  ///
  /// `rows` (empty, or one flag per state) restricts the transition kernel to the successors of
  /// the flagged states; the other states' rows are empty. Forward-backward and FFBS of an
  /// episode are then exact only when every state its forward messages put positive mass on
  /// before a step of this action is flagged (BayesAdaptiveGibbs flags them by a support pass
  /// over the episodes it redraws). A state-independent transition ignores `rows`.
  void set_action_model(int action, const bn::Network& network, bool transitions = true,
                        bool observations = true, std::span<const char> rows = {});
  /// Sets action a's transition kernel from rows the caller already has: for every state s with
  /// rows[s] set, successors(s, emit) calls emit(next, p) for the successors of s, in the order
  /// and with the probabilities set_action_model would build from the caller's network (the
  /// product of expected CPT entries, NetworkHmmBuilder::enumerate_successors); the other rows
  /// stay empty, with the exactness condition of set_action_model's `rows`. For a caller that
  /// enumerated those successors anyway. The transition must depend on the state (a
  /// state-independent one is set by set_action_model). InvalidArgument on a bad action or
  /// flag count.
  template <class Successors>
  void set_transition_rows(int action, std::span<const char> rows, Successors&& successors) {
    if (action < 0 || action >= num_actions_ ||
        rows.size() != static_cast<std::size_t>(num_states_)) {
      throw InvalidArgument("DbnHmm::set_transition_rows: action " + std::to_string(action) +
                            " with " + std::to_string(rows.size()) + " row flags (" +
                            std::to_string(num_actions_) + " actions, " +
                            std::to_string(num_states_) + " states)");
    }
    SparseKernel& kernel = evidence_ ? base_[action] : hmm_.kernel(action);
    kernel.assign(num_states_, [&](int s, auto&& emit) {
      if (rows[static_cast<std::size_t>(s)] != 0) successors(s, emit);
    });
    if (evidence_) rebuild_folded(action);
    reset_[action] = 0;
    has_transition_[action] = 1;
  }
  /// Fills only the emission rows of action a that no set_action_model has filled yet (the
  /// (action, observation) pairs sync_history read since), from `network`'s observation CPTs,
  /// and keeps the others: for a caller whose observation CPTs have not changed since it last
  /// set them. Throws like set_action_model.
  void add_emissions(int action, const bn::Network& network);

  /// FFBS: draws s_0..s_T of episode e from p(states | observations, evidence) into `states`
  /// (flat state indices, size episode_length(e) + 1). On HmmStatus::impossible `states` is
  /// unspecified. Throws fbrl::InvalidArgument when an action of the episode has no model yet.
  HmmResult sample(int episode, bn::Rng& rng, std::span<int> states);
  /// FFBS with several backward draws from each forward pass: independent sequences given the
  /// same models, one per output (each of episode_length(e) + 1 entries). With one output this
  /// is sample(). On HmmStatus::impossible the outputs are unspecified.
  HmmResult sample_many(int episode, bn::Rng& rng, std::span<const std::span<int>> draws);
  /// The log-likelihood log p(o_1..o_T [, evidence] | models) of episode e (forward pass only).
  /// With `steps` >= 0, of the episode's first `steps` steps only (the whole episode when it is
  /// shorter; -1: all of it).
  HmmResult log_likelihood(int episode, std::int64_t steps = -1);
  /// Smoothing marginals p(s_t | everything of episode e) into `marginals`, row-major
  /// (episode_length(e) + 1) x num_states().
  HmmResult smooth(int episode, std::span<double> marginals);

  /// True when action a's transition does not depend on the current state (it then splits
  /// episodes instead of being a kernel). Always false with evidence.
  [[nodiscard]] bool is_state_independent(int action) const { return reset_[action] != 0; }
  /// The start distribution over flat states.
  [[nodiscard]] std::span<const double> start_distribution() const noexcept { return start_; }
  /// The emission row (over flat states) of global history step t, or an empty span when the
  /// step has no evidence on s_t. Requires t below the steps read by sync_history().
  [[nodiscard]] std::span<const double> step_emission(std::int64_t t) const {
    const int e = step_emission_[static_cast<std::size_t>(t)];
    return e < 0 ? std::span<const double>() : hmm_.emission(e);
  }
  /// Feature values of flat state s.
  [[nodiscard]] std::span<const int> decode(std::int32_t s) const {
    return {decoded_.data() + static_cast<std::size_t>(s) * n_, static_cast<std::size_t>(n_)};
  }
  /// Flat index of feature values (feature 0 most significant).
  [[nodiscard]] std::int32_t encode(std::span<const int> values) const noexcept {
    std::int32_t s = 0;
    for (int i = 0; i < n_; ++i) s += values[i] * strides_[i];
    return s;
  }
  /// Nonzeros stored in all kernels (a cost measure: one FFBS sweep is about this times the
  /// number of steps that use them).
  [[nodiscard]] std::size_t num_kernel_nonzeros() const noexcept;

 private:
  template <class Segment>
  // Calls segment(view, first, last) for each independent segment of the episode's first
  // max_steps steps (-1: all).
  HmmResult for_each_segment(int episode, Segment&& segment, std::int64_t max_steps = -1);
  void distribution_of_outputs(const bn::Network& network, int num_inputs, std::span<double> out);
  void rebuild_folded(int action);
  void check_network(int action, const bn::Network& network, const char* where) const;
  // The emission rows of `action` (only those not filled yet when `only_new`).
  void fill_emissions(int action, const bn::Network& network, bool only_new);

  const History* history_ = nullptr;
  int n_ = 0;
  int m_ = 0;
  int num_actions_ = 0;
  std::int32_t num_states_ = 1;
  std::vector<int> cards_;
  std::vector<int> obs_cards_;
  std::vector<std::int32_t> strides_;
  std::vector<int> decoded_;  // num_states x n
  TransitionEvidenceFn evidence_;

  NetworkHmmBuilder builder_;
  HiddenMarkovModel hmm_;
  ForwardBackward fb_;
  std::vector<double> start_;                    // pi over S
  std::vector<double> initial_;                  // scratch: a segment's initial distribution
  std::vector<std::vector<double>> reset_dist_;  // per action: q(s') when state independent
  std::vector<char> reset_;                      // per action
  std::vector<char> has_transition_;             // per action: transitions set
  std::vector<char> has_observation_;            // per action: observations set
  std::vector<SparseKernel> base_;               // per action, only with evidence

  // Per history step: kernel id and emission id (-1 = none), and the action.
  std::vector<int> step_kernel_;
  std::vector<int> step_emission_;
  std::map<std::pair<int, std::vector<int>>, int> emission_ids_;  // (action, observation) -> id
  // Emission id -> (action, a step whose observation it is).
  std::vector<int> emission_action_;
  std::vector<std::int64_t> emission_step_;
  std::vector<char> emission_filled_;  // per emission id: its row is set
  // Folded kernel id - num_actions -> (action, reward, terminal); ids per action.
  std::vector<int> folded_action_;
  std::vector<double> folded_reward_;
  std::vector<char> folded_terminal_;
  std::vector<std::vector<int>> folded_of_action_;

  // Scratch for distribution_of_outputs.
  std::vector<int> dist_values_;
  std::vector<double> dist_rows_;
};

}  // namespace fbrl::inference
