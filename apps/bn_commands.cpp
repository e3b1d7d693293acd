#include "commands.hpp"

namespace fbrl::apps {

void add_bn_commands(CLI::App& app) { app.add_subcommand("bn", "Bayes-net tools")->require_subcommand(1); }

}  // namespace fbrl::apps
