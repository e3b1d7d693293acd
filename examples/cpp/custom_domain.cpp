// Tutorial: a new factored POMDP written against the domain API, learned by FBA-POMCP.
//
//   example_custom_domain [EPISODES] [PARTICLES] [SIMULATIONS] [SEED]
//
// The problem, "garden": it rains or not, the soil is dry or wet, and each step the gardener
// waits or waters. Rain persists a little (0.6). When the gardener waits, wet soil tends to dry
// up unless it rains; watering wets it. The gardener sees neither directly: a cloud reading (90%
// right about the rain) and a moisture sensor (85% right about the soil). Wet soil is worth 1 per
// step and watering costs 0.5, so watering only pays when it is not raining.
//
// What the gardener does not know is how the soil evolves when it waits: which of `rain`,
// `soil` and `rain'` the next soil depends on (the truth: `soil` and `rain'`), and how. That one
// node is learned; every other node is known. FBA-POMCP keeps a joint belief over the hidden
// state, the graph of that node and its Dirichlet counts, and the program prints, after the
// episodes, the belief's posterior probability of each candidate edge. After a few dozen
// episodes it is still spread (rain and rain' are correlated, and a gardener who waters when it
// is dry sees little of the soil drying), and it sharpens with more: try 200 episodes.
//
// The steps: (1) fill a domains::FactoredDomain (spaces, one two-slice network per action, start
// distribution, reward and terminal functions, structure prior and proposal, prior counts);
// (2) check it with the conformance kit; (3) build the agent with planning's factory and play
// episodes against the true model; (4) read the edge posterior off the particles.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <span>
#include <utility>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/domains/conformance.hpp"
#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/simulator.hpp"
#include "fbrl/planning/agents.hpp"

namespace bn = fbrl::bn;
namespace domains = fbrl::domains;
namespace planning = fbrl::planning;

namespace {

// Node ids of the garden's networks (fbrl::domains' layout [s, s', o], see factored_domain.hpp):
// state features at t are inputs 0..n-1, at t+1 outputs 0..n-1 (nodes n..2n-1), observation
// features outputs n..n+m-1 (nodes 2n..).
constexpr int kRain = 0, kSoil = 1;           // state features (and their input nodes)
constexpr int kRainNext = 2, kSoilNext = 3;   // next-state nodes
constexpr int kOutRain = 0, kOutSoil = 1;     // their output indices
constexpr int kOutCloud = 2, kOutSensor = 3;  // observation outputs
constexpr int kWait = 0, kWater = 1;          // actions
constexpr double kKnownCount = 1e4;           // counts that make a node "known"
constexpr double kPriorTotal = 10.0;          // C of the learned node's rows

// Sets the table of `output` from a function of its parents' values (in the structure's sorted
// parent order) that returns P(value = 1); the nodes here are all binary.
template <class P1>
void set_binary_table(bn::Network& net, int output, P1&& p1) {
  const bn::TwoSliceStructure& st = net.structure();
  const std::span<const int> parents = st.parents(output);
  std::vector<int> pv(parents.size());
  for (int c = 0; c < st.num_parent_configs(output); ++c) {
    // Configuration c in mixed radix, first parent most significant (bn's convention).
    int rest = c;
    for (int k = static_cast<int>(parents.size()) - 1; k >= 0; --k) {
      pv[static_cast<std::size_t>(k)] = rest % 2;
      rest /= 2;
    }
    const double p = p1(std::span<const int>(pv));
    const double row[2] = {1.0 - p, p};
    net.table(output).set_row(c, row);
  }
}

domains::FactoredDomain make_garden() {
  domains::FactoredDomain d;
  d.name = "garden";
  d.state_space =
      bn::FactoredSpace({{"rain", 2, {"dry-sky", "rain"}}, {"soil", 2, {"dry", "wet"}}});
  d.observation_space = bn::FactoredSpace(
      {{"cloud", 2, {"clear", "cloudy"}}, {"sensor", 2, {"reads-dry", "reads-wet"}}});
  d.num_actions = 2;
  d.action_names = {"wait", "water"};
  d.discount = 0.95;
  d.reward_range = 1.5;  // rewards lie in [-0.5, 1]
  d.horizon = 10;

  const std::vector<int> inputs = {2, 2};
  const std::vector<int> outputs = {2, 2, 2, 2};
  for (int a = 0; a < d.num_actions; ++a) {
    // The true graph: rain' <- rain; cloud <- rain'; sensor <- soil'; soil' <- {soil, rain'}
    // when waiting, no parents when watering.
    bn::TwoSliceStructure st(inputs, outputs);
    st.set_parents(kOutRain, {kRain});
    st.set_parents(kOutSoil, a == kWait ? std::vector<int>{kSoil, kRainNext} : std::vector<int>{});
    st.set_parents(kOutCloud, {kRainNext});
    st.set_parents(kOutSensor, {kSoilNext});
    bn::Network truth(st);
    set_binary_table(truth, kOutRain, [](auto pv) { return pv[0] == 1 ? 0.6 : 0.4; });
    set_binary_table(truth, kOutCloud, [](auto pv) { return pv[0] == 1 ? 0.9 : 0.1; });
    set_binary_table(truth, kOutSensor, [](auto pv) { return pv[0] == 1 ? 0.85 : 0.15; });
    if (a == kWait) {
      // Parents sorted by node id: soil (1), rain' (2).
      set_binary_table(truth, kOutSoil, [](auto pv) {
        if (pv[1] == 1) return 0.9;      // rain wets the soil
        return pv[0] == 1 ? 0.6 : 0.05;  // otherwise wet soil dries, dry soil stays dry
      });
    } else {
      set_binary_table(truth, kOutSoil, [](auto) { return 0.95; });
    }

    // What the agent believes before any data: the truth for the known nodes; for soil' under
    // `wait`, an even row under any parents (a Dirichlet(5, 5) per row with C = 10).
    bn::Network believed = truth;
    std::vector<bool> learned(4, false);
    std::vector<double> totals(4, kKnownCount);
    bn::StructurePrior prior(2, 4, 0.0);  // every edge forbidden unless said otherwise
    for (int j = 0; j < 4; ++j) {
      if (a == kWait && j == kOutSoil) continue;
      for (const int q : st.parents(j)) prior.require_edge(q, j);  // known nodes keep their graph
    }
    if (a == kWait) {
      set_binary_table(believed, kOutSoil, [](auto) { return 0.5; });
      learned[kOutSoil] = true;
      totals[kOutSoil] = kPriorTotal;
      for (const int candidate : {kRain, kSoil, kRainNext}) {
        prior.set_edge_probability(candidate, kOutSoil, 0.5);
      }
    }

    // One action's pieces, in the order FactoredDomain documents.
    d.true_structure.push_back(st);
    d.true_model.push_back(std::move(truth));
    d.prior_structure.push_back(domains::required_structure(prior, st));
    d.proposal.edges.emplace_back(prior.candidates().begin(), prior.candidates().end());
    d.structure_prior.push_back(std::move(prior));
    d.learned.push_back(std::move(learned));
    d.prior_model.push_back(std::move(believed));
    d.prior_totals.push_back(std::move(totals));
  }

  // Start: no rain, dry soil more likely.
  d.start = bn::Network(bn::TwoSliceStructure({}, inputs));
  set_binary_table(d.start, kRain, [](auto) { return 0.3; });
  set_binary_table(d.start, kSoil, [](auto) { return 0.3; });

  d.reward = [](std::span<const int>, int action, std::span<const int> next) {
    return (next[kSoil] == 1 ? 1.0 : 0.0) - (action == kWater ? 0.5 : 0.0);
  };
  d.terminal = [](std::span<const int>, int, std::span<const int>) { return false; };
  // Prior counts for any parent set the chains may propose, from the believed model.
  d.prior_counts = domains::prior_counts_from_model(d.prior_model, d.prior_totals);
  domains::validate(d);  // throws InvalidArgument naming the first inconsistency
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const int episodes = argc > 1 ? std::atoi(argv[1]) : 30;
    const int particles = argc > 2 ? std::atoi(argv[2]) : 100;
    const int simulations = argc > 3 ? std::atoi(argv[3]) : 300;
    const std::uint64_t seed = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 1;

    // (1) + (2): the domain, and the conformance kit's verdict on it (shapes, CPT rows, support,
    // rewards, determinism, prior counts for sampled graphs, the flat prior).
    const domains::FactoredDomain garden = make_garden();
    const domains::ConformanceReport report = domains::check_conformance(garden);
    std::printf("%s", report.to_string().c_str());
    if (!report.ok()) return 1;

    // (3) FBA-POMCP: graphs from the structure prior, importance sampling, reinvigoration by
    // MH-within-Gibbs when the belief degenerates. The options are those of `fbrl run`.
    planning::AgentOptions options;
    options.particles = static_cast<std::size_t>(particles);
    options.planner.simulations = simulations;
    options.planner.exploration = garden.reward_range;
    options.planner.max_depth = garden.horizon;
    options.horizon = garden.horizon;
    const auto agent = planning::make_fba_pomcp_agent(garden, options);

    // Two engines, as the runner uses: one for the world, one for the agent.
    bn::Rng world_rng(seed), agent_rng(seed + 1);
    domains::DomainEnvironment world(garden);
    double total = 0.0;
    for (int e = 0; e < episodes; ++e) {
      world.reset(world_rng);
      double ret = 0.0, weight = 1.0;
      for (int t = 0; t < garden.horizon; ++t) {
        const int action = agent->act(agent_rng);
        const domains::ObservedStep step = world.step(action, world_rng);
        ret += weight * step.reward;
        weight *= garden.discount;
        agent->observe(action, step.observation, step.reward, step.terminal, agent_rng);
        if (step.terminal) break;
      }
      agent->end_episode(agent_rng);  // new start states; the model belief carries over
      total += ret;
    }
    std::printf("%d episodes: mean discounted return %.3f, %lld reinvigorations\n", episodes,
                total / episodes, static_cast<long long>(agent->stats().reinvigorations));

    // (4) The posterior over the learned node's parents: the weighted share of particles whose
    // graph for `wait` holds each candidate edge (under the prior each is 1/2).
    const auto& filter = agent->belief().filter();
    std::printf("P(edge -> soil' | wait) over %zu particles:\n", filter.size());
    const char* names[] = {"rain", "soil", "rain'"};
    for (const int candidate : {kRain, kSoil, kRainNext}) {
      double p = 0.0;
      for (std::size_t i = 0; i < filter.size(); ++i) {
        if (filter.particle(i).graph(kWait).has_edge(candidate, kOutSoil)) p += filter.weight(i);
      }
      std::printf("  %-6s %.2f%s\n", names[candidate], p,
                  candidate == kRain ? "" : "  (a true parent)");
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
