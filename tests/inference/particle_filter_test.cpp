// The importance-sampling particle filter against the exact filter of a tiny HMM.
#include "fbrl/inference/particle_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl_test.hpp"
#include "tiny_hmm.hpp"

#if defined(FBRL_WITH_TBB)
#include <tbb/global_control.h>
#endif

namespace fi = fbrl::inference;
using fbrl::testing::BruteForce;
using fbrl::testing::TinyEpisode;
using fbrl::testing::TinyHmm;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The bootstrap propagator: sample s' from the model, weigh with p(o | a, s').
struct Bootstrap {
  const TinyHmm* model;
  double operator()(int& s, const int& a, const int& o, fbrl::bn::Rng& rng) const {
    s = model->sample_next(a, s, rng);
    return model->emission(a, o, s);
  }
};

// The same in log space.
struct LogBootstrap {
  const TinyHmm* model;
  fi::LogWeight operator()(int& s, const int& a, const int& o, fbrl::bn::Rng& rng) const {
    s = model->sample_next(a, s, rng);
    return {std::log(model->emission(a, o, s))};
  }
};

TinyEpisode fixed_episode(const TinyHmm& m) {
  TinyEpisode ep;
  ep.initial.assign(static_cast<std::size_t>(m.S), 0.0);
  for (int s = 0; s < m.S; ++s) ep.initial[s] = (s == 5) ? 0.0 : 1.0 + (s % 3);
  double z = 0.0;
  for (double v : ep.initial) z += v;
  for (double& v : ep.initial) v /= z;
  ep.actions = {1, 0, 1, 0};
  ep.observations = {1, 1, 0, 1};
  ep.finish();
  return ep;
}

int draw_initial(const TinyEpisode& ep, fbrl::bn::Rng& rng) {
  const double u = rng.uniform();
  double c = 0.0;
  int last = 0;
  for (std::size_t s = 0; s < ep.initial.size(); ++s) {
    if (ep.initial[s] > 0.0) {
      c += ep.initial[s];
      last = static_cast<int>(s);
      if (u < c) return last;
    }
  }
  return last;
}

template <class Filter>
std::vector<double> histogram(const Filter& pf, int num_states) {
  std::vector<double> h(static_cast<std::size_t>(num_states), 0.0);
  pf.for_each_weighted([&](const int& s, double w) { h[static_cast<std::size_t>(s)] += w; });
  return h;
}

// A particle with a heap buffer that counts its copies.
struct Heavy {
  int state = 0;
  std::vector<double> counts = std::vector<double>(64, 1.0);
  static inline int copy_constructions = 0;
  static inline int copy_assignments = 0;
  Heavy() = default;
  Heavy(const Heavy& o) : state(o.state), counts(o.counts) { ++copy_constructions; }
  Heavy& operator=(const Heavy& o) {
    state = o.state;
    counts = o.counts;  // same size: reuses the buffer
    ++copy_assignments;
    return *this;
  }
};

}  // namespace

// Exact property: for any unbiased resampling scheme (and adaptive resampling), the estimate
//   Z_hat(s) = prod_t L_t * sum_i w_i [x_i = s]
// is unbiased for p(s_T = s, o_1..T). R independent small filters give a mean whose standard error
// is estimated from the replicas; the test allows 5 standard errors (plus 1e-12 for states of
// probability zero, where every replica must give exactly 0).
TEST(ParticleFilter, UnnormalisedEstimatesAreUnbiased) {
  const TinyHmm m(3);
  const TinyEpisode ep = fixed_episode(m);
  const BruteForce exact(m, ep);
  const std::size_t T = ep.actions.size();
  ASSERT_GT(exact.likelihood, 0.0);
  fbrl::bn::Rng rng(fbrl::testing::seed(21));
  struct Config {
    fi::ResamplingScheme scheme;
    fi::ResampleWhen when;
  };
  for (const Config c : {Config{fi::ResamplingScheme::multinomial, fi::ResampleWhen::every_step},
                         Config{fi::ResamplingScheme::systematic, fi::ResampleWhen::every_step},
                         Config{fi::ResamplingScheme::stratified, fi::ResampleWhen::ess_below},
                         Config{fi::ResamplingScheme::multinomial, fi::ResampleWhen::never}}) {
    SCOPED_TRACE(fi::to_string(c.scheme));
    fi::ParticleFilterOptions opt;
    opt.scheme = c.scheme;
    opt.when = c.when;
    opt.ess_threshold = 0.6;
    fi::ParticleFilter<int, Bootstrap> pf(Bootstrap{&m}, opt);
    constexpr int kReps = 4000;
    constexpr std::size_t kParticles = 16;
    std::vector<double> sum(8, 0.0), sum_sq(8, 0.0);
    for (int r = 0; r < kReps; ++r) {
      pf.initialize(
          kParticles, [&](int& s, fbrl::bn::Rng& g) { s = draw_initial(ep, g); }, rng);
      for (std::size_t t = 0; t < T; ++t) (void)pf.update(ep.actions[t], ep.observations[t], rng);
      const double z = std::exp(pf.log_likelihood());
      const auto h = histogram(pf, m.S);
      for (int s = 0; s < m.S; ++s) {
        const double est = z * h[s];
        sum[s] += est;
        sum_sq[s] += est * est;
      }
    }
    for (int s = 0; s < m.S; ++s) {
      const double mean = sum[s] / kReps;
      const double var = std::max(sum_sq[s] / kReps - mean * mean, 0.0);
      const double target = exact.filtered[T][s] * exact.likelihood;
      EXPECT_NEAR(mean, target, 5.0 * std::sqrt(var / kReps) + 1e-12) << "state " << s;
    }
  }
}

// With many particles the weighted histogram approaches the exact filtering posterior. Bound:
// 0.5 sum_s 5 sqrt((T + 1) p_s (1 - p_s) / N), i.e. five standard deviations of N iid draws per
// cell with the variance inflated by the T + 1 sampling stages (initial draw plus one resampling
// per step). This is a stated envelope, not a theorem; the exact check is the unbiasedness test.
TEST(ParticleFilter, ManyParticlesMatchTheExactFilter) {
  const TinyHmm m(3);
  const TinyEpisode ep = fixed_episode(m);
  fbrl::bn::Rng rng(fbrl::testing::seed(22));
  constexpr std::size_t kParticles = 100000;
  for (auto scheme : {fi::ResamplingScheme::multinomial, fi::ResamplingScheme::systematic}) {
    fi::ParticleFilterOptions opt;
    opt.scheme = scheme;
    fi::ParticleFilter<int, Bootstrap> pf(Bootstrap{&m}, opt);
    pf.initialize(
        kParticles, [&](int& s, fbrl::bn::Rng& g) { s = draw_initial(ep, g); }, rng);
    for (std::size_t t = 0; t < ep.actions.size(); ++t) {
      const auto r = pf.update(ep.actions[t], ep.observations[t], rng);
      ASSERT_TRUE(r.ok());
      EXPECT_TRUE(r.resampled);
      TinyEpisode prefix = ep;
      prefix.actions.resize(t + 1);
      prefix.observations.resize(t + 1);
      prefix.finish();
      const BruteForce exact(m, prefix);
      const auto& p = exact.filtered[t + 1];
      double bound = 0.0;
      for (double v : p) {
        bound += 5.0 * std::sqrt(static_cast<double>(t + 2) * v * (1.0 - v) / kParticles);
      }
      bound *= 0.5;
      const auto h = histogram(pf, m.S);
      EXPECT_LT(fbrl::testing::total_variation(h, p), bound) << "step " << t + 1;
      for (int s = 0; s < m.S; ++s) {
        if (p[s] == 0.0) {
          EXPECT_EQ(h[s], 0.0) << "impossible state " << s << " has weight";
        }
      }
    }
  }
}

TEST(ParticleFilter, ImpossibleObservationIsTypedAndLeavesADefinedState) {
  const TinyHmm m(3);
  fi::ParticleFilter<int, Bootstrap> pf(Bootstrap{&m});
  // Every particle in state 0, absorbing under action 0, where o = 1 has probability zero.
  pf.assign(std::vector<int>(50, 0));
  fbrl::bn::Rng rng(fbrl::testing::seed(23));
  fi::LikelihoodTrigger trigger(-10.0);
  const auto r = pf.update(0, 1, rng);
  trigger.add(r.log_likelihood);
  EXPECT_EQ(r.status, fi::UpdateStatus::all_weights_zero);
  EXPECT_FALSE(r);
  EXPECT_EQ(r.log_likelihood, -kInf);
  EXPECT_FALSE(r.resampled);
  EXPECT_EQ(pf.log_likelihood(), -kInf);
  EXPECT_TRUE(trigger.fired());
  EXPECT_TRUE(pf.has_uniform_weights());
  double total = 0.0;
  for (double w : pf.weights()) {
    EXPECT_FALSE(std::isnan(w));
    total += w;
  }
  EXPECT_NEAR(total, 1.0, 1e-12);
  EXPECT_EQ(pf.size(), 50u);
  EXPECT_EQ(pf.sample(rng), 0);  // still usable
  // A possible observation afterwards is an ordinary update; the accumulated sum stays -inf
  // until the caller resets it (e.g. after reinvigorating).
  const auto r2 = pf.update(0, 0, rng);
  EXPECT_TRUE(r2.ok());
  EXPECT_NEAR(r2.log_likelihood, 0.0, 1e-15);  // o = 0 is certain in state 0
  EXPECT_EQ(pf.log_likelihood(), -kInf);
  pf.reset_log_likelihood();
  trigger.reset();
  EXPECT_EQ(pf.log_likelihood(), 0.0);
  EXPECT_FALSE(trigger.fired());
}

TEST(ParticleFilter, LogLikelihoodIsTheLogOfTheMeanWeightFactor) {
  // Deterministic factors i / N for particle i under uniform weights: L = mean = (N + 1) / (2N).
  auto factor = [](int& x, const int&, const int&, fbrl::bn::Rng&) { return x / 10.0; };
  fi::ParticleFilter<int, decltype(factor)> pf(factor);
  std::vector<int> xs;
  for (int i = 1; i <= 10; ++i) xs.push_back(i);
  pf.assign(xs);
  fbrl::bn::Rng rng(1);
  const auto r = pf.update(0, 0, rng);
  EXPECT_NEAR(r.log_likelihood, std::log(0.55), 1e-15);
  EXPECT_NEAR(r.effective_sample_size, 55.0 * 55.0 / 385.0, 1e-12);
  // Non-uniform weights without resampling: L = sum_i w_i l_i.
  fi::ParticleFilterOptions opt;
  opt.when = fi::ResampleWhen::never;
  pf.set_options(opt);
  pf.assign(xs);
  std::vector<double> w(10, 0.0);
  w[9] = 3.0;
  w[0] = 1.0;
  pf.set_weights(w);
  const auto r2 = pf.update(0, 0, rng);
  EXPECT_NEAR(r2.log_likelihood, std::log(0.75 * 1.0 + 0.25 * 0.1), 1e-15);
  EXPECT_FALSE(r2.resampled);
}

TEST(ParticleFilter, LogWeightPropagatorsAgreeAndDoNotUnderflow) {
  const TinyHmm m(3);
  const TinyEpisode ep = fixed_episode(m);
  fi::ParticleFilterOptions opt;
  opt.when = fi::ResampleWhen::ess_below;
  fi::ParticleFilter<int, Bootstrap> lin(Bootstrap{&m}, opt);
  fi::ParticleFilter<int, LogBootstrap> lg(LogBootstrap{&m}, opt);
  fbrl::bn::Rng r1(fbrl::testing::seed(24));
  fbrl::bn::Rng r2 = r1;
  lin.initialize(
      500, [&](int& s, fbrl::bn::Rng& g) { s = draw_initial(ep, g); }, r1);
  lg.initialize(
      500, [&](int& s, fbrl::bn::Rng& g) { s = draw_initial(ep, g); }, r2);
  for (std::size_t t = 0; t < ep.actions.size(); ++t) {
    const auto a = lin.update(ep.actions[t], ep.observations[t], r1);
    const auto b = lg.update(ep.actions[t], ep.observations[t], r2);
    ASSERT_EQ(a.resampled, b.resampled);
    EXPECT_NEAR(a.log_likelihood, b.log_likelihood, 1e-12);
    for (std::size_t i = 0; i < lin.size(); ++i) {
      ASSERT_EQ(lin.particle(i), lg.particle(i));
      EXPECT_NEAR(lin.weight(i), lg.weight(i), 1e-12);
    }
  }
  // Factors of exp(-2000) underflow in linear space; in log space the update is fine.
  auto tiny = [](int& x, const int&, const int&, fbrl::bn::Rng&) {
    return fi::LogWeight{-2000.0 - x};
  };
  fi::ParticleFilter<int, decltype(tiny)> pf(tiny);
  pf.assign({0, 1});
  fbrl::bn::Rng rng(2);
  const auto r = pf.update(0, 0, rng);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r.log_likelihood, -2000.0 + std::log(0.5 * (1.0 + std::exp(-1.0))), 1e-9);
}

TEST(ParticleFilter, AdaptiveResamplingAndWeightedSampling) {
  // Factors 1 and 0.5 alternating: ESS = N (1.5^2 / 2) / 1.25 = 0.9 N, above a 0.5 threshold.
  auto factor = [](int& x, const int&, const int&, fbrl::bn::Rng&) {
    return (x % 2 == 0) ? 1.0 : 0.5;
  };
  fi::ParticleFilterOptions opt;
  opt.when = fi::ResampleWhen::ess_below;
  opt.ess_threshold = 0.5;
  fi::ParticleFilter<int, decltype(factor)> pf(factor, opt);
  std::vector<int> xs(4);
  for (int i = 0; i < 4; ++i) xs[i] = i;
  pf.assign(xs);
  fbrl::bn::Rng rng(fbrl::testing::seed(25));
  const auto r = pf.update(0, 0, rng);
  EXPECT_FALSE(r.resampled);
  EXPECT_NEAR(r.effective_sample_size, 3.6, 1e-12);
  EXPECT_FALSE(pf.has_uniform_weights());
  EXPECT_NEAR(pf.weight(0), 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(pf.weight(1), 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(pf.expectation([](int x) { return x; }), (0 * 2 + 1 * 1 + 2 * 2 + 3 * 1) / 6.0,
              1e-15);
  // sample_index follows the weights (iid draws: the bound of tiny_hmm.hpp).
  std::vector<double> w(pf.weights().begin(), pf.weights().end());
  w[2] = 0.0;  // and never returns a zero-weight particle
  pf.set_weights(w);
  std::vector<double> exact(pf.weights().begin(), pf.weights().end());
  std::vector<double> freq(4, 0.0);
  constexpr int kDraws = 50000;
  for (int i = 0; i < kDraws; ++i) freq[pf.sample_index(rng)] += 1.0 / kDraws;
  EXPECT_EQ(freq[2], 0.0);
  EXPECT_LT(fbrl::testing::total_variation(freq, exact), fbrl::testing::tv_bound(exact, kDraws));
  int out = -1;
  pf.sample(out, rng);
  EXPECT_NE(out, 2);
  // Repeated strong evidence drives the ESS below the threshold: resampling happens.
  auto harsh = [](int& x, const int&, const int&, fbrl::bn::Rng&) { return x == 0 ? 1.0 : 1e-3; };
  fi::ParticleFilter<int, decltype(harsh)> pf2(harsh, opt);
  pf2.assign(xs);
  EXPECT_TRUE(pf2.update(0, 0, rng).resampled);
  EXPECT_TRUE(pf2.has_uniform_weights());
}

TEST(ParticleFilter, ResamplingReusesParticleStorage) {
  auto step = [](Heavy& h, const int&, const int&, fbrl::bn::Rng& rng) {
    h.state = static_cast<int>(rng.below(4));
    h.counts[static_cast<std::size_t>(h.state)] += 1.0;
    return h.state == 0 ? 1.0 : 0.25;
  };
  fi::ParticleFilter<Heavy, decltype(step)> pf(step);
  fbrl::bn::Rng rng(fbrl::testing::seed(26));
  pf.initialize(
      200, [](Heavy& h, fbrl::bn::Rng& g) { h.state = static_cast<int>(g.below(4)); }, rng);
  std::vector<const double*> buffers;
  for (const auto& h : pf.particles()) buffers.push_back(h.counts.data());
  Heavy::copy_constructions = 0;
  Heavy::copy_assignments = 0;
  std::size_t copies = 0;
  for (int t = 0; t < 10; ++t) {
    const auto r = pf.update(0, 0, rng);
    ASSERT_TRUE(r.resampled);
    copies += r.copies;
  }
  EXPECT_EQ(Heavy::copy_constructions, 0);
  EXPECT_EQ(static_cast<std::size_t>(Heavy::copy_assignments), copies);
  EXPECT_LT(copies, 10u * 200u);  // survivors are not copied
  for (std::size_t i = 0; i < pf.size(); ++i) {
    EXPECT_EQ(pf.particle(i).counts.data(), buffers[i]) << "particle " << i << " reallocated";
  }
}

// distinct_lineages() against particles that carry their own root: after every update it is the
// number of distinct roots among them, under each scheme and when resampling only sometimes.
TEST(ParticleFilter, DistinctLineagesCountTheSurvivingRootsOfTheLastAssignment) {
  struct Rooted {
    int root = 0;
    int state = 0;
  };
  auto step = [](Rooted& p, const int&, const int&, fbrl::bn::Rng& rng) {
    p.state = static_cast<int>(rng.below(4));
    return p.state == 0 ? 1.0 : 0.2;
  };
  for (const auto when : {fi::ResampleWhen::every_step, fi::ResampleWhen::ess_below}) {
    for (const auto scheme :
         {fi::ResamplingScheme::multinomial, fi::ResamplingScheme::systematic}) {
      fi::ParticleFilter<Rooted, decltype(step)> pf(step, {.scheme = scheme, .when = when});
      fbrl::bn::Rng rng(fbrl::testing::seed(27));
      std::vector<Rooted> start(64);
      for (int i = 0; i < 64; ++i) start[static_cast<std::size_t>(i)].root = i;
      pf.assign(start);
      EXPECT_EQ(pf.distinct_lineages(), 64u);
      std::size_t last = 64;
      for (int t = 0; t < 30; ++t) {
        (void)pf.update(0, 0, rng);
        std::vector<bool> seen(64, false);
        std::size_t distinct = 0;
        for (const auto& p : pf.particles()) {
          if (!seen[static_cast<std::size_t>(p.root)]) ++distinct;
          seen[static_cast<std::size_t>(p.root)] = true;
        }
        ASSERT_EQ(pf.distinct_lineages(), distinct) << "step " << t;
        ASSERT_LE(distinct, last);
        last = distinct;
      }
      EXPECT_LT(last, 64u);  // resampling 30 times lost some
      pf.reset_lineages();
      EXPECT_EQ(pf.distinct_lineages(), 64u);
    }
  }
}

TEST(ParticleFilter, BadFactorsAndArgumentsThrow) {
  auto negative = [](int& x, const int&, const int&, fbrl::bn::Rng&) {
    return x == 3 ? -1.0 : 1.0;
  };
  fi::ParticleFilter<int, decltype(negative)> pf(negative);
  pf.assign({0, 1, 2, 3});
  fbrl::bn::Rng rng(1);
  EXPECT_THROW(pf.update(0, 0, rng), fbrl::NumericalError);
  EXPECT_TRUE(pf.has_uniform_weights());  // left valid
  auto nan = [](int&, const int&, const int&, fbrl::bn::Rng&) { return std::nan(""); };
  fi::ParticleFilter<int, decltype(nan)> pf2(nan);
  pf2.assign({0});
  EXPECT_THROW(pf2.update(0, 0, rng), fbrl::NumericalError);
  EXPECT_THROW(pf.set_weights(std::vector<double>{1.0}), fbrl::InvalidArgument);
  EXPECT_THROW(pf.set_weights(std::vector<double>(4, 0.0)), fbrl::InvalidArgument);
  EXPECT_THROW(pf.set_weights(std::vector<double>{1.0, -1.0, 1.0, 1.0}), fbrl::InvalidArgument);
  fi::ParticleFilterOptions bad;
  bad.ess_threshold = 1.5;
  EXPECT_THROW(pf.set_options(bad), fbrl::InvalidArgument);
  fi::ParticleFilter<int, decltype(negative)> empty(negative);
  EXPECT_THROW(empty.update(0, 0, rng), fbrl::InvalidArgument);
  EXPECT_THROW((void)empty.sample_index(rng), fbrl::InvalidArgument);
}

// Parallel blocks: the result depends on the block size only, not on the number of threads.
TEST(ParticleFilter, ParallelBlocksAreDeterministic) {
  const TinyHmm m(3);
  const TinyEpisode ep = fixed_episode(m);
  fi::ParticleFilterOptions opt;
  opt.parallel_block = 64;
  auto run = [&](int threads) {
#if defined(FBRL_WITH_TBB)
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(threads));
#else
    (void)threads;
#endif
    fi::ParticleFilter<int, Bootstrap> pf(Bootstrap{&m}, opt);
    fbrl::bn::Rng rng(fbrl::testing::seed(27));
    pf.initialize(
        4000, [&](int& s, fbrl::bn::Rng& g) { s = draw_initial(ep, g); }, rng);
    std::vector<double> lls;
    for (std::size_t t = 0; t < ep.actions.size(); ++t) {
      lls.push_back(pf.update(ep.actions[t], ep.observations[t], rng).log_likelihood);
    }
    std::vector<int> xs(pf.particles().begin(), pf.particles().end());
    return std::make_pair(xs, lls);
  };
  const auto one = run(1);
  const auto two = run(2);
  EXPECT_EQ(one.first, two.first);
  EXPECT_EQ(one.second, two.second);
  // And the parallel filter is still a filter: log-likelihood close to the exact one.
  const BruteForce exact(m, ep);
  double ll = 0.0;
  for (double v : one.second) ll += v;
  // The standard deviation of log Z_hat on this episode is about 0.11 at 1000 particles
  // (measured over 200 filters), so about 0.055 at 4000: allow 6 of those.
  EXPECT_NEAR(ll, std::log(exact.likelihood), 0.33);
}
