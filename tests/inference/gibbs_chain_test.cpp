// Tests of the chain's scaling machinery against exact answers: a DbnHmm synced with a grown
// history, random-scan blocks of episodes, chains extended with new steps and episodes, the
// incrementally kept counts, and the Reinvigorator's kept chains.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "exact_posterior.hpp"
#include "fbrl/inference/reinvigoration.hpp"
#include "fbrl_test.hpp"

namespace fbrl::inference {
namespace {

using fbrl::testing::ExactPosterior;
using fbrl::testing::graph_set_index;
using fbrl::testing::make_history;
using fbrl::testing::TinyStep;

std::shared_ptr<const BayesAdaptiveModel> tiny_model(const fbrl::testing::TinyOptions& o = {}) {
  return std::make_shared<const BayesAdaptiveModel>(fbrl::testing::tiny_spec(o));
}

std::vector<bn::TwoSliceStructure> required_graphs(const BayesAdaptiveModel& model) {
  return {model.required_structure(0), model.required_structure(1)};
}

// The episodes of the tests below: four, ten hidden states in all (4^10 sequences enumerated).
const std::vector<std::vector<TinyStep>> kEpisodes = {
    {{0, 1, 0.0}, {1, 0}}, {{0, 0, 1.0}}, {{0, 0, 0.0}, {0, 1, 1.0}}, {{0, 1, 1.0}}};

const ExactPosterior& four_episode_posterior(const BayesAdaptiveModel& model) {
  return fbrl::testing::cached_exact_posterior("tiny/four-episodes", model,
                                               make_history(kEpisodes));
}

// Steps [from, to) of kEpisodes, numbered in order (0-1 episode 0, 2 episode 1, 3-4 episode 2,
// 5 episode 3), appended to h; a step of a later episode opens it.
constexpr std::size_t kSteps = 6;
void add_steps(History& h, std::size_t from, std::size_t to) {
  std::size_t k = 0;
  for (std::size_t e = 0; e < kEpisodes.size(); ++e) {
    for (const auto& st : kEpisodes[e]) {
      if (k >= from && k < to) {
        while (h.num_episodes() <= static_cast<int>(e)) h.begin_episode();
        const int o = st.observation;
        h.add(st.action, Percept{std::span<const int>(&o, 1), st.reward, st.action == 1});
      }
      ++k;
    }
  }
}

// The pooled histogram over (graph set, current state) of `chains` chains (each made by
// `make`), `samples` recorded iterations each, and its total-variation bound from the spread
// between chains: the between-chain variance of each cell estimates the pooled estimate's
// variance including autocorrelation (9 degrees of freedom: the bound uses twice it).
struct Pooled {
  double tv = 0.0;
  double bound = 0.0;
  double design = 0.0;  // mean variance over that of independent draws
};

template <class Make>
Pooled pooled_against(const ExactPosterior& exact, const BayesAdaptiveModel& model, int chains,
                      int samples, std::uint64_t seed, Make&& make) {
  const std::size_t cells = exact.joint.size();
  std::vector<std::vector<double>> per_chain(static_cast<std::size_t>(chains),
                                             std::vector<double>(cells, 0.0));
  for (int c = 0; c < chains; ++c) {
    bn::Rng rng(bn::derive_seed(seed, static_cast<std::uint64_t>(c)));
    make(rng, [&](BayesAdaptiveGibbs& chain) {
      const int g = graph_set_index(exact.graph_sets, chain.graphs());
      EXPECT_GE(g, 0);
      std::int32_t s = chain.current_state();
      EXPECT_GE(s, 0);
      per_chain[c][static_cast<std::size_t>(g) * exact.num_states + s] += 1.0 / samples;
      (void)model;
    });
  }
  std::vector<double> mean(cells, 0.0), variance(cells, 0.0);
  for (std::size_t k = 0; k < cells; ++k) {
    for (int c = 0; c < chains; ++c) mean[k] += per_chain[c][k] / chains;
    for (int c = 0; c < chains; ++c) {
      variance[k] += (per_chain[c][k] - mean[k]) * (per_chain[c][k] - mean[k]);
    }
    variance[k] /= double(chains - 1) * chains;
  }
  Pooled out;
  out.tv = fbrl::testing::total_variation(mean, exact.joint);
  double var_sum = 0.0, iid_sum = 0.0;
  for (std::size_t k = 0; k < cells; ++k) {
    var_sum += variance[k];
    iid_sum += exact.joint[k] * (1 - exact.joint[k]) / (double(chains) * samples);
  }
  out.design = var_sum / iid_sum;
  // Twice the estimated design effect (never below 1) in the 5-sigma bound of exact_posterior.
  out.bound = fbrl::testing::design_effect_tv_bound(exact.joint, double(chains) * samples,
                                                    2.0 * std::max(out.design, 1.0));
  return out;
}

// ---- DbnHmm::sync_history ---------------------------------------------------------------

TEST(DbnHmmSync, AGrownHistoryGivesWhatAFreshHmmGives) {
  for (const bool evidence : {false, true}) {
    const auto model = tiny_model({.evidence = evidence});
    bn::Rng rng(fbrl::testing::seed(60));
    std::vector<bn::Network> nets;
    for (int a = 0; a < 2; ++a) {
      auto g = model->required_structure(a);
      if (a == 0) g.set_parents(2, {2});
      const bn::Network counts = model->prior_network(a, g);
      bn::Network theta = counts;
      for (int j = 0; j < model->num_outputs(); ++j) {
        sample_dirichlet_rows(counts.table(j), rng, theta.table(j));
      }
      nets.push_back(std::move(theta));
    }
    History grown(1);
    add_steps(grown, 0, kSteps);
    History h(1);
    add_steps(h, 0, 1);
    DbnHmm hmm(model->state_cardinalities(), model->observation_cardinalities(), 2,
               model->spec().start, h, model->spec().evidence);
    hmm.set_action_model(0, nets[0]);
    ASSERT_TRUE(hmm.log_likelihood(0).ok());
    add_steps(h, 1, kSteps);  // the rest of episode 0, then episodes 1-3
    hmm.sync_history();
    EXPECT_FALSE(hmm.has_model(1));  // action 1 appears for the first time
    for (int a = 0; a < 2; ++a) {
      if (!hmm.has_model(a)) hmm.set_action_model(a, nets[a]);
    }
    DbnHmm fresh(model->state_cardinalities(), model->observation_cardinalities(), 2,
                 model->spec().start, grown, model->spec().evidence);
    for (int a = 0; a < 2; ++a) fresh.set_action_model(a, nets[a]);
    for (int e = 0; e < h.num_episodes(); ++e) {
      EXPECT_DOUBLE_EQ(hmm.log_likelihood(e).log_likelihood, fresh.log_likelihood(e).log_likelihood)
          << "episode " << e << " evidence " << evidence;
    }
  }
  // A cleared history cannot be synced.
  const auto model = tiny_model();
  History h = make_history(kEpisodes);
  DbnHmm hmm(model->state_cardinalities(), model->observation_cardinalities(), 2,
             model->spec().start, h);
  h.clear();
  EXPECT_THROW(hmm.sync_history(), InvalidArgument);
}

// add_emissions fills the rows of the (action, observation) pairs a sync added and keeps the
// rows set before: with a second network, the old step keeps the first network's row and the
// new step gets the second's, each equal to what a fresh HMM of that network gives.
TEST(DbnHmmSync, AddEmissionsFillsOnlyTheRowsOfNewObservations) {
  const auto model = tiny_model();
  bn::Rng rng(fbrl::testing::seed(61));
  const auto draw = [&](int a) {
    const bn::Network counts = model->prior_network(a, model->required_structure(a));
    bn::Network theta = counts;
    for (int j = 0; j < model->num_outputs(); ++j) {
      sample_dirichlet_rows(counts.table(j), rng, theta.table(j));
    }
    return theta;
  };
  const bn::Network first = draw(0);
  const bn::Network second = draw(0);
  const bn::Network other = draw(1);
  History h(1);
  add_steps(h, 0, 1);  // action 0, observation 1
  DbnHmm hmm(model->state_cardinalities(), model->observation_cardinalities(), 2,
             model->spec().start, h);
  hmm.set_action_model(0, first);
  add_steps(h, 1, 3);  // action 1, observation 0; then action 0, observation 0 (a new pair)
  hmm.sync_history();
  EXPECT_TRUE(hmm.has_transitions(0));
  EXPECT_FALSE(hmm.has_model(0));
  hmm.add_emissions(0, second);
  hmm.set_action_model(1, other);
  EXPECT_TRUE(hmm.has_model(0));
  const auto row = [&](const bn::Network& net, std::int64_t step) {
    DbnHmm fresh(model->state_cardinalities(), model->observation_cardinalities(), 2,
                 model->spec().start, h);
    fresh.set_action_model(0, net);
    const auto e = fresh.step_emission(step);
    return std::vector<double>(e.begin(), e.end());
  };
  const auto old_row = hmm.step_emission(0);
  const auto new_row = hmm.step_emission(2);
  EXPECT_EQ(std::vector<double>(old_row.begin(), old_row.end()), row(first, 0));
  EXPECT_EQ(std::vector<double>(new_row.begin(), new_row.end()), row(second, 2));
  EXPECT_NE(row(first, 2), row(second, 2));  // the two networks do differ there
  EXPECT_THROW(hmm.add_emissions(2, second), InvalidArgument);
}

// ---- Random scan and kept counts --------------------------------------------------------

// The data counts N kept incrementally equal a count from scratch of the chain's sequences
// after every iteration (exactly: integer counts in doubles), over many random-scan
// iterations with graph moves, through extensions of the history.
// With each state sampler.
class IncrementalCounts : public ::testing::TestWithParam<StateSamplerKind> {};

TEST_P(IncrementalCounts, EqualARecountAfterEveryIteration) {
  const auto model = tiny_model();
  History h(1);
  add_steps(h, 0, 1);
  BayesAdaptiveGibbs chain(
      *model, h,
      {.graph_moves_per_iteration = 2, .episodes_per_iteration = 2, .state_sampler = GetParam()});
  ASSERT_EQ(chain.state_sampler(), GetParam());
  bn::Rng rng(fbrl::testing::seed(61));
  ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
  bn::Rng spare(fbrl::testing::seed(62));
  const auto check = [&] {
    // A particle's blocks are built from the graphs' prior blocks and the data counts, not
    // from the counts networks: they must be the same bits.
    const auto particle = chain.make_particle(spare);
    for (int a = 0; a < 2; ++a) {
      const auto& g = chain.graphs()[a];
      ASSERT_EQ(particle.graph(a), g);
      for (int j : model->learned_outputs(a)) {
        bn::CountTable expected;
        model->prior_counts(a, j, g.parents(j), expected);
        std::vector<double> data(expected.data().size(), 0.0);
        std::vector<int> node(5);
        for (int e = 0; e < h.num_episodes(); ++e) {
          const auto seq = chain.states(e);
          ASSERT_EQ(seq.size(), static_cast<std::size_t>(h.episode_length(e) + 1));
          for (std::int64_t t = h.episode_begin(e); t < h.episode_end(e); ++t) {
            if (h.action(t) != a) continue;
            const auto i = static_cast<std::size_t>(t - h.episode_begin(e));
            node = {seq[i] >> 1, seq[i] & 1, seq[i + 1] >> 1, seq[i + 1] & 1, h.observation(t)[0]};
            data[static_cast<std::size_t>(g.parent_config(j, node)) * 2 + node[2 + j]] += 1.0;
          }
        }
        const auto& actual = chain.counts(a).table(j);
        const auto& layout = particle.action_graph(a);
        const auto& l = layout.learned()[static_cast<std::size_t>(layout.learned_index(j))];
        const auto block = particle.counts(a);
        for (int c = 0; c < expected.num_configs(); ++c) {
          ASSERT_EQ(block[static_cast<std::size_t>(l.totals + c)], actual.total(c));
          for (int v = 0; v < 2; ++v) {
            ASSERT_EQ(block[static_cast<std::size_t>(l.counts + c * 2 + v)], actual.count(c, v));
          }
          for (int v = 0; v < 2; ++v) {
            ASSERT_EQ(actual.count(c, v), expected.count(c, v) + data[std::size_t(c) * 2 + v])
                << "action " << a << " output " << j << " config " << c;
          }
        }
      }
    }
  };
  // Grown in stages: step 0, then 1-2 (episode 0 ends, episode 1 opens), 3-4, 5.
  const std::size_t stages[] = {1, 3, 5, kSteps};
  for (std::size_t k = 0; k < 4; ++k) {
    if (k > 0) {
      add_steps(h, stages[k - 1], stages[k]);
      ASSERT_TRUE(chain.behind_history());
      ASSERT_TRUE(chain.extend(rng));
      check();
    }
    for (int i = 0; i < 150; ++i) {
      chain.iterate(rng);
      check();
    }
  }
  EXPECT_GT(chain.graph_statistics().accepted, 0u);
}

INSTANTIATE_TEST_SUITE_P(Samplers, IncrementalCounts,
                         ::testing::Values(StateSamplerKind::flat, StateSamplerKind::blocked,
                                           StateSamplerKind::pgas));

// Random-scan blocks of 2 and 3 episodes (the last one and 1 or 2 others) against the exact
// posterior over (graphs, current state); 10 chains x 1500 recorded iterations after 50 of burn-in.
class RandomScan : public ::testing::TestWithParam<int> {};

TEST_P(RandomScan, MatchesTheExactPosterior) {
  const auto model = tiny_model();
  const History h = make_history(kEpisodes);
  const auto& exact = four_episode_posterior(*model);
  const int samples = 1500;
  const auto pooled = pooled_against(
      exact, *model, 10, samples, fbrl::testing::seed(62), [&](bn::Rng& rng, auto&& record) {
        BayesAdaptiveGibbs chain(*model, h, {.episodes_per_iteration = GetParam()});
        ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
        for (int i = 0; i < 50; ++i) chain.iterate(rng);
        for (int i = 0; i < samples; ++i) {
          chain.iterate(rng);
          record(chain);
        }
        // Each iteration draws the block (the last episode and GetParam() - 1 others).
        EXPECT_EQ(chain.episodes_drawn(), 4 + (50 + samples) * GetParam());
      });
  EXPECT_LT(pooled.tv, pooled.bound) << "design " << pooled.design;
  RecordProperty("design", std::to_string(pooled.design));
}

INSTANTIATE_TEST_SUITE_P(Blocks, RandomScan, ::testing::Values(2, 3));

TEST(RandomScan, RefusesABlockOfTheLastEpisodeAlone) {
  const auto model = tiny_model();
  const History h = make_history(kEpisodes);
  EXPECT_THROW(BayesAdaptiveGibbs(*model, h, {.episodes_per_iteration = 1}), InvalidArgument);
  EXPECT_THROW(BayesAdaptiveGibbs(*model, h, {.episodes_per_iteration = -1}), InvalidArgument);
}

// A chain started on the first step only, extended three times as steps and episodes arrive,
// with iterations between: after the last extension its states follow the exact posterior of
// the whole history (the warm start only moves where the chain starts).
TEST(PersistentChain, ExtendedByStepsAndEpisodesMatchesTheExactPosterior) {
  const auto model = tiny_model();
  const auto& exact = four_episode_posterior(*model);
  const int samples = 1500;
  std::vector<std::unique_ptr<History>> histories;
  const auto pooled = pooled_against(
      exact, *model, 10, samples, fbrl::testing::seed(63), [&](bn::Rng& rng, auto&& record) {
        histories.push_back(std::make_unique<History>(1));
        History& h = *histories.back();
        add_steps(h, 0, 1);
        BayesAdaptiveGibbs chain(*model, h, {.episodes_per_iteration = 2});
        ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
        for (std::size_t k : {3u, 5u, 6u}) {
          for (int i = 0; i < 10; ++i) chain.iterate(rng);
          add_steps(h, k == 3 ? 1 : (k == 5 ? 3 : 5), k);
          ASSERT_TRUE(chain.extend(rng));
        }
        for (int i = 0; i < samples; ++i) {
          chain.iterate(rng);
          record(chain);
        }
      });
  EXPECT_LT(pooled.tv, pooled.bound) << "design " << pooled.design;
  RecordProperty("design", std::to_string(pooled.design));
}

// ---- Iterations that draw only the rows their block can read -----------------------------
//
// A clock model: features c in {0, 1, 2} (known, c' = min(c + 1, 2)) and binary f; a binary
// observation o. Node ids: 0 c, 1 f, 2 c', 3 f', 4 o. Under both actions f' | f is required and
// learned, c -> f' is a candidate (p 1/2; prior rows keyed by f, replicated over c), and o | f'
// is learned. Every episode starts at c = 0. In the history below action 0 is taken only at
// c = 0 and action 1 only at c = 1, so a block can be in just 2 of the 6 states before a step of
// either action: the support pass keeps each kernel to 2 rows and draws 2 rows of each f' table
// (of 2 without the c edge, of 6 with it). With `evidence` the reward of action 0 is f' (the
// kernels are then folded with the evidence per (action, reward)).
BayesAdaptiveSpec clock_spec(bool evidence = false) {
  BayesAdaptiveSpec spec;
  const std::vector<int> cards{3, 2};
  spec.state_space = bn::FactoredSpace::from_cardinalities(cards, "x");
  spec.observation_space = bn::FactoredSpace::from_cardinalities(std::vector<int>{2}, "o");
  spec.num_actions = 2;
  spec.start = bn::Network(bn::TwoSliceStructure({}, cards));
  spec.start.table(0).set_row(0, std::vector<double>{1.0, 0.0, 0.0});
  spec.start.table(1).set_row(0, std::vector<double>{1.0, 1.0});
  bn::StructurePrior prior(2, 3, 0.0, false);
  prior.require_edge(0, 0);
  prior.require_edge(1, 1);
  prior.set_edge_probability(0, 1, 0.5);
  prior.require_edge(3, 2);
  spec.structure_prior = {prior, prior};
  spec.learned = {{false, true, true}, {false, true, true}};
  spec.prior_counts = [](int a, int j, std::span<const int> parents, bn::CountTable& out) {
    for (int c = 0; c < out.num_configs(); ++c) {
      if (j == 0) {  // c' = min(c + 1, 2): parents {c}
        for (int v = 0; v < 3; ++v) out.set(c, v, v == std::min(c + 1, 2) ? 1.0 : 0.0);
        continue;
      }
      // The value of the last parent (f for f', f' for o; both binary and listed last).
      const int last = c % 2;
      double r0 = last == 0 ? 3.0 : 1.0;
      double total = 4.0;
      if (j == 1) {  // weak: the data moves f'
        r0 = a == 0 ? (last == 0 ? 0.6 : 0.2) : (last == 0 ? 0.2 : 0.4);
        total = 0.8;
      }
      out.set(c, 0, r0);
      out.set(c, 1, total - r0);
      (void)parents;
    }
  };
  if (evidence) {
    spec.evidence = reward_terminal_evidence(
        [](std::span<const int>, int a, std::span<const int> s_next) {
          return a == 0 ? static_cast<double>(s_next[1]) : 0.0;
        },
        nullptr);
  }
  return spec;
}

// Episodes: action 0 at c = 0, then action 1 at c = 1 (9 hidden states: 6^9 sequences). The
// rewards matter only with evidence; the last step is action 1, whose reward says nothing, so
// the current state stays uncertain with evidence too.
const std::vector<std::vector<TinyStep>> kClockEpisodes = {
    {{0, 0, 1.0}, {1, 1}}, {{0, 1, 0.0}, {1, 1}}, {{0, 0, 0.0}, {1, 0}}};

void add_clock_step(History& h, const TinyStep& st) {
  const int o = st.observation;
  h.add(st.action, Percept{std::span<const int>(&o, 1), st.reward});
}

void add_clock_episode(History& h, std::size_t e) {
  h.begin_episode();
  for (const auto& st : kClockEpisodes[e]) add_clock_step(h, st);
}

History clock_history(std::size_t episodes) {
  History h(1);
  for (std::size_t e = 0; e < episodes; ++e) add_clock_episode(h, e);
  return h;
}

// DbnHmm with rows restricted to the states the episodes can occupy gives the same bits as with
// full kernels (the skipped terms are exact zeros); without a state they need, it does not.
TEST(RestrictedKernels, GiveTheFullKernelsBitsOnTheStatesTheEpisodesReach) {
  const BayesAdaptiveModel model(clock_spec());
  const History h = clock_history(3);
  const auto make = [&](std::span<const char> rows0, std::span<const char> rows1) {
    DbnHmm hmm(model.state_cardinalities(), model.observation_cardinalities(), 2,
               model.spec().start, h);
    hmm.set_action_model(0, model.prior_network(0, model.required_structure(0)), true, true, rows0);
    hmm.set_action_model(1, model.prior_network(1, model.required_structure(1)), true, true, rows1);
    return hmm;
  };
  // Flat state = 2 c + f.
  const std::vector<char> at0{1, 1, 0, 0, 0, 0};
  const std::vector<char> at1{0, 0, 1, 1, 0, 0};
  const std::vector<char> half{1, 0, 0, 0, 0, 0};
  DbnHmm full = make({}, {});
  DbnHmm restricted = make(at0, at1);
  DbnHmm missing = make(half, at1);
  // The same restricted kernels from successor lists the caller enumerated
  // (set_transition_rows, as the chain's support pass does).
  DbnHmm listed(model.state_cardinalities(), model.observation_cardinalities(), 2,
                model.spec().start, h);
  NetworkHmmBuilder builder(model.state_cardinalities());
  for (int a = 0; a < 2; ++a) {
    const bn::Network net = model.prior_network(a, model.required_structure(a));
    listed.set_action_model(a, net, false, true);
    listed.set_transition_rows(a, a == 0 ? at0 : at1, [&](int s, auto&& emit) {
      builder.enumerate_successors(
          net.structure(), listed.decode(s),
          [&](int output, int) -> const bn::CountTable& { return net.table(output); }, emit);
    });
  }
  for (int e = 0; e < h.num_episodes(); ++e) {
    const HmmResult a = full.log_likelihood(e);
    ASSERT_TRUE(a.ok());
    EXPECT_EQ(restricted.log_likelihood(e).log_likelihood, a.log_likelihood) << "episode " << e;
    EXPECT_EQ(listed.log_likelihood(e).log_likelihood, a.log_likelihood) << "episode " << e;
    EXPECT_LT(missing.log_likelihood(e).log_likelihood, a.log_likelihood) << "episode " << e;
    for (std::uint64_t k = 0; k < 20; ++k) {
      std::vector<int> x(static_cast<std::size_t>(h.episode_length(e) + 1));
      std::vector<int> y(x.size());
      std::vector<int> z(x.size());
      bn::Rng r1(fbrl::testing::seed(70 + k));
      bn::Rng r2(fbrl::testing::seed(70 + k));
      bn::Rng r3(fbrl::testing::seed(70 + k));
      ASSERT_TRUE(full.sample(e, r1, x).ok());
      ASSERT_TRUE(restricted.sample(e, r2, y).ok());
      ASSERT_TRUE(listed.sample(e, r3, z).ok());
      EXPECT_EQ(x, y);
      EXPECT_EQ(x, z);
    }
  }
  EXPECT_EQ(listed.num_kernel_nonzeros(), restricted.num_kernel_nonzeros());
  EXPECT_THROW(listed.set_transition_rows(0, std::vector<char>(5, 1), [](int, auto&&) {}),
               InvalidArgument);
  EXPECT_EQ(restricted.num_kernel_nonzeros(), 4u * 2u);  // 2 rows per action, 2 successors each
  EXPECT_THROW((void)make(std::vector<char>(5, 1), {}), InvalidArgument);
}

// The chain on the clock history: each iteration draws 2 rows of each f' table, and its states
// follow the exact posterior over (graphs, current state). The chains start on the first
// episode and are extended by the other two (extend() draws the undrawn rows they read).
// Without and with the reward as evidence.
class RestrictedChain : public ::testing::TestWithParam<bool> {};

TEST_P(RestrictedChain, DrawsOnlyTheRowsItsBlockReadsAndMatchesTheExactPosterior) {
  const auto model = std::make_shared<const BayesAdaptiveModel>(clock_spec(GetParam()));
  const auto& exact = fbrl::testing::cached_exact_posterior(
      GetParam() ? "clock/evidence" : "clock/plain", *model, clock_history(3));
  const int samples = 1500;
  std::vector<std::unique_ptr<History>> histories;
  const auto pooled = pooled_against(
      exact, *model, 10, samples, fbrl::testing::seed(65), [&](bn::Rng& rng, auto&& record) {
        histories.push_back(std::make_unique<History>(clock_history(1)));
        History& h = *histories.back();
        BayesAdaptiveGibbs chain(*model, h, {.episodes_per_iteration = 2});
        ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
        for (int i = 0; i < 20; ++i) chain.iterate(rng);
        for (std::size_t e = 1; e < kClockEpisodes.size(); ++e) add_clock_episode(h, e);
        ASSERT_TRUE(chain.extend(rng));
        for (int i = 0; i < 20; ++i) chain.iterate(rng);
        const std::int64_t before = chain.transition_rows_drawn();
        for (int i = 0; i < samples; ++i) {
          chain.iterate(rng);
          record(chain);
        }
        EXPECT_EQ(chain.transition_rows_drawn() - before, 4 * samples);
      });
  EXPECT_LT(pooled.tv, pooled.bound) << "design " << pooled.design;
  RecordProperty("design", std::to_string(pooled.design));
}

INSTANTIATE_TEST_SUITE_P(Clock, RestrictedChain, ::testing::Bool());

// The extension itself, weighted: chains run to stationarity on the clock history's first
// episode and the first step of the second, then extend() takes in the rest of the second
// episode and a third: the third clock episode (which reaches only states the last block
// reached, so no CPT row is drawn), or a one-step detour of action 1 at c = 0 observing 0 (it
// observed 1 at c = 1), where action 1's f' rows (c = 0, f) are new when it has the c -> f'
// edge: extend() draws those 2 rows, and only those. An extended state is the old posterior times
// p(new sequences | G, theta), so weighted by exp(extension_log_weight()) the states follow the
// exact posterior of the whole history. Without and with the reward as evidence.
// The weighted-extension check with a given state sampler: flat (the exact likelihood ratio as
// the weight, and the rows drawn checked) or factored (the product of SMC estimates Z-hat).
void check_weighted_extension(bool evidence, StateSamplerKind sampler, int chains = 10000) {
  const auto model = std::make_shared<const BayesAdaptiveModel>(clock_spec(evidence));
  const std::vector<TinyStep> detour{{1, 0}};
  for (const bool take_detour : {false, true}) {
    const std::vector<TinyStep>& last = take_detour ? detour : kClockEpisodes[2];
    History full = clock_history(2);
    full.begin_episode();
    for (const auto& st : last) add_clock_step(full, st);
    const auto& exact = fbrl::testing::cached_exact_posterior(
        std::string(evidence ? "clock/evidence" : "clock/plain") +
            (take_detour ? "/detour" : "/three"),
        *model, full);
    std::vector<double> weights;
    std::vector<std::size_t> cells;
    double max_log = -std::numeric_limits<double>::infinity();
    int failures = 0;
    bn::Rng rng(fbrl::testing::seed(take_detour ? 67 : 66));
    for (int c = 0; c < chains; ++c) {
      History h = clock_history(1);
      h.begin_episode();
      add_clock_step(h, kClockEpisodes[1][0]);
      BayesAdaptiveGibbs chain(*model, h, {.episodes_per_iteration = 2, .state_sampler = sampler});
      ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
      // 20 or 21 iterations: on this history the c edge's BD ratio and prior ratio are 1, so
      // every graph move is accepted and the graphs' parity follows the iteration count.
      const int burn_in = 20 + static_cast<int>(rng.below(2));
      for (int i = 0; i < burn_in; ++i) chain.iterate(rng);
      add_clock_step(h, kClockEpisodes[1][1]);
      h.begin_episode();
      for (const auto& st : last) add_clock_step(h, st);
      const std::int64_t rows = chain.transition_rows_drawn();
      if (!chain.extend(rng)) {
        // Only SMC can fail on a possible history (every particle died: Z-hat = 0, a weight of
        // 0, which is what the chain then counts for).
        ASSERT_NE(sampler, StateSamplerKind::flat);
        ++failures;
        cells.push_back(0);
        weights.push_back(-std::numeric_limits<double>::infinity());
        continue;
      }
      const bool new_rows = take_detour && chain.graphs()[1].parents(1).size() == 2;
      if (sampler == StateSamplerKind::flat) {
        ASSERT_EQ(chain.transition_rows_drawn() - rows, new_rows ? 2 : 0);
      } else {
        ASSERT_EQ(chain.transition_rows_drawn(), rows);  // every row was drawn already
      }
      const int g = graph_set_index(exact.graph_sets, chain.graphs());
      ASSERT_GE(g, 0);
      ASSERT_GE(chain.current_state(), 0);
      cells.push_back(static_cast<std::size_t>(g) * exact.num_states +
                      static_cast<std::size_t>(chain.current_state()));
      weights.push_back(chain.extension_log_weight());
      max_log = std::max(max_log, weights.back());
    }
    EXPECT_LT(failures, chains / 20);  // about 1% with the reward as evidence and 16 particles
    double total = 0.0;
    for (double& w : weights) total += (w = std::exp(w - max_log));
    std::vector<double> estimate(exact.joint.size(), 0.0);
    for (int c = 0; c < chains; ++c) estimate[cells[c]] += weights[c] / total;
    // Each cell's self-normalised estimate has the delta-method variance
    // sum_i wn_i^2 (1[cell_i = k] - estimate_k)^2 (wn the normalised weights); the bound is the
    // 5-sigma variance_tv_bound of twice these variances (for the start, which is near but not
    // exactly at stationarity after 20 iterations). Without the weights the detour's estimate
    // is 0.07 away, twice the bound.
    std::vector<double> variances(estimate.size(), 0.0);
    for (std::size_t k = 0; k < estimate.size(); ++k) {
      for (int c = 0; c < chains; ++c) {
        const double wn = weights[c] / total;
        const double d = (cells[c] == k ? 1.0 : 0.0) - estimate[k];
        variances[k] += 2.0 * wn * wn * d * d;
      }
    }
    const double bound = fbrl::testing::variance_tv_bound(variances);
    EXPECT_LT(fbrl::testing::total_variation(estimate, exact.joint), bound)
        << (take_detour ? "detour" : "third episode");
  }
}

TEST_P(RestrictedChain, ExtensionWeightedByItsLikelihoodMatchesTheExactPosterior) {
  check_weighted_extension(GetParam(), StateSamplerKind::flat);
}

// A factored chain keeps the grown episode's old states and draws the new steps by SMC; weighted
// by Z-hat the extended states follow the exact posterior too (blocked without and with the
// reward as evidence, pgas with it). Without the weights the detour case fails as the flat one.
TEST(FactoredExtension, WeightedBySmcEstimatesMatchesTheExactPosterior) {
  check_weighted_extension(false, StateSamplerKind::blocked, 4000);
  check_weighted_extension(true, StateSamplerKind::blocked, 4000);
  check_weighted_extension(true, StateSamplerKind::pgas, 4000);
}

// ---- Reinvigorator ----------------------------------------------------------------------

// Kept chains: the second run extends them (no burn-in), its particles follow the exact
// posterior of the grown history, and copies, moves and a cleared history start cold.
TEST(Reinvigorator, KeepsItsChainsAndTheirParticlesMatchTheExactPosterior) {
  const auto model = tiny_model();
  const auto& exact = four_episode_posterior(*model);
  History h(1);
  add_steps(h, 0, 3);
  ReinvigorationOptions options;
  options.chains = 8;
  options.num_particles = 4000;
  options.burn_in = 30;
  options.gibbs.episodes_per_iteration = 2;
  options.draws_per_iteration = 1;
  Reinvigorator reinvigorator(options);
  bn::Rng rng(fbrl::testing::seed(64));
  const auto first = reinvigorator.run(*model, h, {}, {}, rng);
  ASSERT_EQ(first.status, ReinvigorationStatus::ok);
  EXPECT_EQ(first.warm_chains, 0);
  EXPECT_EQ(reinvigorator.num_kept_chains(), 8);
  add_steps(h, 3, kSteps);
  const auto second = reinvigorator.run(*model, h, first.particles, {}, rng);
  ASSERT_EQ(second.status, ReinvigorationStatus::ok);
  EXPECT_EQ(second.warm_chains, 8);
  EXPECT_EQ(second.iterations, 4000);  // warm_burn_in 0: one iteration per particle
  std::vector<double> hist(exact.joint.size(), 0.0);
  for (const auto& x : second.particles) {
    const int g = graph_set_index(exact.graph_sets, x);
    ASSERT_GE(g, 0);
    hist[static_cast<std::size_t>(g) * 4 + x.state()[0] * 2 + x.state()[1]] += 1.0 / 4000;
  }
  // 500 consecutive states per chain: the RandomScan and PersistentChain tests measure design
  // effects of 1.3-1.7 for such runs (8 root seeds); the bound uses 4.
  EXPECT_LT(fbrl::testing::total_variation(hist, exact.joint),
            fbrl::testing::design_effect_tv_bound(exact.joint, 4000.0, 4.0));

  Reinvigorator copy = reinvigorator;
  EXPECT_EQ(copy.num_kept_chains(), 0);
  Reinvigorator moved = std::move(reinvigorator);
  EXPECT_EQ(moved.num_kept_chains(), 0);
  // A history that shrank (cleared, then shorter) cannot extend the kept chains.
  (void)copy.run(*model, h, {}, {}, rng);
  EXPECT_EQ(copy.num_kept_chains(), 8);
  h.clear();
  add_steps(h, 0, 2);
  const auto after_clear = copy.run(*model, h, {}, {}, rng);
  EXPECT_EQ(after_clear.status, ReinvigorationStatus::ok);
  EXPECT_EQ(after_clear.warm_chains, 0);
  options.persistent = false;
  Reinvigorator cold(options);
  (void)cold.run(*model, h, {}, {}, rng);
  EXPECT_EQ(cold.num_kept_chains(), 0);
}

// ---- The blocked state sampler inside the chain -------------------------------------------
//
// The chain with step 3 by blocked Gibbs sweeps instead of flat FFBS: its states follow the
// exact posterior over (graphs, current state), as the flat chain's do. The tiny model (four
// episodes, two binary features, one block each), the clock model without and with the reward
// as evidence (the evidence links both features into one block of 6 values), and the tiny
// model's chain grown by extend() (which draws the new part by flat FFBS).
struct BlockedCase {
  const char* name;
  bool clock;
  bool evidence;
  bool extended;
  StateSamplerKind sampler = StateSamplerKind::blocked;
};

class BlockedChain : public ::testing::TestWithParam<BlockedCase> {};

TEST_P(BlockedChain, MatchesTheExactPosterior) {
  const BlockedCase c = GetParam();
  const auto model =
      c.clock ? std::make_shared<const BayesAdaptiveModel>(clock_spec(c.evidence)) : tiny_model();
  const ExactPosterior& exact =
      c.clock ? fbrl::testing::cached_exact_posterior(c.evidence ? "clock/evidence" : "clock/plain",
                                                      *model, clock_history(3))
              : four_episode_posterior(*model);
  const int samples = 1500;
  std::vector<std::unique_ptr<History>> histories;
  const auto pooled = pooled_against(
      exact, *model, 10, samples, fbrl::testing::seed(90), [&](bn::Rng& rng, auto&& record) {
        histories.push_back(std::make_unique<History>(
            c.clock ? clock_history(3) : (c.extended ? History(1) : make_history(kEpisodes))));
        History& h = *histories.back();
        if (c.extended) add_steps(h, 0, 1);
        BayesAdaptiveGibbs chain(
            *model, h,
            {.episodes_per_iteration = 2, .state_sampler = c.sampler, .pgas_particles = 4});
        ASSERT_EQ(chain.state_sampler(), c.sampler);
        // The symmetry moves relabel the factored sequences too (the tiny model has some).
        if (!c.clock) {
          ASSERT_FALSE(chain.symmetries().empty());
        }
        ASSERT_TRUE(chain.initialize(required_graphs(*model), rng));
        if (c.extended) {
          for (std::size_t k : {3u, 5u, 6u}) {
            for (int i = 0; i < 10; ++i) chain.iterate(rng);
            add_steps(h, k == 3 ? 1 : (k == 5 ? 3 : 5), k);
            ASSERT_TRUE(chain.extend(rng));
          }
        }
        for (int i = 0; i < 50; ++i) chain.iterate(rng);
        for (int i = 0; i < samples; ++i) {
          chain.iterate(rng);
          record(chain);
        }
        EXPECT_EQ(chain.ffbs_failures(), 0);
        if (!c.clock) {
          EXPECT_GT(chain.symmetry_statistics().accepted, 0u);
        }
      });
  EXPECT_LT(pooled.tv, pooled.bound) << "design " << pooled.design;
  RecordProperty("design", std::to_string(pooled.design));
}

INSTANTIATE_TEST_SUITE_P(
    Models, BlockedChain,
    ::testing::Values(
        BlockedCase{"tiny", false, false, false}, BlockedCase{"tiny_extended", false, false, true},
        BlockedCase{"clock", true, false, false}, BlockedCase{"clock_evidence", true, true, false},
        BlockedCase{"pgas_tiny", false, false, false, StateSamplerKind::pgas},
        BlockedCase{"pgas_tiny_extended", false, false, true, StateSamplerKind::pgas},
        BlockedCase{"pgas_clock_evidence", true, true, false, StateSamplerKind::pgas}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(BlockedChain, AutoIsFlatOnSmallModels) {
  const auto model = tiny_model();
  const History h = make_history(kEpisodes);
  EXPECT_EQ(
      BayesAdaptiveGibbs(*model, h, {.state_sampler = StateSamplerKind::automatic}).state_sampler(),
      StateSamplerKind::flat);
  EXPECT_THROW(
      BayesAdaptiveGibbs(*model, h, {.state_sampler = StateSamplerKind::pgas, .pgas_particles = 1}),
      InvalidArgument);
  // The original variant runs flat whatever is asked.
  EXPECT_EQ(
      BayesAdaptiveGibbs(
          *model, h, {.variant = McmcVariant::original, .state_sampler = StateSamplerKind::blocked})
          .state_sampler(),
      StateSamplerKind::flat);
}

// n binary features, each x_i' | x_i and o_i | x_i' learned (prior rows (4, 1) and (1, 4)), one
// action, no candidate edges; every feature starts 1 with probability 3/4.
BayesAdaptiveSpec wide_spec(int n) {
  BayesAdaptiveSpec spec;
  const std::vector<int> cards(n, 2);
  spec.state_space = bn::FactoredSpace::from_cardinalities(cards, "x");
  spec.observation_space = bn::FactoredSpace::from_cardinalities(cards, "o");
  spec.num_actions = 1;
  spec.start = bn::Network(bn::TwoSliceStructure({}, cards));
  for (int i = 0; i < n; ++i) spec.start.table(i).set_row(0, std::vector<double>{1.0, 3.0});
  bn::StructurePrior prior(n, 2 * n, 0.0, false);
  for (int i = 0; i < n; ++i) {
    prior.require_edge(i, i);
    prior.require_edge(n + i, n + i);
  }
  spec.structure_prior = {prior};
  spec.learned = {std::vector<bool>(2 * n, true)};
  spec.prior_counts = [](int, int, std::span<const int>, bn::CountTable& out) {
    for (int c = 0; c < out.num_configs(); ++c) {
      out.set(c, 0, c == 0 ? 4.0 : 1.0);
      out.set(c, 1, c == 0 ? 1.0 : 4.0);
    }
  };
  return spec;
}

// A model whose joint state has no flat index: 40 binary features (2^40 states), each x_i' | x_i
// and o_i | x_i' learned. The factored chains start, iterate, extend and make particles without
// forming the joint state (their flat states() refuse with the size); the flat sampler refuses
// the model at construction, naming the option.
TEST(FactoredChain, RunsWhereTheJointStateHasNoFlatIndex) {
  constexpr int n = 40;
  const BayesAdaptiveModel model(wide_spec(n));
  History h(n);
  bn::Rng data(fbrl::testing::seed(95));
  std::vector<int> o(n);
  const auto add = [&](int steps) {
    for (int t = 0; t < steps; ++t) {
      for (int& v : o) v = static_cast<int>(data.below(2));
      h.add(0, Percept{o, 0.0, false});
    }
  };
  h.begin_episode();
  add(10);
  try {
    BayesAdaptiveGibbs flat(model, h, {.state_sampler = StateSamplerKind::flat});
    ADD_FAILURE() << "flat accepted 2^40 states";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("--mcmc-state-sampler flat"), std::string::npos);
  }
  EXPECT_EQ(
      BayesAdaptiveGibbs(model, h, {.state_sampler = StateSamplerKind::automatic}).state_sampler(),
      StateSamplerKind::blocked);
  for (const auto kind : {StateSamplerKind::blocked, StateSamplerKind::pgas}) {
    History grown = h;
    BayesAdaptiveGibbs chain(model, grown, {.state_sampler = kind});
    bn::Rng rng(fbrl::testing::seed(96));
    ASSERT_TRUE(
        chain.initialize(std::vector<bn::TwoSliceStructure>{model.required_structure(0)}, rng));
    for (int i = 0; i < 5; ++i) chain.iterate(rng);
    for (int t = 0; t < 5; ++t) {
      for (int& v : o) v = static_cast<int>(data.below(2));
      grown.add(0, Percept{o, 0.0, false});
    }
    grown.begin_episode();
    for (int t = 0; t < 3; ++t) grown.add(0, Percept{o, 0.0, false});
    ASSERT_TRUE(chain.extend(rng));
    for (int i = 0; i < 5; ++i) chain.iterate(rng);
    EXPECT_EQ(chain.state_values(0).size(), static_cast<std::size_t>(16 * n));
    EXPECT_EQ(chain.state_values(1).size(), static_cast<std::size_t>(4 * n));
    EXPECT_THROW((void)chain.states(0), InvalidArgument);
    EXPECT_THROW((void)chain.hmm(), InvalidArgument);
    const auto current = chain.current_values();
    ASSERT_EQ(current.size(), static_cast<std::size_t>(n));
    const auto particle = chain.make_particle(rng);
    EXPECT_TRUE(std::equal(current.begin(), current.end(), particle.state().begin()));
    // The counts of x_0' | x_0 are the 18 transitions of the two episodes' sequences.
    const auto& counts = chain.counts(0).table(0);
    double data_total = 0.0;
    for (int c = 0; c < 2; ++c) data_total += counts.total(c) - 5.0;
    EXPECT_EQ(data_total, 18.0);
  }
}

// The trigger on 40 noisy signals per step: the paper's fixed threshold (-10) fires at almost
// every step (each step's log-likelihood is about -40 x 0.5 nats); scaled by the 40 observation
// features (-400) it does not fire in 10 steps (about -200 by then).
TEST(Trigger, ScalesWithTheObservationFeaturesWhenAsked) {
  constexpr int n = 40;
  const auto model = std::make_shared<const BayesAdaptiveModel>(wide_spec(n));
  int fired[2] = {0, 0};
  for (const bool scaled : {false, true}) {
    BayesAdaptiveBeliefOptions options;
    options.num_particles = 50;
    options.reinvigoration.gibbs.state_sampler = StateSamplerKind::blocked;
    options.reinvigoration.burn_in = 2;
    options.reinvigoration.trigger = scaled ? ReinvigorationTrigger::log_likelihood_per_feature
                                            : ReinvigorationTrigger::log_likelihood;
    BayesAdaptiveBelief belief(model, options);
    bn::Rng rng(fbrl::testing::seed(97));
    bn::Rng data(fbrl::testing::seed(98));
    belief.reset(rng);
    belief.begin_episode(rng);
    std::vector<int> o(n);
    for (int t = 0; t < 10; ++t) {
      for (int& v : o) v = data.uniform() < 0.7 ? 1 : 0;
      if (belief.update(0, Percept{o, 0.0, false}, rng).triggered) ++fired[scaled ? 1 : 0];
    }
  }
  EXPECT_GE(fired[0], 8);
  EXPECT_EQ(fired[1], 0);
}

TEST(Trigger, NamesParse) {
  EXPECT_EQ(parse_reinvigoration_trigger("log-likelihood"), ReinvigorationTrigger::log_likelihood);
  EXPECT_EQ(parse_reinvigoration_trigger("log-likelihood-per-feature"),
            ReinvigorationTrigger::log_likelihood_per_feature);
  EXPECT_EQ(parse_reinvigoration_trigger("lineages"), ReinvigorationTrigger::lineages);
  EXPECT_THROW((void)parse_reinvigoration_trigger("sometimes"), InvalidArgument);
}

// The lineage trigger fires at the first update that leaves fewer than lineage_fraction * N
// distinct ancestors: a belief that never reinvigorates, on the same engine, shows when that is
// (the two make the same draws until the first reinvigoration).
TEST(Trigger, LineagesFireAtTheFirstStepWithTooFewDistinctAncestors) {
  constexpr int n = 6;
  const auto model = std::make_shared<const BayesAdaptiveModel>(wide_spec(n));
  BayesAdaptiveBeliefOptions options;
  options.num_particles = 40;
  options.reinvigoration.gibbs.state_sampler = StateSamplerKind::blocked;
  options.reinvigoration.burn_in = 2;
  options.reinvigoration.trigger = ReinvigorationTrigger::lineages;
  options.reinvigoration.lineage_fraction = 0.25;
  std::vector<int> o(n);
  auto observe = [&](bn::Rng& data) {
    for (int& v : o) v = data.uniform() < 0.7 ? 1 : 0;
    return Percept{o, 0.0, false};
  };
  // Without reinvigoration: the first step with fewer than 10 distinct ancestors.
  int expected = -1;
  {
    BayesAdaptiveBeliefOptions off = options;
    off.reinvigorate = false;
    BayesAdaptiveBelief belief(model, off);
    bn::Rng rng(fbrl::testing::seed(99));
    bn::Rng data(fbrl::testing::seed(100));
    belief.reset(rng);
    belief.begin_episode(rng);
    for (int t = 0; t < 60 && expected < 0; ++t) {
      (void)belief.update(0, observe(data), rng);
      if (belief.filter().distinct_lineages() < 10) expected = t;
    }
  }
  ASSERT_GE(expected, 1);  // so that the belief below has updates before its trigger
  BayesAdaptiveBelief belief(model, options);
  bn::Rng rng(fbrl::testing::seed(99));
  bn::Rng data(fbrl::testing::seed(100));
  belief.reset(rng);
  belief.begin_episode(rng);
  int first = -1;
  for (int t = 0; t <= expected; ++t) {
    if (belief.update(0, observe(data), rng).triggered && first < 0) first = t;
  }
  EXPECT_EQ(first, expected);
  EXPECT_EQ(belief.filter().distinct_lineages(), 40u);  // the new particles are 40 new roots
  options.reinvigoration.lineage_fraction = 0.0;
  EXPECT_THROW(BayesAdaptiveBelief(model, options), InvalidArgument);
}

}  // namespace
}  // namespace fbrl::inference
