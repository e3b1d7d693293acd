// Sub-command registration for the `fbrl` front end. Each family of commands lives in its own
// source file and adds itself to the CLI11 application here.
#pragma once

#include <CLI/CLI.hpp>

namespace fbrl::apps {

/// `fbrl bn score|sample|mcmc`: the Bayes-net tools.
void add_bn_commands(CLI::App& app);

/// `fbrl run|reproduce|plot|merge`: the experiment runner.
void add_experiment_commands(CLI::App& app);

}  // namespace fbrl::apps
