#include "commands.hpp"

namespace fbrl::apps {

void add_experiment_commands(CLI::App& app) { (void)app; }

}  // namespace fbrl::apps
