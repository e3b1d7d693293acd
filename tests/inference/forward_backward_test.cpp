// Forward-backward and FFBS against brute-force enumeration of every state sequence.
#include "fbrl/inference/forward_backward.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/inference/network_hmm.hpp"
#include "fbrl_test.hpp"
#include "tiny_hmm.hpp"

namespace fi = fbrl::inference;
using fbrl::testing::BruteForce;
using fbrl::testing::TinyEpisode;
using fbrl::testing::TinyHmm;

namespace {

// An episode sampled from the model itself (so its likelihood is positive), from an initial
// distribution with zero-probability states.
TinyEpisode sampled_episode(const TinyHmm& m, int steps, fbrl::bn::Rng& rng) {
  TinyEpisode ep;
  ep.initial.assign(static_cast<std::size_t>(m.S), 0.0);
  for (int s = 0; s < m.S; ++s) ep.initial[s] = (s % 3 == 1) ? 0.0 : 1.0 + s;
  double z = 0.0;
  for (double v : ep.initial) z += v;
  for (double& v : ep.initial) v /= z;
  // s_0 from the initial distribution.
  double u = rng.uniform(), c = 0.0;
  int s = 0;
  for (int k = 0; k < m.S; ++k) {
    c += ep.initial[k];
    if (u < c && ep.initial[k] > 0) {
      s = k;
      break;
    }
  }
  for (int t = 0; t < steps; ++t) {
    const int a = static_cast<int>(rng.below(2));
    s = m.sample_next(a, s, rng);
    ep.actions.push_back(a);
    ep.observations.push_back(m.sample_observation(a, s, rng));
  }
  ep.finish();
  return ep;
}

constexpr double kTol = 1e-12;

void expect_matches_brute_force(const TinyHmm& m, const TinyEpisode& ep) {
  fi::HiddenMarkovModel model;
  m.build(model);
  const BruteForce exact(m, ep);
  ASSERT_GT(exact.likelihood, 0.0);
  fi::ForwardBackward fb;
  const auto r = fb.smooth(model, ep.view());
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r.log_likelihood, std::log(exact.likelihood), kTol);
  ASSERT_EQ(fb.num_steps(), ep.actions.size());
  for (std::size_t t = 0; t <= ep.actions.size(); ++t) {
    const auto f = fb.filtered(t);
    const auto g = fb.smoothed(t);
    for (int s = 0; s < m.S; ++s) {
      EXPECT_NEAR(f[s], exact.filtered[t][s], kTol) << "filtered t=" << t << " s=" << s;
      EXPECT_NEAR(g[s], exact.smoothed[t][s], kTol) << "smoothed t=" << t << " s=" << s;
    }
  }
  double sum_log_c = 0.0;
  for (double v : fb.step_log_likelihoods()) sum_log_c += v;
  EXPECT_NEAR(sum_log_c, r.log_likelihood, kTol);
}

}  // namespace

TEST(SparseKernel, FactoredBuildMatchesDenseProductAndSkipsZeros) {
  const TinyHmm m(3);
  fi::HiddenMarkovModel model;
  m.build(model);
  for (int a = 0; a < TinyHmm::A; ++a) {
    const auto& k = model.kernel(a);
    std::size_t dense_nonzeros = 0;
    for (int s = 0; s < m.S; ++s) {
      std::vector<double> row(static_cast<std::size_t>(m.S), 0.0);
      const auto succ = k.successors(s);
      for (std::size_t j = 0; j < succ.size(); ++j) {
        EXPECT_GT(succ.probabilities[j], 0.0);
        row[succ.states[j]] += succ.probabilities[j];
      }
      for (int n = 0; n < m.S; ++n) {
        EXPECT_NEAR(row[n], m.transition(a, s, n), 1e-15);
        if (m.transition(a, s, n) > 0) ++dense_nonzeros;
      }
      EXPECT_NEAR(k.row_sum(s), 1.0, 1e-15);
    }
    EXPECT_EQ(k.num_nonzeros(), dense_nonzeros);
    EXPECT_LT(k.num_nonzeros(), static_cast<std::size_t>(m.S * m.S));  // sparse indeed
    k.check_stochastic();
    // Columns are the transpose of the rows.
    for (int n = 0; n < m.S; ++n) {
      const auto pred = k.predecessors(n);
      double col = 0.0;
      for (std::size_t j = 0; j < pred.size(); ++j) {
        EXPECT_EQ(pred.probabilities[j], m.transition(a, pred.states[j], n));
        col += pred.probabilities[j];
      }
      double dense_col = 0.0;
      for (int s = 0; s < m.S; ++s) dense_col += m.transition(a, s, n);
      EXPECT_NEAR(col, dense_col, 1e-14);
    }
  }
}

TEST(SparseKernel, RejectsBadEntriesAndChecksRows) {
  fi::SparseKernel k;
  EXPECT_THROW(k.assign(2, [](int, auto&& emit) { emit(2, 0.5); }), fbrl::InvalidArgument);
  EXPECT_THROW(k.assign(2, [](int, auto&& emit) { emit(0, -0.5); }), fbrl::NumericalError);
  EXPECT_THROW(k.assign(2, [](int, auto&& emit) { emit(0, std::nan("")); }), fbrl::NumericalError);
  k.assign(2, [](int s, auto&& emit) {
    if (s == 0) emit(1, 0.5);
  });
  EXPECT_EQ(k.num_nonzeros(), 1u);
  EXPECT_EQ(k.successors(1).size(), 0u);
  EXPECT_THROW(k.check_stochastic(), fbrl::InvalidArgument);
}

TEST(FactoredSuccessorEnumerator, IntraSliceDependenciesFollowTheOrder) {
  // Two ternary features; feature 0 depends on next feature 1 (order 1, 0).
  const std::vector<int> cards{3, 3};
  const std::vector<int> order{1, 0};
  fi::FactoredSuccessorEnumerator en(cards, order);
  const std::vector<double> r1{0.5, 0.0, 0.5};
  std::vector<std::vector<double>> r0{{1.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.25, 0.75}};
  std::vector<double> dense(9, 0.0);
  int emitted = 0;
  en.enumerate(
      [&](int f, std::span<const int> next) -> std::span<const double> {
        if (f == 1) return r1;
        return r0[static_cast<std::size_t>(next[1])];
      },
      [&](std::int32_t s, double p) {
        dense[s] += p;
        ++emitted;
      });
  EXPECT_EQ(emitted, 3);
  EXPECT_DOUBLE_EQ(dense[0 * 3 + 0], 0.5);    // next1 = 0 -> next0 = 0
  EXPECT_DOUBLE_EQ(dense[1 * 3 + 2], 0.125);  // next1 = 2 -> next0 = 1 w.p. 0.25
  EXPECT_DOUBLE_EQ(dense[2 * 3 + 2], 0.375);
  EXPECT_THROW(fi::FactoredSuccessorEnumerator(cards, std::vector<int>{0, 0}),
               fbrl::InvalidArgument);
  EXPECT_THROW(
      en.enumerate([&](int, std::span<const int>) { return std::span<const double>(r1).first(2); },
                   [](std::int32_t, double) {}),
      fbrl::InvalidArgument);
}

TEST(ForwardBackward, MarginalsAndLikelihoodMatchBruteForce) {
  fbrl::bn::Rng rng(fbrl::testing::seed(1));
  for (int features : {2, 3}) {
    const TinyHmm m(features);
    for (int steps : {1, 2, 4}) {
      SCOPED_TRACE(::testing::Message() << features << " features, " << steps << " steps");
      expect_matches_brute_force(m, sampled_episode(m, steps, rng));
    }
  }
}

TEST(ForwardBackward, TwoEpisodesOneEmptyAreIndependentSequences) {
  fbrl::bn::Rng rng(fbrl::testing::seed(2));
  const TinyHmm m(3);
  fi::HiddenMarkovModel model;
  m.build(model);
  const TinyEpisode first = sampled_episode(m, 3, rng);
  TinyEpisode empty = sampled_episode(m, 0, rng);
  const BruteForce e1(m, first), e2(m, empty);
  fi::ForwardBackward fb;  // one workspace for both: long episode first, then the empty one
  const auto r1 = fb.smooth(model, first.view());
  const auto r2 = fb.smooth(model, empty.view());
  ASSERT_TRUE(r1.ok());
  ASSERT_TRUE(r2.ok());
  EXPECT_NEAR(r1.log_likelihood + r2.log_likelihood, std::log(e1.likelihood * e2.likelihood), kTol);
  EXPECT_NEAR(r2.log_likelihood, 0.0, kTol);  // an empty episode has no evidence
  EXPECT_EQ(fb.num_steps(), 0u);
  for (int s = 0; s < m.S; ++s) EXPECT_NEAR(fb.smoothed(0)[s], empty.initial[s], kTol);
  std::vector<int> seq(1, -1);
  ASSERT_TRUE(fb.sample(model, empty.view(), rng, seq).ok());
  EXPECT_GT(empty.initial[seq[0]], 0.0);  // never a zero-probability initial state
  // An unnormalised initial vector scales the likelihood.
  std::vector<double> scaled = empty.initial;
  for (double& v : scaled) v *= 4.0;
  EXPECT_NEAR(fb.forward(model, {scaled, {}, {}}).log_likelihood, std::log(4.0), kTol);
}

TEST(ForwardBackward, ImpossibleEvidenceIsTypedAndNeverNaN) {
  const TinyHmm m(3);
  fi::HiddenMarkovModel model;
  m.build(model);
  fi::ForwardBackward fb;
  // Start surely in state 0 (all features 0), absorbing under action 0; o = 1 is impossible
  // there (next_0 = next_1 = 0), so the third observation has probability zero.
  TinyEpisode ep;
  ep.initial.assign(8, 0.0);
  ep.initial[0] = 1.0;
  ep.actions = {0, 0, 0};
  ep.observations = {0, 0, 1};
  ep.finish();
  // Check the premise by brute force.
  ASSERT_EQ(BruteForce(m, ep).likelihood, 0.0);
  const auto r = fb.smooth(model, ep.view());
  EXPECT_EQ(r.status, fi::HmmStatus::impossible);
  EXPECT_EQ(r.log_likelihood, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.failed_step, 3);
  EXPECT_FALSE(std::isnan(r.log_likelihood));
  std::vector<int> seq(4, -7);
  fbrl::bn::Rng rng(fbrl::testing::seed(3));
  EXPECT_FALSE(fb.sample(model, ep.view(), rng, seq).ok());
  EXPECT_EQ(seq, std::vector<int>(4, -7));  // untouched
  EXPECT_THROW(fb.sample_backward(model, ep.view(), rng, seq), fbrl::InvalidArgument);
  EXPECT_THROW((void)fb.filtered(0), fbrl::InvalidArgument);
  // A zero initial distribution fails at step 0.
  std::vector<double> zero(8, 0.0);
  const auto r0 = fb.forward(model, {zero, {}, {}});
  EXPECT_EQ(r0.status, fi::HmmStatus::impossible);
  EXPECT_EQ(r0.failed_step, 0);
  // The workspace recovers: a possible episode afterwards is exact again.
  fbrl::bn::Rng rng2(fbrl::testing::seed(4));
  expect_matches_brute_force(m, sampled_episode(m, 3, rng2));
}

// Two states that never move, evidence 0.9 vs 0.1 per step for 3000 steps: the second state's
// filtering probability (1/9)^t leaves the double range (it is flushed to zero below 1e-280
// rather than going subnormal); the likelihood stays exact:
//   log p = log(0.5 0.9^T + 0.5 0.1^T) = log 0.5 + T log 0.9 + log1p((1/9)^T).
TEST(ForwardBackward, LongEpisodesStayExactAndFinite) {
  fi::HiddenMarkovModel model(2, 1, 1);
  model.kernel(0).assign(2, [](int s, auto&& emit) { emit(s, 1.0); });
  model.emission(0)[0] = 0.9;
  model.emission(0)[1] = 0.1;
  constexpr std::size_t kSteps = 3000;
  const std::vector<double> init{0.5, 0.5};
  const std::vector<int> kernels(kSteps, 0), emissions(kSteps, 0);
  fi::ForwardBackward fb;
  const auto r = fb.smooth(model, {init, kernels, emissions});
  ASSERT_TRUE(r.ok());
  const double exact = std::log(0.5) + kSteps * std::log(0.9);
  EXPECT_NEAR(r.log_likelihood, exact, 1e-9 * std::abs(exact));
  EXPECT_EQ(fb.filtered(kSteps)[1], 0.0);
  EXPECT_NEAR(fb.filtered(10)[1], std::pow(1.0 / 9.0, 10) / (1.0 + std::pow(1.0 / 9.0, 10)), 1e-15);
  EXPECT_NEAR(fb.smoothed(0)[0], 1.0, 1e-15);
  EXPECT_EQ(fb.smoothed(0)[1], 0.0);
  std::vector<int> seq(kSteps + 1);
  fbrl::bn::Rng rng(fbrl::testing::seed(7));
  ASSERT_TRUE(fb.sample(model, {init, kernels, emissions}, rng, seq).ok());
  for (int s : seq) ASSERT_EQ(s, 0);
}

TEST(ForwardBackward, MalformedEpisodesThrow) {
  const TinyHmm m(2);
  fi::HiddenMarkovModel model;
  m.build(model);
  fi::ForwardBackward fb;
  const std::vector<double> init(4, 0.25), short_init(3, 1.0 / 3);
  const std::vector<int> bad_kernel{2}, good_kernel{0}, bad_emission{4}, two{0, 1};
  EXPECT_THROW(fb.forward(model, {short_init, {}, {}}), fbrl::InvalidArgument);
  EXPECT_THROW(fb.forward(model, {init, bad_kernel, {}}), fbrl::InvalidArgument);
  EXPECT_THROW(fb.forward(model, {init, good_kernel, bad_emission}), fbrl::InvalidArgument);
  EXPECT_THROW(fb.forward(model, {init, good_kernel, two}), fbrl::InvalidArgument);
  std::vector<int> seq(5);
  fbrl::bn::Rng rng(1);
  EXPECT_THROW(fb.sample(model, {init, good_kernel, {}}, rng, seq), fbrl::InvalidArgument);
  // No evidence at all (emission ids empty or -1): the likelihood is 1.
  const std::vector<int> none{-1};
  EXPECT_NEAR(fb.forward(model, {init, good_kernel, none}).log_likelihood, 0.0, 1e-15);
  EXPECT_NEAR(fb.forward(model, {init, good_kernel, {}}).log_likelihood, 0.0, 1e-15);
}

// FFBS draws whole sequences; their empirical distribution must match the exact posterior over
// sequences. M independent draws: TV <= tv_bound(p, M) except with probability 1e-9 (see
// tiny_hmm.hpp: Jensen per cell plus McDiarmid).
TEST(ForwardBackward, FfbsSequenceFrequenciesMatchExactPosterior) {
  fbrl::bn::Rng rng(fbrl::testing::seed(5));
  const TinyHmm m(3);
  fi::HiddenMarkovModel model;
  m.build(model);
  const TinyEpisode ep = sampled_episode(m, 3, rng);
  const BruteForce exact(m, ep);
  fi::ForwardBackward fb;
  const std::size_t T = ep.actions.size();
  std::vector<int> seq(T + 1);
  constexpr int kDraws = 60000;
  for (bool reuse_forward : {false, true}) {
    std::vector<double> freq(exact.sequence_posterior.size(), 0.0);
    if (reuse_forward) {
      ASSERT_TRUE(fb.forward(model, ep.view()).ok());
    }
    for (int i = 0; i < kDraws; ++i) {
      if (reuse_forward) {
        fb.sample_backward(model, ep.view(), rng, seq);
      } else {
        ASSERT_TRUE(fb.sample(model, ep.view(), rng, seq).ok());
      }
      std::size_t code = 0;
      for (int s : seq) code = code * static_cast<std::size_t>(m.S) + static_cast<std::size_t>(s);
      ASSERT_GT(exact.sequence_posterior[code], 0.0) << "sampled an impossible sequence";
      freq[code] += 1.0 / kDraws;
    }
    const double tv = fbrl::testing::total_variation(freq, exact.sequence_posterior);
    const double bound = fbrl::testing::tv_bound(exact.sequence_posterior, kDraws);
    EXPECT_LT(tv, bound) << "reuse_forward=" << reuse_forward;
  }
}

TEST(ForwardBackward, WarmWorkspaceAllocatesNothing) {
  fbrl::bn::Rng rng(fbrl::testing::seed(6));
  const TinyHmm m(3);
  fi::HiddenMarkovModel model;
  m.build(model);
  const TinyEpisode ep = sampled_episode(m, 20, rng);
  const TinyEpisode shorter = sampled_episode(m, 5, rng);
  fi::ForwardBackward fb;
  std::vector<int> seq(ep.actions.size() + 1), seq2(shorter.actions.size() + 1);
  ASSERT_TRUE(fb.smooth(model, ep.view()).ok());  // warm up to the longest episode
  const auto before = fbrl::testing::allocation_count();
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(fb.sample(model, ep.view(), rng, seq).ok());
    ASSERT_TRUE(fb.smooth(model, shorter.view()).ok());
    ASSERT_TRUE(fb.sample(model, shorter.view(), rng, seq2).ok());
  }
  EXPECT_EQ(fbrl::testing::allocation_count(), before);
  // Rebuilding a kernel of the same shape reuses its storage too.
  fi::HiddenMarkovModel again;
  m.build(again);
  const auto before_rebuild = fbrl::testing::allocation_count();
  std::vector<int> cards(3, 2), ws(3);
  fi::FactoredSuccessorEnumerator en(cards);
  const auto after_enumerator = fbrl::testing::allocation_count();
  std::array<std::array<double, 2>, 3> rows{};  // one buffer per feature (see the enumerator)
  fi::build_factored_kernel(again.kernel(0), en, ws,
                            [&](std::span<const int> cur, int f, std::span<const int>) {
                              const double q = m.p1[0][f][2 * cur[f] + cur[(f + 1) % 3]];
                              rows[f] = {1.0 - q, q};
                              return std::span<const double>(rows[f]);
                            });
  EXPECT_EQ(again.kernel(0).num_nonzeros(), model.kernel(0).num_nonzeros());
  const auto after_build = fbrl::testing::allocation_count();
  EXPECT_GT(after_enumerator, before_rebuild);  // constructing the enumerator allocates
  EXPECT_EQ(after_build, after_enumerator);
}

// The kernel and emission rows read from a bn::Network equal the dense model's.
TEST(NetworkHmmBuilder, MatchesTheDenseModel) {
  const TinyHmm m(3);
  fi::NetworkHmmBuilder builder(std::vector<int>{2, 2, 2});
  for (int a = 0; a < TinyHmm::A; ++a) {
    fbrl::bn::TwoSliceStructure st({2, 2, 2}, {2, 2, 2, 2});
    for (int f = 0; f < 3; ++f) st.set_parents(f, {f, (f + 1) % 3});
    st.set_parents(3, {3, 4});  // o | next_0, next_1 (node ids 3, 4)
    fbrl::bn::Network net(st);
    for (int f = 0; f < 3; ++f) {
      const auto strides = net.structure().parent_strides(f);
      const auto parents = net.structure().parents(f);
      for (int xf = 0; xf < 2; ++xf) {
        for (int xg = 0; xg < 2; ++xg) {
          // parents are sorted node ids: map (x_f, x_g) to the configuration.
          int config = 0;
          for (std::size_t k = 0; k < parents.size(); ++k) {
            config += (parents[k] == f ? xf : xg) * strides[k];
          }
          // Counts (not probabilities): the builder must normalise by the row total.
          const double q = m.p1[a][f][2 * xf + xg];
          const std::vector<double> counts{10.0 * (1.0 - q), 10.0 * q};
          net.table(f).set_row(config, counts);
        }
      }
    }
    for (int c = 0; c < 4; ++c) {
      const double q = m.o1[a][c];
      const std::vector<double> row{1.0 - q, q};
      net.table(3).set_row(c, row);
    }
    fi::SparseKernel k;
    builder.build_kernel(net, k);
    for (int s = 0; s < 8; ++s) {
      std::vector<double> row(8, 0.0);
      const auto succ = k.successors(s);
      for (std::size_t j = 0; j < succ.size(); ++j) row[succ.states[j]] += succ.probabilities[j];
      for (int n = 0; n < 8; ++n) EXPECT_NEAR(row[n], m.transition(a, s, n), 1e-14);
    }
    std::vector<double> e(8);
    for (int o = 0; o < 2; ++o) {
      const std::vector<int> obs{o};
      builder.fill_emission(net, obs, e);
      for (int n = 0; n < 8; ++n) EXPECT_NEAR(e[n], m.emission(a, o, n), 1e-15);
    }
    // An observation with a slice-t parent cannot be an emission row.
    fbrl::bn::Network bad = net;
    bad.set_parents(3, {0, 3});
    EXPECT_THROW(builder.fill_emission(bad, std::vector<int>{0}, e), fbrl::InvalidArgument);
    EXPECT_THROW(builder.fill_emission(net, std::vector<int>{2}, e), fbrl::InvalidArgument);
  }
}
