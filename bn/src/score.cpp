#include "fbrl/bn/score.hpp"

#include <math.h>  // lgamma_r

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/marginal.hpp"

namespace fbrl::bn {

double log_gamma(double x) noexcept {
#if defined(__GLIBC__) || defined(__APPLE__)
  int sign = 0;
  return ::lgamma_r(x, &sign);
#else
  return std::lgamma(x);
#endif
}

double bd_family_score(const CountTable& prior, const CountTable& counts) {
  if (prior.num_configs() != counts.num_configs() || prior.cardinality() != counts.cardinality()) {
    throw InvalidArgument("BD score: prior table is " + std::to_string(prior.num_configs()) +
                          " x " + std::to_string(prior.cardinality()) + " but counts are " +
                          std::to_string(counts.num_configs()) + " x " +
                          std::to_string(counts.cardinality()));
  }
  return bd_family_score(prior, counts.data());
}

double bd_family_score(const CountTable& prior, std::span<const double> counts) {
  const int q = prior.num_configs();
  const int r = prior.cardinality();
  if (counts.size() != static_cast<std::size_t>(q) * static_cast<std::size_t>(r)) {
    throw InvalidArgument("BD score: " + std::to_string(counts.size()) + " counts for a " +
                          std::to_string(q) + " x " + std::to_string(r) + " prior table");
  }
  double score = 0.0;
  for (int e = 0; e < q; ++e) {
    const double* n = counts.data() + static_cast<std::size_t>(e) * r;
    double n_e = 0.0;
    int nonzero = 0;
    for (int v = 0; v < r; ++v) {
      n_e += n[v];
      if (n[v] > 0.0) ++nonzero;
    }
    if (n_e == 0.0) continue;
    const double a_e = prior.total(e);
    if (!(a_e > 0.0)) {
      if (nonzero > 1) return -HUGE_VAL;
      score -= std::log(static_cast<double>(r));
      continue;
    }
    score -= log_gamma_ratio(a_e, n_e);
    const auto a = prior.row(e);
    for (int v = 0; v < r; ++v) {
      const double term = log_gamma_ratio(a[v], n[v]);
      if (term == -HUGE_VAL) return -HUGE_VAL;
      score += term;
    }
  }
  return score;
}

UniformBDTable::UniformBDTable(double alpha, int cardinality, int max_count)
    : alpha_(alpha), cardinality_(cardinality) {
  if (!(alpha > 0.0) || !std::isfinite(alpha) || cardinality < 1 || max_count < 0) {
    throw InvalidArgument("uniform BD table needs alpha > 0, cardinality >= 1, max_count >= 0");
  }
  limit_ = static_cast<double>(max_count) + 1.0;
  cell_.resize(static_cast<std::size_t>(max_count) + 1);
  row_.resize(static_cast<std::size_t>(max_count) + 1);
  const double ra = alpha * cardinality;
  const double lg_a = log_gamma(alpha), lg_ra = log_gamma(ra);
  for (int n = 0; n <= max_count; ++n) {
    cell_[n] = n == 0 ? 0.0 : log_gamma(alpha + n) - lg_a;
    row_[n] = n == 0 ? 0.0 : log_gamma(ra + n) - lg_ra;
  }
}

double UniformBDTable::cell(double n) const {
  if (n >= 0.0 && n < limit_) {
    const auto i = static_cast<std::int32_t>(n);
    if (static_cast<double>(i) == n) return cell_[i];
  }
  return log_gamma_ratio(alpha_, n);
}

double UniformBDTable::row(double n) const {
  if (n >= 0.0 && n < limit_) {
    const auto i = static_cast<std::int32_t>(n);
    if (static_cast<double>(i) == n) return row_[i];
  }
  return log_gamma_ratio(alpha_ * cardinality_, n);
}

double UniformBDTable::score(const CountTable& counts) const {
  assert(counts.cardinality() == cardinality_);
  const double* d = counts.data().data();
  double score = 0.0;
  for (int e = 0; e < counts.num_configs(); ++e) {
    double s = -row(counts.total(e));
    for (int v = 0; v < cardinality_; ++v) s += cell(d[v]);
    d += cardinality_;
    score += s;
  }
  return score;
}

double UniformBDTable::score(std::span<const std::int32_t> histogram) const {
  const std::int32_t* h = histogram.data();
  const std::int32_t* end = h + histogram.size();
  const double* cell = cell_.data();
  const double* row = row_.data();
  double score = 0.0;
  for (; h != end; h += cardinality_) {
    std::int32_t total = 0;
    double s = 0.0;
    for (int v = 0; v < cardinality_; ++v) {
      total += h[v];
      s += cell[h[v]];
    }
    score += s - row[total];
  }
  return score;
}

PriorCountsFn bind_index(IndexedPriorCountsFn fn, int index) {
  return [fn = std::move(fn), index](int output, std::span<const int> parents, CountTable& out) {
    fn(index, output, parents, out);
  };
}

PriorCounts PriorCounts::bdeu(double ess) {
  if (!(ess > 0.0) || !std::isfinite(ess)) {
    throw InvalidArgument("BDeu needs an equivalent sample size > 0 (got " + std::to_string(ess) +
                          ")");
  }
  PriorCounts p;
  p.kind_ = Kind::kBDeu;
  p.ess_ = ess;
  return p;
}

PriorCounts PriorCounts::k2() {
  PriorCounts p;
  p.kind_ = Kind::kK2;
  p.ess_ = 0.0;
  return p;
}

PriorCounts PriorCounts::bde(Network prior_network, double ess) {
  if (!(ess > 0.0) || !std::isfinite(ess)) {
    throw InvalidArgument("BDe needs an equivalent sample size > 0 (got " + std::to_string(ess) +
                          ")");
  }
  PriorCounts p;
  p.kind_ = Kind::kBDe;
  p.ess_ = ess;
  p.network_ = std::make_shared<const Network>(std::move(prior_network));
  return p;
}

PriorCounts PriorCounts::custom(PriorCountsFn fn) {
  if (!fn) throw InvalidArgument("custom prior counts need a callable");
  PriorCounts p;
  p.kind_ = Kind::kCustom;
  p.ess_ = 0.0;
  p.fn_ = std::move(fn);
  return p;
}

std::optional<double> PriorCounts::uniform_cell(int num_configs, int cardinality) const {
  switch (kind_) {
    case Kind::kBDeu:
      return ess_ / (static_cast<double>(num_configs) * cardinality);
    case Kind::kK2:
      return 1.0;
    default:
      return std::nullopt;
  }
}

void PriorCounts::fill(int num_inputs, int output, std::span<const int> parents,
                       std::span<const int> cardinalities, CountTable& out) const {
  const int node = num_inputs + output;
  std::int64_t q = 1;
  for (int p : parents) q *= cardinalities[p];
  const int r = cardinalities[node];
  if (out.num_configs() != q || out.cardinality() != r) out = CountTable(static_cast<int>(q), r);
  if (auto a = uniform_cell(static_cast<int>(q), r)) {
    out.fill(*a);
    return;
  }
  if (kind_ == Kind::kCustom) {
    out.fill(0.0);
    fn_(output, parents, out);
    if (out.num_configs() != q || out.cardinality() != r) {
      throw InvalidArgument("custom prior counts for output " + std::to_string(output) +
                            " resized the table");
    }
    return;
  }
  // BDe: ess * P(parents..., node) from the prior network.
  const auto& s = network_->structure();
  if (s.num_nodes() != static_cast<int>(cardinalities.size()) ||
      !std::equal(cardinalities.begin(), cardinalities.end(), s.cardinalities().begin())) {
    throw InvalidArgument("BDe prior network's nodes do not match the data's variables");
  }
  std::vector<int> nodes(parents.begin(), parents.end());
  nodes.push_back(node);
  const auto joint = joint_marginal(*network_, nodes);
  std::vector<double> row(r);
  for (int e = 0; e < q; ++e) {
    for (int v = 0; v < r; ++v) row[v] = ess_ * joint[static_cast<std::size_t>(e) * r + v];
    out.set_row(e, row);
  }
}

BDScore::BDScore(const Dataset& data, PriorCounts prior, int num_inputs)
    : stats_(data), prior_(std::move(prior)), num_inputs_(num_inputs) {
  if (num_inputs < 0 || num_inputs > stats_.num_columns()) {
    throw InvalidArgument("BD score: " + std::to_string(num_inputs) +
                          " input nodes for a dataset of " + std::to_string(stats_.num_columns()) +
                          " columns");
  }
}

const UniformBDTable& BDScore::uniform_table(double alpha, int cardinality) {
  for (const auto& [key, table] : tables_) {
    if (key.first == alpha && key.second == cardinality) return *table;
  }
  const auto max_count = static_cast<int>(std::min<std::int64_t>(stats_.num_rows(), 1 << 24));
  tables_.emplace_back(std::make_pair(alpha, cardinality),
                       std::make_unique<UniformBDTable>(alpha, cardinality, max_count));
  return *tables_.back().second;
}

double BDScore::compute_family(int output, std::span<const int> parents) {
  if (output < 0 || output >= num_outputs()) {
    throw InvalidArgument("BD score: output index " + std::to_string(output) + " out of range");
  }
  const int node = num_inputs_ + output;
  stats_.check_family(node, parents);
  const int q = stats_.num_configs(parents);
  const int r = stats_.cardinality(node);
  if (auto alpha = prior_.uniform_cell(q, r); alpha && stats_.num_rows() <= (1 << 24)) {
    histogram_.resize(static_cast<std::size_t>(q) * r);
    stats_.count_histogram(node, parents, histogram_);
    return uniform_table(*alpha, r).score(histogram_);
  }
  stats_.count(node, parents, counts_);
  prior_.fill(num_inputs_, output, parents, stats_.cardinalities(), prior_counts_);
  return bd_family_score(prior_counts_, counts_);
}

double BDScore::family(int output, std::span<const int> parents) {
  auto it = cache_.find(FamilyView{num_inputs_ + output, parents});
  if (it != cache_.end()) return it->second;
  const double score = compute_family(output, parents);
  cache_.emplace(FamilyKey{num_inputs_ + output, std::vector<int>(parents.begin(), parents.end())},
                 score);
  return score;
}

void BDScore::check_structure(const TwoSliceStructure& s) const {
  const auto a = s.cardinalities();
  const auto b = stats_.cardinalities();
  if (s.num_inputs() != num_inputs_ || !std::equal(a.begin(), a.end(), b.begin(), b.end())) {
    throw InvalidArgument("BD score: the structure's nodes do not match the data's columns");
  }
}

double BDScore::total(const TwoSliceStructure& s) {
  check_structure(s);
  double score = 0.0;
  for (int j = 0; j < s.num_outputs(); ++j) score += family(j, s.parents(j));
  return score;
}

std::vector<double> BDScore::families(const TwoSliceStructure& s) {
  check_structure(s);
  std::vector<double> out(s.num_outputs());
  for (int j = 0; j < s.num_outputs(); ++j) out[j] = family(j, s.parents(j));
  return out;
}

double BDScore::delta(const TwoSliceStructure& s, const EdgeEdit& e) {
  check_structure(s);
  if (!is_applicable(s, e)) {
    throw InvalidArgument("BD score delta: edit '" + to_string(s, e) + "' is not applicable");
  }
  auto changed = [&](int output, int remove, int add) {
    auto ps = s.parents(output);
    scratch_parents_.clear();
    for (int p : ps) {
      if (p != remove) scratch_parents_.push_back(p);
    }
    if (add >= 0) {
      scratch_parents_.insert(
          std::lower_bound(scratch_parents_.begin(), scratch_parents_.end(), add), add);
    }
    const double after = family(output, scratch_parents_);
    return after - family(output, s.parents(output));
  };
  switch (e.kind) {
    case EditKind::kAdd:
      return changed(e.child, -1, e.parent);
    case EditKind::kRemove:
      return changed(e.child, e.parent, -1);
    case EditKind::kReverse: {
      const double d1 = changed(e.child, e.parent, -1);
      return d1 + changed(e.parent - num_inputs_, -1, num_inputs_ + e.child);
    }
  }
  return 0.0;
}

}  // namespace fbrl::bn
