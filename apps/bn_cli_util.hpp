// Helpers shared by the `fbrl bn` sub-commands (bn_commands.cpp, bn_learn_commands.cpp).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "fbrl/bn/bn.hpp"

namespace fbrl::apps {

/// `fbrl bn learn|compare` (bn_learn_commands.cpp), added to the `bn` sub-command.
void add_bn_learn_commands(CLI::App& bn);

/// Is the text a BIF file (a .bif name, or a first word network/variable/probability)? Otherwise
/// it is read as a parent list.
[[nodiscard]] bool looks_like_bif(const std::string& path, const std::string& text);

/// The prior counts of --score bdeu|k2|bde; bde needs a prior network (InvalidArgument without).
[[nodiscard]] bn::PriorCounts make_prior(const std::string& kind, double ess,
                                         const bn::BayesNet* prior_net);

/// A CLI11 check: the value is a whole number from `lo` to `hi` (checked on the text, so a value
/// too large for the option's type is named with its range instead of "Could not convert").
[[nodiscard]] CLI::Validator whole_number(long long lo, long long hi);
/// A CLI11 check: the value is a number > 0.
[[nodiscard]] CLI::Validator positive_number();

/// A score with six decimals, "-inf" for an impossible structure.
[[nodiscard]] std::string format(double v);

/// A JSON number, or null for a non-finite value (JSON has no infinity).
[[nodiscard]] nlohmann::ordered_json json_number(double v);

/// Order MCMC for `fbrl bn mcmc --sampler order`, reported in the edge sampler's result type: edge
/// posteriors averaged over recorded orders, the best DAG compatible with a recorded order, and
/// the swap proposals' acceptance. `max_parents` < 0 means 3 (order MCMC needs a bound).
[[nodiscard]] bn::StructureMcmcResult run_order_sampler(bn::BDScore& score,
                                                        const bn::StructurePrior& prior,
                                                        const bn::StructureMcmcOptions& options,
                                                        int max_parents, bn::Rng& rng);

}  // namespace fbrl::apps
