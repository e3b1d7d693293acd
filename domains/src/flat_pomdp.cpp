// FlatPomdp: queries, sampling, and the builder that resolves `.pomdp`-style assignments.
//
// Resolution. The builder records assignments in three tables (T rows keyed by (a, s), O rows
// keyed by (a, s'), R rows keyed by (a, s)). An assignment may use wildcards, so it applies to a
// set of rows; within a row, assignments apply in the order they were made. Resolving row by row:
//   1. An assignment whose set of cells equals that of a later one is dead (it is overwritten
//      everywhere), so duplicates are dropped up front.
//   2. The live assignments are indexed four ways: concrete (a, key), (a, *), (*, key), (*, *).
//   3. For a row, only the assignments after the last one that overwrites the whole row matter;
//      the four lists are cut there and merged in order.
//   4. The row is rebuilt in a sparse accumulator (a dense value array plus a stamp array, so
//      clearing it costs nothing), checked, renormalised and appended to the CSR arrays.
// The work is proportional to the model's size plus the assignments that matter, not to
// |rows| x |assignments|.
#include "fbrl/domains/flat_pomdp.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

#include "fbrl/bn/error.hpp"

namespace fbrl::domains {

namespace {

using detail::FlatCommand;
using Op = FlatCommand::Op;
constexpr int kAll = FlatPomdpBuilder::kAll;

/// Index of the sampled entry of a row given its cumulative sums (last one exactly 1) and u in
/// [0, 1). Short rows (the usual case) are scanned; long rows are bisected.
inline std::int64_t sample_index(const double* cumulative, std::int64_t n, double u) noexcept {
  if (n <= 8) {
    for (std::int64_t k = 0; k + 1 < n; ++k) {
      if (u < cumulative[k]) return k;
    }
    return n - 1;
  }
  const double* it = std::upper_bound(cumulative, cumulative + n, u);
  const std::int64_t k = it - cumulative;
  return k < n ? k : n - 1;
}

/// The position of `id` in a sorted run of ids, or -1.
inline std::int64_t find_sorted(const int* ids, std::int64_t n, int id) noexcept {
  const int* it = std::lower_bound(ids, ids + n, id);
  return (it != ids + n && *it == id) ? it - ids : -1;
}

std::string format_number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", x);
  return buffer;
}

std::string name_or_index(const std::vector<std::string>& names, int i) {
  if (i == kAll) return "*";
  if (i >= 0 && static_cast<std::size_t>(i) < names.size()) return "'" + names[i] + "'";
  return std::to_string(i);
}

// ------------------------------------------------------------------------------------------
// The four-way index of a table's live assignments.
class CommandIndex {
 public:
  CommandIndex(const std::vector<FlatCommand>& commands, int num_actions, int num_keys)
      : commands_(commands), num_keys_(num_keys) {
    const std::size_t n = commands.size();
    // 1. Dead assignments: an earlier one with exactly the same cells as a later one.
    std::vector<std::uint8_t> live(n, 1);
    {
      std::vector<int> order(n);
      std::iota(order.begin(), order.end(), 0);
      auto scope = [&](int id) {
        const FlatCommand& c = commands[id];
        return std::make_tuple(c.action, c.key, c.i, c.j);
      };
      std::stable_sort(order.begin(), order.end(),
                       [&](int x, int y) { return scope(x) < scope(y); });
      for (std::size_t k = 0; k + 1 < n; ++k) {
        if (scope(order[k]) == scope(order[k + 1])) live[order[k]] = 0;
      }
    }
    // 2. Buckets, each in assignment order.
    const std::int64_t rows = static_cast<std::int64_t>(num_actions) * num_keys;
    cell_begin_.assign(static_cast<std::size_t>(rows) + 1, 0);
    key_begin_.assign(static_cast<std::size_t>(num_keys) + 1, 0);
    by_action_.assign(static_cast<std::size_t>(num_actions), {});
    for (std::size_t id = 0; id < n; ++id) {
      if (!live[id]) continue;
      const FlatCommand& c = commands[id];
      if (c.action != kAll && c.key != kAll) {
        ++cell_begin_[static_cast<std::size_t>(row(c.action, c.key)) + 1];
      } else if (c.key != kAll) {
        ++key_begin_[static_cast<std::size_t>(c.key) + 1];
      }
    }
    std::partial_sum(cell_begin_.begin(), cell_begin_.end(), cell_begin_.begin());
    std::partial_sum(key_begin_.begin(), key_begin_.end(), key_begin_.begin());
    cells_.resize(static_cast<std::size_t>(cell_begin_.back()));
    by_key_.resize(static_cast<std::size_t>(key_begin_.back()));
    std::vector<std::int64_t> cell_fill(cell_begin_.begin(), cell_begin_.end() - 1);
    std::vector<std::int64_t> key_fill(key_begin_.begin(), key_begin_.end() - 1);
    for (std::size_t id = 0; id < n; ++id) {
      if (!live[id]) continue;
      const FlatCommand& c = commands[id];
      const int cid = static_cast<int>(id);
      if (c.action != kAll && c.key != kAll) {
        cells_[static_cast<std::size_t>(
            cell_fill[static_cast<std::size_t>(row(c.action, c.key))]++)] = cid;
      } else if (c.key != kAll) {
        by_key_[static_cast<std::size_t>(key_fill[static_cast<std::size_t>(c.key)]++)] = cid;
      } else if (c.action != kAll) {
        by_action_[static_cast<std::size_t>(c.action)].push_back(cid);
      } else {
        global_.push_back(cid);
      }
    }
  }

  /// The assignments that decide row (a, key), in order; the first one may overwrite the whole
  /// row, none before it matters. `full` tells whether an assignment overwrites a whole row.
  template <typename Full>
  void collect(int a, int key, Full full, std::vector<int>& out) const {
    const std::int64_t r = row(a, key);
    const std::span<const int> lists[4] = {
        std::span<const int>(cells_.data() + cell_begin_[static_cast<std::size_t>(r)],
                             cells_.data() + cell_begin_[static_cast<std::size_t>(r) + 1]),
        std::span<const int>(by_key_.data() + key_begin_[static_cast<std::size_t>(key)],
                             by_key_.data() + key_begin_[static_cast<std::size_t>(key) + 1]),
        std::span<const int>(by_action_[static_cast<std::size_t>(a)]),
        std::span<const int>(global_)};
    // The last whole-row assignment over the four lists: scan each from the back, stopping as
    // soon as the ids drop below the best found so far.
    int threshold = -1;
    for (const auto& list : lists) {
      for (std::size_t k = list.size(); k-- > 0;) {
        if (list[k] <= threshold) break;
        if (full(commands_[static_cast<std::size_t>(list[k])])) {
          threshold = list[k];
          break;
        }
      }
    }
    out.clear();
    for (const auto& list : lists) {
      const auto* first = std::lower_bound(list.data(), list.data() + list.size(), threshold);
      out.insert(out.end(), first, list.data() + list.size());
    }
    std::sort(out.begin(), out.end());
  }

 private:
  [[nodiscard]] std::int64_t row(int a, int key) const noexcept {
    return static_cast<std::int64_t>(a) * num_keys_ + key;
  }
  const std::vector<FlatCommand>& commands_;
  int num_keys_;
  std::vector<std::int64_t> cell_begin_;
  std::vector<int> cells_;
  std::vector<std::int64_t> key_begin_;
  std::vector<int> by_key_;
  std::vector<std::vector<int>> by_action_;
  std::vector<int> global_;
};

// A sparse accumulator over [0, n): set() in O(1), clear() in O(1) amortised.
class SparseAccumulator {
 public:
  explicit SparseAccumulator(int n)
      : value_(static_cast<std::size_t>(n), 0.0), stamp_(static_cast<std::size_t>(n), 0) {}
  void clear() {
    touched_.clear();
    if (++generation_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0U);
      generation_ = 1;
    }
  }
  void set(int i, double v) {
    auto& stamp = stamp_[static_cast<std::size_t>(i)];
    if (stamp != generation_) {
      stamp = generation_;
      touched_.push_back(i);
    }
    value_[static_cast<std::size_t>(i)] = v;
  }
  void fill(double v) {
    clear();
    if (v == 0.0) return;
    for (int i = 0; i < static_cast<int>(value_.size()); ++i) set(i, v);
  }
  /// The non-zero entries, sorted by index.
  void extract(std::vector<int>& ids, std::vector<double>& values) {
    std::sort(touched_.begin(), touched_.end());
    ids.clear();
    values.clear();
    for (int i : touched_) {
      const double v = value_[static_cast<std::size_t>(i)];
      if (v != 0.0) {
        ids.push_back(i);
        values.push_back(v);
      }
    }
  }

 private:
  std::vector<double> value_;
  std::vector<std::uint32_t> stamp_;
  std::uint32_t generation_ = 1;
  std::vector<int> touched_;
};

// The reward accumulator of one row (s, a): a default vector over o and exceptions per s'.
class RewardAccumulator {
 public:
  RewardAccumulator(int num_states, int num_observations)
      : num_obs_(num_observations),
        default_(static_cast<std::size_t>(num_observations), 0.0),
        stamp_(static_cast<std::size_t>(num_states), 0),
        slot_of_(static_cast<std::size_t>(num_states), 0) {}

  void reset_all(double v) {
    std::fill(default_.begin(), default_.end(), v);
    clear_exceptions();
  }
  void reset_all(const double* by_obs) {
    std::copy(by_obs, by_obs + num_obs_, default_.begin());
    clear_exceptions();
  }
  void set_default_obs(int o, double v) {
    default_[static_cast<std::size_t>(o)] = v;
    for (std::size_t k = 0; k < nexts_.size(); ++k) slots_[k * num_obs_ + o] = v;
  }
  double* slot(int next) {
    auto& stamp = stamp_[static_cast<std::size_t>(next)];
    if (stamp != generation_) {
      stamp = generation_;
      slot_of_[static_cast<std::size_t>(next)] = static_cast<int>(nexts_.size());
      nexts_.push_back(next);
      slots_.insert(slots_.end(), default_.begin(), default_.end());
    }
    return slots_.data() +
           static_cast<std::size_t>(slot_of_[static_cast<std::size_t>(next)]) * num_obs_;
  }
  [[nodiscard]] int find(int next) const {
    return stamp_[static_cast<std::size_t>(next)] == generation_
               ? slot_of_[static_cast<std::size_t>(next)]
               : -1;
  }
  [[nodiscard]] const std::vector<double>& default_values() const { return default_; }
  [[nodiscard]] const std::vector<int>& nexts() const { return nexts_; }
  [[nodiscard]] const double* slot_values(int k) const {
    return slots_.data() + static_cast<std::size_t>(k) * num_obs_;
  }

 private:
  void clear_exceptions() {
    nexts_.clear();
    slots_.clear();
    if (++generation_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0U);
      generation_ = 1;
    }
  }
  std::size_t num_obs_;
  std::vector<double> default_;
  std::vector<std::uint32_t> stamp_;
  std::vector<int> slot_of_;
  std::uint32_t generation_ = 1;
  std::vector<int> nexts_;
  std::vector<double> slots_;
};

}  // namespace

// ============================================================================================
// FlatPomdp

void FlatPomdp::check_state(State s) const {
  if (s < 0 || s >= num_states_) {
    throw InvalidArgument("FlatPomdp: state " + std::to_string(s) + " out of range [0, " +
                          std::to_string(num_states_) + ")");
  }
}
void FlatPomdp::check_action(Action a) const {
  if (a < 0 || a >= num_actions_) {
    throw InvalidArgument("FlatPomdp: action " + std::to_string(a) + " out of range [0, " +
                          std::to_string(num_actions_) + ")");
  }
}
void FlatPomdp::check_observation(Observation o) const {
  if (o < 0 || o >= num_observations_) {
    throw InvalidArgument("FlatPomdp: observation " + std::to_string(o) + " out of range [0, " +
                          std::to_string(num_observations_) + ")");
  }
}

FlatPomdp::State FlatPomdp::sample_start(bn::Rng& rng) const {
  const auto k = sample_index(start_cumulative_.data(),
                              static_cast<std::int64_t>(start_cumulative_.size()), rng.uniform());
  return start_support_[static_cast<std::size_t>(k)];
}

FlatPomdp::StepResult FlatPomdp::step(State& s, Action a, bn::Rng& rng) const {
  assert(s >= 0 && s < num_states_ && a >= 0 && a < num_actions_);
  const std::int64_t r = row(s, a);
  const std::int64_t tb = t_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k =
      tb + sample_index(t_cumulative_.data() + tb, t_begin_[static_cast<std::size_t>(r) + 1] - tb,
                        rng.uniform());
  const State next = t_next_[static_cast<std::size_t>(k)];
  const std::int64_t orow = row(next, a);
  const std::int64_t ob = o_begin_[static_cast<std::size_t>(orow)];
  const std::int64_t ok =
      ob + sample_index(o_cumulative_.data() + ob,
                        o_begin_[static_cast<std::size_t>(orow) + 1] - ob, rng.uniform());
  StepResult result;
  result.observation = o_obs_[static_cast<std::size_t>(ok)];
  result.reward = reward_at(t_reward_[static_cast<std::size_t>(k)], result.observation);
  result.terminal = ((row_flags_[static_cast<std::size_t>(r)] & 1U) |
                     terminal_state_[static_cast<std::size_t>(next)]) != 0;
  s = next;
  return result;
}

FlatPomdp::RolloutStepResult FlatPomdp::rollout_step(State& s, Action a, bn::Rng& rng) const {
  assert(s >= 0 && s < num_states_ && a >= 0 && a < num_actions_);
  const std::int64_t r = row(s, a);
  const std::int64_t tb = t_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k =
      tb + sample_index(t_cumulative_.data() + tb, t_begin_[static_cast<std::size_t>(r) + 1] - tb,
                        rng.uniform());
  const State next = t_next_[static_cast<std::size_t>(k)];
  const std::int64_t ref = t_reward_[static_cast<std::size_t>(k)];
  RolloutStepResult result;
  // The observation is drawn only when the reward depends on it.
  result.reward = reward_at(ref, (ref & 1) != 0 ? sample_observation(a, next, rng) : 0);
  result.terminal = ((row_flags_[static_cast<std::size_t>(r)] & 1U) |
                     terminal_state_[static_cast<std::size_t>(next)]) != 0;
  s = next;
  return result;
}

FlatPomdp::State FlatPomdp::sample_next_state(State s, Action a, bn::Rng& rng) const {
  assert(s >= 0 && s < num_states_ && a >= 0 && a < num_actions_);
  const std::int64_t r = row(s, a);
  const std::int64_t tb = t_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k =
      tb + sample_index(t_cumulative_.data() + tb, t_begin_[static_cast<std::size_t>(r) + 1] - tb,
                        rng.uniform());
  return t_next_[static_cast<std::size_t>(k)];
}

FlatPomdp::Observation FlatPomdp::sample_observation(Action a, State next, bn::Rng& rng) const {
  assert(next >= 0 && next < num_states_ && a >= 0 && a < num_actions_);
  const std::int64_t r = row(next, a);
  const std::int64_t ob = o_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k =
      ob + sample_index(o_cumulative_.data() + ob, o_begin_[static_cast<std::size_t>(r) + 1] - ob,
                        rng.uniform());
  return o_obs_[static_cast<std::size_t>(k)];
}

double FlatPomdp::start_probability(State s) const {
  check_state(s);
  return start_[static_cast<std::size_t>(s)];
}

double FlatPomdp::transition_probability(State s, Action a, State next) const {
  check_state(s);
  check_action(a);
  check_state(next);
  const std::int64_t r = row(s, a);
  const std::int64_t b = t_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k =
      find_sorted(t_next_.data() + b, t_begin_[static_cast<std::size_t>(r) + 1] - b, next);
  return k < 0 ? 0.0 : t_prob_[static_cast<std::size_t>(b + k)];
}

FlatPomdp::SparseRow FlatPomdp::transitions(State s, Action a) const {
  check_state(s);
  check_action(a);
  const std::int64_t r = row(s, a);
  const auto b = static_cast<std::size_t>(t_begin_[static_cast<std::size_t>(r)]);
  const auto e = static_cast<std::size_t>(t_begin_[static_cast<std::size_t>(r) + 1]);
  return {std::span<const int>(t_next_).subspan(b, e - b),
          std::span<const double>(t_prob_).subspan(b, e - b)};
}

double FlatPomdp::observation_probability(Action a, State next, Observation o) const {
  check_action(a);
  check_state(next);
  check_observation(o);
  const std::int64_t r = row(next, a);
  const std::int64_t b = o_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k =
      find_sorted(o_obs_.data() + b, o_begin_[static_cast<std::size_t>(r) + 1] - b, o);
  return k < 0 ? 0.0 : o_prob_[static_cast<std::size_t>(b + k)];
}

FlatPomdp::SparseRow FlatPomdp::observations(Action a, State next) const {
  check_action(a);
  check_state(next);
  const std::int64_t r = row(next, a);
  const auto b = static_cast<std::size_t>(o_begin_[static_cast<std::size_t>(r)]);
  const auto e = static_cast<std::size_t>(o_begin_[static_cast<std::size_t>(r) + 1]);
  return {std::span<const int>(o_obs_).subspan(b, e - b),
          std::span<const double>(o_prob_).subspan(b, e - b)};
}

double FlatPomdp::reward(State s, Action a, State next, Observation o) const {
  check_state(s);
  check_action(a);
  check_state(next);
  check_observation(o);
  const std::int64_t r = row(s, a);
  const std::int64_t b = r_except_begin_[static_cast<std::size_t>(r)];
  const std::int64_t k = find_sorted(r_except_next_.data() + b,
                                     r_except_begin_[static_cast<std::size_t>(r) + 1] - b, next);
  const std::int64_t ref = k < 0 ? r_default_[static_cast<std::size_t>(r)]
                                 : r_except_ref_[static_cast<std::size_t>(b + k)];
  return reward_at(ref, o);
}

double FlatPomdp::expected_reward(State s, Action a) const {
  check_state(s);
  check_action(a);
  return expected_reward_[static_cast<std::size_t>(row(s, a))];
}

bool FlatPomdp::terminal(State s, Action a, State next) const {
  check_state(s);
  check_action(a);
  check_state(next);
  return ((row_flags_[static_cast<std::size_t>(row(s, a))] & 1U) |
          terminal_state_[static_cast<std::size_t>(next)]) != 0;
}

bool FlatPomdp::is_reset(State s, Action a) const {
  check_state(s);
  check_action(a);
  return (row_flags_[static_cast<std::size_t>(row(s, a))] & 2U) != 0;
}

namespace {
std::string name_of(const std::vector<std::string>& names, int i) {
  return names.empty() ? std::to_string(i) : names[static_cast<std::size_t>(i)];
}
int index_of(const std::vector<std::string>& names, std::string_view name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}
}  // namespace

std::string FlatPomdp::state_name(State s) const {
  check_state(s);
  return name_of(state_names_, s);
}
std::string FlatPomdp::action_name(Action a) const {
  check_action(a);
  return name_of(action_names_, a);
}
std::string FlatPomdp::observation_name(Observation o) const {
  check_observation(o);
  return name_of(observation_names_, o);
}
FlatPomdp::State FlatPomdp::find_state(std::string_view name) const {
  return index_of(state_names_, name);
}
FlatPomdp::Action FlatPomdp::find_action(std::string_view name) const {
  return index_of(action_names_, name);
}
FlatPomdp::Observation FlatPomdp::find_observation(std::string_view name) const {
  return index_of(observation_names_, name);
}

std::int64_t FlatPomdp::num_stored_entries() const noexcept {
  return static_cast<std::int64_t>(t_next_.size() + o_obs_.size() + reward_pool_.size());
}

// ============================================================================================
// FlatPomdpBuilder: recording

FlatPomdpBuilder::FlatPomdpBuilder(int num_states, int num_actions, int num_observations,
                                   std::int64_t max_entries)
    : num_states_(num_states),
      num_actions_(num_actions),
      num_observations_(num_observations),
      max_entries_(max_entries) {
  if (num_states < 1 || num_actions < 1 || num_observations < 1) {
    throw InvalidArgument("FlatPomdpBuilder: sizes must be at least 1 (got " +
                          std::to_string(num_states) + " states, " + std::to_string(num_actions) +
                          " actions, " + std::to_string(num_observations) + " observations)");
  }
  if (max_entries < 1 || static_cast<std::int64_t>(num_actions) * num_states > max_entries ||
      static_cast<std::int64_t>(num_states) * num_observations > max_entries) {
    throw InvalidArgument(
        "FlatPomdpBuilder: " + std::to_string(num_states) + " states, " +
        std::to_string(num_actions) + " actions and " + std::to_string(num_observations) +
        " observations exceed the size limit of " + std::to_string(max_entries) + " entries");
  }
  terminal_rows_.assign(static_cast<std::size_t>(num_actions) * num_states, 0);
  terminal_states_.assign(static_cast<std::size_t>(num_states), 0);
}

void FlatPomdpBuilder::fail(int line, const std::string& what) const {
  if (!source_.empty()) throw ParseError(source_, line, what);
  throw InvalidArgument("FlatPomdpBuilder: " + what);
}

void FlatPomdpBuilder::check_index(int index, int size, bool wildcard_ok, const char* what) const {
  if (index == kAll && wildcard_ok) return;
  if (index < 0 || index >= size) {
    fail(line_, std::string(what) + " index " + std::to_string(index) + " out of range [0, " +
                    std::to_string(size) + ")");
  }
}

void FlatPomdpBuilder::check_probability(double p, const char* table) const {
  if (!(p >= 0.0) || !std::isfinite(p)) {
    fail(line_, std::string(table) + ": probability " + format_number(p) +
                    " is not a finite non-negative number");
  }
}

void FlatPomdpBuilder::check_span(std::span<const double> values, std::int64_t size,
                                  const char* what) const {
  if (static_cast<std::int64_t>(values.size()) != size) {
    fail(line_, std::string(what) + ": expected " + std::to_string(size) + " values, got " +
                    std::to_string(values.size()));
  }
}

std::int64_t FlatPomdpBuilder::store(std::span<const double> values) {
  const auto offset = static_cast<std::int64_t>(pool_.size());
  pool_.insert(pool_.end(), values.begin(), values.end());
  return offset;
}

void FlatPomdpBuilder::push(std::vector<detail::FlatCommand>& table, detail::FlatCommand c) {
  c.line = line_;
  table.push_back(c);
}

std::string FlatPomdpBuilder::describe_state(int s) const { return name_or_index(state_names_, s); }
std::string FlatPomdpBuilder::describe_action(int a) const {
  return name_or_index(action_names_, a);
}

FlatPomdpBuilder& FlatPomdpBuilder::set_discount(double discount) {
  if (!(discount >= 0.0 && discount <= 1.0)) {
    fail(line_, "discount " + format_number(discount) + " is not in [0, 1]");
  }
  discount_ = discount;
  discount_set_ = true;
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_start(std::span<const double> probabilities) {
  check_span(probabilities, num_states_, "start distribution");
  for (double p : probabilities) check_probability(p, "start");
  start_.assign(probabilities.begin(), probabilities.end());
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_start_uniform() {
  start_.clear();
  return *this;
}

namespace {
void check_names(const std::vector<std::string>& names, int size, const char* what,
                 const std::function<void(const std::string&)>& fail) {
  if (names.empty()) return;
  if (names.size() != static_cast<std::size_t>(size)) {
    fail(std::string("expected ") + std::to_string(size) + " " + what + " names, got " +
         std::to_string(names.size()));
  }
  std::vector<std::string> sorted = names;
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end()) fail(std::string("duplicate ") + what + " name '" + *dup + "'");
  if (!sorted.empty() && sorted.front().empty()) fail(std::string("empty ") + what + " name");
}
}  // namespace

FlatPomdpBuilder& FlatPomdpBuilder::set_state_names(std::vector<std::string> names) {
  check_names(names, num_states_, "state", [&](const std::string& m) { fail(line_, m); });
  state_names_ = std::move(names);
  return *this;
}
FlatPomdpBuilder& FlatPomdpBuilder::set_action_names(std::vector<std::string> names) {
  check_names(names, num_actions_, "action", [&](const std::string& m) { fail(line_, m); });
  action_names_ = std::move(names);
  return *this;
}
FlatPomdpBuilder& FlatPomdpBuilder::set_observation_names(std::vector<std::string> names) {
  check_names(names, num_observations_, "observation",
              [&](const std::string& m) { fail(line_, m); });
  observation_names_ = std::move(names);
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_tolerance(double tolerance) {
  if (!(tolerance >= 0.0 && tolerance < 1.0)) {
    fail(line_, "tolerance " + format_number(tolerance) + " is not in [0, 1)");
  }
  tolerance_ = tolerance;
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_reset_ends_episode(bool ends) {
  reset_ends_episode_ = ends;
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_source(std::string source) {
  source_ = std::move(source);
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_line(int line) {
  line_ = line;
  return *this;
}

// --- transitions ------------------------------------------------------------------------------

FlatPomdpBuilder& FlatPomdpBuilder::set_transition(State s, Action a, State next, double p) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  check_index(next, num_states_, true, "next state");
  check_probability(p, "T");
  push(t_commands_, {.action = a, .key = s, .i = next, .op = Op::kCell, .value = p});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_transition_row(State s, Action a,
                                                       std::span<const double> probabilities) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  check_span(probabilities, num_states_, "T row");
  for (double p : probabilities) check_probability(p, "T");
  push(t_commands_, {.action = a, .key = s, .op = Op::kRow, .data = store(probabilities)});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_transition_uniform(State s, Action a) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  push(t_commands_, {.action = a, .key = s, .op = Op::kUniform});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_transition_identity(State s, Action a) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  push(t_commands_, {.action = a, .key = s, .op = Op::kIdentity});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_transition_reset(State s, Action a) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  push(t_commands_, {.action = a, .key = s, .op = Op::kReset});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_transition_matrix(Action a,
                                                          std::span<const double> matrix) {
  check_index(a, num_actions_, true, "action");
  check_span(matrix, static_cast<std::int64_t>(num_states_) * num_states_, "T matrix");
  for (double p : matrix) check_probability(p, "T");
  push(t_commands_,
       {.action = a, .op = Op::kRow, .data = store(matrix), .key_stride = num_states_});
  return *this;
}

// --- observations -----------------------------------------------------------------------------

FlatPomdpBuilder& FlatPomdpBuilder::set_observation(Action a, State next, Observation o, double p) {
  check_index(a, num_actions_, true, "action");
  check_index(next, num_states_, true, "state");
  check_index(o, num_observations_, true, "observation");
  check_probability(p, "O");
  push(o_commands_, {.action = a, .key = next, .i = o, .op = Op::kCell, .value = p});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_observation_row(Action a, State next,
                                                        std::span<const double> row) {
  check_index(a, num_actions_, true, "action");
  check_index(next, num_states_, true, "state");
  check_span(row, num_observations_, "O row");
  for (double p : row) check_probability(p, "O");
  push(o_commands_, {.action = a, .key = next, .op = Op::kRow, .data = store(row)});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_observation_uniform(Action a, State next) {
  check_index(a, num_actions_, true, "action");
  check_index(next, num_states_, true, "state");
  push(o_commands_, {.action = a, .key = next, .op = Op::kUniform});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_observation_matrix(Action a,
                                                           std::span<const double> matrix) {
  check_index(a, num_actions_, true, "action");
  check_span(matrix, static_cast<std::int64_t>(num_states_) * num_observations_, "O matrix");
  for (double p : matrix) check_probability(p, "O");
  push(o_commands_,
       {.action = a, .op = Op::kRow, .data = store(matrix), .key_stride = num_observations_});
  return *this;
}

// --- rewards ----------------------------------------------------------------------------------

namespace {
bool all_finite(std::span<const double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}
}  // namespace

FlatPomdpBuilder& FlatPomdpBuilder::set_reward(State s, Action a, State next, Observation o,
                                               double r) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  check_index(next, num_states_, true, "next state");
  check_index(o, num_observations_, true, "observation");
  if (!std::isfinite(r)) fail(line_, "R: reward " + format_number(r) + " is not finite");
  push(r_commands_, {.action = a, .key = s, .i = next, .j = o, .op = Op::kCell, .value = r});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_reward_row(State s, Action a, State next,
                                                   std::span<const double> by_observation) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  check_index(next, num_states_, true, "next state");
  check_span(by_observation, num_observations_, "R row");
  if (!all_finite(by_observation)) fail(line_, "R: a reward is not finite");
  push(r_commands_,
       {.action = a, .key = s, .i = next, .op = Op::kRow, .data = store(by_observation)});
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_reward_matrix(State s, Action a,
                                                      std::span<const double> matrix) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  check_span(matrix, static_cast<std::int64_t>(num_states_) * num_observations_, "R matrix");
  if (!all_finite(matrix)) fail(line_, "R: a reward is not finite");
  push(r_commands_, {.action = a, .key = s, .op = Op::kMatrix, .data = store(matrix)});
  return *this;
}

// --- episode ends -----------------------------------------------------------------------------

FlatPomdpBuilder& FlatPomdpBuilder::set_terminal(State s, Action a) {
  check_index(s, num_states_, true, "state");
  check_index(a, num_actions_, true, "action");
  for (int aa = 0; aa < num_actions_; ++aa) {
    if (a != kAll && aa != a) continue;
    for (int ss = 0; ss < num_states_; ++ss) {
      if (s != kAll && ss != s) continue;
      terminal_rows_[static_cast<std::size_t>(aa) * num_states_ + ss] = 1;
    }
  }
  return *this;
}

FlatPomdpBuilder& FlatPomdpBuilder::set_terminal_state(State next) {
  check_index(next, num_states_, true, "state");
  for (int ss = 0; ss < num_states_; ++ss) {
    if (next == kAll || ss == next) terminal_states_[static_cast<std::size_t>(ss)] = 1;
  }
  return *this;
}

// ============================================================================================
// FlatPomdpBuilder: resolution

namespace {

/// Checks that a row sums to one within `tolerance`, then renormalises it exactly and writes its
/// cumulative sums (the last one exactly 1). Returns false with the sum when it does not.
bool normalise(std::vector<double>& values, std::vector<double>& cumulative, double tolerance,
               double& sum) {
  sum = 0.0;
  for (double v : values) sum += v;
  if (!(std::abs(sum - 1.0) <= tolerance) || sum <= 0.0) return false;
  cumulative.resize(values.size());
  double running = 0.0;
  for (std::size_t k = 0; k < values.size(); ++k) {
    values[k] /= sum;
    running += values[k];
    cumulative[k] = running;
  }
  if (!cumulative.empty()) cumulative.back() = 1.0;
  return true;
}

std::string sum_message(double sum, double tolerance) {
  return sum == 0.0 ? std::string("no probabilities are given (the row is all zero)")
                    : "the probabilities sum to " + format_number(sum) +
                          " instead of 1 (tolerance " + format_number(tolerance) + ")";
}

}  // namespace

FlatPomdp FlatPomdpBuilder::build() const {
  const int S = num_states_;
  const int A = num_actions_;
  const int NO = num_observations_;
  if (!discount_set_) fail(0, "no discount factor was given");

  FlatPomdp m;
  m.num_states_ = S;
  m.num_actions_ = A;
  m.num_observations_ = NO;
  m.discount_ = discount_;
  m.state_names_ = state_names_;
  m.action_names_ = action_names_;
  m.observation_names_ = observation_names_;

  std::int64_t entries = 0;
  auto count_entries = [&](std::int64_t n, int line) {
    entries += n;
    if (entries > max_entries_) {
      fail(line, "the model needs more than " + std::to_string(max_entries_) +
                     " stored entries (the size limit)");
    }
  };

  // --- start distribution ---------------------------------------------------------------------
  std::vector<int> ids;
  std::vector<double> values;
  std::vector<double> cumulative;
  if (start_.empty()) {
    m.start_.assign(static_cast<std::size_t>(S), 1.0 / S);
  } else {
    m.start_ = start_;
  }
  {
    ids.clear();
    values.clear();
    for (int s = 0; s < S; ++s) {
      if (m.start_[static_cast<std::size_t>(s)] != 0.0) {
        ids.push_back(s);
        values.push_back(m.start_[static_cast<std::size_t>(s)]);
      }
    }
    double sum = 0.0;
    if (!normalise(values, cumulative, tolerance_, sum)) {
      fail(0, "start distribution: " + sum_message(sum, tolerance_));
    }
    std::fill(m.start_.begin(), m.start_.end(), 0.0);
    for (std::size_t k = 0; k < ids.size(); ++k)
      m.start_[static_cast<std::size_t>(ids[k])] = values[k];
    m.start_support_ = ids;
    m.start_cumulative_ = cumulative;
  }

  const std::int64_t rows = static_cast<std::int64_t>(A) * S;
  std::vector<int> list;
  auto full_tt = [](const FlatCommand& c) { return c.i == kAll; };

  // --- observations: rows (a, next) -------------------------------------------------------------
  {
    const CommandIndex index(o_commands_, A, S);
    SparseAccumulator acc(NO);
    m.o_begin_.assign(static_cast<std::size_t>(rows) + 1, 0);
    for (int a = 0; a < A; ++a) {
      for (int next = 0; next < S; ++next) {
        index.collect(a, next, full_tt, list);
        acc.clear();
        int line = 0;
        for (int id : list) {
          const FlatCommand& c = o_commands_[static_cast<std::size_t>(id)];
          line = c.line;
          switch (c.op) {
            case Op::kCell:
              if (c.i == kAll) {
                acc.fill(c.value);
              } else {
                acc.set(c.i, c.value);
              }
              break;
            case Op::kRow: {
              acc.clear();
              const double* base = pool_.data() + c.data + next * c.key_stride;
              for (int o = 0; o < NO; ++o) {
                if (base[o] != 0.0) acc.set(o, base[o]);
              }
              break;
            }
            case Op::kUniform:
              acc.fill(1.0 / NO);
              break;
            default:
              assert(false);
          }
        }
        acc.extract(ids, values);
        double sum = 0.0;
        if (!normalise(values, cumulative, tolerance_, sum)) {
          fail(line, "O: action " + describe_action(a) + ", state " + describe_state(next) + ": " +
                         sum_message(sum, tolerance_));
        }
        count_entries(static_cast<std::int64_t>(ids.size()), line);
        m.o_obs_.insert(m.o_obs_.end(), ids.begin(), ids.end());
        m.o_prob_.insert(m.o_prob_.end(), values.begin(), values.end());
        m.o_cumulative_.insert(m.o_cumulative_.end(), cumulative.begin(), cumulative.end());
        m.o_begin_[static_cast<std::size_t>(m.row(next, a)) + 1] =
            static_cast<std::int64_t>(m.o_obs_.size());
      }
    }
  }

  // --- transitions and rewards: rows (s, a) -----------------------------------------------------
  const CommandIndex t_index(t_commands_, A, S);
  const CommandIndex r_index(r_commands_, A, S);
  SparseAccumulator acc(S);
  RewardAccumulator racc(S, NO);
  std::vector<std::int64_t> slot_ref;
  std::vector<int> order;
  auto full_r = [](const FlatCommand& c) { return c.i == kAll && c.j == kAll; };
  auto store_reward = [&](const double* by_obs, int line) -> std::int64_t {
    const bool constant =
        std::all_of(by_obs, by_obs + NO, [&](double v) { return v == by_obs[0]; });
    const auto offset = static_cast<std::int64_t>(m.reward_pool_.size());
    if (constant) {
      m.reward_pool_.push_back(by_obs[0]);
      count_entries(1, line);
      return offset << 1;
    }
    m.reward_pool_.insert(m.reward_pool_.end(), by_obs, by_obs + NO);
    m.reward_uses_obs_ = true;
    count_entries(NO, line);
    return (offset << 1) | 1;
  };

  m.t_begin_.assign(static_cast<std::size_t>(rows) + 1, 0);
  m.r_default_.assign(static_cast<std::size_t>(rows), 0);
  m.r_except_begin_.assign(static_cast<std::size_t>(rows) + 1, 0);
  m.expected_reward_.assign(static_cast<std::size_t>(rows), 0.0);
  m.row_flags_.assign(static_cast<std::size_t>(rows), 0);
  m.terminal_state_ = terminal_states_;
  double min_reward = std::numeric_limits<double>::infinity();
  double max_reward = -std::numeric_limits<double>::infinity();

  for (int a = 0; a < A; ++a) {
    for (int s = 0; s < S; ++s) {
      const std::int64_t r = m.row(s, a);
      // Transition row.
      t_index.collect(a, s, full_tt, list);
      acc.clear();
      bool reset = false;
      int line = 0;
      for (int id : list) {
        const FlatCommand& c = t_commands_[static_cast<std::size_t>(id)];
        line = c.line;
        reset = false;
        switch (c.op) {
          case Op::kCell:
            if (c.i == kAll) {
              acc.fill(c.value);
            } else {
              acc.set(c.i, c.value);
            }
            break;
          case Op::kRow: {
            acc.clear();
            const double* base = pool_.data() + c.data + s * c.key_stride;
            for (int next = 0; next < S; ++next) {
              if (base[next] != 0.0) acc.set(next, base[next]);
            }
            break;
          }
          case Op::kUniform:
            acc.fill(1.0 / S);
            break;
          case Op::kIdentity:
            acc.clear();
            acc.set(s, 1.0);
            break;
          case Op::kReset:
            acc.clear();
            for (int next : m.start_support_)
              acc.set(next, m.start_[static_cast<std::size_t>(next)]);
            reset = true;
            break;
          default:
            assert(false);
        }
      }
      acc.extract(ids, values);
      double sum = 0.0;
      if (!normalise(values, cumulative, tolerance_, sum)) {
        fail(line, "T: action " + describe_action(a) + ", state " + describe_state(s) + ": " +
                       sum_message(sum, tolerance_));
      }
      count_entries(static_cast<std::int64_t>(ids.size()), line);
      const auto t_first = m.t_next_.size();
      m.t_next_.insert(m.t_next_.end(), ids.begin(), ids.end());
      m.t_prob_.insert(m.t_prob_.end(), values.begin(), values.end());
      m.t_cumulative_.insert(m.t_cumulative_.end(), cumulative.begin(), cumulative.end());
      m.t_begin_[static_cast<std::size_t>(r) + 1] = static_cast<std::int64_t>(m.t_next_.size());
      m.row_flags_[static_cast<std::size_t>(r)] = static_cast<std::uint8_t>(
          ((terminal_rows_[static_cast<std::size_t>(r)] != 0 || (reset && reset_ends_episode_))
               ? 1U
               : 0U) |
          (reset ? 2U : 0U));

      // Reward row.
      r_index.collect(a, s, full_r, list);
      racc.reset_all(0.0);
      int rline = 0;
      for (int id : list) {
        const FlatCommand& c = r_commands_[static_cast<std::size_t>(id)];
        rline = c.line;
        switch (c.op) {
          case Op::kCell:
            if (c.i == kAll && c.j == kAll) {
              racc.reset_all(c.value);
            } else if (c.i == kAll) {
              racc.set_default_obs(c.j, c.value);
            } else if (c.j == kAll) {
              std::fill_n(racc.slot(c.i), NO, c.value);
            } else {
              racc.slot(c.i)[c.j] = c.value;
            }
            break;
          case Op::kRow: {
            const double* base = pool_.data() + c.data;
            if (c.i == kAll) {
              racc.reset_all(base);
            } else {
              std::copy_n(base, NO, racc.slot(c.i));
            }
            break;
          }
          case Op::kMatrix: {
            const double* base = pool_.data() + c.data;
            racc.reset_all(base);  // row next = 0 as the default; the others as exceptions
            for (int next = 1; next < S; ++next) {
              std::copy_n(base + static_cast<std::int64_t>(next) * NO, NO, racc.slot(next));
            }
            break;
          }
          default:
            assert(false);
        }
      }
      const std::int64_t default_ref = store_reward(racc.default_values().data(), rline);
      m.r_default_[static_cast<std::size_t>(r)] = default_ref;
      const auto& nexts = racc.nexts();
      order.resize(nexts.size());
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int x, int y) {
        return nexts[static_cast<std::size_t>(x)] < nexts[static_cast<std::size_t>(y)];
      });
      slot_ref.assign(nexts.size(), default_ref);
      const double* def = racc.default_values().data();
      for (int k : order) {
        const double* v = racc.slot_values(k);
        if (std::equal(v, v + NO, def)) continue;
        slot_ref[static_cast<std::size_t>(k)] = store_reward(v, rline);
        m.r_except_next_.push_back(nexts[static_cast<std::size_t>(k)]);
        m.r_except_ref_.push_back(slot_ref[static_cast<std::size_t>(k)]);
      }
      m.r_except_begin_[static_cast<std::size_t>(r) + 1] =
          static_cast<std::int64_t>(m.r_except_next_.size());

      // Reward references of the transition non-zeros, expected reward and range.
      double expected = 0.0;
      for (std::size_t k = t_first; k < m.t_next_.size(); ++k) {
        const int next = m.t_next_[k];
        const int slot = racc.find(next);
        const std::int64_t ref = slot < 0 ? default_ref : slot_ref[static_cast<std::size_t>(slot)];
        m.t_reward_.push_back(ref);
        const double p = m.t_prob_[k];
        if ((ref & 1) == 0) {
          const double value = m.reward_at(ref, 0);
          expected += p * value;
          min_reward = std::min(min_reward, value);
          max_reward = std::max(max_reward, value);
        } else {
          const std::int64_t orow = m.row(next, a);
          for (auto q = m.o_begin_[static_cast<std::size_t>(orow)];
               q < m.o_begin_[static_cast<std::size_t>(orow) + 1]; ++q) {
            const double value = m.reward_at(ref, m.o_obs_[static_cast<std::size_t>(q)]);
            expected += p * m.o_prob_[static_cast<std::size_t>(q)] * value;
            min_reward = std::min(min_reward, value);
            max_reward = std::max(max_reward, value);
          }
        }
      }
      m.expected_reward_[static_cast<std::size_t>(r)] = expected;
    }
  }
  m.min_reward_ = min_reward;
  m.max_reward_ = max_reward;
  return m;
}

// ============================================================================================
// The classic Tiger

FlatPomdp flat_tiger(const FlatTigerOptions& options) {
  if (!(options.listen_accuracy >= 0.0 && options.listen_accuracy <= 1.0)) {
    throw InvalidArgument("flat_tiger: listen_accuracy " + format_number(options.listen_accuracy) +
                          " is not in [0, 1]");
  }
  constexpr int kLeft = 0, kRight = 1;
  constexpr int kOpenLeft = 0, kOpenRight = 1, kListen = 2;
  FlatPomdpBuilder b(2, 3, 2);
  b.set_discount(options.discount);
  b.set_state_names({"tiger-left", "tiger-right"});
  b.set_action_names({"open-left", "open-right", "listen"});
  b.set_observation_names({"tiger-left", "tiger-right"});
  b.set_start_uniform();
  // Listening leaves the tiger where it is; opening a door places it again uniformly.
  b.set_transition_identity(kAll, kListen);
  b.set_transition_uniform(kAll, kOpenLeft);
  b.set_transition_uniform(kAll, kOpenRight);
  if (options.episodic) {
    b.set_terminal(kAll, kOpenLeft);
    b.set_terminal(kAll, kOpenRight);
  }
  const double p = options.listen_accuracy;
  b.set_observation(kListen, kLeft, kLeft, p).set_observation(kListen, kLeft, kRight, 1.0 - p);
  b.set_observation(kListen, kRight, kRight, p).set_observation(kListen, kRight, kLeft, 1.0 - p);
  b.set_observation_uniform(kOpenLeft, kAll);
  b.set_observation_uniform(kOpenRight, kAll);
  b.set_reward(kAll, kListen, kAll, kAll, -1.0);
  b.set_reward(kLeft, kOpenLeft, kAll, kAll, -100.0);
  b.set_reward(kRight, kOpenLeft, kAll, kAll, 10.0);
  b.set_reward(kRight, kOpenRight, kAll, kAll, -100.0);
  b.set_reward(kLeft, kOpenRight, kAll, kAll, 10.0);
  return b.build();
}

}  // namespace fbrl::domains
