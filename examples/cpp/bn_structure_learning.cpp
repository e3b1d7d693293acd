// Tutorial: fbrl::bn on its own. Learn the structure of a Bayes net from data it generated.
//
//   example_bn_structure_learning NETWORK.bif [ROWS] [SEED]
//
// The steps, each a few calls of the bn module and nothing else (the program links fbrl::bn
// alone):
//   1. read a network in BIF, the format of the bnlearn repository (tests/bn/data/asia.bif);
//   2. draw ROWS complete samples from it (forward sampling in topological order);
//   3. score a few candidate structures with the BD metric (here BDeu, equivalent sample size 1);
//   4. learn a structure by hill climbing on that score;
//   5. compare what was learned with the truth: structural Hamming distance, and the distance
//      between equivalence classes (CPDAGs), since data alone cannot orient every edge.
// The exit status is 1 when the learned graph scores far below the truth (a failed search), 2 on
// bad input.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <span>
#include <string>
#include <vector>

#include "fbrl/bn/compare.hpp"
#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/io.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/search.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_prior.hpp"

namespace bn = fbrl::bn;

namespace {

// Prints a structure as one "child <- parents" line per node with parents.
void print_structure(const char* title, const bn::TwoSliceStructure& s,
                     const bn::FactoredSpace& space) {
  std::printf("%s (%d edges)\n", title, s.num_edges());
  for (int j = 0; j < s.num_outputs(); ++j) {
    const std::span<const int> parents = s.parents(j);
    if (parents.empty()) continue;
    std::printf("  %-8s <-", space.variable(j).name.c_str());
    // A static network has no input nodes, so node id == variable index.
    for (const int p : parents) std::printf(" %s", space.variable(p).name.c_str());
    std::printf("\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s NETWORK.bif [ROWS] [SEED]\n", argv[0]);
    return 2;
  }
  try {
    const std::string path = argv[1];
    const std::int64_t rows = argc > 2 ? std::atoll(argv[2]) : 5000;
    const std::uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 1;

    // 1. A BIF file becomes a BayesNet: the variables (names, states) and a Network whose
    // output node i is variable i. Bad input is a typed fbrl::ParseError with "file:line".
    const bn::BayesNet truth = bn::read_bif(path);
    std::printf("%s: %d variables\n", truth.name.c_str(), truth.space.num_variables());

    // 2. Sample. Every random draw in fbrl comes from an engine passed in explicitly, so the
    // same seed gives the same data on every machine.
    bn::Rng rng(seed);
    bn::Dataset data(truth.space);
    std::vector<int> row(static_cast<std::size_t>(truth.space.num_variables()));
    for (std::int64_t r = 0; r < rows; ++r) {
      truth.network.sample_outputs(row, rng);
      data.add_row(row);
    }
    std::printf("sampled %lld rows\n", static_cast<long long>(data.num_rows()));

    // 3. Score structures. BDScore counts each family once and caches its score; total() is the
    // log marginal likelihood of the data under a structure with its CPTs integrated out.
    bn::BDScore score(data, bn::PriorCounts::bdeu(1.0));
    const bn::TwoSliceStructure& true_graph = truth.network.structure();
    const bn::TwoSliceStructure empty = bn::empty_structure(score);
    const double true_score = score.total(true_graph);
    std::printf("BD score: empty graph %.1f, true graph %.1f\n", score.total(empty), true_score);

    // 4. Hill climbing over DAGs. The structure prior says which edges are allowed (here all,
    // each with probability 1/2, so the objective is the BD score itself); the engine only draws
    // the perturbations of random restarts.
    const bn::StructurePrior prior(0, truth.space.num_variables());
    bn::HillClimbOptions options;
    options.restarts = 2;
    const bn::SearchResult learned = bn::hill_climb(score, prior, options, rng);
    std::printf("hill climbing: %lld moves, BD score %.1f\n", static_cast<long long>(learned.moves),
                learned.score);

    // 5. Compare. Edges the data cannot orient may come out reversed, so the CPDAG distance
    // (between Markov equivalence classes) is the fairer measure.
    print_structure("true structure", true_graph, truth.space);
    print_structure("learned structure", learned.structure, truth.space);
    const bn::StructureDifference d = bn::compare_structures(true_graph, learned.structure);
    const int cpdag_distance = bn::cpdag_hamming_distance(true_graph, learned.structure);
    std::printf(
        "against the truth: %d extra, %d missing, %d reversed (SHD %d); CPDAG distance %d\n",
        d.extra, d.missing, d.reversed, d.shd(), cpdag_distance);

    // The search maximises the score, so it should not end far below the truth's: that would be
    // a search failure. (It may end above it: with finite data a slightly different graph can
    // explain the sample better.) The tests run this with the exit status as the check.
    if (learned.score < true_score - 10.0) {
      std::fprintf(stderr, "the learned graph scores %.1f, far below the truth's %.1f\n",
                   learned.score, true_score);
      return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
