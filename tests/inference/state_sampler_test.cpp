// The factored state samplers alone (graphs and CPTs fixed) against the exact posterior of an
// episode's sequence, enumerated over every joint sequence: the clock model, a 3-feature DBN whose
// observation has two parents, a deterministic link (x2 = x0 xor x1, as RockSample's distance is a
// function of the position) and rewards as evidence. Each test runs R independent chains from
// one fixed sequence for a number of sweeps and compares the distribution of their final states
// with the exact one, step by step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "exact_posterior.hpp"
#include "fbrl/inference/state_sampler.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

// A small DBN: start network, one network per action (inputs x_{t-1}, outputs x_t then the
// observations) and a one-episode history.
struct Dbn {
  std::vector<int> cards;
  bn::Network start;
  std::vector<bn::Network> nets;
  History history;
  TransitionEvidenceFn evidence;
};

int num_states(const Dbn& d) {
  int s = 1;
  for (int c : d.cards) s *= c;
  return s;
}

void decode(const Dbn& d, int s, int* out) {
  const int n = static_cast<int>(d.cards.size());
  for (int i = n - 1; i >= 0; --i) {
    out[i] = s % d.cards[i];
    s /= d.cards[i];
  }
}

int encode(const Dbn& d, const int* x) {
  int s = 0;
  for (std::size_t i = 0; i < d.cards.size(); ++i) s = s * d.cards[i] + x[i];
  return s;
}

// p(x, o [, evidence]) of a sequence of flat states, computed from the tables directly.
double joint_probability(const Dbn& d, int episode, const std::vector<int>& seq) {
  const int n = static_cast<int>(d.cards.size());
  const int m = d.history.num_observation_features();
  std::vector<int> node(static_cast<std::size_t>(2 * n + m));
  decode(d, seq[0], node.data());
  double p = 1.0;
  const auto& ss = d.start.structure();
  for (int j = 0; j < n; ++j) p *= d.start.table(j).expected(ss.parent_config(j, node), node[j]);
  const std::int64_t g0 = d.history.episode_begin(episode);
  for (std::size_t t = 1; t < seq.size() && p > 0.0; ++t) {
    const std::int64_t g = g0 + static_cast<std::int64_t>(t) - 1;
    const int a = d.history.action(g);
    decode(d, seq[t - 1], node.data());
    decode(d, seq[t], node.data() + n);
    const auto o = d.history.observation(g);
    std::copy(o.begin(), o.end(), node.begin() + 2 * n);
    const auto& st = d.nets[a].structure();
    for (int j = 0; j < n + m; ++j) {
      p *= d.nets[a].table(j).expected(st.parent_config(j, node), node[n + j]);
    }
    if (d.evidence) {
      p *= d.evidence(std::span<const int>(node.data(), n), a,
                      std::span<const int>(node.data() + n, n), d.history.reward(g),
                      d.history.terminal(g));
    }
  }
  return p;
}

// The exact marginals p(x_t = s | o) of every step, and the most probable sequence.
struct Exact {
  std::vector<std::vector<double>> marginals;  // [t][flat state]
  std::vector<int> mode;
  double z = 0.0;  // p(o [, evidence])
};

Exact enumerate(const Dbn& d, int episode) {
  const int S = num_states(d);
  const auto len = static_cast<std::size_t>(d.history.episode_length(episode) + 1);
  Exact out;
  out.marginals.assign(len, std::vector<double>(static_cast<std::size_t>(S), 0.0));
  std::vector<int> seq(len, 0);
  double z = 0.0, best = -1.0;
  while (true) {
    const double p = joint_probability(d, episode, seq);
    z += p;
    for (std::size_t t = 0; t < len; ++t) out.marginals[t][static_cast<std::size_t>(seq[t])] += p;
    if (p > best) {
      best = p;
      out.mode = seq;
    }
    std::size_t i = len;
    while (i > 0 && ++seq[i - 1] == S) seq[--i] = 0;
    if (i == 0) break;
  }
  for (auto& row : out.marginals) {
    for (double& x : row) x /= z;
  }
  out.z = z;
  return out;
}

// R independent chains of `sampler` from the flat sequence `from`, `sweeps` sweeps each: the
// frequencies of their final states, step by step.
template <class Sampler, class... Options>
std::vector<std::vector<double>> run_chains(const Dbn& d, Sampler& sampler, int episode,
                                            const std::vector<int>& from, int chains, int sweeps,
                                            std::uint64_t seed, Options... options) {
  const int n = static_cast<int>(d.cards.size());
  const int S = num_states(d);
  sampler.set_networks(d.nets);
  std::vector<std::vector<double>> freq(from.size(), std::vector<double>(S, 0.0));
  std::vector<int> values(from.size() * static_cast<std::size_t>(n));
  for (int c = 0; c < chains; ++c) {
    bn::Rng rng(bn::derive_seed(seed, static_cast<std::uint64_t>(c)));
    for (std::size_t t = 0; t < from.size(); ++t) decode(d, from[t], values.data() + t * n);
    for (int k = 0; k < sweeps; ++k) EXPECT_TRUE(sampler.sweep(episode, values, rng, options...));
    for (std::size_t t = 0; t < from.size(); ++t) {
      freq[t][static_cast<std::size_t>(encode(d, values.data() + t * n))] += 1.0 / chains;
    }
  }
  return freq;
}

std::vector<std::vector<double>> chain_marginals(const Dbn& d, int episode,
                                                 std::vector<std::vector<int>> blocks,
                                                 const std::vector<int>& from, int chains,
                                                 int sweeps, std::uint64_t seed,
                                                 bool random_order = false) {
  BlockedStateSampler sampler(d.cards, d.start, d.history, d.evidence, std::move(blocks));
  return run_chains(d, sampler, episode, from, chains, sweeps, seed, random_order);
}

std::vector<std::vector<double>> pgas_marginals(const Dbn& d, int particles,
                                                const std::vector<int>& from, int chains,
                                                int sweeps, std::uint64_t seed) {
  PgasStateSampler sampler(d.cards, d.start, d.history, d.evidence, particles);
  return run_chains(d, sampler, 0, from, chains, sweeps, seed);
}

// The largest total variation over the steps, and whether every step is within its 5-sigma
// bound for `chains` independent draws (variance_tv_bound of the multinomial).
struct Check {
  double worst_tv = 0.0;
  double worst_excess = -1.0;  // max over steps of tv - bound
};

Check check(const Exact& exact, const std::vector<std::vector<double>>& freq, int chains) {
  Check out;
  for (std::size_t t = 0; t < freq.size(); ++t) {
    const auto& p = exact.marginals[t];
    std::vector<double> var;
    for (double q : p) var.push_back(q * (1 - q) / chains);
    const double tv = fbrl::testing::total_variation(freq[t], p);
    out.worst_tv = std::max(out.worst_tv, tv);
    out.worst_excess = std::max(out.worst_excess, tv - fbrl::testing::variance_tv_bound(var));
  }
  return out;
}

bn::Network make_net(std::vector<int> in, std::vector<int> out) {
  return bn::Network(bn::TwoSliceStructure(std::move(in), std::move(out)));
}

void set_binary_rows(bn::CountTable& t, std::initializer_list<double> p_one) {
  int c = 0;
  for (double p : p_one) {
    t.set_row(c++, std::vector<double>{1.0 - p, p});
  }
}

History history_of(int m, const std::vector<std::vector<int>>& obs,
                   std::vector<double> rewards = {}) {
  History h(m);
  h.begin_episode();
  for (std::size_t t = 0; t < obs.size(); ++t) {
    h.add(0, Percept{obs[t], rewards.empty() ? 0.0 : rewards[t], false});
  }
  return h;
}

// Three binary features: x0' | x0 (sticky), x1' | x1, x0, x2' | x2, x1' (a parent in the same
// slice); o0 | x0', x1' (two parents), o1 | x2'. Start: x0 uniform, x1 | x0, x2 independent.
Dbn three_feature_dbn(bool evidence) {
  Dbn d;
  d.cards = {2, 2, 2};
  d.start = make_net({}, {2, 2, 2});
  d.start.set_parents(1, {0});
  set_binary_rows(d.start.table(0), {0.5});
  set_binary_rows(d.start.table(1), {0.3, 0.8});
  set_binary_rows(d.start.table(2), {0.6});
  bn::Network net = make_net({2, 2, 2}, {2, 2, 2, 2, 2});
  net.set_parents(0, {0});
  net.set_parents(1, {0, 1});
  net.set_parents(2, {2, 4});
  net.set_parents(3, {3, 4});
  net.set_parents(4, {5});
  set_binary_rows(net.table(0), {0.2, 0.85});
  set_binary_rows(net.table(1), {0.1, 0.7, 0.4, 0.9});
  set_binary_rows(net.table(2), {0.15, 0.5, 0.6, 0.9});
  set_binary_rows(net.table(3), {0.1, 0.7, 0.6, 0.95});
  set_binary_rows(net.table(4), {0.2, 0.8});
  d.nets.push_back(std::move(net));
  const std::vector<std::vector<int>> obs{{1, 0}, {0, 1}, {1, 1}};
  if (evidence) {
    // r = x0' + x1 (reads both slices), exactly observed.
    d.evidence = reward_terminal_evidence(
        [](std::span<const int> s, int, std::span<const int> s_next) {
          return static_cast<double>(s_next[0] + s[1]);
        },
        nullptr);
    d.history = history_of(2, obs, {1.0, 1.0, 2.0});
  } else {
    d.history = history_of(2, obs);
  }
  return d;
}

// The deterministic link: x0, x1 sticky binary, x2' = x0' xor x1' exactly (and so at the
// start); o0 | x2' (0.9 right), o1 | x0' (0.75 right).
Dbn xor_dbn() {
  Dbn d;
  d.cards = {2, 2, 2};
  d.start = make_net({}, {2, 2, 2});
  d.start.set_parents(2, {0, 1});
  set_binary_rows(d.start.table(0), {0.5});
  set_binary_rows(d.start.table(1), {0.4});
  set_binary_rows(d.start.table(2), {0.0, 1.0, 1.0, 0.0});
  bn::Network net = make_net({2, 2, 2}, {2, 2, 2, 2, 2});
  net.set_parents(0, {0});
  net.set_parents(1, {1});
  net.set_parents(2, {3, 4});
  net.set_parents(3, {5});
  net.set_parents(4, {3});
  set_binary_rows(net.table(0), {0.15, 0.85});
  set_binary_rows(net.table(1), {0.2, 0.8});
  set_binary_rows(net.table(2), {0.0, 1.0, 1.0, 0.0});
  set_binary_rows(net.table(3), {0.1, 0.9});
  set_binary_rows(net.table(4), {0.25, 0.75});
  d.nets.push_back(std::move(net));
  d.history = history_of(2, {{1, 0}, {0, 1}, {1, 1}});
  return d;
}

// The clock: c' = min(c + 1, 2) exactly (c starts at 0), f' | f, c (learned in the chain's
// model; fixed here), o | f'; two actions.
Dbn clock_dbn() {
  Dbn d;
  d.cards = {3, 2};
  d.start = make_net({}, {3, 2});
  d.start.table(0).set_row(0, std::vector<double>{1.0, 0.0, 0.0});
  set_binary_rows(d.start.table(1), {0.5});
  for (int a = 0; a < 2; ++a) {
    bn::Network net = make_net({3, 2}, {3, 2, 2});
    net.set_parents(0, {0});
    net.set_parents(1, {0, 1});
    net.set_parents(2, {3});
    for (int c = 0; c < 3; ++c) {
      std::vector<double> row(3, 0.0);
      row[static_cast<std::size_t>(std::min(c + 1, 2))] = 1.0;
      net.table(0).set_row(c, row);
    }
    if (a == 0) {
      set_binary_rows(net.table(1), {0.3, 0.8, 0.5, 0.9, 0.2, 0.6});
    } else {
      set_binary_rows(net.table(1), {0.6, 0.3, 0.7, 0.1, 0.4, 0.5});
    }
    set_binary_rows(net.table(2), {0.25, 0.8});
    d.nets.push_back(std::move(net));
  }
  History h(1);
  h.begin_episode();
  const int steps[4][2] = {{0, 0}, {1, 1}, {0, 1}, {1, 0}};
  for (const auto& st : steps) h.add(st[0], Percept{std::span<const int>(&st[1], 1), 0.0, false});
  d.history = std::move(h);
  return d;
}

std::vector<const bn::Network*> pointers(const Dbn& d) {
  std::vector<const bn::Network*> out;
  for (const auto& net : d.nets) out.push_back(&net);
  return out;
}

constexpr int kChains = 4000;
constexpr int kSweeps = 30;

TEST(BlockedStateSampler, ClockModelMatchesTheExactPosterior) {
  const Dbn d = clock_dbn();
  const auto blocks = derive_state_blocks(2, d.start, pointers(d));
  // c's rows are deterministic but read only c: two blocks of one feature.
  ASSERT_EQ(blocks, (std::vector<std::vector<int>>{{0}, {1}}));
  const Exact exact = enumerate(d, 0);
  const auto freq =
      chain_marginals(d, 0, blocks, exact.mode, kChains, kSweeps, fbrl::testing::seed(1));
  const Check c = check(exact, freq, kChains);
  EXPECT_LT(c.worst_excess, 0.0) << "worst tv " << c.worst_tv;
}

TEST(BlockedStateSampler, ObservationWithTwoParentsMatchesTheExactPosterior) {
  const Dbn d = three_feature_dbn(false);
  const auto blocks = derive_state_blocks(3, d.start, pointers(d));
  ASSERT_EQ(blocks.size(), 3u);  // nothing deterministic
  const Exact exact = enumerate(d, 0);
  for (const bool random_order : {false, true}) {
    const auto freq = chain_marginals(d, 0, blocks, exact.mode, kChains, kSweeps,
                                      fbrl::testing::seed(2), random_order);
    const Check c = check(exact, freq, kChains);
    EXPECT_LT(c.worst_excess, 0.0) << "worst tv " << c.worst_tv << " random " << random_order;
  }
  // A block of two features (K = 4) is exact too.
  const auto freq =
      chain_marginals(d, 0, {{0, 2}, {1}}, exact.mode, kChains, kSweeps, fbrl::testing::seed(3));
  EXPECT_LT(check(exact, freq, kChains).worst_excess, 0.0);
}

// r = x0' + x1 observed exactly ties x0 at t to x1 at t - 1: the features the reward reads
// form one block (derive_state_blocks' `linked`), which matches the exact posterior; one-feature
// blocks cannot move x0 or x1 alone and do not.
TEST(BlockedStateSampler, RewardsAsEvidenceMatchTheExactPosterior) {
  const Dbn d = three_feature_dbn(true);
  const Exact exact = enumerate(d, 0);
  const std::vector<int> reads{0, 1};
  const auto blocks = derive_state_blocks(3, d.start, pointers(d), reads);
  ASSERT_EQ(blocks, (std::vector<std::vector<int>>{{0, 1}, {2}}));
  const auto freq =
      chain_marginals(d, 0, blocks, exact.mode, kChains, kSweeps, fbrl::testing::seed(4));
  const Check c = check(exact, freq, kChains);
  EXPECT_LT(c.worst_excess, 0.0) << "worst tv " << c.worst_tv;
  // The evidence matters: the plain model's posterior is far from it.
  const Exact plain = enumerate(three_feature_dbn(false), 0);
  EXPECT_GT(check(plain, freq, kChains).worst_excess, 0.05);
  const auto single =
      chain_marginals(d, 0, {{0}, {1}, {2}}, exact.mode, kChains, kSweeps, fbrl::testing::seed(4));
  EXPECT_GT(check(exact, single, kChains).worst_excess, 0.05);
}

// x2 = x0 xor x1 at every step: a block of one feature is pinned by the two others, so
// one-feature Gibbs never moves from its start and fails the check; the derived block {x0, x1,
// x2} mixes and passes it.
TEST(BlockedStateSampler, DeterministicLinkNeedsTheDerivedBlock) {
  const Dbn d = xor_dbn();
  const Exact exact = enumerate(d, 0);
  const auto blocks = derive_state_blocks(3, d.start, pointers(d));
  ASSERT_EQ(blocks, (std::vector<std::vector<int>>{{0, 1, 2}}));
  const auto good =
      chain_marginals(d, 0, blocks, exact.mode, kChains, kSweeps, fbrl::testing::seed(5));
  const Check ok = check(exact, good, kChains);
  EXPECT_LT(ok.worst_excess, 0.0) << "worst tv " << ok.worst_tv;
  const auto stuck =
      chain_marginals(d, 0, {{0}, {1}, {2}}, exact.mode, kChains, kSweeps, fbrl::testing::seed(5));
  const Check bad = check(exact, stuck, kChains);
  EXPECT_GT(bad.worst_excess, 0.1) << "worst tv " << bad.worst_tv;
  // Every chain stayed where it started.
  for (std::size_t t = 0; t < stuck.size(); ++t) {
    EXPECT_NEAR(stuck[t][static_cast<std::size_t>(exact.mode[t])], 1.0, 1e-9) << "step " << t;
  }
}

TEST(BlockedStateSampler, RefusesABlockAboveTheBoundAndBadPartitions) {
  const Dbn d = xor_dbn();
  EXPECT_THROW(BlockedStateSampler(d.cards, d.start, d.history, {}, {{0, 1, 2}}, 4),
               InvalidArgument);
  try {
    BlockedStateSampler s(d.cards, d.start, d.history, {}, {{0, 1, 2}}, 4);
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("--mcmc-state-sampler"), std::string::npos) << what;
    EXPECT_NE(what.find("8 joint values"), std::string::npos) << what;
  }
  EXPECT_THROW(BlockedStateSampler(d.cards, d.start, d.history, {}, {{0, 1}}), InvalidArgument);
  EXPECT_THROW(BlockedStateSampler(d.cards, d.start, d.history, {}, {{0, 1}, {1, 2}}),
               InvalidArgument);
  EXPECT_THROW((void)parse_state_sampler("fast"), InvalidArgument);
  EXPECT_EQ(parse_state_sampler("auto"), StateSamplerKind::automatic);
}

TEST(BlockedStateSampler, LogJointIsTheEnumeratedProbability) {
  const Dbn d = three_feature_dbn(true);
  BlockedStateSampler sampler(d.cards, d.start, d.history, d.evidence, {{0}, {1}, {2}});
  sampler.set_networks(d.nets);
  const std::vector<int> seq{1, 6, 3, 7};
  std::vector<int> values(12);
  for (std::size_t t = 0; t < seq.size(); ++t) decode(d, seq[t], values.data() + 3 * t);
  const double p = joint_probability(d, 0, seq);
  ASSERT_GT(p, 0.0);
  EXPECT_NEAR(sampler.log_joint(0, values), std::log(p), 1e-12);
}

// PGAS with N = 2 (the smallest exact one) and N = 8 on the four models, from the most probable
// sequence: exact for any N >= 2, including the deterministic link (the prior proposal keeps
// x2 = x0 xor x1) and the reward evidence, which blocks of one feature cannot serve.
TEST(PgasStateSampler, MatchesTheExactPosteriorOnEveryModel) {
  const Dbn models[] = {clock_dbn(), three_feature_dbn(false), three_feature_dbn(true), xor_dbn()};
  const char* names[] = {"clock", "two parents", "evidence", "xor"};
  for (std::size_t k = 0; k < 4; ++k) {
    const Exact exact = enumerate(models[k], 0);
    for (const int particles : {2, 8}) {
      // Two particles mix slowly where the evidence is sharp (a free particle rarely matches the
      // observed reward): 2000 chains of 300 sweeps. Eight: 4000 of 30.
      const int chains = particles == 2 ? kChains / 2 : kChains;
      const auto freq =
          pgas_marginals(models[k], particles, exact.mode, chains,
                         particles == 2 ? 10 * kSweeps : kSweeps, fbrl::testing::seed(20 + k));
      const Check c = check(exact, freq, chains);
      EXPECT_LT(c.worst_excess, 0.0)
          << names[k] << " N = " << particles << " worst tv " << c.worst_tv;
    }
  }
}

// The unconditional pass (extend from step 0 and from step 1 given x_1): its estimate Z-hat is
// unbiased for p(o) (its mean over M runs within 5 standard errors, estimated from the runs) and
// its draws weighted by Z-hat follow the exact posterior (the 5-sigma bound with the variance of
// a self-normalised estimate, sum_i w_i^2 (1[x_i = s] - p_s)^2 / (sum w)^2 per cell).
TEST(PgasStateSampler, ExtendIsProperlyWeighted) {
  const Dbn d = three_feature_dbn(true);
  const Exact exact = enumerate(d, 0);
  PgasStateSampler sampler(d.cards, d.start, d.history, d.evidence, 4);
  sampler.set_networks(d.nets);
  const int runs = 20000;
  const int S = num_states(d);
  bn::Rng rng(fbrl::testing::seed(30));
  std::vector<int> values(12, 0);
  double sum = 0.0, sum2 = 0.0;
  std::vector<double> w(runs);
  std::vector<std::vector<int>> last(runs);
  for (int r = 0; r < runs; ++r) {
    // Every particle may die (the reward evidence is sharp): Z-hat = 0 then, still unbiased.
    const double lz = sampler.extend(0, 0, values, rng);
    w[r] = std::exp(lz);
    sum += w[r];
    sum2 += w[r] * w[r];
    last[r] = {encode(d, values.data()), encode(d, values.data() + 9)};
    if (w[r] == 0.0) last[r] = {0, 0};  // unspecified values, weight 0
  }
  const double mean = sum / runs;
  const double se = std::sqrt((sum2 / runs - mean * mean) / runs);
  EXPECT_LT(std::abs(mean - exact.z), 5.0 * se) << "mean " << mean << " exact " << exact.z;
  for (const std::size_t t : {std::size_t{0}, std::size_t{3}}) {
    std::vector<double> freq(S, 0.0), var(S, 0.0);
    for (int r = 0; r < runs; ++r) freq[last[r][t == 0 ? 0 : 1]] += w[r] / sum;
    for (int r = 0; r < runs; ++r) {
      for (int s = 0; s < S; ++s) {
        const double dev = (last[r][t == 0 ? 0 : 1] == s ? 1.0 : 0.0) - exact.marginals[t][s];
        var[s] += w[r] * w[r] * dev * dev / (sum * sum);
      }
    }
    EXPECT_LT(fbrl::testing::total_variation(freq, exact.marginals[t]),
              fbrl::testing::variance_tv_bound(var))
        << "step " << t;
  }
}

// N < 2 is refused with the option's name.
TEST(PgasStateSampler, RefusesFewerThanTwoParticles) {
  const Dbn d = xor_dbn();
  try {
    PgasStateSampler s(d.cards, d.start, d.history, {}, 1);
    ADD_FAILURE() << "accepted one particle";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("--mcmc-pgas-particles"), std::string::npos);
  }
}

TEST(FlatKernelNonzeros, CountsTheProductOfTheSupports) {
  const Dbn d = clock_dbn();
  // 6 states; per action each row of c' allows one value and of f' two: 12 per action.
  EXPECT_EQ(flat_kernel_nonzeros(d.cards, pointers(d)), 24.0);
}

}  // namespace
}  // namespace fbrl::inference
