#include "fbrl/inference/forward_backward.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "fbrl/inference/log_math.hpp"

namespace fbrl::inference {

// ---- SparseKernel ------------------------------------------------------------------------

void SparseKernel::begin_assign(int num_states) {
  if (num_states < 0) {
    throw InvalidArgument("SparseKernel::assign: negative number of states " +
                          std::to_string(num_states));
  }
  num_states_ = num_states;
  row_start_.clear();
  row_start_.push_back(0);
  row_state_.clear();
  row_prob_.clear();
}

void SparseKernel::push(int s, std::int64_t next, double p) {
  if (next < 0 || next >= num_states_) {
    throw InvalidArgument("SparseKernel::assign: state " + std::to_string(s) + " has successor " +
                          std::to_string(next) + " outside 0.." + std::to_string(num_states_ - 1));
  }
  if (!(p >= 0.0) || !std::isfinite(p)) {
    throw NumericalError("SparseKernel::assign: K(" + std::to_string(s) + ", " +
                         std::to_string(next) + ") = " + std::to_string(p) +
                         " is not a probability");
  }
  if (p == 0.0) return;
  row_state_.push_back(static_cast<std::int32_t>(next));
  row_prob_.push_back(p);
}

void SparseKernel::finish_assign() {
  // Transpose by counting sort: column starts from the column counts, then scatter in row order
  // (so each column lists its predecessors in increasing order).
  const auto n = static_cast<std::size_t>(num_states_);
  const std::size_t nnz = row_state_.size();
  col_start_.assign(n + 1, 0);
  for (std::int32_t c : row_state_) ++col_start_[static_cast<std::size_t>(c) + 1];
  for (std::size_t c = 0; c < n; ++c) col_start_[c + 1] += col_start_[c];
  col_state_.resize(nnz);
  col_prob_.resize(nnz);
  cursor_.assign(col_start_.begin(), col_start_.end() - 1);
  for (std::size_t r = 0; r < n; ++r) {
    for (auto k = static_cast<std::size_t>(row_start_[r]);
         k < static_cast<std::size_t>(row_start_[r + 1]); ++k) {
      const auto c = static_cast<std::size_t>(row_state_[k]);
      const auto pos = static_cast<std::size_t>(cursor_[c]++);
      col_state_[pos] = static_cast<std::int32_t>(r);
      col_prob_[pos] = row_prob_[k];
    }
  }
}

double SparseKernel::row_sum(int s) const noexcept {
  double sum = 0.0;
  for (double p : successors(s).probabilities) sum += p;
  return sum;
}

void SparseKernel::check_stochastic(double tolerance) const {
  for (int s = 0; s < num_states_; ++s) {
    const double sum = row_sum(s);
    if (!(std::abs(sum - 1.0) <= tolerance)) {
      throw InvalidArgument("SparseKernel: row " + std::to_string(s) + " sums to " +
                            std::to_string(sum) + ", not 1");
    }
  }
}

// ---- FactoredSuccessorEnumerator ---------------------------------------------------------

FactoredSuccessorEnumerator::FactoredSuccessorEnumerator(std::span<const int> cardinalities,
                                                         std::span<const int> order)
    : cards_(cardinalities.begin(), cardinalities.end()) {
  const std::size_t f = cards_.size();
  strides_.assign(f, 1);
  std::int64_t size = 1;
  for (std::size_t i = f; i-- > 0;) {
    if (cards_[i] < 1) {
      throw InvalidArgument("FactoredSuccessorEnumerator: feature " + std::to_string(i) +
                            " has cardinality " + std::to_string(cards_[i]));
    }
    strides_[i] = static_cast<std::int32_t>(size);
    size *= cards_[i];
    if (size > std::numeric_limits<std::int32_t>::max()) {
      throw InvalidArgument("FactoredSuccessorEnumerator: more than 2^31 - 1 states");
    }
  }
  num_states_ = static_cast<std::int32_t>(size);
  if (order.empty()) {
    order_.resize(f);
    std::iota(order_.begin(), order_.end(), 0);
  } else {
    order_.assign(order.begin(), order.end());
    std::vector<int> seen(f, 0);
    bool ok = order_.size() == f;
    for (int v : order_) {
      if (!ok || v < 0 || static_cast<std::size_t>(v) >= f || seen[v]++) {
        ok = false;
        break;
      }
    }
    if (!ok) {
      throw InvalidArgument("FactoredSuccessorEnumerator: the order is not a permutation of 0.." +
                            std::to_string(static_cast<int>(f) - 1));
    }
  }
  rows_.resize(f);
  prob_.resize(f);
  index_.resize(f);
  cursor_.resize(f);
  values_.assign(f, 0);
}

void FactoredSuccessorEnumerator::bad_row(int feature, std::size_t size) const {
  throw InvalidArgument("FactoredSuccessorEnumerator: the row of feature " +
                        std::to_string(feature) + " has " + std::to_string(size) +
                        " entries, its cardinality is " + std::to_string(cards_[feature]));
}

// ---- HiddenMarkovModel -------------------------------------------------------------------

HiddenMarkovModel::HiddenMarkovModel(int num_states, int num_kernels, int num_emissions)
    : num_states_(num_states) {
  if (num_states < 1) {
    throw InvalidArgument("HiddenMarkovModel: num_states must be at least 1, got " +
                          std::to_string(num_states));
  }
  set_num_kernels(num_kernels);
  set_num_emissions(num_emissions);
}

void HiddenMarkovModel::set_num_kernels(int n) {
  if (n < 0) throw InvalidArgument("HiddenMarkovModel: negative number of kernels");
  kernels_.resize(static_cast<std::size_t>(n));
}

void HiddenMarkovModel::set_num_emissions(int n) {
  if (n < 0) throw InvalidArgument("HiddenMarkovModel: negative number of emission rows");
  emissions_.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(num_states_), 1.0);
  num_emissions_ = n;
}

std::span<double> HiddenMarkovModel::emission(int m) {
  if (m < 0 || m >= num_emissions_) {
    throw InvalidArgument("HiddenMarkovModel: emission id " + std::to_string(m) + " outside 0.." +
                          std::to_string(num_emissions_ - 1));
  }
  const auto s = static_cast<std::size_t>(num_states_);
  return std::span<double>(emissions_).subspan(static_cast<std::size_t>(m) * s, s);
}

std::span<const double> HiddenMarkovModel::emission(int m) const {
  return const_cast<HiddenMarkovModel*>(this)->emission(m);
}

void HiddenMarkovModel::check_sizes() const {
  for (std::size_t k = 0; k < kernels_.size(); ++k) {
    if (kernels_[k].num_states() != num_states_) {
      throw InvalidArgument("HiddenMarkovModel: kernel " + std::to_string(k) + " has " +
                            std::to_string(kernels_[k].num_states()) + " states, the model " +
                            std::to_string(num_states_));
    }
  }
}

// ---- ForwardBackward ---------------------------------------------------------------------

namespace {

// Filtering probabilities below this are set to zero after normalisation. They are far below
// double precision relative to the normaliser (the largest entry is at least 1/S), and keeping
// them would drive the next steps into subnormal arithmetic, which is two orders of magnitude
// slower (a state ruled out by the observations decays geometrically). The only observable
// effect: a history whose likelihood relative to its own filtering path falls below 1e-280 can
// be reported impossible.
constexpr double kNegligible = 1e-280;

// Draws an index from non-negative weights w (sum `total` > 0) by a linear scan; never returns
// an index of weight zero.
inline std::size_t draw_linear(std::span<const double> w, double total, fbrl::bn::Rng& rng) {
  const double target = rng.uniform() * total;
  double c = 0.0;
  std::size_t last = w.size();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] > 0.0) {
      c += w[i];
      last = i;
      if (target < c) return i;
    }
  }
  return last;  // rounding at the top end
}

}  // namespace

void ForwardBackward::reserve(std::size_t max_steps, int num_states) {
  const std::size_t cells = (max_steps + 1) * static_cast<std::size_t>(std::max(num_states, 0));
  alpha_.reserve(cells);
  gamma_.reserve(cells);
  scales_.reserve(max_steps + 1);
  log_scales_.reserve(max_steps + 1);
}

void ForwardBackward::validate(const HiddenMarkovModel& model, const EpisodeView& ep) const {
  const int s = model.num_states();
  if (s < 1) throw InvalidArgument("ForwardBackward: the model has no states");
  if (ep.initial.size() != static_cast<std::size_t>(s)) {
    throw InvalidArgument("ForwardBackward: the initial distribution has " +
                          std::to_string(ep.initial.size()) + " entries, the model " +
                          std::to_string(s) + " states");
  }
  if (!ep.emissions.empty() && ep.emissions.size() != ep.kernels.size()) {
    throw InvalidArgument("ForwardBackward: " + std::to_string(ep.kernels.size()) +
                          " kernel ids but " + std::to_string(ep.emissions.size()) +
                          " emission ids");
  }
  for (std::size_t t = 0; t < ep.kernels.size(); ++t) {
    const int k = ep.kernels[t];
    if (k < 0 || k >= model.num_kernels()) {
      throw InvalidArgument("ForwardBackward: step " + std::to_string(t + 1) + " uses kernel " +
                            std::to_string(k) + " of " + std::to_string(model.num_kernels()));
    }
    if (model.kernel(k).num_states() != s) {
      throw InvalidArgument("ForwardBackward: kernel " + std::to_string(k) + " has " +
                            std::to_string(model.kernel(k).num_states()) + " states, the model " +
                            std::to_string(s));
    }
    if (!ep.emissions.empty()) {
      const int m = ep.emissions[t];
      if (m < -1 || m >= model.num_emissions()) {
        throw InvalidArgument("ForwardBackward: step " + std::to_string(t + 1) + " uses emission " +
                              std::to_string(m) + " of " + std::to_string(model.num_emissions()));
      }
    }
  }
}

void ForwardBackward::prepare(std::size_t steps, int num_states) {
  num_states_ = num_states;
  steps_ = steps;
  const std::size_t cells = (steps + 1) * static_cast<std::size_t>(num_states);
  if (alpha_.size() < cells) alpha_.resize(cells);
  if (scales_.size() < steps + 1) {
    scales_.resize(steps + 1);
    log_scales_.resize(steps + 1);
  }
  const auto s = static_cast<std::size_t>(num_states);
  if (beta_.size() < 2 * s) beta_.resize(2 * s);
  if (tmp_.size() < s) tmp_.resize(s);
  if (support_.size() < s) support_.resize(s);
  if (reach_.size() < s) reach_.resize(s, 0U);
  if (reached_.size() < s) reached_.resize(s);
}

HmmResult ForwardBackward::forward(const HiddenMarkovModel& model, const EpisodeView& ep) {
  validate(model, ep);
  const std::size_t steps = ep.kernels.size();
  const int ns = model.num_states();
  prepare(steps, ns);
  ok_ = false;
  smoothed_ = false;
  const auto n = static_cast<std::size_t>(ns);
  HmmResult result;

  auto fail = [&](std::size_t t) {
    result.status = HmmStatus::impossible;
    result.log_likelihood = kLogZero;
    result.failed_step = static_cast<std::int64_t>(t);
    return result;
  };
  auto check_total = [&](double total, std::size_t t) {
    if (!std::isfinite(total)) {
      throw NumericalError("ForwardBackward: the evidence at step " + std::to_string(t) +
                           " gives a non-finite normaliser (NaN or infinite probabilities)");
    }
  };

  // Normalises a dense alpha_t in place (a loop the compiler vectorises), then lists its support
  // (the states with alpha_t(s) > 0, ascending) in support_ when it is small enough for the next
  // step to use: the scan stops as soon as the support is known to be too large.
  std::size_t support = 0;
  auto normalise = [&](double* a, double sum) {
    const double inv = 1.0 / sum;
    for (std::size_t s = 0; s < n; ++s) {
      const double v = a[s] * inv;
      a[s] = v < kNegligible ? 0.0 : v;
    }
    support = 0;
    for (std::size_t s = 0; s < n && 4 * support < n; ++s) {
      if (a[s] > 0.0) support_[support++] = static_cast<std::int32_t>(s);
    }
  };

  // t = 0: the initial distribution.
  double* a0 = alpha_.data();
  double total = 0.0;
  for (std::size_t s = 0; s < n; ++s) {
    const double p = ep.initial[s];
    if (!(p >= 0.0)) {
      throw NumericalError("ForwardBackward: initial probability of state " + std::to_string(s) +
                           " is " + std::to_string(p));
    }
    a0[s] = p;
    total += p;
  }
  check_total(total, 0);
  if (!(total > 0.0)) return fail(0);
  normalise(a0, total);
  scales_[0] = total;
  log_scales_[0] = std::log(total);
  double loglik = log_scales_[0];

  for (std::size_t t = 1; t <= steps; ++t) {
    const double* prev = alpha_.data() + (t - 1) * n;
    double* cur = alpha_.data() + t * n;
    const SparseKernel& k = model.kernel(ep.kernels[t - 1]);
    const std::int64_t* cs = k.column_starts().data();
    const std::int32_t* rows = k.column_states().data();
    const double* probs = k.column_probabilities().data();
    const int m = ep.emissions.empty() ? -1 : ep.emissions[t - 1];
    const double* e = m >= 0 ? model.emission(m).data() : nullptr;
    // sum_s alpha_{t-1}(s) K_t(s, s') over the predecessors s of s'.
    auto gather = [&](std::size_t s_next) {
      double acc = 0.0;
      for (std::int64_t j = cs[s_next]; j < cs[s_next + 1]; ++j) acc += prev[rows[j]] * probs[j];
      return acc;
    };
    // When alpha_{t-1} lives on few states (a known or deterministic feature), only the states
    // one step reaches from it can have mass: gather there, in ascending order, and leave the
    // rest zero. A state skipped this way, or ruled out by the evidence, would sum only +0.0
    // terms, so skipping it changes no bit of alpha_t or c_t.
    total = 0.0;
    const bool dense = 4 * support >= n;
    if (!dense) {
      if (++stamp_ == 0) {
        std::fill(reach_.begin(), reach_.end(), 0U);
        stamp_ = 1;
      }
      const std::int64_t* rs = k.row_starts().data();
      const std::int32_t* succ = k.row_states().data();
      std::size_t reached = 0;
      for (std::size_t i = 0; i < support; ++i) {
        const auto from = static_cast<std::size_t>(support_[i]);
        for (std::int64_t j = rs[from]; j < rs[from + 1]; ++j) {
          const auto to = static_cast<std::size_t>(succ[j]);
          if (reach_[to] == stamp_) continue;
          reach_[to] = stamp_;
          reached_[reached++] = succ[j];
        }
      }
      std::sort(reached_.begin(), reached_.begin() + static_cast<std::ptrdiff_t>(reached));
      std::fill(cur, cur + n, 0.0);
      for (std::size_t i = 0; i < reached; ++i) {
        const auto s = static_cast<std::size_t>(reached_[i]);
        const double es = e != nullptr ? e[s] : 1.0;
        if (es == 0.0) continue;
        const double acc = gather(s) * es;
        cur[s] = acc;
        total += acc;
      }
      check_total(total, t);
      if (!(total > 0.0)) return fail(t);
      const double inv = 1.0 / total;
      support = 0;
      for (std::size_t i = 0; i < reached; ++i) {
        const auto s = static_cast<std::size_t>(reached_[i]);
        const double v = cur[s] * inv;
        cur[s] = v < kNegligible ? 0.0 : v;
        if (cur[s] > 0.0) support_[support++] = reached_[i];
      }
    } else if (e != nullptr) {
      for (std::size_t s = 0; s < n; ++s) {
        const double acc = gather(s) * e[s];
        cur[s] = acc;
        total += acc;
      }
    } else {
      for (std::size_t s = 0; s < n; ++s) {
        const double acc = gather(s);
        cur[s] = acc;
        total += acc;
      }
    }
    if (dense) {
      check_total(total, t);
      if (!(total > 0.0)) return fail(t);
      normalise(cur, total);
    }
    scales_[t] = total;
    log_scales_[t] = std::log(total);
    loglik += log_scales_[t];
  }
  ok_ = true;
  result.log_likelihood = loglik;
  return result;
}

HmmResult ForwardBackward::smooth(const HiddenMarkovModel& model, const EpisodeView& ep) {
  const HmmResult result = forward(model, ep);
  if (!result) return result;
  const auto n = static_cast<std::size_t>(num_states_);
  const std::size_t steps = steps_;
  const std::size_t cells = (steps + 1) * n;
  if (gamma_.size() < cells) gamma_.resize(cells);
  double* beta = beta_.data();           // beta_t
  double* beta_prev = beta_.data() + n;  // beta_{t-1}
  std::fill(beta, beta + n, 1.0);
  {
    const double* a = alpha_.data() + steps * n;
    double* g = gamma_.data() + steps * n;
    for (std::size_t s = 0; s < n; ++s) g[s] = a[s];
  }
  for (std::size_t t = steps; t >= 1; --t) {
    const SparseKernel& k = model.kernel(ep.kernels[t - 1]);
    const int m = ep.emissions.empty() ? -1 : ep.emissions[t - 1];
    const double inv = 1.0 / scales_[t];
    double* w = tmp_.data();
    if (m >= 0) {
      const double* e = model.emission(m).data();
      for (std::size_t s = 0; s < n; ++s) w[s] = e[s] * beta[s] * inv;
    } else {
      for (std::size_t s = 0; s < n; ++s) w[s] = beta[s] * inv;
    }
    const std::int64_t* rs = k.row_starts().data();
    const std::int32_t* cols = k.row_states().data();
    const double* probs = k.row_probabilities().data();
    const double* a = alpha_.data() + (t - 1) * n;
    double* g = gamma_.data() + (t - 1) * n;
    for (std::size_t s = 0; s < n; ++s) {
      double acc = 0.0;
      for (std::int64_t j = rs[s]; j < rs[s + 1]; ++j) acc += probs[j] * w[cols[j]];
      // beta's alpha-weighted mean is 1, so its maximum is at least 1: the same threshold.
      if (acc < kNegligible) acc = 0.0;
      beta_prev[s] = acc;
      g[s] = a[s] * acc;
    }
    std::swap(beta, beta_prev);
  }
  smoothed_ = true;
  return result;
}

HmmResult ForwardBackward::sample(const HiddenMarkovModel& model, const EpisodeView& ep,
                                  fbrl::bn::Rng& rng, std::span<int> states) {
  if (states.size() != ep.kernels.size() + 1) {
    throw InvalidArgument("ForwardBackward::sample: " + std::to_string(states.size()) +
                          " slots for " + std::to_string(ep.kernels.size() + 1) + " states");
  }
  const HmmResult result = forward(model, ep);
  if (result) sample_backward(model, ep, rng, states);
  return result;
}

void ForwardBackward::sample_backward(const HiddenMarkovModel& model, const EpisodeView& ep,
                                      fbrl::bn::Rng& rng, std::span<int> states) const {
  if (!ok_) {
    throw InvalidArgument("ForwardBackward::sample_backward: no successful forward pass");
  }
  if (ep.kernels.size() != steps_ || model.num_states() != num_states_ ||
      states.size() != steps_ + 1) {
    throw InvalidArgument(
        "ForwardBackward::sample_backward: the episode, model or output size differs from the "
        "last forward pass");
  }
  const auto n = static_cast<std::size_t>(num_states_);
  const std::size_t steps = steps_;
  {
    std::span<const double> a(alpha_.data() + steps * n, n);
    double total = 0.0;
    for (double v : a) total += v;
    states[steps] = static_cast<int>(draw_linear(a, total, rng));
  }
  for (std::size_t t = steps; t >= 1; --t) {
    const SparseKernel& k = model.kernel(ep.kernels[t - 1]);
    const auto col = k.predecessors(states[t]);
    const double* a = alpha_.data() + (t - 1) * n;
    double total = 0.0;
    for (std::size_t j = 0; j < col.size(); ++j) total += a[col.states[j]] * col.probabilities[j];
    const double target = rng.uniform() * total;
    double c = 0.0;
    int chosen = -1;
    for (std::size_t j = 0; j < col.size(); ++j) {
      const double w = a[col.states[j]] * col.probabilities[j];
      if (w > 0.0) {
        c += w;
        chosen = col.states[j];
        if (target < c) break;
      }
    }
    if (chosen < 0) {
      // Cannot happen after a successful forward pass (alpha_t(s_t) > 0 needs a predecessor of
      // positive weight); guard against a model changed between the passes.
      throw NumericalError("ForwardBackward::sample_backward: state " + std::to_string(states[t]) +
                           " at step " + std::to_string(t) + " has no possible predecessor");
    }
    states[t - 1] = chosen;
  }
}

std::span<const double> ForwardBackward::filtered(std::size_t t) const {
  if (!ok_ || t > steps_) {
    throw InvalidArgument("ForwardBackward::filtered: step " + std::to_string(t) +
                          " is not available");
  }
  const auto n = static_cast<std::size_t>(num_states_);
  return std::span<const double>(alpha_).subspan(t * n, n);
}

std::span<const double> ForwardBackward::smoothed(std::size_t t) const {
  if (!smoothed_ || t > steps_) {
    throw InvalidArgument("ForwardBackward::smoothed: step " + std::to_string(t) +
                          " is not available (call smooth() first)");
  }
  const auto n = static_cast<std::size_t>(num_states_);
  return std::span<const double>(gamma_).subspan(t * n, n);
}

}  // namespace fbrl::inference
