// One description type for every factored reference problem (Tiger, Factored Tiger, Collision
// Avoidance, Gridworld, ...): the true environment as a 2-slice dynamic Bayes net per action, the
// known reward and terminal functions, the start distribution, and everything a Bayesian agent
// needs to start learning: the structure prior, its Metropolis-Hastings proposal and the prior
// Dirichlet counts for any parent set of any node.
//
// Node layout (the same in every network of a domain, following fbrl::bn's convention that
// inputs are nodes 0..I-1 and outputs I..I+O-1). With n state features and m observation
// features:
//
//   node 0 .. n-1        state feature i at time t            (input i)
//   node n .. 2n-1       state feature i at time t+1          (output index i)
//   node 2n .. 2n+m-1    observation feature k at time t+1    (output index n+k)
//
// So a full node assignment of one step is the contiguous vector [s, s', o] of size 2n+m, and
// `step` below fills its s' and o parts in place. Next-state nodes have parents among the inputs
// (and possibly earlier next-state nodes); observation nodes have parents among the next-state
// nodes only (the paper's form; `validate` checks it, the tabular prior relies on it).
//
// Everything here is plain data plus std::function callbacks, so the planning and inference
// modules can consume a domain without knowing which one it is.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::domains {

/// The known reward r(s, a, s'): state features at t, the action, state features at t+1.
using RewardFunction =
    std::function<double(std::span<const int> state, int action, std::span<const int> next_state)>;

/// The known terminal condition: true when the step (s, a, s') ends the episode.
using TerminalFunction =
    std::function<bool(std::span<const int> state, int action, std::span<const int> next_state)>;

/// A domain's rollout knowledge (POMCP's "preferred actions"): writes the indices of the actions
/// worth trying in the state whose features are `state` into `out` (room for every action) and
/// returns how many it wrote; 0 means no preference (a rollout then picks uniformly). Called at
/// every rollout step, so it must not allocate.
using PreferredActionsFunction = std::function<int(std::span<const int> state, std::span<int> out)>;

/// A domain's value estimate of a state, for the `value` rollout policy: the leaf of a search is
/// worth this instead of a rollout's return. Called once per new leaf: it must not allocate.
using LeafValueFunction = std::function<double(std::span<const int> state)>;

/// Prior Dirichlet counts for any parent set: bn's indexed prior-count callback with the action
/// as the index. `fn(action, output, parents, out)` fills `out` (already sized: one row per
/// configuration of `parents` in bn's mixed radix, first parent most significant; one column per
/// value of the node; all zeros) for output index `output` of action `action`'s network, where
/// `parents` are sorted, duplicate-free node ids other than the node itself. Throws
/// InvalidArgument on bad ids. `bn::PriorCounts::custom(bn::bind_index(fn, action))` turns it into
/// one action's BD prior-count policy.
using PriorCountsFunction = bn::IndexedPriorCountsFn;

/// The Metropolis-Hastings structure proposal of a domain: per action, the candidate edges it
/// toggles (exactly the candidates of that action's structure prior). A proposal picks an action
/// uniformly among those with at least one candidate, then one of that action's candidates
/// uniformly (bn::propose_toggle on the action's prior), and toggles it. The move is its own
/// reverse with the same probability, so the proposal ratio is 1.
struct StructureProposal {
  std::vector<std::vector<bn::Edge>> edges;  ///< per action
  /// The actions with at least one candidate edge, ascending.
  [[nodiscard]] std::vector<int> actions_with_candidates() const;
};

/// A draw from a structure prior: its required edges plus each candidate independently with its
/// probability, on the nodes of `shape`. Candidates are visited in (child, parent) order, one
/// uniform each. The result does not depend on shape's edges, but only outputs whose parents
/// differ from them are rewritten, so passing a graph close to the draws (prior_structure[a] or
/// true_structure[a]) is cheapest. Throws InvalidArgument when the nodes differ, the draw is
/// cyclic or exceeds the prior's maximum in-degree (never for the domains here: their candidates
/// cannot form cycles and they have no in-degree bound).
[[nodiscard]] bn::TwoSliceStructure sample_structure(const bn::StructurePrior& prior,
                                                     const bn::TwoSliceStructure& shape,
                                                     bn::Rng& rng);

/// The graph with exactly the prior's required edges, on the nodes of `shape`.
[[nodiscard]] bn::TwoSliceStructure required_structure(const bn::StructurePrior& prior,
                                                       const bn::TwoSliceStructure& shape);

/// A factored POMDP with known rewards, plus the prior knowledge of a Bayesian agent.
struct FactoredDomain {
  /// The domain's name (the `fbrl run --domain` name of the built-in ones).
  std::string name;
  bn::FactoredSpace state_space;        ///< n state features
  bn::FactoredSpace observation_space;  ///< m observation features
  /// The number of actions.
  int num_actions = 0;
  /// The actions' names, one per action.
  std::vector<std::string> action_names;
  /// The discount factor, in (0, 1].
  double discount = 0.95;
  /// max r - min r over the domain: the preset UCB exploration constant.
  double reward_range = 1.0;
  /// The preset maximum number of steps of an episode (and default planning depth).
  int horizon = 0;

  /// Per action: inputs = state features at t; outputs = next-state features (same order) then
  /// observation features. Every table holds probabilities (rows sum to 1).
  std::vector<bn::Network> true_model;
  /// A static network (no inputs) whose outputs are the state features: the start distribution.
  bn::Network start;
  /// The known reward r(s, a, s').
  RewardFunction reward;
  /// The known end of an episode.
  TerminalFunction terminal;
  /// Optional: the preferred actions of a state for the `preferred` rollout policy (empty: the
  /// domain has none, and that policy is refused).
  PreferredActionsFunction preferred_actions;
  /// Optional: the value estimate of a state for the `value` rollout policy (empty: the domain
  /// has none, and that policy is refused).
  LeafValueFunction leaf_value;
  /// The structure of each true_model network.
  std::vector<bn::TwoSliceStructure> true_structure;

  /// Per action, the prior over that action's graph (nodes as in true_model).
  std::vector<bn::StructurePrior> structure_prior;
  /// Which edges the MH structure proposal toggles.
  StructureProposal proposal;
  /// Per action, the graph an agent that does not know the structure starts from (the structure
  /// prior's required edges).
  std::vector<bn::TwoSliceStructure> prior_structure;
  /// learned[action][output]: true when the node's CPT is learned, false when it is known (its
  /// prior counts are then so large that learning does not move it).
  std::vector<std::vector<bool>> learned;
  /// Prior counts for any parent set of any output node (see PriorCountsFunction).
  PriorCountsFunction prior_counts;
  /// The expected model the prior counts encode (same node layout and structures as the true
  /// model; known nodes equal the truth) and the per (action, output) total count of each row.
  /// prior_counts is derived from these by `counts_from_model`.
  std::vector<bn::Network> prior_model;
  /// The prior totals: prior_totals[action][output] is the total count of every row of that node.
  std::vector<std::vector<double>> prior_totals;

  /// The number n of state features.
  [[nodiscard]] int num_state_features() const { return state_space.num_variables(); }
  /// The number m of observation features.
  [[nodiscard]] int num_observation_features() const { return observation_space.num_variables(); }
  /// 2n + m: the size of a full node assignment of one step.
  [[nodiscard]] int num_nodes() const {
    return 2 * num_state_features() + num_observation_features();
  }
  /// Node id of next-state feature i (n + i); its output index is i.
  [[nodiscard]] int next_state_node(int i) const { return num_state_features() + i; }
  /// Node id of observation feature k (2n + k); its output index is n + k.
  [[nodiscard]] int observation_node(int k) const { return 2 * num_state_features() + k; }
  /// Output index of observation feature k (n + k).
  [[nodiscard]] int observation_output(int k) const { return num_state_features() + k; }
};

/// What one step returned besides the sampled s' and o.
struct StepOutcome {
  /// The reward of the step.
  double reward = 0.0;
  /// Whether the step ended the episode.
  bool terminal = false;
};

/// Throws InvalidArgument naming the first inconsistency: sizes of the per-action vectors, the
/// networks' node cardinalities, observation parents outside the next-state slice, next-state
/// parents among observation nodes, true_structure differing from true_model, CPT rows of the
/// true model or start that do not sum to 1, a true structure the structure prior excludes,
/// missing callbacks.
void validate(const FactoredDomain& domain);

/// Draws a start state into `state` (size n). No allocation.
inline void sample_start(const FactoredDomain& domain, std::span<int> state, bn::Rng& rng) {
  domain.start.sample_outputs(state, rng);
}

/// One true step. `values` is a full node assignment [s, s', o] (size num_nodes()) whose s part
/// the caller has filled; s' and o are sampled in place from the true model of `action`, and
/// the known reward and terminal condition are evaluated. No allocation besides what the
/// std::function callbacks do (none for the built-in domains).
inline StepOutcome step(const FactoredDomain& domain, int action, std::span<int> values,
                        bn::Rng& rng) {
  domain.true_model[action].sample_outputs(values, rng);
  const auto n = static_cast<std::size_t>(domain.num_state_features());
  const std::span<const int> s = values.first(n);
  const std::span<const int> s_next = values.subspan(n, n);
  return {domain.reward(s, action, s_next), domain.terminal(s, action, s_next)};
}

/// The prior counts of output `output` of `action` for `parents` as a fresh table (sized and
/// filled through domain.prior_counts).
[[nodiscard]] bn::CountTable prior_table(const FactoredDomain& domain, int action, int output,
                                         std::span<const int> parents);

/// Prior counts of output `output` of `model` for an arbitrary parent set: `total` times the
/// model's expected CPT of the node, where a parent of the model that is missing from `parents`
/// is averaged out uniformly over its values and a parent in `parents` the model does not use is
/// ignored (its configurations repeat the same row). So the true parent set gives total x the
/// model's rows, supersets replicate them and subsets average them (e.g. Tiger's C(0.5, 0.5)
/// without the tiger feature, Collision Avoidance's uniform C/H without obstacle_y).
/// `parents` must be sorted, duplicate-free node ids of the network other than the node itself
/// (InvalidArgument otherwise); total must be > 0 and finite.
[[nodiscard]] bn::CountTable counts_from_model(const bn::Network& model, int output,
                                               std::span<const int> parents, double total);
/// The same into `out`, which must already have the right shape (InvalidArgument otherwise).
void fill_counts_from_model(const bn::Network& model, int output, std::span<const int> parents,
                            double total, bn::CountTable& out);

/// The PriorCountsFunction of `counts_from_model` over a per-action model and per (action,
/// output) totals (copied into the callback).
[[nodiscard]] PriorCountsFunction prior_counts_from_model(std::vector<bn::Network> model,
                                                          std::vector<std::vector<double>> totals);

/// The prior counts of every output of `action` under the graph `graph` (a Network of counts).
[[nodiscard]] bn::Network prior_network(const FactoredDomain& domain, int action,
                                        const bn::TwoSliceStructure& graph);

}  // namespace fbrl::domains
