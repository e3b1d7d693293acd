#include "fbrl/bn/search.hpp"

#include <cmath>
#include <deque>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/score_cache.hpp"

namespace fbrl::bn {
namespace {

TwoSliceStructure starting_graph(const BDScore& score, const StructurePrior& prior,
                                 const std::optional<TwoSliceStructure>& start) {
  TwoSliceStructure s = start ? *start : empty_structure(score);
  if (s.num_inputs() != prior.num_inputs() || s.num_outputs() != prior.num_outputs()) {
    throw InvalidArgument("structure search: the start graph has " + std::to_string(s.num_nodes()) +
                          " nodes but the prior has " + std::to_string(prior.num_nodes()));
  }
  try {
    prior.add_required_edges(s);
  } catch (const InvalidArgument&) {
    throw InvalidArgument("structure search: the required edges make a cycle with the start graph");
  }
  if (!prior.admits(s)) {
    throw InvalidArgument(
        "structure search: the start graph has a forbidden edge or too many parents");
  }
  return s;
}

// Greedy ascent from the cache's structure. Returns the number of moves made.
std::int64_t climb(ScoreCache& cache, double min_improvement, std::int64_t max_moves) {
  std::int64_t moves = 0;
  while (moves < max_moves) {
    EdgeEdit best{};
    double best_delta = min_improvement;
    bool found = false;
    cache.for_each_move([&](const EdgeEdit& e, double d) {
      if (d > best_delta) {
        best_delta = d;
        best = e;
        found = true;
      }
    });
    if (!found) break;
    cache.apply(best);
    ++moves;
  }
  return moves;
}

void check_common(double min_improvement, std::int64_t max_moves) {
  if (!(min_improvement >= 0.0) || !std::isfinite(min_improvement)) {
    throw InvalidArgument("structure search: min_improvement must be finite and >= 0");
  }
  if (max_moves < 0) throw InvalidArgument("structure search: max_moves must be >= 0");
}

SearchResult result_of(const ScoreCache& cache) {
  SearchResult r;
  r.structure = cache.structure();
  r.score = cache.score();
  r.objective = cache.objective();
  return r;
}

}  // namespace

TwoSliceStructure empty_structure(const BDScore& score) {
  const auto cards = score.cardinalities();
  const int ni = score.num_inputs();
  return TwoSliceStructure(std::vector<int>(cards.begin(), cards.begin() + ni),
                           std::vector<int>(cards.begin() + ni, cards.end()));
}

SearchResult hill_climb(BDScore& score, const StructurePrior& prior,
                        const HillClimbOptions& options, Rng& rng) {
  check_common(options.min_improvement, options.max_moves);
  if (options.restarts < 0) throw InvalidArgument("hill climbing: restarts must be >= 0");
  if (options.restarts > 0 && options.perturbation < 1) {
    throw InvalidArgument("hill climbing: restarts need a perturbation of at least 1 move");
  }
  ScoreCache cache(score, prior, starting_graph(score, prior, options.start));
  std::int64_t moves = climb(cache, options.min_improvement, options.max_moves);
  SearchResult best = result_of(cache);
  std::vector<EdgeEdit> allowed;
  for (int r = 0; r < options.restarts; ++r) {
    cache.reset(best.structure);
    for (int k = 0; k < options.perturbation; ++k) {
      allowed.clear();
      cache.for_each_move([&](const EdgeEdit& e, double) { allowed.push_back(e); });
      if (allowed.empty()) break;
      cache.apply(allowed[static_cast<std::size_t>(rng.below(allowed.size()))]);
      ++moves;
    }
    moves += climb(cache, options.min_improvement, options.max_moves);
    if (cache.objective() > best.objective + options.min_improvement) best = result_of(cache);
  }
  best.moves = moves;
  best.climbs = 1 + options.restarts;
  return best;
}

SearchResult tabu_search(BDScore& score, const StructurePrior& prior, const TabuOptions& options) {
  check_common(options.min_improvement, options.max_moves);
  if (options.tabu_length < 1 || options.patience < 1) {
    throw InvalidArgument("tabu search: tabu_length and patience must be >= 1");
  }
  ScoreCache cache(score, prior, starting_graph(score, prior, options.start));
  const TwoSliceStructure& s = cache.structure();
  const int ni = s.num_inputs(), no = s.num_outputs();
  const auto cells = static_cast<std::size_t>(s.num_nodes()) * static_cast<std::size_t>(no);
  // Zobrist hashing of edge sets: a graph's hash is the XOR of the keys of its edges, so a move's
  // result is hashed in O(1). A hash match is confirmed against the stored adjacency.
  std::vector<std::uint64_t> key(cells);
  Rng key_rng(0x7ab0u);
  for (auto& k : key) k = key_rng();
  auto at = [no](int parent, int child) {
    return static_cast<std::size_t>(parent) * static_cast<std::size_t>(no) +
           static_cast<std::size_t>(child);
  };
  std::vector<char> adj(cells, 0);
  std::uint64_t hash = 0;
  for (int c = 0; c < no; ++c) {
    for (int p : s.parents(c)) {
      adj[at(p, c)] = 1;
      hash ^= key[at(p, c)];
    }
  }
  struct Visited {
    std::uint64_t hash;
    std::vector<char> adj;
  };
  std::deque<Visited> tabu{{hash, adj}};
  // The (one or two) cells a move toggles.
  auto toggled = [&](const EdgeEdit& e, std::size_t out[2]) {
    out[0] = at(e.parent, e.child);
    if (e.kind != EditKind::kReverse) return 1;
    out[1] = at(ni + e.child, e.parent - ni);
    return 2;
  };
  auto is_tabu = [&](const EdgeEdit& e) {
    std::size_t cell[2];
    const int n = toggled(e, cell);
    std::uint64_t h = hash;
    for (int i = 0; i < n; ++i) h ^= key[cell[i]];
    for (const Visited& v : tabu) {
      if (v.hash != h) continue;
      bool same = true;
      for (std::size_t i = 0; i < cells && same; ++i) {
        const bool flip = cell[0] == i || (n == 2 && cell[1] == i);
        same = (adj[i] != 0) != flip ? v.adj[i] != 0 : v.adj[i] == 0;
      }
      if (same) return true;
    }
    return false;
  };
  SearchResult best = result_of(cache);
  std::int64_t moves = 0;
  int since_best = 0;
  while (moves < options.max_moves && since_best < options.patience) {
    EdgeEdit chosen{};
    double chosen_delta = -HUGE_VAL;
    bool found = false;
    cache.for_each_move([&](const EdgeEdit& e, double d) {
      if ((!found || d > chosen_delta) && !is_tabu(e)) {
        chosen = e;
        chosen_delta = d;
        found = true;
      }
    });
    if (!found) break;
    std::size_t cell[2];
    const int n = toggled(chosen, cell);
    for (int i = 0; i < n; ++i) {
      adj[cell[i]] ^= 1;
      hash ^= key[cell[i]];
    }
    cache.apply(chosen);
    ++moves;
    tabu.push_back({hash, adj});
    if (static_cast<int>(tabu.size()) > options.tabu_length) tabu.pop_front();
    if (cache.objective() > best.objective + options.min_improvement) {
      best = result_of(cache);
      since_best = 0;
    } else {
      ++since_best;
    }
  }
  best.moves = moves;
  best.climbs = 1;
  return best;
}

}  // namespace fbrl::bn
