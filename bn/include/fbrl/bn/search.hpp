// Score-based structure search: greedy hill climbing with random restarts, and tabu search.
//
// Both maximise the objective BD score(G) + log StructurePrior(G) over the DAGs the prior admits:
// every required edge present, no forbidden edge, at most max_in_degree() parents per node. With
// the default prior (edge probability 1/2 everywhere) the objective is the BD score itself, so a
// whitelist is `require_edge`, a blacklist `forbid_edge` and a parent limit `set_max_in_degree`.
// The moves are add, remove and reverse one edge, scored by a ScoreCache (only the families the
// move touches; only the changed columns recomputed).
//
// Hill climbing takes the best move while it improves the objective by more than
// `min_improvement`, so it stops at a local optimum: no single move improves it by more than
// that. Ties go to the first move in ScoreCache::for_each_move order, so a run is deterministic.
// Each restart perturbs the best structure found so far with `perturbation` random allowed moves
// and climbs again; the best local optimum is kept. There is no guarantee of a global optimum.
//
// Tabu search takes the best move whose resulting graph is not among the last `tabu_length`
// graphs visited, even when it lowers the objective, and stops after `patience` consecutive moves
// without a new best (or when every move leads to a tabu graph). It returns the best graph
// visited.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>

#include "fbrl/bn/random.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"

namespace fbrl::bn {

/// Settings of hill_climb.
struct HillClimbOptions {
  /// Starting graph; default the empty graph. Required edges are added to it; it must then be
  /// admitted by the prior (InvalidArgument otherwise).
  std::optional<TwoSliceStructure> start;
  int restarts = 0;      ///< climbs after the first, each from a perturbed best graph
  int perturbation = 1;  ///< random moves applied before each restart (>= 1 when restarts > 0)
  double min_improvement = 1e-9;  ///< a move must gain more than this (>= 0)
  std::int64_t max_moves = std::numeric_limits<std::int64_t>::max();  ///< per climb
};

/// Settings of tabu_search.
struct TabuOptions {
  std::optional<TwoSliceStructure> start;  ///< as in HillClimbOptions
  int tabu_length = 10;                    ///< graphs remembered (>= 1)
  int patience = 10;                       ///< moves without a new best before stopping (>= 1)
  double min_improvement = 1e-9;           ///< a new best must gain more than this
  /// Moves at most (the climb stops there).
  std::int64_t max_moves = std::numeric_limits<std::int64_t>::max();
};

/// What a search found.
struct SearchResult {
  TwoSliceStructure structure;  ///< the best graph found
  double score = 0.0;           ///< its BD score
  double objective = 0.0;       ///< its BD score + log structure prior
  std::int64_t moves = 0;       ///< moves applied (perturbations included)
  int climbs = 0;               ///< hill climbs run (1 + restarts); 1 for tabu search
};

/// The empty graph over the score's nodes (inputs and outputs as the data's columns).
[[nodiscard]] TwoSliceStructure empty_structure(const BDScore& score);

/// Hill climbing (see the file comment). `rng` draws the restart perturbations only.
[[nodiscard]] SearchResult hill_climb(BDScore& score, const StructurePrior& prior,
                                      const HillClimbOptions& options, Rng& rng);

/// Tabu search (see the file comment). Deterministic.
[[nodiscard]] SearchResult tabu_search(BDScore& score, const StructurePrior& prior,
                                       const TabuOptions& options);

}  // namespace fbrl::bn
