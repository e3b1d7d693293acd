#include "fbrl/bn/score_cache.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {
namespace {

// after - before with the -inf conventions: never NaN.
double difference(double after, double before) {
  if (after == -HUGE_VAL) return -HUGE_VAL;
  if (before == -HUGE_VAL) return HUGE_VAL;
  return after - before;
}

}  // namespace

ScoreCache::ScoreCache(BDScore& score, const StructurePrior& prior, TwoSliceStructure start)
    : score_(&score), prior_(&prior) {
  reset(std::move(start));
}

void ScoreCache::reset(TwoSliceStructure s) {
  (void)score_->families(s);  // validates the nodes against the data
  if (!prior_->admits(s)) {
    throw InvalidArgument("score cache: the structure is not admitted by the structure prior");
  }
  s_ = std::move(s);
  const int no = s_.num_outputs();
  const auto cells = static_cast<std::size_t>(s_.num_nodes()) * static_cast<std::size_t>(no);
  d_.assign(cells, -HUGE_VAL);
  adj_.assign(cells, 0);
  for (int c = 0; c < no; ++c) {
    for (int p : s_.parents(c)) adj_[idx(p, c)] = 1;
  }
  family_.assign(no, 0.0);
  family_prior_.assign(no, 0.0);
  words_ = (static_cast<std::size_t>(no) + 63) / 64;
  anc_.assign(static_cast<std::size_t>(no) * words_, 0);
  scratch_.reserve(static_cast<std::size_t>(s_.num_nodes()));
  for (int c = 0; c < no; ++c) recompute_column(c);
  recompute_ancestors();
  recompute_totals();
}

void ScoreCache::recompute_column(int c) {
  ++columns_recomputed_;
  const int ni = s_.num_inputs(), nn = s_.num_nodes();
  const int node = ni + c;
  const auto ps = s_.parents(c);
  const double base = score_->family(c, ps);
  family_[c] = base;
  double fp = 0.0;
  const int max_in = prior_->max_in_degree(c);
  for (int p = 0; p < nn; ++p) {
    if (p == node) continue;
    const double prob = prior_->edge_probability(p, c);
    const bool present = adj_[idx(p, c)] != 0;
    if (prob > 0.0 && prob < 1.0) fp += present ? std::log(prob) : std::log1p(-prob);
    double d = -HUGE_VAL;
    if (present) {
      if (prob < 1.0) {
        scratch_.clear();
        for (int q : ps) {
          if (q != p) scratch_.push_back(q);
        }
        const double prior_delta = prob <= 0.0 ? 0.0 : std::log1p(-prob) - std::log(prob);
        d = difference(score_->family(c, scratch_), base) + prior_delta;
      }
    } else if (prob > 0.0 && static_cast<int>(ps.size()) < max_in) {
      scratch_.assign(ps.begin(), ps.end());
      scratch_.insert(std::lower_bound(scratch_.begin(), scratch_.end(), p), p);
      const double prior_delta = prob >= 1.0 ? 0.0 : std::log(prob) - std::log1p(-prob);
      d = difference(score_->family(c, scratch_), base) + prior_delta;
    }
    d_[idx(p, c)] = d;
  }
  family_prior_[c] = fp;
}

void ScoreCache::recompute_ancestors() {
  const int ni = s_.num_inputs();
  for (int j : s_.topological_order()) {
    std::uint64_t* a = anc_.data() + static_cast<std::size_t>(j) * words_;
    std::fill(a, a + words_, 0);
    for (int p : s_.parents(j)) {
      if (p < ni) continue;
      const int q = p - ni;
      const std::uint64_t* b = anc_.data() + static_cast<std::size_t>(q) * words_;
      for (std::size_t w = 0; w < words_; ++w) a[w] |= b[w];
      a[static_cast<std::size_t>(q >> 6)] |= std::uint64_t{1} << (q & 63);
    }
  }
}

void ScoreCache::recompute_totals() {
  total_score_ = 0.0;
  total_prior_ = 0.0;
  for (std::size_t c = 0; c < family_.size(); ++c) {
    total_score_ += family_[c];
    total_prior_ += family_prior_[c];
  }
}

bool ScoreCache::reverse_allowed(int parent, int child) const {
  const int ni = s_.num_inputs();
  const int q = parent - ni;  // the parent's output index
  if (prior_->edge_probability(parent, child) >= 1.0) return false;
  if (!(prior_->edge_probability(ni + child, q) > 0.0)) return false;
  if (static_cast<int>(s_.parents(q).size()) >= prior_->max_in_degree(q)) return false;
  // Reversing closes a cycle iff another path parent ~> child exists, i.e. parent is an ancestor
  // of (or is) another output parent of child.
  for (int r : s_.parents(child)) {
    if (r < ni || r == parent) continue;
    if (is_ancestor(q, r - ni)) return false;
  }
  return true;
}

bool ScoreCache::allowed(const EdgeEdit& e) const {
  const int ni = s_.num_inputs();
  if (e.parent < 0 || e.parent >= s_.num_nodes() || e.child < 0 || e.child >= s_.num_outputs() ||
      e.parent == ni + e.child) {
    return false;
  }
  const bool present = adj_[idx(e.parent, e.child)] != 0;
  const double prob = prior_->edge_probability(e.parent, e.child);
  switch (e.kind) {
    case EditKind::kAdd:
      return !present && prob > 0.0 &&
             static_cast<int>(s_.parents(e.child).size()) < prior_->max_in_degree(e.child) &&
             (e.parent < ni || !is_ancestor(e.child, e.parent - ni));
    case EditKind::kRemove:
      return present && prob < 1.0;
    case EditKind::kReverse:
      return present && e.parent >= ni && reverse_allowed(e.parent, e.child);
  }
  return false;
}

double ScoreCache::delta(const EdgeEdit& e) const {
  assert(allowed(e));
  const double d = d_[idx(e.parent, e.child)];
  if (e.kind != EditKind::kReverse) return d;
  const int ni = s_.num_inputs();
  const double back = d_[idx(ni + e.child, e.parent - ni)];
  if (d == -HUGE_VAL || back == -HUGE_VAL) return -HUGE_VAL;
  return d + back;
}

void ScoreCache::apply(const EdgeEdit& e) {
  if (!allowed(e)) {
    throw InvalidArgument("score cache: edit '" + to_string(s_, e) +
                          "' is not allowed on the current structure");
  }
  apply_edit(s_, e);
  const int ni = s_.num_inputs();
  switch (e.kind) {
    case EditKind::kAdd:
      adj_[idx(e.parent, e.child)] = 1;
      recompute_column(e.child);
      break;
    case EditKind::kRemove:
      adj_[idx(e.parent, e.child)] = 0;
      recompute_column(e.child);
      break;
    case EditKind::kReverse:
      adj_[idx(e.parent, e.child)] = 0;
      adj_[idx(ni + e.child, e.parent - ni)] = 1;
      recompute_column(e.child);
      recompute_column(e.parent - ni);
      break;
  }
  recompute_ancestors();
  recompute_totals();
}

}  // namespace fbrl::bn
