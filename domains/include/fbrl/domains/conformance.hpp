// A conformance kit for factored domains: checks any FactoredDomain (the built-in ones or a
// project's own) for the properties the planners and beliefs rely on. It has no test-framework
// dependency: call `check_conformance` and inspect the report, or `require_conformance`, which
// throws fbrl::Error listing every failure. In a GoogleTest test:
//
//   const auto report = fbrl::domains::check_conformance(my_domain);
//   EXPECT_TRUE(report.ok()) << report.to_string();
//
// What is checked (each is one named entry of the report):
//   shape          `validate`: sizes, node layout, the paper's slice restrictions, the true
//                  structure allowed by the structure prior, the proposal's edges are candidates;
//   cpt-rows       every CPT row of the true model, the prior model and the start sums to 1;
//   support        sampling agrees with the probabilities: for every node and parent
//                  configuration (up to a limit) every sampled value has probability > 0, and
//                  every full step sampled along random trajectories has probability > 0;
//   rewards        rewards along the trajectories are finite and span at most reward_range;
//   determinism    two runs with the same seed give exactly the same trajectories;
//   prior          prior counts for the true structure, the prior (required-edges) structure and
//                  a few structures drawn from the structure prior have the right shape, are
//                  finite and non-negative, and every row has a positive total;
//   prior-support  under the true structure, every value the true model can produce has a
//                  positive prior count (else the posterior could never explain real data);
//   tabular        (optional) the flat prior's sizes, row totals and start distribution.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// Settings of the conformance checks.
struct ConformanceOptions {
  std::uint64_t seed = 0x5eed5eedULL;  ///< for every random draw of the kit
  int episodes = 20;                   ///< random-action episodes for support/determinism
  int max_steps = 0;                   ///< per episode; 0 = the domain's horizon
  int samples_per_row = 32;            ///< draws per (node, parent configuration)
  int max_rows_per_node = 2048;        ///< parent configurations checked per node
  int random_structures = 8;           ///< draws from the structure prior whose counts are checked
  double tolerance = 1e-9;             ///< for row sums
  bool check_tabular = true;           ///< also build and check the flat prior
  std::int64_t max_tabular_entries = 5'000'000;  ///< skip the tabular check above this |S|^2|A|
};

/// The result of check_conformance: which checks passed, and a message for each failure.
struct ConformanceReport {
  /// The domain's name.
  std::string domain;
  std::vector<std::string> passed;    ///< names of the checks that passed
  std::vector<std::string> failures;  ///< "check: message" for every failure
  /// No check failed.
  [[nodiscard]] bool ok() const { return failures.empty(); }
  /// A multi-line summary: the domain, then one line per check.
  [[nodiscard]] std::string to_string() const;
};

/// Runs every check; never throws for a failing property (only for std::bad_alloc and the like).
[[nodiscard]] ConformanceReport check_conformance(const FactoredDomain& domain,
                                                  const ConformanceOptions& options = {});

/// Runs every check and throws fbrl::Error with the report when one fails.
void require_conformance(const FactoredDomain& domain, const ConformanceOptions& options = {});

/// The `support` check for one network on its own: for each output and parent configuration (up
/// to max_rows), `samples` draws of CountTable::sample must have positive expected probability.
/// Returns the failures (empty when it conforms). `rng` drives the draws.
[[nodiscard]] std::vector<std::string> check_sampling_support(const bn::Network& network,
                                                              int samples, int max_rows,
                                                              bn::Rng& rng);

/// The `prior` check for one table: shape (configs x cardinality), finite non-negative cells,
/// positive row totals. Returns the failures; `what` prefixes each message.
[[nodiscard]] std::vector<std::string> check_prior_table(const bn::CountTable& table,
                                                         int num_configs, int cardinality,
                                                         const std::string& what);

}  // namespace fbrl::domains
