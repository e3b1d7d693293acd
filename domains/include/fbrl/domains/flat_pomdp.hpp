// A flat (tabular) POMDP: states, actions and observations are plain indices, and the
// transition, observation and reward functions are sparse tables.
//
// This is the model that Cassandra `.pomdp` files describe (see pomdp_reader.hpp) and that
// POMCP or BA-POMCP can run on directly. It models the planning module's generative-model
// concept structurally (the same member names and signatures; the domains module does not depend
// on planning):
//
//   using State = int; using Action = int; using Observation = int;
//   StepResult step(State& s, Action a, bn::Rng& rng) const;   // s becomes the next state
//   State sample_start(bn::Rng& rng) const;
//   int num_actions() const;  double discount() const;
//   RolloutStepResult rollout_step(State& s, Action a, bn::Rng& rng) const;  // optional hook
//
// The semantics, with S, A, O the sets of states, actions and observations:
//
//   T(s' | s, a)      the transition probabilities, one sparse row per (s, a);
//   O(o | a, s')      the observation probabilities, one sparse row per (a, s'): an observation
//                     depends on the action and on the state it leads to;
//   R(s, a, s', o)    the reward of the step, any real number (a cost is a negative reward);
//   b0(s)             the start distribution;
//   terminal(s, a, s') whether the step ends the episode: either every transition out of (s, a)
//                     ends it (a "terminal row", e.g. opening a door in the episodic Tiger, or a
//                     `reset` row of an RL-style .pomdp file) or arriving in s' does (a terminal
//                     state).
//
// Storage. Each transition row (s, a) is a run of successor ids sorted ascending, their
// probabilities and their cumulative sums (CSR layout); the observation rows likewise. Sampling a
// step reads one run of each, front to back, and allocates nothing. Rewards are stored compactly:
// per row (s, a) a default reward vector over o plus exceptions per s'; each vector is a single
// value when the reward does not depend on o. Every transition non-zero carries a direct
// reference to its reward, so `step` looks a reward up in O(1); `reward(s, a, s', o)` answers for
// any s', including transitions of probability zero (which a learned model may need).
//
// Construction goes through FlatPomdpBuilder, which validates everything: each T and O row must
// sum to one within a tolerance (the error names the action and the state); rows are then
// renormalised exactly, so sampling is exact.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fbrl/bn/random.hpp"

namespace fbrl::domains {

class FlatPomdpBuilder;

namespace detail {
/// One recorded assignment of a FlatPomdpBuilder (an implementation detail).
struct FlatCommand {
  enum class Op : std::uint8_t { kCell, kRow, kUniform, kIdentity, kReset, kMatrix };
  int action = -1;  ///< -1: every action
  int key = -1;     ///< s for T and R, next for O; -1: all
  int i = -1;       ///< T: next; O: o; R: next; -1: all
  int j = -1;       ///< R: o; -1: all
  Op op = Op::kCell;
  double value = 0.0;
  std::int64_t data = -1;       ///< offset of the values in the builder's pool
  std::int64_t key_stride = 0;  ///< a matrix's row `key` starts at data + key * key_stride
  int line = 0;
};
}  // namespace detail

/// A tabular POMDP with sparse rows. Immutable once built (by FlatPomdpBuilder); cheap to share
/// by const reference between threads (every const member is thread-safe).
class FlatPomdp {
 public:
  /// A state index, 0..num_states()-1.
  using State = int;
  /// An action index, 0..num_actions()-1.
  using Action = int;
  /// An observation index, 0..num_observations()-1.
  using Observation = int;

  /// What one simulated step returns (the next state is written into the `State&` argument).
  struct StepResult {
    /// The observation drawn.
    Observation observation = 0;
    /// The reward of the step.
    double reward = 0.0;
    bool terminal = false;  ///< the episode ended with this step
  };

  /// What a rollout step returns: the same transition as step() without the observation.
  struct RolloutStepResult {
    /// The reward of the step.
    double reward = 0.0;
    /// Whether the step ended the episode.
    bool terminal = false;
  };

  /// A sparse probability row: `ids[k]` (ascending) has probability `probabilities[k] > 0`.
  struct SparseRow {
    /// The indices with positive probability, ascending.
    std::span<const int> ids;
    /// Their probabilities, in the same order.
    std::span<const double> probabilities;
  };

  // --- sizes -------------------------------------------------------------------------------
  /// The number of states.
  [[nodiscard]] int num_states() const noexcept { return num_states_; }
  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return num_actions_; }
  /// The number of observations.
  [[nodiscard]] int num_observations() const noexcept { return num_observations_; }
  /// The discount factor, in [0, 1].
  [[nodiscard]] double discount() const noexcept { return discount_; }

  // --- the generative model (hot path: no allocation, no validation in Release) -----------
  /// Draws a state from the start distribution.
  [[nodiscard]] State sample_start(bn::Rng& rng) const;
  /// Simulates one step from `s` under `a`: draws s' ~ T(.|s,a) and o ~ O(.|a,s'), sets s = s',
  /// and returns o, R(s, a, s', o) and whether the episode ended. Preconditions (checked only by
  /// assertions): 0 <= s < num_states(), 0 <= a < num_actions().
  StepResult step(State& s, Action a, bn::Rng& rng) const;
  /// The same transition as step() without producing the observation (planners use it in
  /// rollouts): cheaper when the reward does not depend on the observation, which is then not
  /// drawn at all. Same preconditions as step().
  RolloutStepResult rollout_step(State& s, Action a, bn::Rng& rng) const;
  /// Draws s' ~ T(. | s, a).
  [[nodiscard]] State sample_next_state(State s, Action a, bn::Rng& rng) const;
  /// Draws o ~ O(. | a, s').
  [[nodiscard]] Observation sample_observation(Action a, State next, bn::Rng& rng) const;

  // --- explicit probabilities -------------------------------------------------------------
  /// b0(s). Throws fbrl::InvalidArgument for an index out of range (as do all queries below).
  [[nodiscard]] double start_probability(State s) const;
  /// The start distribution as a dense vector of num_states() probabilities.
  [[nodiscard]] std::span<const double> start_distribution() const noexcept { return start_; }
  /// T(next | s, a) (a binary search in the row).
  [[nodiscard]] double transition_probability(State s, Action a, State next) const;
  /// The non-zero entries of T(. | s, a).
  [[nodiscard]] SparseRow transitions(State s, Action a) const;
  /// O(o | a, next): the likelihood of observing o after reaching `next` with `a`.
  [[nodiscard]] double observation_probability(Action a, State next, Observation o) const;
  /// The non-zero entries of O(. | a, next).
  [[nodiscard]] SparseRow observations(Action a, State next) const;

  // --- rewards and episode ends -----------------------------------------------------------
  /// R(s, a, next, o), defined for every combination (0 unless the model says otherwise).
  [[nodiscard]] double reward(State s, Action a, State next, Observation o) const;
  /// sum_{s'} T(s'|s,a) sum_o O(o|a,s') R(s,a,s',o), precomputed.
  [[nodiscard]] double expected_reward(State s, Action a) const;
  /// True when some reward depends on the observation (else R(s, a, s', o) = R(s, a, s')).
  [[nodiscard]] bool reward_depends_on_observation() const noexcept { return reward_uses_obs_; }
  /// The smallest and largest reward of a step with non-zero probability (for UCB constants).
  [[nodiscard]] double min_reward() const noexcept { return min_reward_; }
  /// The largest reward of a step with non-zero probability.
  [[nodiscard]] double max_reward() const noexcept { return max_reward_; }
  /// Whether the step s --a--> next ends the episode.
  [[nodiscard]] bool terminal(State s, Action a, State next) const;
  /// True when (s, a) was given as a `reset` row: its successor distribution is the start
  /// distribution (and it is terminal when the builder was told that resets end the episode).
  [[nodiscard]] bool is_reset(State s, Action a) const;

  // --- names (optional; without them the index is the name) -------------------------------
  /// The name of state `s` (its index when the model has no names).
  [[nodiscard]] std::string state_name(State s) const;
  /// The name of action `a` (its index when the model has no names).
  [[nodiscard]] std::string action_name(Action a) const;
  /// The name of observation `o` (its index when the model has no names).
  [[nodiscard]] std::string observation_name(Observation o) const;
  /// The index of a named state/action/observation, or -1 when there is no such name.
  [[nodiscard]] State find_state(std::string_view name) const;
  /// The index of the action called `name`, or -1.
  [[nodiscard]] Action find_action(std::string_view name) const;
  /// The index of the observation called `name`, or -1.
  [[nodiscard]] Observation find_observation(std::string_view name) const;

  /// Stored entries (transition and observation non-zeros, reward values): the memory size.
  [[nodiscard]] std::int64_t num_stored_entries() const noexcept;

 private:
  friend class FlatPomdpBuilder;
  FlatPomdp() = default;

  [[nodiscard]] std::int64_t row(State s, Action a) const noexcept {
    return static_cast<std::int64_t>(a) * num_states_ + s;
  }
  [[nodiscard]] double reward_at(std::int64_t ref, Observation o) const noexcept {
    // ref = (offset << 1) | per_observation: a single value, or one value per observation.
    return reward_pool_[static_cast<std::size_t>((ref >> 1) + (ref & 1) * o)];
  }
  void check_state(State s) const;
  void check_action(Action a) const;
  void check_observation(Observation o) const;

  int num_states_ = 0;
  int num_actions_ = 0;
  int num_observations_ = 0;
  double discount_ = 1.0;

  std::vector<double> start_;       // dense b0
  std::vector<int> start_support_;  // states with b0 > 0, ascending
  std::vector<double> start_cumulative_;

  // Transitions, CSR over rows a * |S| + s.
  std::vector<std::int64_t> t_begin_;  // |A||S| + 1
  std::vector<int> t_next_;
  std::vector<double> t_prob_;
  std::vector<double> t_cumulative_;
  std::vector<std::int64_t> t_reward_;  // reward reference of each non-zero

  // Observations, CSR over rows a * |S| + s'.
  std::vector<std::int64_t> o_begin_;
  std::vector<int> o_obs_;
  std::vector<double> o_prob_;
  std::vector<double> o_cumulative_;

  // Rewards: per row (s, a) a default reference and exceptions per next state.
  std::vector<double> reward_pool_;
  std::vector<std::int64_t> r_default_;       // |A||S|
  std::vector<std::int64_t> r_except_begin_;  // |A||S| + 1
  std::vector<int> r_except_next_;
  std::vector<std::int64_t> r_except_ref_;
  std::vector<double> expected_reward_;  // |A||S|
  bool reward_uses_obs_ = false;
  double min_reward_ = 0.0;
  double max_reward_ = 0.0;

  std::vector<std::uint8_t> row_flags_;       // per row: bit 0 terminal, bit 1 reset
  std::vector<std::uint8_t> terminal_state_;  // per next state: arriving ends the episode

  std::vector<std::string> state_names_;
  std::vector<std::string> action_names_;
  std::vector<std::string> observation_names_;
};

/// Builds a FlatPomdp from assignments, with the semantics of the `.pomdp` format: every table
/// starts at zero; each assignment writes a set of cells; a later assignment overrides an earlier
/// one where they overlap; `kAll` in an index position means every value of that index (a
/// wildcard). So a general rule followed by exceptions works in either table.
///
/// Arguments follow FlatPomdp's order (state before action, as in step(s, a)): the file's
/// `T: a : s : s' p` is set_transition(s, a, s', p), `R: a : s : s' : o v` is
/// set_reward(s, a, s', o, v); O entries are (a, s', o) in both.
///
/// All indices are checked when an assignment is made, probabilities must be finite and
/// non-negative and rewards finite (fbrl::InvalidArgument otherwise). `build()` resolves the
/// assignments and validates the result: every T row and every O row must sum to one within
/// `tolerance` (default 1e-5), and the start distribution too.
///
/// Errors carry positions when the builder is fed from a file: after `set_source(name)`, each
/// assignment is tagged with the line given by the last `set_line(line)`, and every failure is
/// thrown as fbrl::ParseError(name, line, ...) instead, the line being that of the assignment at
/// fault (for a bad row: the last assignment that touched the row; 0 when none did).
class FlatPomdpBuilder {
 public:
  /// A state index.
  using State = FlatPomdp::State;
  /// An action index.
  using Action = FlatPomdp::Action;
  /// An observation index.
  using Observation = FlatPomdp::Observation;

  /// Wildcard index: every state / action / observation.
  static constexpr int kAll = -1;
  /// Default bound on the stored entries (transition and observation non-zeros plus reward
  /// values) and on |A| x |S| and |S| x |O|: 2^26 entries, some 1.5 GB.
  static constexpr std::int64_t kDefaultMaxEntries = std::int64_t{1} << 26;

  /// An empty model with the given sizes (each >= 1). `max_entries` bounds the memory the model
  /// may use; building a larger one fails (that keeps hostile inputs from exhausting memory).
  FlatPomdpBuilder(int num_states, int num_actions, int num_observations,
                   std::int64_t max_entries = kDefaultMaxEntries);

  // --- global settings --------------------------------------------------------------------
  /// The discount factor in [0, 1]. Required.
  FlatPomdpBuilder& set_discount(double discount);
  /// The start distribution, |S| probabilities (default: uniform).
  FlatPomdpBuilder& set_start(std::span<const double> probabilities);
  /// A uniform start distribution (the default).
  FlatPomdpBuilder& set_start_uniform();
  /// Names, each list empty or of the matching size, without duplicates.
  FlatPomdpBuilder& set_state_names(std::vector<std::string> names);
  /// The actions' names (empty, or one per action, without duplicates).
  FlatPomdpBuilder& set_action_names(std::vector<std::string> names);
  /// The observations' names (empty, or one per observation, without duplicates).
  FlatPomdpBuilder& set_observation_names(std::vector<std::string> names);
  /// Row-sum tolerance (default 1e-5).
  FlatPomdpBuilder& set_tolerance(double tolerance);
  /// Whether `reset` rows end the episode (default true: episodic). If false, a reset only
  /// resamples the state from the start distribution and the episode goes on.
  FlatPomdpBuilder& set_reset_ends_episode(bool ends);
  /// Source name for errors; once set, failures are fbrl::ParseError(source, line, ...).
  FlatPomdpBuilder& set_source(std::string source);
  /// The line that tags the following assignments.
  FlatPomdpBuilder& set_line(int line);

  // --- transitions T(next | s, a); s, a and next accept kAll -------------------------------
  /// T(next | s, a) = p.
  FlatPomdpBuilder& set_transition(State s, Action a, State next, double p);
  /// The whole row T(. | s, a): |S| probabilities.
  FlatPomdpBuilder& set_transition_row(State s, Action a, std::span<const double> probabilities);
  /// T(. | s, a) uniform over the states.
  FlatPomdpBuilder& set_transition_uniform(State s, Action a);
  /// T(. | s, a) = 1 at s (the state does not change).
  FlatPomdpBuilder& set_transition_identity(State s, Action a);
  /// T(. | s, a) = the start distribution, and the row is marked as a reset (see
  /// set_reset_ends_episode). A later assignment to the row clears the mark.
  FlatPomdpBuilder& set_transition_reset(State s, Action a);
  /// Every row of action a: an |S| x |S| matrix, row-major (row s, column next).
  FlatPomdpBuilder& set_transition_matrix(Action a, std::span<const double> matrix);

  // --- observations O(o | a, next); a, next and o accept kAll ------------------------------
  /// O(o | a, next) = p.
  FlatPomdpBuilder& set_observation(Action a, State next, Observation o, double p);
  /// The whole row O(. | a, next): |O| probabilities.
  FlatPomdpBuilder& set_observation_row(Action a, State next, std::span<const double> row);
  /// O(. | a, next) uniform over the observations.
  FlatPomdpBuilder& set_observation_uniform(Action a, State next);
  /// Every row of action a: an |S| x |O| matrix, row-major (row next, column o).
  FlatPomdpBuilder& set_observation_matrix(Action a, std::span<const double> matrix);

  // --- rewards R(s, a, next, o); every index accepts kAll ----------------------------------
  /// R(s, a, next, o) = r.
  FlatPomdpBuilder& set_reward(State s, Action a, State next, Observation o, double r);
  /// R(s, a, next, .) for every o: |O| values.
  FlatPomdpBuilder& set_reward_row(State s, Action a, State next,
                                   std::span<const double> by_observation);
  /// R(s, a, ., .): an |S| x |O| matrix, row-major (row next, column o).
  FlatPomdpBuilder& set_reward_matrix(State s, Action a, std::span<const double> matrix);

  // --- episode ends ------------------------------------------------------------------------
  /// Every transition out of (s, a) ends the episode (kAll accepted).
  FlatPomdpBuilder& set_terminal(State s, Action a);
  /// Arriving in `next` ends the episode (kAll accepted).
  FlatPomdpBuilder& set_terminal_state(State next);

  /// Resolves and validates the assignments. The builder can be reused afterwards.
  [[nodiscard]] FlatPomdp build() const;

  /// The number of states.
  [[nodiscard]] int num_states() const noexcept { return num_states_; }
  /// The number of actions.
  [[nodiscard]] int num_actions() const noexcept { return num_actions_; }
  /// The number of observations.
  [[nodiscard]] int num_observations() const noexcept { return num_observations_; }

 private:
  [[noreturn]] void fail(int line, const std::string& what) const;
  void check_index(int index, int size, bool wildcard_ok, const char* what) const;
  void check_probability(double p, const char* table) const;
  void check_span(std::span<const double> values, std::int64_t size, const char* what) const;
  std::int64_t store(std::span<const double> values);
  void push(std::vector<detail::FlatCommand>& table, detail::FlatCommand c);
  [[nodiscard]] std::string describe_state(int s) const;
  [[nodiscard]] std::string describe_action(int a) const;

  int num_states_;
  int num_actions_;
  int num_observations_;
  std::int64_t max_entries_;
  double discount_ = -1.0;  // < 0: not set
  bool discount_set_ = false;
  std::vector<double> start_;  // empty: uniform
  double tolerance_ = 1e-5;
  bool reset_ends_episode_ = true;
  std::string source_;
  int line_ = 0;
  std::vector<std::string> state_names_;
  std::vector<std::string> action_names_;
  std::vector<std::string> observation_names_;
  std::vector<double> pool_;
  std::vector<detail::FlatCommand> t_commands_;
  std::vector<detail::FlatCommand> o_commands_;
  std::vector<detail::FlatCommand> r_commands_;
  std::vector<std::uint8_t> terminal_rows_;    // |A||S|
  std::vector<std::uint8_t> terminal_states_;  // |S|
};

/// Options of the built-in flat Tiger.
struct FlatTigerOptions {
  /// Episodic (the paper's variant): opening a door ends the episode. Otherwise the tiger is
  /// placed again uniformly and the episode goes on (the classic Tiger file).
  bool episodic = true;
  double listen_accuracy = 0.85;  ///< P(hear the tiger's side | listen)
  /// The discount factor.
  double discount = 0.95;
};

/// The classic Tiger problem as a FlatPomdp. States 0 tiger-left, 1 tiger-right; actions
/// 0 open-left, 1 open-right, 2 listen; observations 0 tiger-left (heard left), 1 tiger-right.
/// Listening costs 1 and hears the tiger's side with probability `listen_accuracy`; opening the
/// tiger's door gives -100, the other door +10, an uninformative observation, and a uniformly
/// re-placed tiger (ending the episode when `episodic`). Start uniform.
[[nodiscard]] FlatPomdp flat_tiger(const FlatTigerOptions& options = {});

}  // namespace fbrl::domains
