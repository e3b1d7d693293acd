// `fbrl`: the command-line front end. Every failure becomes one line on stderr and exit code 2.
#include <cstdio>
#include <exception>
#include <new>
#include <string>

#include "commands.hpp"
#include "fbrl/bn/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"fbrl: Bayesian reinforcement learning in factored POMDPs"};
  app.require_subcommand(1);
  app.set_version_flag("--version", FBRL_VERSION_STRING);
  fbrl::apps::add_bn_commands(app);
  fbrl::apps::add_experiment_commands(app);
  // A word where a command is expected must name one: CLI11 alone would only say that a command
  // is required, without naming the word it did not know.
  {
    CLI::App* level = &app;
    for (int i = 1; i < argc && level->get_require_subcommand_min() > 0; ++i) {
      const std::string word = argv[i];
      if (word.empty() || word[0] == '-') break;
      CLI::App* sub = nullptr;
      std::string known;
      for (CLI::App* s : level->get_subcommands({})) {
        known += (known.empty() ? "" : ", ") + s->get_name();
        if (s->get_name() == word) sub = s;
      }
      if (sub == nullptr) {
        std::fprintf(stderr, "fbrl: error: unknown command '%s' (known: %s)\n", word.c_str(),
                     known.c_str());
        return 2;
      }
      level = sub;
    }
  }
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
  } catch (const std::bad_alloc&) {
    // The commands turn this into what was being built where they can; this is the last resort.
    std::fprintf(stderr, "fbrl: error: out of memory\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fbrl: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
