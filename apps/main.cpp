// `fbrl`: the command-line front end. Every failure becomes one line on stderr and exit code 2.
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "fbrl/bn/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"fbrl: Bayesian reinforcement learning in factored POMDPs"};
  app.require_subcommand(1);
  app.set_version_flag("--version", FBRL_VERSION_STRING);
  fbrl::apps::add_bn_commands(app);
  fbrl::apps::add_experiment_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "fbrl: error: %s\n", e.what());
    return 2;
  } catch (const fbrl::Error& e) {
    std::fprintf(stderr, "fbrl: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fbrl: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
