// Structure priors and proposals: the proposal ratio checked by enumerating every admitted DAG.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "fbrl/bn/bn.hpp"
#include "fbrl_test.hpp"

namespace fbrl::bn {
namespace {

// Every structure over `empty`'s nodes admitted by `prior`.
std::vector<TwoSliceStructure> admitted(const TwoSliceStructure& empty,
                                        const StructurePrior& prior) {
  std::vector<Edge> all;
  for (int c = 0; c < empty.num_outputs(); ++c) {
    for (int p = 0; p < empty.num_nodes(); ++p) {
      if (p != empty.output_node(c)) all.push_back({p, c});
    }
  }
  std::vector<TwoSliceStructure> out;
  for (std::uint64_t mask = 0; mask < (std::uint64_t{1} << all.size()); ++mask) {
    std::vector<std::vector<int>> ps(empty.num_outputs());
    for (std::size_t k = 0; k < all.size(); ++k) {
      if (mask >> k & 1U) ps[all[k].child].push_back(all[k].parent);
    }
    TwoSliceStructure s = empty;
    bool ok = true;
    for (int c = 0; c < empty.num_outputs() && ok; ++c) {
      try {
        s.set_parents(c, ps[c]);
      } catch (const InvalidArgument&) {
        ok = false;
      }
    }
    if (ok && prior.admits(s)) out.push_back(s);
  }
  return out;
}

int index_of(const std::vector<TwoSliceStructure>& all, const TwoSliceStructure& s) {
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i] == s) return static_cast<int>(i);
  }
  return -1;
}

// Q[i][j] = probability that the mixed kernel proposes DAG j (legally) from DAG i, and the
// reported log ratio of each such move. Checks q(i->j) * exp(ratio) == q(j->i) and legality.
void check_detailed_proposal_balance(const TwoSliceStructure& empty, const StructurePrior& prior,
                                     double p_reverse) {
  const auto all = admitted(empty, prior);
  const std::size_t n = all.size();
  std::vector<std::vector<double>> q(n, std::vector<double>(n, 0.0));
  std::vector<std::vector<double>> ratio(n, std::vector<double>(n, NAN));
  auto record = [&](std::size_t i, const TwoSliceStructure& s, const Proposal& p, double mass) {
    if (!p.legal) return;
    TwoSliceStructure t = s;
    ASSERT_NO_THROW(apply_edit(t, p.edit));  // never a cycle
    ASSERT_TRUE(prior.admits(t));
    EXPECT_NEAR(prior.log_prior_delta(s, p.edit), prior.log_prior(t) - prior.log_prior(s), 1e-12);
    const int j = index_of(all, t);
    ASSERT_GE(j, 0);
    q[i][j] += mass;
    ratio[i][j] = p.log_proposal_ratio;
  };
  const int c = static_cast<int>(prior.candidates().size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto& s = all[i];
    for (int k = 0; k < c; ++k) record(i, s, toggle_proposal(s, prior, k), (1 - p_reverse) / c);
    const auto rev = reversible_edges(s, prior);
    for (std::size_t k = 0; k < rev.size(); ++k) {
      record(i, s, reverse_proposal(s, prior, static_cast<int>(k)),
             p_reverse / static_cast<double>(rev.size()));
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (q[i][j] == 0.0) {
        EXPECT_EQ(q[j][i], 0.0) << "one-way move " << i << " -> " << j;
        continue;
      }
      // log q(j -> i) - log q(i -> j) is what the proposal reports.
      EXPECT_NEAR(std::log(q[j][i]) - std::log(q[i][j]), ratio[i][j], 1e-12);
    }
  }
}

TEST(StructurePrior, ThreeNodeDagCountAndUniformPrior) {
  TwoSliceStructure empty({}, {2, 2, 2});
  StructurePrior prior(0, 3);
  const auto all = admitted(empty, prior);
  EXPECT_EQ(all.size(), 25u);  // the number of labelled DAGs on 3 nodes
  EXPECT_EQ(prior.candidates().size(), 6u);
  for (const auto& s : all) EXPECT_NEAR(prior.log_prior(s), 6 * std::log(0.5), 1e-12);
}

TEST(StructurePrior, RequiredForbiddenAndInDegree) {
  TwoSliceStructure s({}, {2, 2, 2});
  StructurePrior prior(0, 3, 0.3);
  prior.require_edge(0, 1);
  prior.forbid_edge(2, 0);
  prior.set_max_in_degree(1);
  EXPECT_FALSE(prior.admits(s));
  EXPECT_EQ(prior.log_prior(s), -HUGE_VAL);
  prior.add_required_edges(s);
  EXPECT_TRUE(prior.admits(s));
  EXPECT_EQ(prior.candidates().size(), 4u);
  // Candidates 1->0, 0->2, 1->2, 2->1, all absent: 4 * log 0.7.
  EXPECT_NEAR(prior.log_prior(s), 4 * std::log(0.7), 1e-12);
  TwoSliceStructure t = s;
  t.set_parents(1, {0, 2});
  EXPECT_FALSE(prior.admits(t));                                         // in-degree 2
  EXPECT_THROW(prior.set_edge_probability(0, 0, 0.5), InvalidArgument);  // self-loop
  EXPECT_THROW(prior.set_edge_probability(0, 1, 1.5), InvalidArgument);
}

TEST(StructurePrior, PerOutputInDegreeBounds) {
  StructurePrior prior(1, 3, 0.5);
  prior.set_max_in_degree(2);
  prior.set_max_in_degree(1, 0);  // output 1 may have no parent
  EXPECT_EQ(prior.max_in_degree(0), 2);
  EXPECT_EQ(prior.max_in_degree(1), 0);
  EXPECT_EQ(prior.max_in_degree(), 2);
  TwoSliceStructure s({2}, {2, 2, 2});
  s.set_parents(0, {0, 3});  // two parents: within output 0's bound
  EXPECT_TRUE(prior.admits(s));
  TwoSliceStructure t({2}, {2, 2, 2});
  t.set_parents(1, {0});  // one parent: above output 1's bound
  EXPECT_FALSE(prior.admits(t));
  EXPECT_EQ(prior.log_prior_delta(s, {EditKind::kAdd, 0, 1}), -HUGE_VAL);
  EXPECT_GT(prior.log_prior_delta(s, {EditKind::kAdd, 0, 2}), -HUGE_VAL);
  prior.set_max_in_degree(3);  // one bound for all again
  EXPECT_EQ(prior.max_in_degree(1), 3);
  EXPECT_THROW(prior.set_max_in_degree(3, 1), InvalidArgument);   // no output 3
  EXPECT_THROW(prior.set_max_in_degree(0, -1), InvalidArgument);  // negative
}

TEST(Proposals, RatioMatchesEnumerationWithPerOutputBounds) {
  TwoSliceStructure empty({}, {2, 2, 2, 2});
  StructurePrior prior(0, 4, 0.4);
  prior.set_max_in_degree(0, 1);
  prior.set_max_in_degree(2, 0);
  check_detailed_proposal_balance(empty, prior, 0.5);
}

TEST(Proposals, RatioMatchesEnumerationUniform) {
  TwoSliceStructure empty({}, {2, 2, 2});
  check_detailed_proposal_balance(empty, StructurePrior(0, 3), 0.3);
}

TEST(Proposals, RatioMatchesEnumerationWithConstraints) {
  TwoSliceStructure empty({}, {2, 2, 2, 2});
  StructurePrior prior(0, 4, 0.4);
  prior.require_edge(0, 1);
  prior.forbid_edge(3, 0);
  prior.set_edge_probability(2, 3, 0.9);
  prior.set_max_in_degree(2);
  check_detailed_proposal_balance(empty, prior, 0.5);
}

TEST(Proposals, TwoSliceWithoutIntraSliceEdges) {
  TwoSliceStructure empty({2, 2}, {2, 2});
  StructurePrior prior(2, 2, 0.5, /*allow_intra_slice=*/false);
  EXPECT_EQ(prior.candidates().size(), 4u);
  check_detailed_proposal_balance(empty, prior, 0.2);
  TwoSliceStructure s = empty;
  s.set_parents(0, {0, 1});
  EXPECT_TRUE(reversible_edges(s, prior).empty());
  Rng rng(fbrl::testing::seed(21));
  EXPECT_FALSE(propose_reverse(s, prior, rng).legal);
}

TEST(Proposals, RandomWalkNeverLeavesTheDags) {
  TwoSliceStructure s({1}, {2, 2, 2, 2, 2});
  StructurePrior prior(1, 5, 0.5);
  prior.set_max_in_degree(3);
  Rng rng(fbrl::testing::seed(22));
  for (int it = 0; it < 3000; ++it) {
    const Proposal p =
        rng.uniform() < 0.3 ? propose_reverse(s, prior, rng) : propose_toggle(s, prior, rng);
    if (!p.legal) continue;
    apply_edit(s, p.edit);  // throws on a cycle
    ASSERT_TRUE(prior.admits(s));
  }
}

TEST(MetropolisHastings, AcceptEdgeCases) {
  Rng rng(fbrl::testing::seed(23));
  EXPECT_TRUE(metropolis_hastings_accept(0.0, rng));
  EXPECT_TRUE(metropolis_hastings_accept(HUGE_VAL, rng));
  EXPECT_FALSE(metropolis_hastings_accept(-HUGE_VAL, rng));
  EXPECT_FALSE(metropolis_hastings_accept(NAN, rng));
  const int n = 20000;
  int accepted = 0;
  for (int i = 0; i < n; ++i) accepted += metropolis_hastings_accept(std::log(0.3), rng);
  EXPECT_NEAR(accepted, 0.3 * n, 5 * std::sqrt(n * 0.3 * 0.7));  // 5 sigma binomial
}

}  // namespace
}  // namespace fbrl::bn
