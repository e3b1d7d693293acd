// The JSON prior file of `fbrl run --domain problem.pomdpx --prior prior.json` (the schema is in
// docs/domains.md). Only the syntax is here, in the front end, because the library modules do not
// use nlohmann-json; the meaning is domains::apply_prior_spec.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/prior_spec.hpp"

namespace fbrl::apps::experiment {

/// Reads the prior file at `path` for `domain` (names are resolved against its variables and
/// actions; a "mean_model" PomdpX file is read relative to the prior file's folder). Throws
/// fbrl::InvalidArgument naming the file and the entry for any problem.
[[nodiscard]] domains::PriorSpec read_prior_file(const std::string& path,
                                                 const domains::FactoredDomain& domain);

/// The "mean_model" file a prior file names, resolved against the prior file's folder ("" when it
/// names none). Throws fbrl::InvalidArgument naming the file when it cannot be read.
[[nodiscard]] std::string prior_mean_model_file(const std::string& path);

/// The name a prior file gives node `node` of `domain`: a state feature `x` is "x" (its value
/// now) and "x'" (its next value); an observation feature its name.
[[nodiscard]] std::string prior_node_name(const domains::FactoredDomain& domain, int node);

/// The prior file of `domain`'s learned nodes, with their means inline.
[[nodiscard]] nlohmann::ordered_json prior_file_json(const domains::FactoredDomain& domain);

}  // namespace fbrl::apps::experiment
