// Forward-backward and forward-filtering backward-sampling (FFBS) for a discrete hidden Markov
// model whose transitions change from step to step (one kernel per action, say) and are sparse.
//
// The model. States are 0..S-1. An episode of T steps has hidden states s_0..s_T:
//
//     s_0 ~ pi                        (the episode's initial distribution, a vector of S entries)
//     s_t ~ K_{k_t}(s_{t-1}, .)       t = 1..T, k_t the step's kernel id (e.g. the action a_{t-1})
//     evidence at t: e_{m_t}(s_t)     an emission row (e.g. p(o_t | a_{t-1}, s_t)); none if m_t =
//     -1
//
// The kernels are SparseKernel objects: only the nonzero K(s, s') are stored, by rows
// (successors) and by columns (predecessors). A dynamic Bayes net supplies them without ever
// building an S x S table: the successors of s are the product of each next-state feature's
// nonzero support (FactoredSuccessorEnumerator / build_factored_kernel below). Evidence that
// depends on (s_{t-1}, s_t), not only on s_t, can be folded into a kernel per (action,
// observation) pair: K'(s, s') = K(s, s') p(o | s, a, s').
//
// The algorithms (scaled messages; c_t are the scales):
//
//     alpha_0(s)  = pi(s) / c_0,                       c_0 = sum_s pi(s)
//     alpha_t(s') = e_t(s') sum_s alpha_{t-1}(s) K_t(s, s') / c_t,   c_t = the sum of the numerator
//     log p(evidence) = sum_{t=0..T} log c_t           (alpha_t = p(s_t | evidence up to t))
//     beta_T = 1,  beta_{t-1}(s) = sum_s' K_t(s, s') e_t(s') beta_t(s') / c_t
//     gamma_t = alpha_t * beta_t = p(s_t | all evidence)            (smoothing marginals)
//     FFBS: s_T ~ alpha_T, then s_{t-1} ~ alpha_{t-1}(.) K_t(., s_t) for t = T..1
//
// Cost per step: forward O(nnz(K_t) + S) by gathering over predecessors; when alpha_{t-1} lives
// on fewer than S/4 states (a feature that is known or moves deterministically), only the states
// one step reaches from that support gather, in ascending order, which gives the same bits as
// the full pass (the skipped sums are all +0.0). FFBS backward draws touch one column per step. A
// ForwardBackward object is a workspace: its buffers grow to the longest episode seen and are
// reused, so repeated calls allocate nothing. Independent episodes are independent calls (sum their
// log-likelihoods).
//
// Precision: filtering probabilities (and backward messages) below 1e-280 are set to zero. They
// are far below double precision relative to the normaliser, and keeping them would push the
// arithmetic into the subnormal range, which is about 100 times slower (a state ruled out by the
// observations decays geometrically over a long episode). So a history whose probability along
// some state path is below 1e-280 times the total is treated as if that path were impossible.
//
// Failure modes: evidence of probability zero under the model (an observation impossible given
// the history, a zero initial distribution) returns HmmStatus::impossible with the step and
// log_likelihood = -inf, never NaN; the messages past that step are unspecified and sampling is
// refused. Malformed input (sizes, ids out of range) throws fbrl::InvalidArgument; NaN or
// infinite probabilities throw fbrl::NumericalError.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"

namespace fbrl::inference {

/// A sparse transition kernel K(s, s') over states 0..S-1, stored by rows (successors of s) and
/// by columns (predecessors of s'), both in compressed form. Rows need not sum to one (a row may
/// be empty or sub-stochastic, e.g. for terminal states); check_stochastic() verifies when
/// wanted. Rebuilding with assign() reuses the storage.
class SparseKernel {
 public:
  /// The nonzero entries of one row or column: parallel arrays of states and probabilities.
  struct Entries {
    /// The states with a nonzero entry.
    std::span<const std::int32_t> states;
    /// Their probabilities, in the same order.
    std::span<const double> probabilities;
    /// The number of entries.
    [[nodiscard]] std::size_t size() const noexcept { return states.size(); }
  };

  SparseKernel() = default;

  /// Rebuilds the kernel over `num_states` states from a successor function:
  /// `successors(s, emit)` is called for s = 0..S-1, in order, and calls `emit(next, p)` for
  /// each successor of s (next an integer state, p a probability). p == 0 is skipped; repeated
  /// successors of one row are kept as separate entries (their probabilities add up).
  /// Throws fbrl::InvalidArgument for a state out of range and fbrl::NumericalError for a
  /// negative or non-finite probability, naming the row.
  template <class Successors>
  void assign(int num_states, Successors&& successors) {
    begin_assign(num_states);
    for (int s = 0; s < num_states; ++s) {
      successors(s,
                 [this, s](auto next, double p) { push(s, static_cast<std::int64_t>(next), p); });
      row_start_.push_back(static_cast<std::int64_t>(row_state_.size()));
    }
    finish_assign();
  }

  /// The number of states S.
  [[nodiscard]] int num_states() const noexcept { return num_states_; }
  /// The number of nonzero entries.
  [[nodiscard]] std::size_t num_nonzeros() const noexcept { return row_state_.size(); }

  /// The successors s' of s with K(s, s') > 0.
  [[nodiscard]] Entries successors(int s) const noexcept {
    const auto b = static_cast<std::size_t>(row_start_[s]);
    const auto e = static_cast<std::size_t>(row_start_[s + 1]);
    return {std::span(row_state_).subspan(b, e - b), std::span(row_prob_).subspan(b, e - b)};
  }
  /// The predecessors s of s' with K(s, s') > 0.
  [[nodiscard]] Entries predecessors(int s_next) const noexcept {
    const auto b = static_cast<std::size_t>(col_start_[s_next]);
    const auto e = static_cast<std::size_t>(col_start_[s_next + 1]);
    return {std::span(col_state_).subspan(b, e - b), std::span(col_prob_).subspan(b, e - b)};
  }

  /// Sum of K(s, .) over the successors of s.
  [[nodiscard]] double row_sum(int s) const noexcept;

  /// Throws fbrl::InvalidArgument naming the first row whose sum differs from 1 by more than
  /// `tolerance` (empty rows included).
  void check_stochastic(double tolerance = 1e-9) const;

  /// Compressed storage, for code that wants raw loops: row r has entries
  /// [row_starts()[r], row_starts()[r+1]) of row_states()/row_probabilities(); likewise columns.
  [[nodiscard]] std::span<const std::int64_t> row_starts() const noexcept { return row_start_; }
  /// The successor state of each entry, row by row (see row_starts).
  [[nodiscard]] std::span<const std::int32_t> row_states() const noexcept { return row_state_; }
  /// The probability of each entry, row by row.
  [[nodiscard]] std::span<const double> row_probabilities() const noexcept { return row_prob_; }
  /// Where each column's entries start in column_states()/column_probabilities() (S + 1 values).
  [[nodiscard]] std::span<const std::int64_t> column_starts() const noexcept { return col_start_; }
  /// The predecessor state of each entry, column by column.
  [[nodiscard]] std::span<const std::int32_t> column_states() const noexcept { return col_state_; }
  /// The probability of each entry, column by column.
  [[nodiscard]] std::span<const double> column_probabilities() const noexcept { return col_prob_; }

 private:
  void begin_assign(int num_states);
  void push(int s, std::int64_t next, double p);
  void finish_assign();

  int num_states_ = 0;
  std::vector<std::int64_t> row_start_{0};
  std::vector<std::int32_t> row_state_;
  std::vector<double> row_prob_;
  std::vector<std::int64_t> col_start_{0};
  std::vector<std::int32_t> col_state_;
  std::vector<double> col_prob_;
  std::vector<std::int64_t> cursor_;  // scratch of the transpose
};

/// Enumerates the successors of one state of a factored space as the product of each
/// next-state feature's nonzero support, without touching the zero entries.
///
/// Features are enumerated depth-first in `order` (default 0..F-1). At depth d the caller's
/// `row(feature, next_values)` gives the distribution of feature order[d] (a span of its
/// cardinality); next_values holds the values already chosen for the features earlier in the
/// order (so intra-slice dependencies work when `order` is topological). The successor index is
/// mixed-radix with feature 0 most significant. For the paper's 2-slice form (next-state
/// features depend only on slice t) `row` simply ignores next_values.
///
/// Lifetime of the rows: the enumerator keeps the span row() returned for a feature while it
/// enumerates the values of the features after it, so the memory must stay unchanged until the
/// next row() call for the same feature. Use one buffer per feature (or point into a CPT), not
/// one shared buffer.
///
/// Cost: one row() call per internal node of the enumeration tree plus one emit per successor.
/// Allocation-free after construction.
class FactoredSuccessorEnumerator {
 public:
  FactoredSuccessorEnumerator() = default;
  /// Throws fbrl::InvalidArgument for a cardinality < 1, an order that is not a permutation of
  /// 0..F-1, or a space of more than 2^31 - 1 states.
  explicit FactoredSuccessorEnumerator(std::span<const int> cardinalities,
                                       std::span<const int> order = {});

  /// The number F of features.
  [[nodiscard]] int num_features() const noexcept { return static_cast<int>(cards_.size()); }
  /// The number of joint states (the product of the cardinalities).
  [[nodiscard]] std::int32_t num_states() const noexcept { return num_states_; }
  /// The features' cardinalities.
  [[nodiscard]] std::span<const int> cardinalities() const noexcept { return cards_; }
  /// The features' strides in the flat index (feature 0 most significant).
  [[nodiscard]] std::span<const std::int32_t> strides() const noexcept { return strides_; }

  /// Calls emit(next_state, probability) for every next state of nonzero probability.
  /// Throws fbrl::InvalidArgument if a row has the wrong size.
  template <class Row, class Emit>
  void enumerate(Row&& row, Emit&& emit) {
    const int f = num_features();
    if (f == 0) {
      emit(std::int32_t{0}, 1.0);
      return;
    }
    int d = 0;
    enter(0, 1.0, 0, row);
    while (d >= 0) {
      const int feature = order_[d];
      const auto r = rows_[d];
      int v = ++cursor_[d];
      while (v < cards_[feature] && !(r[v] > 0.0)) v = ++cursor_[d];
      if (v >= cards_[feature]) {
        --d;
        continue;
      }
      values_[feature] = v;
      const double p = prob_[d] * r[v];
      const std::int32_t index = index_[d] + v * strides_[feature];
      if (d + 1 == f) {
        emit(index, p);
      } else {
        ++d;
        enter(d, p, index, row);
      }
    }
  }

 private:
  template <class Row>
  void enter(int d, double p, std::int32_t index, Row& row) {
    const int feature = order_[d];
    std::span<const double> r = row(feature, std::span<const int>(values_));
    if (r.size() != static_cast<std::size_t>(cards_[feature])) bad_row(feature, r.size());
    rows_[d] = r;
    prob_[d] = p;
    index_[d] = index;
    cursor_[d] = -1;
  }
  [[noreturn]] void bad_row(int feature, std::size_t size) const;

  std::vector<int> cards_;
  std::vector<int> order_;
  std::vector<std::int32_t> strides_;
  std::int32_t num_states_ = 1;
  std::vector<std::span<const double>> rows_;
  std::vector<double> prob_;
  std::vector<std::int32_t> index_;
  std::vector<int> cursor_;
  std::vector<int> values_;
};

/// Builds `kernel` over a factored space (the same space in both slices) from per-feature
/// conditional distributions: K(s, s') = prod_f row(current, f, next)[s'_f], where `current`
/// is the decoded s (feature values, feature 0 most significant) and `next` the next-state
/// values chosen so far in the enumerator's order. `row(current, feature, next)` returns a span
/// of the feature's cardinality, valid as described for FactoredSuccessorEnumerator (one buffer
/// per feature). A DBN implements it by looking up the CPT row of the feature's parent
/// configuration (NetworkHmmBuilder does this for a bn::Network). `current_workspace` holds at
/// least F ints. With `rows` (one flag per state) only the rows of the flagged states are
/// enumerated; the others stay empty (a caller that knows which states a pass can occupy).
/// Cost O(sum over s of the enumeration tree size); allocation-free once the kernel's storage
/// has grown to its size.
template <class Row>
void build_factored_kernel(SparseKernel& kernel, FactoredSuccessorEnumerator& enumerator,
                           std::span<int> current_workspace, Row&& row,
                           std::span<const char> rows = {}) {
  const int f = enumerator.num_features();
  if (current_workspace.size() < static_cast<std::size_t>(f)) {
    throw InvalidArgument("build_factored_kernel: the workspace needs one entry per feature");
  }
  const auto cards = enumerator.cardinalities();
  std::span<int> current = current_workspace.first(static_cast<std::size_t>(f));
  for (auto& v : current) v = 0;
  if (!rows.empty() && rows.size() != static_cast<std::size_t>(enumerator.num_states())) {
    throw InvalidArgument("build_factored_kernel: " + std::to_string(rows.size()) +
                          " row flags for " + std::to_string(enumerator.num_states()) + " states");
  }
  kernel.assign(static_cast<int>(enumerator.num_states()), [&](int s, auto&& emit) {
    if (rows.empty() || rows[static_cast<std::size_t>(s)] != 0) {
      enumerator.enumerate(
          [&](int feature, std::span<const int> next) -> std::span<const double> {
            return row(std::span<const int>(current), feature, next);
          },
          emit);
    }
    // Advance `current` to the next state (odometer, last feature fastest).
    for (int g = f - 1; g >= 0; --g) {
      if (++current[g] < cards[g]) break;
      current[g] = 0;
    }
  });
}

/// The kernels and emission rows of an HMM over S states (the part that depends on the model's
/// parameters; an episode says which kernel and emission each step uses). Rebuilding kernels or
/// rewriting emission rows in place reuses the storage.
class HiddenMarkovModel {
 public:
  HiddenMarkovModel() = default;
  /// Throws fbrl::InvalidArgument for num_states < 1 or negative counts.
  HiddenMarkovModel(int num_states, int num_kernels, int num_emissions);

  /// The number of states S.
  [[nodiscard]] int num_states() const noexcept { return num_states_; }
  /// The number of kernels.
  [[nodiscard]] int num_kernels() const noexcept { return static_cast<int>(kernels_.size()); }
  /// The number of emission rows.
  [[nodiscard]] int num_emissions() const noexcept { return num_emissions_; }

  /// Resizes the kernel list (new kernels are empty; existing ones keep their storage).
  void set_num_kernels(int n);
  /// Resizes the emission table (new rows are all ones: no evidence).
  void set_num_emissions(int n);

  /// Kernel k.
  [[nodiscard]] SparseKernel& kernel(int k) { return kernels_.at(static_cast<std::size_t>(k)); }
  /// Kernel k, read-only.
  [[nodiscard]] const SparseKernel& kernel(int k) const {
    return kernels_.at(static_cast<std::size_t>(k));
  }
  /// Emission row m: S non-negative likelihoods e_m(s). Writable in place.
  [[nodiscard]] std::span<double> emission(int m);
  /// Emission row m, read-only.
  [[nodiscard]] std::span<const double> emission(int m) const;

  /// Throws fbrl::InvalidArgument naming the first kernel whose size is not num_states().
  void check_sizes() const;

 private:
  int num_states_ = 0;
  int num_emissions_ = 0;
  std::vector<SparseKernel> kernels_;
  std::vector<double> emissions_;  // num_emissions_ x num_states_
};

/// One episode: the initial distribution and, per step t = 1..T, the kernel id kernels[t-1] and
/// the emission id emissions[t-1] (-1 = no evidence at that step; an empty span = none at all).
/// A view: the caller owns the arrays. T = kernels.size() may be 0 (only s_0, weighted by pi).
struct EpisodeView {
  /// The start distribution pi (S values).
  std::span<const double> initial;
  /// The kernel id of each step.
  std::span<const int> kernels;
  /// The emission id of each step (-1: no evidence at that step).
  std::span<const int> emissions;
};

enum class HmmStatus {
  ok,          ///< the evidence has positive probability
  impossible,  ///< the evidence has probability zero under the model (see failed_step)
};

/// The result of a forward-backward pass: whether the evidence is possible, and its likelihood.
struct HmmResult {
  /// Whether the evidence has positive probability.
  HmmStatus status = HmmStatus::ok;
  /// log p(evidence of the episode); -inf when impossible.
  double log_likelihood = 0.0;
  /// The first step t whose evidence had probability zero given the earlier ones (0: the initial
  /// distribution is all zero); -1 when ok.
  std::int64_t failed_step = -1;

  /// The evidence has positive probability.
  [[nodiscard]] bool ok() const noexcept { return status == HmmStatus::ok; }
  /// ok().
  explicit operator bool() const noexcept { return ok(); }
};

/// The workspace of the forward-backward algorithms (see the file comment). Not thread-safe:
/// use one per thread (or per chain).
class ForwardBackward {
 public:
  ForwardBackward() = default;

  /// Pre-sizes the buffers for episodes of up to max_steps steps over num_states states.
  void reserve(std::size_t max_steps, int num_states);

  /// The forward pass: filtering distributions alpha_t and the log-likelihood.
  HmmResult forward(const HiddenMarkovModel& model, const EpisodeView& episode);

  /// forward() followed by the backward pass: smoothing marginals gamma_t.
  HmmResult smooth(const HiddenMarkovModel& model, const EpisodeView& episode);

  /// FFBS: forward() and one backward draw of the whole state sequence s_0..s_T into `states`
  /// (size T + 1). When the evidence is impossible, `states` is left untouched.
  HmmResult sample(const HiddenMarkovModel& model, const EpisodeView& episode, fbrl::bn::Rng& rng,
                   std::span<int> states);

  /// Another backward draw after a successful forward() (or smooth() or sample()) on the same
  /// model and episode: draws many sequences for the price of one forward pass. Throws
  /// fbrl::InvalidArgument when the last forward pass failed or sizes disagree.
  void sample_backward(const HiddenMarkovModel& model, const EpisodeView& episode,
                       fbrl::bn::Rng& rng, std::span<int> states) const;

  /// T of the last episode processed.
  [[nodiscard]] std::size_t num_steps() const noexcept { return steps_; }
  /// p(s_t | evidence up to t), t = 0..T, after forward() (and the other passes).
  [[nodiscard]] std::span<const double> filtered(std::size_t t) const;
  /// p(s_t | all evidence of the episode), t = 0..T, after smooth().
  [[nodiscard]] std::span<const double> smoothed(std::size_t t) const;
  /// log c_t = log p(evidence at t | evidence before t), t = 0..T, after forward().
  [[nodiscard]] std::span<const double> step_log_likelihoods() const noexcept {
    return std::span<const double>(log_scales_).first(ok_ ? steps_ + 1 : 0);
  }

 private:
  void validate(const HiddenMarkovModel& model, const EpisodeView& episode) const;
  void prepare(std::size_t steps, int num_states);

  int num_states_ = 0;
  std::size_t steps_ = 0;
  bool ok_ = false;
  bool smoothed_ = false;
  std::vector<double> alpha_;   // (T+1) x S filtering distributions
  std::vector<double> gamma_;   // (T+1) x S smoothing marginals
  std::vector<double> scales_;  // c_t
  std::vector<double> log_scales_;
  std::vector<double> beta_;           // 2 x S
  std::vector<double> tmp_;            // S
  std::vector<std::int32_t> support_;  // S: the states with alpha_{t-1} > 0
  std::vector<std::uint32_t> reach_;   // S: == stamp_ when one step reaches the state
  std::vector<std::int32_t> reached_;  // S: the states one step reaches
  std::uint32_t stamp_ = 0;
};

}  // namespace fbrl::inference
