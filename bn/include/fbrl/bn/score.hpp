// Bayesian-Dirichlet (BD) scores of network structures on complete data.
//
// For a node X with parent set Pa, prior counts a[e, v] and data counts N[e, v] (e a parent
// configuration, v a value of X), the log marginal likelihood of the family is
//
//   score(X, Pa) = sum_e [ lnG(a_e) - lnG(a_e + N_e) + sum_v ( lnG(a_ev + N_ev) - lnG(a_ev) ) ]
//
// with a_e = sum_v a_ev, N_e = sum_v N_ev and lnG the log-gamma function (evaluated exactly).
// A cell with a = 0 and N = 0 contributes 0; a cell with a = 0 and N > 0 makes the score -inf
// (the prior rules that value out). The total score of a structure is the sum over its output
// nodes, so a single-edge edit changes one family (two for a reversal).
//
// Prior-count policies (PriorCounts):
//   BDeu(ess)   a_ev = ess / (q r)        (q parent configurations, r values); score-equivalent.
//   K2          a_ev = 1.
//   BDe(net, ess) a_ev = ess * P_net(X = v, Pa = e): the joint marginal of a prior network
//               (input nodes uniform), computed exactly by variable elimination.
//   custom(fn)  fn(output, parents, out) fills the table, e.g. a domain's hand-made prior.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/edit.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/statistics.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::bn {

/// ln Gamma(x) for x > 0 (thread-safe: does not touch the global `signgam`).
[[nodiscard]] double log_gamma(double x) noexcept;

/// lnG(a + n) - lnG(a) with the BD conventions: 0 when n == 0 (whatever a), -inf when a == 0 and
/// n > 0.
[[nodiscard]] inline double log_gamma_ratio(double a, double n) noexcept {
  if (n == 0.0) return 0.0;
  if (!(a > 0.0)) return -HUGE_VAL;
  return log_gamma(a + n) - log_gamma(a);
}

/// The BD family score (log Dirichlet-multinomial marginal likelihood) of data counts under
/// prior counts (same shape, InvalidArgument otherwise). Never NaN: a cell with prior 0 and no
/// data contributes 0, a cell with prior 0 and data makes the score -inf. A row whose prior is all
/// zero is read as the a -> 0 limit of a symmetric Dirichlet, matching CountTable's "an empty row
/// predicts uniformly": 1/K when all its data share one value, 0 (score -inf) otherwise.
[[nodiscard]] double bd_family_score(const CountTable& prior, const CountTable& counts);

/// The same with the data counts as a flat [config][value] array of prior.num_configs() x
/// prior.cardinality() entries.
[[nodiscard]] double bd_family_score(const CountTable& prior, std::span<const double> counts);

/// BD family scores under a prior in which every cell has the same count `alpha` (BDeu, K2), from
/// precomputed tables of lnG(alpha + n) - lnG(alpha) and lnG(r alpha + n) - lnG(r alpha) for
/// integer n <= max_count. Non-integer or larger counts fall back to log_gamma.
class UniformBDTable {
 public:
  UniformBDTable() = default;
  /// alpha > 0, cardinality >= 1, max_count >= 0 (InvalidArgument otherwise).
  UniformBDTable(double alpha, int cardinality, int max_count);

  /// The cell count of the prior.
  [[nodiscard]] double alpha() const { return alpha_; }
  /// The number of values of the child (the columns of the scored tables).
  [[nodiscard]] int cardinality() const { return cardinality_; }
  /// Score of a count table with cardinality() columns (any number of rows). No allocation.
  [[nodiscard]] double score(const CountTable& counts) const;
  /// Score of integer counts [config][value], histogram.size() a multiple of cardinality().
  /// Every count must be <= the max_count given at construction. No allocation.
  [[nodiscard]] double score(std::span<const std::int32_t> histogram) const;

 private:
  [[nodiscard]] double cell(double n) const;
  [[nodiscard]] double row(double n) const;
  double alpha_ = 1.0;
  double limit_ = 0.0;  // counts below this (and integral) are looked up
  int cardinality_ = 1;
  std::vector<double> cell_;  // lnG(alpha + n) - lnG(alpha)
  std::vector<double> row_;   // lnG(r alpha + n) - lnG(r alpha)
};

/// The callback form of a prior-count policy: fill `out` (already sized
/// num_parent_configs x cardinality of the output, all zeros) with the prior counts of output
/// index `output` under the sorted parent node ids `parents`.
using PriorCountsFn =
    std::function<void(int output, std::span<const int> parents, CountTable& out)>;

/// The same for a family of networks indexed by an integer (e.g. one per action): `index`
/// selects the network. bind_index turns one into a PriorCountsFn.
using IndexedPriorCountsFn =
    std::function<void(int index, int output, std::span<const int> parents, CountTable& out)>;
[[nodiscard]] PriorCountsFn bind_index(IndexedPriorCountsFn fn, int index);

/// A prior-count policy (see the file comment).
class PriorCounts {
 public:
  /// Which policy: BDeu, K2 (every cell 1), BDe from a prior network, or a custom callback.
  enum class Kind { kBDeu, kK2, kBDe, kCustom };

  /// BDeu with equivalent sample size ess > 0 (InvalidArgument otherwise).
  [[nodiscard]] static PriorCounts bdeu(double ess = 1.0);
  /// K2: every prior cell count is 1.
  [[nodiscard]] static PriorCounts k2();
  /// BDe from the joint distribution of `prior_network` (its tables read as expected CPTs) and
  /// ess > 0. Node ids of families are the prior network's node ids.
  [[nodiscard]] static PriorCounts bde(Network prior_network, double ess);
  /// A policy whose counts `fn` fills (see PriorCountsFn).
  [[nodiscard]] static PriorCounts custom(PriorCountsFn fn);

  /// The policy's kind.
  [[nodiscard]] Kind kind() const { return kind_; }
  /// The equivalent sample size (BDeu, BDe; 1 for the others).
  [[nodiscard]] double ess() const { return ess_; }
  /// The common cell count when every cell of a q x r family has the same prior (BDeu, K2).
  [[nodiscard]] std::optional<double> uniform_cell(int num_configs, int cardinality) const;
  /// Fills the prior counts of output `output` (node num_inputs + output) under sorted parent ids.
  /// `cardinalities` are those of all nodes. `out` is resized when its shape differs.
  void fill(int num_inputs, int output, std::span<const int> parents,
            std::span<const int> cardinalities, CountTable& out) const;

 private:
  Kind kind_ = Kind::kBDeu;
  double ess_ = 1.0;
  std::shared_ptr<const Network> network_;
  PriorCountsFn fn_;
};

/// BD scores of structures on one dataset under one prior-count policy, with the counts and the
/// family scores cached per family. Dataset columns are node ids: inputs 0..num_inputs-1, then
/// outputs. Not thread-safe (caches, scratch): one per thread or chain.
class BDScore {
 public:
  /// Scores on `data`, whose first `num_inputs` columns are input nodes and the rest outputs, with
  /// the prior counts of `prior`.
  BDScore(const Dataset& data, PriorCounts prior, int num_inputs = 0);

  /// The number of input columns of the data.
  [[nodiscard]] int num_inputs() const { return num_inputs_; }
  /// The number of output columns of the data.
  [[nodiscard]] int num_outputs() const { return stats_.num_columns() - num_inputs_; }
  /// All columns: inputs then outputs.
  [[nodiscard]] int num_nodes() const { return stats_.num_columns(); }
  /// The cardinality of every column, by node id.
  [[nodiscard]] std::span<const int> cardinalities() const { return stats_.cardinalities(); }
  /// The prior-count policy.
  [[nodiscard]] const PriorCounts& prior() const { return prior_; }
  /// The counts of the data (cached per family).
  [[nodiscard]] SufficientStatistics& statistics() { return stats_; }

  /// The (cached) family score of output index `output` under sorted parent node ids.
  double family(int output, std::span<const int> parents);
  /// The family score counted afresh from the data (no cache lookup or insertion).
  double compute_family(int output, std::span<const int> parents);
  /// Sum of the family scores of `s` (InvalidArgument when its cardinalities differ from the
  /// data's).
  double total(const TwoSliceStructure& s);
  /// Family scores of every output of `s`.
  std::vector<double> families(const TwoSliceStructure& s);
  /// score(s after e) - score(s), touching only the families the edit changes. InvalidArgument
  /// when `e` is not applicable to `s`.
  double delta(const TwoSliceStructure& s, const EdgeEdit& e);
  /// The number of family scores cached.
  [[nodiscard]] std::size_t cache_size() const { return cache_.size(); }
  /// Forgets every cached family score.
  void clear_cache() { cache_.clear(); }

 private:
  const UniformBDTable& uniform_table(double alpha, int cardinality);
  void check_structure(const TwoSliceStructure& s) const;

  SufficientStatistics stats_;
  PriorCounts prior_;
  int num_inputs_;
  std::unordered_map<FamilyKey, double, FamilyHash, FamilyEqual> cache_;
  std::vector<std::pair<std::pair<double, int>, std::unique_ptr<UniformBDTable>>> tables_;
  std::vector<std::int32_t> histogram_;
  CountTable counts_, prior_counts_;
  std::vector<int> scratch_parents_;
};

}  // namespace fbrl::bn
