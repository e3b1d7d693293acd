// Exact symmetry moves of Bayes-adaptive reinvigoration: relabellings of the hidden state that
// leave the known parts of a model unchanged, found from the model spec alone.
//
// A state symmetry T is a map of state values s -> T(s) with
//
//     T(s)[tau(i)] = pi_i(s[i])
//
// for a permutation tau of the state features (only features of equal cardinality exchanged)
// and a permutation pi_i of each feature's values. It acts on the node ids of every per-action
// network (input i -> tau(i), next-state output i -> tau(i), observation nodes fixed), so on
// graphs (edges relabelled) and on whole state sequences (every state of every episode). The
// observations are real data and are never relabelled.
//
// Two kinds are proposed, both involutions (T o T = identity):
//   * relabel_values: exchange two values a, b of one feature f (for a binary feature: flip it),
//     tau = identity;
//   * swap_features: exchange two features i, j of equal cardinality, pi = identity.
//
// The finder keeps a candidate only when the model's known parts are invariant under it:
//   * the start distribution (its expected CPTs, including any parents among the state
//     features);
//   * every known (unlearned) CPT of every action, with its fixed parents; and a learned output
//     must map to a learned output;
//   * every action's structure prior (edge probabilities p(u -> v) = p(T u -> T v));
//   * the transition evidence, when the model has one, at the probe percepts given in the
//     options (a fixed-seed sample of transitions): the evidence is an opaque function of a real
//     reward, so the finder can only test it where it is asked to.
// The prior counts callback is NOT required to be invariant: its counts enter the acceptance
// ratio through the BD score of the relabelled families, which the chain computes exactly (on
// Factored Tiger the prior counts are what tells the tiger from the uninformative features).
// Under these invariances, the start and known-CPT factors of the collapsed posterior cancel
// in the acceptance ratio of a move; what is left is the structure prior ratio (0 when
// invariant, kept for safety), the BD ratio of the learned families and, with evidence on, the
// evidence ratio along the history (computed exactly, so the probe test is a filter for
// efficiency, not a condition of correctness). docs/inference.md states the detailed-balance
// argument.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "fbrl/inference/bayes_adaptive.hpp"

namespace fbrl::inference {

/// One involution of the state values (see the file comment).
struct StateSymmetry {
  /// The two kinds of involution: exchange two values of a feature, or exchange two features.
  enum class Kind { relabel_values, swap_features };
  /// Which kind this is.
  Kind kind = Kind::relabel_values;
  /// relabel_values: the feature and the two values exchanged (first < second);
  /// swap_features: the two features (first < second).
  int first = 0;
  /// The second value (relabel_values) or feature (swap_features).
  int second = 0;
  int feature = 0;  ///< relabel_values only: the relabelled feature
  /// tau: feature i of a state becomes feature feature_map[i] of its image.
  std::vector<int> feature_map;
  /// pi: value v of feature i becomes value value_map[i][v].
  std::vector<std::vector<int>> value_map;

  /// The image of state values `s` (n values) into `out` (n values, not aliasing s).
  void apply(std::span<const int> s, std::span<int> out) const noexcept {
    for (std::size_t i = 0; i < s.size(); ++i) {
      out[static_cast<std::size_t>(feature_map[i])] = value_map[i][static_cast<std::size_t>(s[i])];
    }
  }
  /// e.g. "relabel tiger 0<->1" or "swap tiger<->f1".
  [[nodiscard]] std::string describe(const bn::FactoredSpace& space) const;
};

/// Makes the relabelling of values a and b of `feature` (cardinalities of the state features).
[[nodiscard]] StateSymmetry relabel_values_symmetry(std::span<const int> cardinalities, int feature,
                                                    int a, int b);
/// Makes the exchange of features i and j (equal cardinalities).
[[nodiscard]] StateSymmetry swap_features_symmetry(std::span<const int> cardinalities, int i,
                                                   int j);

/// A (reward, terminal) pair at which the finder tests the transition evidence.
struct EvidenceProbe {
  /// The reward to test.
  double reward = 0.0;
  /// The terminal flag to test.
  bool terminal = false;
};

/// Settings of find_symmetries.
struct SymmetryFinderOptions {
  /// Value relabellings are tried for features of at most this many values (all pairs).
  int max_relabel_cardinality = 16;
  /// With transition evidence: the percepts at which ev(s, a, s', r, term) = ev(T s, a, T s',
  /// r, term) is tested, on `evidence_samples` transitions drawn with `seed` (all of them when
  /// |S|^2 |A| is at most that). Empty: the evidence is not tested (the chain's acceptance
  /// ratio still includes it exactly).
  std::vector<EvidenceProbe> evidence_probes;
  /// The number of transitions the evidence is tested on.
  int evidence_samples = 256;
  /// The seed of those draws.
  std::uint64_t seed = 0x5eed5eedULL;
};

/// Every candidate involution (all value pairs of small features, all pairs of features of
/// equal cardinality) under which the model's known parts are invariant (see the file comment).
/// Ordered: relabellings by (feature, a, b), then swaps by (i, j).
[[nodiscard]] std::vector<StateSymmetry> find_symmetries(const BayesAdaptiveModel& model,
                                                         const SymmetryFinderOptions& options = {});

/// The image under `sym` of the family (output `child`, sorted parent node ids `parents`) of a
/// network with `num_inputs` inputs (n for an action network, 0 for the start network) over
/// nodes of cardinalities `node_cards`: its child, its sorted parents, and for every cell
/// config * card + v of the family's table the cell of the image's table it goes to.
struct FamilyImage {
  /// The image's child (output index).
  int child = 0;
  /// The image's parents (sorted node ids).
  std::vector<int> parents;
  /// For each cell of the family's table, the cell of the image's table.
  std::vector<int> cell_map;
};
void map_family(const StateSymmetry& sym, int num_inputs, int num_state_features,
                std::span<const int> node_cards, int child, std::span<const int> parents,
                FamilyImage& out);

/// The image of a structure (every output's parents relabelled).
[[nodiscard]] bn::TwoSliceStructure map_structure(const StateSymmetry& sym,
                                                  const bn::TwoSliceStructure& s,
                                                  int num_state_features);

}  // namespace fbrl::inference
