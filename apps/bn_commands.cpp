// `fbrl bn score|sample|mcmc`: the Bayes-net layer on the command line.
//
//   fbrl bn score  --data D.csv --structure S --score bdeu|k2|bde [--ess X] [--prior N.bif]
//   [--json] fbrl bn sample --network N.bif --rows K --seed X [--output F.csv] fbrl bn mcmc --data
//   D.csv --score bdeu|k2|bde [--ess X] [--prior N.bif] --iterations K
//                  --burn-in B --seed X [--max-parents M] [--reverse-probability P] [--json]
//
// S is a BIF file or a plain-text parent list (`child: parent1 parent2`). Every failure is an
// fbrl::Error (caught in main: one line on stderr, exit code 2).
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <new>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "bn_cli_util.hpp"
#include "commands.hpp"
#include "fbrl/bn/bn.hpp"

namespace fbrl::apps {
namespace {

using namespace fbrl::bn;

struct ScoreOptions {
  std::string data;
  std::string structure;
  std::string score = "bdeu";
  double ess = 1.0;
  std::string prior;
  bool json = false;
};

struct SampleOptions {
  std::string network;
  std::int64_t rows = 0;
  std::uint64_t seed = 1;
  std::string output;
  double max_values = 1e9;  // rows x columns: refused above this (a CSV of several GB)
};

struct McmcOptions {
  std::string data;
  std::string score = "bdeu";
  double ess = 1.0;
  std::string prior;
  std::int64_t iterations = 10000;
  std::int64_t burn_in = 1000;
  std::uint64_t seed = 1;
  int max_parents = -1;
  double reverse_probability = 0.2;
  std::string sampler = "edge";
  bool json = false;
};

// `f()`, with out-of-memory as one line saying what was being built and how big it was.
template <class F>
auto building(const std::string& what, F&& f) {
  try {
    return f();
  } catch (const std::bad_alloc&) {
    throw Error("out of memory building " + what);
  }
}

// "the dataset 'F' (N bytes)": what a file is, for building().
std::string file_text(const char* what, const std::string& path) {
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(path, ec);
  return std::string(what) + " '" + path + "' (" +
         (ec ? std::string("? bytes") : std::to_string(bytes) + " bytes") + ")";
}

void run_score(const ScoreOptions& o) {
  const std::string text = read_text_file(o.structure);
  std::optional<BayesNet> structure_net;
  std::optional<BayesNet> prior_net;
  if (!o.prior.empty()) prior_net = read_bif(o.prior);
  if (looks_like_bif(o.structure, text)) structure_net = parse_bif(text, o.structure);
  const BayesNet* schema_net = prior_net ? &*prior_net : structure_net ? &*structure_net : nullptr;
  const Dataset data = building(file_text("the dataset", o.data), [&] {
    return read_csv(o.data, schema_net != nullptr ? &schema_net->space : nullptr);
  });
  if (data.num_rows() == 0)
    std::fprintf(stderr,
                 "fbrl: warning: '%s' has a header but no rows: every structure scores 0 "
                 "(the score of no data)\n",
                 o.data.c_str());
  TwoSliceStructure s;
  if (structure_net) {
    if (!(structure_net->space == data.space)) {
      // Only reachable with --prior: the structure's variables must match the data's.
      throw InvalidArgument("the structure's variables or states differ from the prior network's");
    }
    s = structure_net->network.structure();
  } else {
    s = parse_parent_list(text, data.space, o.structure);
  }
  const BayesNet* bde_net = prior_net ? &*prior_net : structure_net ? &*structure_net : nullptr;
  BDScore score(data, make_prior(o.score, o.ess, bde_net));
  const auto families = score.families(s);
  double total = 0.0;
  for (double f : families) total += f;
  if (o.json) {
    nlohmann::ordered_json j;
    j["score"] = json_number(total);
    j["families"] = nlohmann::ordered_json::object();
    for (int c = 0; c < s.num_outputs(); ++c) {
      j["families"][data.space.variable(c).name] = json_number(families[c]);
    }
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::cout << "score " << format(total) << '\n';
  for (int c = 0; c < s.num_outputs(); ++c) {
    std::cout << "  " << data.space.variable(c).name << " |";
    for (int p : s.parents(c)) std::cout << ' ' << data.space.variable(p).name;
    std::cout << "  " << format(families[c]) << '\n';
  }
}

void run_sample(const SampleOptions& o) {
  if (o.rows < 0) throw InvalidArgument("--rows must be >= 0");
  const BayesNet net = read_bif(o.network);
  const int columns = net.space.num_variables();
  const double values_total = static_cast<double>(o.rows) * columns;
  if (values_total > o.max_values) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "--rows %lld x %d columns = %.4g values, over the limit of %.4g; raise it with "
                  "--max-values",
                  static_cast<long long>(o.rows), columns, values_total, o.max_values);
    throw InvalidArgument(buf);
  }
  // Rows are drawn and written in blocks (memory does not grow with --rows), to a temporary file
  // renamed onto --output at the end: an error or an interrupt leaves nothing at that name.
  std::optional<AtomicFile> file;
  if (!o.output.empty())
    file.emplace(o.output);
  else
    exit_130_on_interrupt();  // to stdout: the same exit code as with --output
  Rng rng(o.seed);
  Dataset block(net.space);
  std::vector<int> values(static_cast<std::size_t>(columns));
  constexpr std::int64_t kBlockRows = 4096;
  std::int64_t left = o.rows;
  bool first = true;
  do {
    const std::int64_t n = std::min(left, kBlockRows);
    block.values.clear();
    for (std::int64_t r = 0; r < n; ++r) {
      net.network.sample_outputs(values, rng);
      block.values.insert(block.values.end(), values.begin(), values.end());
    }
    std::ostringstream csv;
    write_csv(csv, block);
    std::string text = csv.str();
    if (!first) text.erase(0, text.find('\n') + 1);  // the header once
    if (file)
      file->write(text);
    else
      std::cout << text;
    first = false;
    left -= n;
  } while (left > 0);
  if (file) {
    file->commit();
  } else {
    std::cout.flush();
    if (!std::cout) throw Error("error writing the samples to stdout");
  }
}

void run_mcmc(const McmcOptions& o) {
  if (o.iterations < 0 || o.burn_in < 0) {
    throw InvalidArgument("--iterations and --burn-in must be >= 0");
  }
  std::optional<BayesNet> prior_net;
  if (!o.prior.empty()) prior_net = read_bif(o.prior);
  const Dataset data = building(file_text("the dataset", o.data), [&] {
    return read_csv(o.data, prior_net ? &prior_net->space : nullptr);
  });
  const int n = data.num_columns();
  BDScore score(data, make_prior(o.score, o.ess, prior_net ? &*prior_net : nullptr));
  StructurePrior prior(0, n);
  if (o.max_parents >= 0) prior.set_max_in_degree(o.max_parents);
  TwoSliceStructure start(
      {}, std::vector<int>(data.space.cardinalities().begin(), data.space.cardinalities().end()));
  StructureMcmcOptions options;
  options.iterations = o.iterations;
  options.burn_in = o.burn_in;
  options.reverse_probability = o.reverse_probability;
  Rng rng(o.seed);
  const auto result = building(
      "the structure MCMC of " + std::to_string(n) + " variables x " +
          std::to_string(data.num_rows()) + " rows",
      [&] {
        return o.sampler == "order" ? run_order_sampler(score, prior, options, o.max_parents, rng)
                                    : run_structure_mcmc(score, prior, start, options, rng);
      });
  struct EdgeProb {
    int from, to;
    double p;
  };
  // The edges seen in at least one sample after burn-in (probability > 0), in both output modes.
  std::vector<EdgeProb> edges;
  for (int c = 0; c < n; ++c) {
    for (int p = 0; p < n; ++p) {
      if (p != c && result.edge(p, c) > 0.0) edges.push_back({p, c, result.edge(p, c)});
    }
  }
  std::stable_sort(edges.begin(), edges.end(),
                   [](const EdgeProb& a, const EdgeProb& b) { return a.p > b.p; });
  const double best_score = score.total(result.best);
  const auto& names = data.space;
  if (o.json) {
    nlohmann::ordered_json j;
    j["sampler"] = o.sampler;
    j["iterations"] = o.iterations;
    j["burn_in"] = o.burn_in;
    j["acceptance_rate"] = result.acceptance_rate();
    j["edges"] = nlohmann::ordered_json::array();
    for (const auto& e : edges) {
      j["edges"].push_back({{"from", names.variable(e.from).name},
                            {"to", names.variable(e.to).name},
                            {"probability", e.p}});
    }
    nlohmann::ordered_json parents = nlohmann::ordered_json::object();
    for (int c = 0; c < n; ++c) {
      auto list = nlohmann::ordered_json::array();
      for (int p : result.best.parents(c)) list.push_back(names.variable(p).name);
      parents[names.variable(c).name] = list;
    }
    j["best"] = {{"score", json_number(best_score)},
                 {"log_posterior", json_number(result.best_log_posterior)},
                 {"parents", parents}};
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::cout << "# " << (o.sampler == "order" ? "order" : "structure") << " MCMC: " << o.iterations
            << " iterations after " << o.burn_in << " burn-in, acceptance rate "
            << format(result.acceptance_rate()) << '\n';
  std::cout << "# posterior edge probabilities (from -> to), edges with probability > 0\n";
  for (const auto& e : edges) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4f", e.p);
    std::cout << buf << "  " << names.variable(e.from).name << " -> " << names.variable(e.to).name
              << '\n';
  }
  std::cout << "# best structure found: score " << format(best_score) << '\n';
  std::cout << to_parent_list(result.best, names);
}

}  // namespace

void add_bn_commands(CLI::App& app) {
  CLI::App* bn = app.add_subcommand("bn", "Bayes-net tools: score, sample, structure MCMC");
  bn->require_subcommand(1);

  auto score_opts = std::make_shared<ScoreOptions>();
  CLI::App* score = bn->add_subcommand("score", "BD score of a structure on a CSV dataset");
  score->add_option("--data", score_opts->data, "CSV dataset (header = variable names)")
      ->required();
  score
      ->add_option("--structure", score_opts->structure,
                   "BIF network or parent list ('child: parent1 parent2' per line)")
      ->required();
  score->add_option("--score", score_opts->score, "prior counts: bdeu, k2 or bde")
      ->check(CLI::IsMember({"bdeu", "k2", "bde"}));
  score->add_option("--ess", score_opts->ess, "equivalent sample size (bdeu, bde)");
  score->add_option("--prior", score_opts->prior,
                    "BIF prior network for bde (default: the structure, if BIF)");
  score->add_flag("--json", score_opts->json, "print {\"score\": ..., \"families\": {...}}");
  score->callback([score_opts] { run_score(*score_opts); });

  auto sample_opts = std::make_shared<SampleOptions>();
  CLI::App* sample = bn->add_subcommand("sample", "sample a CSV dataset from a BIF network");
  sample->add_option("--network", sample_opts->network, "BIF network")->required();
  sample->add_option("--rows", sample_opts->rows, "number of rows")->required();
  sample->add_option("--seed", sample_opts->seed, "random seed")
      ->check(whole_number(0, std::numeric_limits<long long>::max()));
  sample->add_option("--output", sample_opts->output,
                     "CSV file to write, atomically (default: stdout)");
  sample
      ->add_option("--max-values", sample_opts->max_values,
                   "refuse more than this many values (rows x columns; default 1e9)")
      ->check(positive_number());
  sample->callback([sample_opts] { run_sample(*sample_opts); });

  auto mcmc_opts = std::make_shared<McmcOptions>();
  CLI::App* mcmc = bn->add_subcommand("mcmc", "structure MCMC: posterior edge probabilities");
  mcmc->add_option("--data", mcmc_opts->data, "CSV dataset")->required();
  mcmc->add_option("--score", mcmc_opts->score, "prior counts: bdeu, k2 or bde")
      ->check(CLI::IsMember({"bdeu", "k2", "bde"}));
  mcmc->add_option("--ess", mcmc_opts->ess, "equivalent sample size (bdeu, bde)");
  mcmc->add_option("--prior", mcmc_opts->prior, "BIF prior network (bde)");
  mcmc->add_option("--iterations", mcmc_opts->iterations, "iterations after burn-in");
  mcmc->add_option("--burn-in", mcmc_opts->burn_in, "iterations discarded first");
  mcmc->add_option("--seed", mcmc_opts->seed, "random seed")
      ->check(whole_number(0, std::numeric_limits<long long>::max()));
  mcmc->add_option("--max-parents", mcmc_opts->max_parents,
                   "maximum parents per node (default: no limit)")
      ->check(whole_number(0, std::numeric_limits<int>::max()));
  mcmc->add_option("--reverse-probability", mcmc_opts->reverse_probability,
                   "chance of an edge-reversal proposal per iteration")
      ->check(CLI::Range(0.0, 1.0));
  mcmc->add_option("--sampler", mcmc_opts->sampler,
                   "edge: single-edge moves over DAGs; order: order MCMC (max parents 3 unless "
                   "--max-parents)")
      ->check(CLI::IsMember({"edge", "order"}));
  mcmc->add_flag("--json", mcmc_opts->json,
                 "print the result as JSON (the same edges as the text: probability > 0)");
  mcmc->callback([mcmc_opts] { run_mcmc(*mcmc_opts); });

  add_bn_learn_commands(*bn);
}

}  // namespace fbrl::apps
