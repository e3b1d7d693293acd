#include "fbrl/bn/order_mcmc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/structure_mcmc.hpp"

namespace fbrl::bn {
namespace {

// Below this a sum of scaled weights may have lost terms to underflow; recompute it exactly.
constexpr double kUnderflowGuard = 1e-290;

}  // namespace

template <class F>
void OrderScores::subsets_of_size(std::span<const int> local, std::vector<int>& stack, int size,
                                  int j, std::size_t limit, std::size_t rank, F& f) const {
  if (j == 0) {
    f(offset_[static_cast<std::size_t>(size)] + rank, size);
    return;
  }
  // Choose the j-th smallest member among local[j-1 .. limit-1]; its rank term is C(value, j).
  for (std::size_t i = static_cast<std::size_t>(j - 1); i < limit; ++i) {
    stack[static_cast<std::size_t>(size - j)] = local[i];
    subsets_of_size(local, stack, size, j - 1, i, rank + binom(local[i], j), f);
  }
}

template <class F>
void OrderScores::for_each_subset(std::span<const int> local, std::vector<int>& stack,
                                  F&& f) const {
  if (stack.size() < static_cast<std::size_t>(k_)) stack.resize(static_cast<std::size_t>(k_));
  f(std::size_t{0}, 0);
  const int top = std::min<int>(k_, static_cast<int>(local.size()));
  for (int s = 1; s <= top; ++s) subsets_of_size(local, stack, s, s, local.size(), 0, f);
}

OrderScores::OrderScores(BDScore& score, const StructurePrior& prior, int max_parents,
                         std::size_t max_entries)
    : num_inputs_(score.num_inputs()),
      num_outputs_(score.num_outputs()),
      cards_(score.cardinalities().begin(), score.cardinalities().end()) {
  if (max_parents < 0) throw InvalidArgument("order MCMC: max_parents must be >= 0");
  if (prior.num_inputs() != num_inputs_ || prior.num_outputs() != num_outputs_) {
    throw InvalidArgument("order MCMC: the structure prior's nodes differ from the data's");
  }
  const int nn = num_nodes();
  const int m = std::max(nn - 1, 0);
  k_ = std::min({max_parents, prior.max_in_degree(), m});
  binom_.assign(static_cast<std::size_t>(m + 1) * static_cast<std::size_t>(k_ + 1), 0);
  const std::size_t cap = std::numeric_limits<std::size_t>::max() / 4;
  for (int a = 0; a <= m; ++a) {
    for (int b = 0; b <= k_; ++b) {
      std::size_t v = 0;
      if (b == 0) {
        v = 1;
      } else if (a > 0) {
        v = std::min(cap, binom(a - 1, b - 1) + binom(a - 1, b));
      }
      binom_[static_cast<std::size_t>(a) * static_cast<std::size_t>(k_ + 1) +
             static_cast<std::size_t>(b)] = v;
    }
  }
  offset_.assign(static_cast<std::size_t>(k_) + 2, 0);
  for (int s = 0; s <= k_; ++s) {
    offset_[static_cast<std::size_t>(s) + 1] = std::min(cap, offset_[s] + binom(m, s));
  }
  per_output_ = offset_[static_cast<std::size_t>(k_) + 1];
  if (num_outputs_ > 0 && per_output_ > max_entries / static_cast<std::size_t>(num_outputs_)) {
    throw InvalidArgument("order MCMC: " + std::to_string(num_outputs_) + " outputs with up to " +
                          std::to_string(k_) + " parents need more than " +
                          std::to_string(max_entries) + " family scores; lower max_parents");
  }
  log_term_.assign(per_output_ * static_cast<std::size_t>(num_outputs_), -HUGE_VAL);
  weight_.assign(log_term_.size(), 0.0);
  node_max_.assign(static_cast<std::size_t>(num_outputs_), -HUGE_VAL);
  std::vector<int> all(static_cast<std::size_t>(m)), stack, parents;
  for (int l = 0; l < m; ++l) all[static_cast<std::size_t>(l)] = l;
  std::vector<char> member(static_cast<std::size_t>(nn), 0);
  for (int c = 0; c < num_outputs_; ++c) {
    const int node = num_inputs_ + c;
    double* terms = log_term_.data() + static_cast<std::size_t>(c) * per_output_;
    const int bound = prior.max_in_degree(c);
    for_each_subset(all, stack, [&](std::size_t index, int size) {
      if (size > bound) {
        terms[index] = -HUGE_VAL;
        return;
      }
      parents.clear();
      for (int i = size; i-- > 0;) {
        const int l = stack[static_cast<std::size_t>(i)];
        parents.push_back(l < node ? l : l + 1);
      }
      double prior_term = 0.0;
      for (int p : parents) member[static_cast<std::size_t>(p)] = 1;
      for (int p = 0; p < nn && prior_term != -HUGE_VAL; ++p) {
        if (p == node) continue;
        const double prob = prior.edge_probability(p, c);
        const bool in = member[static_cast<std::size_t>(p)] != 0;
        if ((prob <= 0.0 && in) || (prob >= 1.0 && !in)) {
          prior_term = -HUGE_VAL;
        } else if (prob > 0.0 && prob < 1.0) {
          prior_term += in ? std::log(prob) : std::log1p(-prob);
        }
      }
      for (int p : parents) member[static_cast<std::size_t>(p)] = 0;
      terms[index] =
          prior_term == -HUGE_VAL ? -HUGE_VAL : score.compute_family(c, parents) + prior_term;
    });
    double mx = -HUGE_VAL;
    for (std::size_t i = 0; i < per_output_; ++i) mx = std::max(mx, terms[i]);
    node_max_[static_cast<std::size_t>(c)] = mx;
    double* w = weight_.data() + static_cast<std::size_t>(c) * per_output_;
    for (std::size_t i = 0; i < per_output_; ++i) {
      w[i] = mx == -HUGE_VAL || terms[i] == -HUGE_VAL ? 0.0 : std::exp(terms[i] - mx);
    }
  }
}

void OrderScores::predecessors(int c, std::span<const int> position, std::vector<int>& out) const {
  out.clear();
  const int node = num_inputs_ + c;
  for (int q = 0; q < num_nodes(); ++q) {
    if (q == node) continue;
    if (q < num_inputs_ || position[static_cast<std::size_t>(q - num_inputs_)] <
                               position[static_cast<std::size_t>(c)]) {
      out.push_back(q);
    }
  }
}

void OrderScores::to_local(int c, std::span<const int> predecessors, std::vector<int>& out) const {
  const int node = num_inputs_ + c;
  out.clear();
  for (int q : predecessors) {
    if (q < 0 || q >= num_nodes() || q == node) {
      throw InvalidArgument("order MCMC: " + std::to_string(q) +
                            " cannot be a predecessor of output " + std::to_string(c));
    }
    out.push_back(q < node ? q : q - 1);
  }
}

double OrderScores::log_sum_local(int c, std::span<const int> local,
                                  std::vector<int>& stack) const {
  const std::size_t base = static_cast<std::size_t>(c) * per_output_;
  const double* w = weight_.data() + base;
  double sum = 0.0;
  for_each_subset(local, stack, [&](std::size_t i, int) { sum += w[i]; });
  if (sum > kUnderflowGuard) return node_max_[static_cast<std::size_t>(c)] + std::log(sum);
  // Every compatible set is far below the node's best: redo the sum relative to their own max.
  const double* t = log_term_.data() + base;
  double mx = -HUGE_VAL;
  for_each_subset(local, stack, [&](std::size_t i, int) { mx = std::max(mx, t[i]); });
  if (mx == -HUGE_VAL) return -HUGE_VAL;
  double s = 0.0;
  for_each_subset(local, stack, [&](std::size_t i, int) {
    if (t[i] != -HUGE_VAL) s += std::exp(t[i] - mx);
  });
  return mx + std::log(s);
}

double OrderScores::node_log_sum(int c, std::span<const int> predecessors) const {
  if (c < 0 || c >= num_outputs_) {
    throw InvalidArgument("order MCMC: output " + std::to_string(c) + " out of range");
  }
  std::vector<int> local, stack;
  to_local(c, predecessors, local);
  if (!std::is_sorted(local.begin(), local.end()) ||
      std::adjacent_find(local.begin(), local.end()) != local.end()) {
    throw InvalidArgument("order MCMC: predecessors must be sorted and distinct");
  }
  return log_sum_local(c, local, stack);
}

std::vector<int> OrderScores::checked_positions(std::span<const int> order) const {
  std::vector<int> position(static_cast<std::size_t>(num_outputs_), -1);
  if (static_cast<int>(order.size()) != num_outputs_) {
    throw InvalidArgument("order MCMC: an order of " + std::to_string(order.size()) +
                          " nodes for " + std::to_string(num_outputs_) + " outputs");
  }
  for (std::size_t t = 0; t < order.size(); ++t) {
    const int c = order[t];
    if (c < 0 || c >= num_outputs_ || position[static_cast<std::size_t>(c)] != -1) {
      throw InvalidArgument("order MCMC: the order is not a permutation of the outputs");
    }
    position[static_cast<std::size_t>(c)] = static_cast<int>(t);
  }
  return position;
}

double OrderScores::log_order_score(std::span<const int> order) const {
  const auto position = checked_positions(order);
  std::vector<int> preds, local, stack;
  double total = 0.0;
  for (int c = 0; c < num_outputs_; ++c) {
    predecessors(c, position, preds);
    to_local(c, preds, local);
    total += log_sum_local(c, local, stack);
  }
  return total;
}

void OrderScores::summarise(int c, std::span<const int> predecessors, NodeSummary& out) const {
  to_local(c, predecessors, out.local);
  out.log_sum = log_sum_local(c, out.local, out.stack);
  out.edge.assign(static_cast<std::size_t>(num_nodes()), 0.0);
  out.best = -HUGE_VAL;
  out.best_parents.clear();
  if (out.log_sum == -HUGE_VAL) return;
  const int node = num_inputs_ + c;
  const double* t = log_term_.data() + static_cast<std::size_t>(c) * per_output_;
  out.best_parents.reserve(static_cast<std::size_t>(k_));
  for_each_subset(out.local, out.stack, [&](std::size_t i, int size) {
    if (t[i] == -HUGE_VAL) return;
    const double p = std::exp(t[i] - out.log_sum);
    for (int j = 0; j < size; ++j) {
      const int l = out.stack[static_cast<std::size_t>(j)];
      out.edge[static_cast<std::size_t>(l < node ? l : l + 1)] += p;
    }
    if (t[i] > out.best) {
      out.best = t[i];
      out.best_parents.clear();
      for (int j = size; j-- > 0;) {
        const int l = out.stack[static_cast<std::size_t>(j)];
        out.best_parents.push_back(l < node ? l : l + 1);
      }
    }
  });
}

TwoSliceStructure OrderScores::best_dag(std::span<const int> order) const {
  const auto position = checked_positions(order);
  TwoSliceStructure s(std::vector<int>(cards_.begin(), cards_.begin() + num_inputs_),
                      std::vector<int>(cards_.begin() + num_inputs_, cards_.end()));
  std::vector<int> preds;
  NodeSummary summary;
  for (int c = 0; c < num_outputs_; ++c) {
    predecessors(c, position, preds);
    summarise(c, preds, summary);
    s.set_parents(c, summary.best_parents);
  }
  return s;
}

std::vector<double> OrderScores::edge_posterior(std::span<const int> order) const {
  const auto position = checked_positions(order);
  std::vector<double> out(static_cast<std::size_t>(num_nodes()) * num_outputs_, 0.0);
  std::vector<int> preds;
  NodeSummary summary;
  for (int c = 0; c < num_outputs_; ++c) {
    predecessors(c, position, preds);
    summarise(c, preds, summary);
    for (int p = 0; p < num_nodes(); ++p) {
      out[static_cast<std::size_t>(p) * num_outputs_ + c] = summary.edge[p];
    }
  }
  return out;
}

TwoSliceStructure OrderScores::sample_dag(std::span<const int> order, Rng& rng) const {
  const auto position = checked_positions(order);
  TwoSliceStructure s(std::vector<int>(cards_.begin(), cards_.begin() + num_inputs_),
                      std::vector<int>(cards_.begin() + num_inputs_, cards_.end()));
  std::vector<int> preds, local, stack, chosen;
  for (int c = 0; c < num_outputs_; ++c) {
    predecessors(c, position, preds);
    to_local(c, preds, local);
    const double log_sum = log_sum_local(c, local, stack);
    if (log_sum == -HUGE_VAL) {
      throw InvalidArgument("order MCMC: no parent set of output " + std::to_string(c) +
                            " is admitted under this order");
    }
    const int node = num_inputs_ + c;
    const double* t = log_term_.data() + static_cast<std::size_t>(c) * per_output_;
    const double u = rng.uniform();
    double acc = 0.0;
    bool done = false;
    for_each_subset(local, stack, [&](std::size_t i, int size) {
      if (done || t[i] == -HUGE_VAL) return;
      acc += std::exp(t[i] - log_sum);
      chosen.clear();  // the last admitted set is kept for rounding at the top of the range
      for (int j = size; j-- > 0;) {
        const int l = stack[static_cast<std::size_t>(j)];
        chosen.push_back(l < node ? l : l + 1);
      }
      if (u < acc) done = true;
    });
    s.set_parents(c, chosen);
  }
  return s;
}

OrderSampler::OrderSampler(const OrderScores& scores, std::vector<int> order)
    : scores_(&scores), order_(std::move(order)) {
  position_ = scores.checked_positions(order_);
  const int no = scores.num_outputs();
  node_log_.assign(static_cast<std::size_t>(no), 0.0);
  proposed_log_.assign(static_cast<std::size_t>(no), 0.0);
  preds_.reserve(static_cast<std::size_t>(scores.num_nodes()));
  local_.reserve(static_cast<std::size_t>(scores.num_nodes()));
  stack_.resize(static_cast<std::size_t>(scores.max_parents()));
  log_score_ = 0.0;
  for (int c = 0; c < no; ++c) {
    scores.predecessors(c, position_, preds_);
    scores.to_local(c, preds_, local_);
    node_log_[static_cast<std::size_t>(c)] = scores.log_sum_local(c, local_, stack_);
    log_score_ += node_log_[static_cast<std::size_t>(c)];
  }
}

bool OrderSampler::step(Rng& rng) {
  const int no = scores_->num_outputs();
  if (no < 2) return false;
  int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(no)));
  int b = static_cast<int>(rng.below(static_cast<std::uint64_t>(no - 1)));
  if (b >= a) ++b;
  if (a > b) std::swap(a, b);
  auto swap_positions = [&] {
    std::swap(order_[static_cast<std::size_t>(a)], order_[static_cast<std::size_t>(b)]);
    position_[static_cast<std::size_t>(order_[static_cast<std::size_t>(a)])] = a;
    position_[static_cast<std::size_t>(order_[static_cast<std::size_t>(b)])] = b;
  };
  swap_positions();
  double before = 0.0, after = 0.0;
  for (int t = a; t <= b; ++t) {
    const int c = order_[static_cast<std::size_t>(t)];
    scores_->predecessors(c, position_, preds_);
    scores_->to_local(c, preds_, local_);
    const double v = scores_->log_sum_local(c, local_, stack_);
    proposed_log_[static_cast<std::size_t>(t)] = v;
    after += v;
    before += node_log_[static_cast<std::size_t>(c)];
  }
  double log_ratio = 0.0;
  if (after == -HUGE_VAL) {
    log_ratio = -HUGE_VAL;
  } else if (before == -HUGE_VAL) {
    log_ratio = HUGE_VAL;
  } else {
    log_ratio = after - before;
  }
  if (!metropolis_hastings_accept(log_ratio, rng)) {
    swap_positions();  // back
    return false;
  }
  log_score_ = 0.0;
  for (int t = a; t <= b; ++t) {
    const int c = order_[static_cast<std::size_t>(t)];
    node_log_[static_cast<std::size_t>(c)] = proposed_log_[static_cast<std::size_t>(t)];
  }
  for (double v : node_log_) log_score_ += v;
  first_ = a;
  last_ = b;
  return true;
}

namespace {

std::vector<int> default_start_order(const StructurePrior& prior) {
  // Kahn's algorithm over the required output -> output edges, smallest index first.
  const int ni = prior.num_inputs(), no = prior.num_outputs();
  std::vector<int> indegree(static_cast<std::size_t>(no), 0), order;
  for (const Edge& e : prior.required()) {
    if (e.parent >= ni) ++indegree[static_cast<std::size_t>(e.child)];
  }
  std::vector<char> done(static_cast<std::size_t>(no), 0);
  for (int round = 0; round < no; ++round) {
    int next = -1;
    for (int c = 0; c < no && next < 0; ++c) {
      if (!done[static_cast<std::size_t>(c)] && indegree[static_cast<std::size_t>(c)] == 0) {
        next = c;
      }
    }
    if (next < 0) throw InvalidArgument("order MCMC: the required edges form a cycle");
    done[static_cast<std::size_t>(next)] = 1;
    order.push_back(next);
    for (const Edge& e : prior.required()) {
      if (e.parent == ni + next) --indegree[static_cast<std::size_t>(e.child)];
    }
  }
  return order;
}

}  // namespace

OrderMcmcResult run_order_mcmc(BDScore& score, const StructurePrior& prior,
                               const OrderMcmcOptions& options, Rng& rng) {
  const OrderScores scores(score, prior, options.max_parents);
  OrderMcmcOptions o = options;
  if (!o.start_order) o.start_order = default_start_order(prior);
  return run_order_mcmc(scores, o, rng);
}

OrderMcmcResult run_order_mcmc(const OrderScores& scores, const OrderMcmcOptions& options,
                               Rng& rng) {
  if (options.iterations < 0 || options.burn_in < 0 || options.thin < 1) {
    throw InvalidArgument("order MCMC needs iterations >= 0, burn-in >= 0, thin >= 1");
  }
  const int no = scores.num_outputs(), nn = scores.num_nodes();
  std::vector<int> start = options.start_order.value_or(std::vector<int>{});
  if (!options.start_order) {
    for (int c = 0; c < no; ++c) start.push_back(c);
  }
  OrderSampler sampler(scores, std::move(start));
  if (sampler.log_score() == -HUGE_VAL) {
    throw InvalidArgument(
        "order MCMC: the structure prior admits no DAG compatible with the starting order");
  }
  OrderMcmcResult result;
  result.num_outputs = no;
  result.edge_probability.assign(static_cast<std::size_t>(nn) * no, 0.0);
  result.best_log_posterior = -HUGE_VAL;
  std::vector<OrderScores::NodeSummary> summary(static_cast<std::size_t>(no));
  std::vector<char> dirty(static_cast<std::size_t>(no), 1);
  std::vector<int> preds;
  std::vector<int> position(static_cast<std::size_t>(no));
  const std::int64_t total = options.burn_in + options.iterations;
  for (std::int64_t it = 0; it < total; ++it) {
    ++result.proposed;
    if (sampler.step(rng)) {
      ++result.accepted;
      for (int t = sampler.changed_first(); t <= sampler.changed_last(); ++t) {
        dirty[static_cast<std::size_t>(sampler.order()[static_cast<std::size_t>(t)])] = 1;
      }
    }
    if (it < options.burn_in || (it - options.burn_in) % options.thin != 0) continue;
    ++result.samples;
    const auto order = sampler.order();
    for (int t = 0; t < no; ++t) position[static_cast<std::size_t>(order[t])] = t;
    double best = 0.0;
    for (int c = 0; c < no; ++c) {
      auto& sc = summary[static_cast<std::size_t>(c)];
      if (dirty[static_cast<std::size_t>(c)]) {
        scores.predecessors(c, position, preds);
        scores.summarise(c, preds, sc);
        dirty[static_cast<std::size_t>(c)] = 0;
      }
      for (int p = 0; p < nn; ++p) {
        result.edge_probability[static_cast<std::size_t>(p) * no + c] += sc.edge[p];
      }
      best += sc.best;
    }
    if (best > result.best_log_posterior) {
      result.best_log_posterior = best;
      const auto cards = scores.cardinalities();
      TwoSliceStructure s(std::vector<int>(cards.begin(), cards.begin() + scores.num_inputs()),
                          std::vector<int>(cards.begin() + scores.num_inputs(), cards.end()));
      for (int c = 0; c < no; ++c)
        s.set_parents(c, summary[static_cast<std::size_t>(c)].best_parents);
      result.best = std::move(s);
    }
  }
  if (result.samples > 0) {
    for (double& p : result.edge_probability) p /= static_cast<double>(result.samples);
  }
  result.last_order.assign(sampler.order().begin(), sampler.order().end());
  result.last_log_order_score = sampler.log_score();
  return result;
}

StructureMcmcResult as_structure_mcmc_result(const OrderMcmcResult& r) {
  StructureMcmcResult out;
  out.edge_probability = r.edge_probability;
  out.num_outputs = r.num_outputs;
  out.best = r.best;
  out.best_log_posterior = r.best_log_posterior;
  out.proposed = r.proposed;
  out.accepted = r.accepted;
  out.samples = r.samples;
  return out;
}

}  // namespace fbrl::bn
