// `fbrl bn learn|compare`, and the order sampler behind `fbrl bn mcmc --sampler order`.
//
//   fbrl bn learn --data D.csv [--method hc|tabu] [--score bdeu|k2|bde] [--ess X] [--prior N.bif]
//                 [--max-parents M] [--restarts R] [--perturbation P] [--tabu-length L]
//                 [--patience K] [--whitelist E] [--blacklist E] [--start S] [--seed X]
//                 [--output F] [--format parents|bif] [--json]
//   fbrl bn compare A B [--data D.csv] [--json]
//
// E is an edge list: one `from -> to` per line (`from to` and `from,to` too), `#` comments. S, A
// and B are BIF files or parent lists. --output is written atomically (a temporary file in the
// same folder, renamed into place).
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "bn_cli_util.hpp"
#include "experiment/results.hpp"

namespace fbrl::apps {
namespace {

using namespace fbrl::bn;

struct LearnOptions {
  std::string data;
  std::string method = "hc";
  std::string score = "bdeu";
  double ess = 1.0;
  std::string prior;
  int max_parents = -1;
  int restarts = 0;
  int perturbation = 1;
  int tabu_length = 10;
  int patience = 10;
  std::string whitelist;
  std::string blacklist;
  std::string start;
  std::uint64_t seed = 1;
  std::string output;
  std::string format;
  bool json = false;
};

struct CompareOptions {
  std::string a;
  std::string b;
  std::string data;
  bool json = false;
};

std::string trim(std::string_view s) {
  std::size_t i = 0, j = s.size();
  while (i < j && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  while (j > i && std::isspace(static_cast<unsigned char>(s[j - 1]))) --j;
  return std::string(s.substr(i, j - i));
}

// Reads `from -> to` lines (also `from to`, `from,to`) into node-id pairs.
std::vector<std::pair<int, int>> read_edge_list(const std::string& path,
                                                const FactoredSpace& space) {
  const std::string text = bn::read_text_file(path);
  std::vector<std::pair<int, int>> edges;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::string rest = trim(line);
    if (rest.empty()) continue;
    std::string from, to;
    if (const auto arrow = rest.find("->"); arrow != std::string::npos) {
      from = trim(std::string_view(rest).substr(0, arrow));
      to = trim(std::string_view(rest).substr(arrow + 2));
    } else {
      for (char& c : rest) {
        if (c == ',') c = ' ';
      }
      std::istringstream words(rest);
      std::string extra;
      words >> from >> to >> extra;
      if (!extra.empty()) to.clear();
    }
    if (from.empty() || to.empty() || to.find_first_of(" \t,") != std::string::npos) {
      throw ParseError(path, number, "expected 'from -> to', got '" + trim(line) + "'");
    }
    const int f = space.find(from), t = space.find(to);
    if (f < 0) throw ParseError(path, number, "unknown variable '" + from + "'");
    if (t < 0) throw ParseError(path, number, "unknown variable '" + to + "'");
    if (f == t) throw ParseError(path, number, "edge from '" + from + "' to itself");
    edges.emplace_back(f, t);
  }
  return edges;
}

// A structure over `space` from a BIF file (its graph; variables must match) or a parent list.
// `source` names where the variables come from in messages ("the data", or a file).
TwoSliceStructure read_structure(const std::string& path, const FactoredSpace& space,
                                 const std::string& source = "the data") {
  const std::string text = bn::read_text_file(path);
  if (!looks_like_bif(path, text)) return parse_parent_list(text, space, path);
  const BayesNet net = parse_bif(text, path);
  if (net.space.num_variables() != space.num_variables()) {
    throw InvalidArgument("'" + path + "' has " + std::to_string(net.space.num_variables()) +
                          " variables but " + source + " has " +
                          std::to_string(space.num_variables()));
  }
  // Same names in any order: rebuild the graph in the data's column order.
  std::vector<int> column(space.num_variables());
  for (int i = 0; i < net.space.num_variables(); ++i) {
    const auto& v = net.space.variable(i);
    const int c = space.find(v.name);
    if (c < 0)
      throw InvalidArgument("'" + path + "': variable '" + v.name + "' is not in " + source);
    if (space.variable(c).cardinality != v.cardinality) {
      throw InvalidArgument("'" + path + "': variable '" + v.name + "' has " +
                            std::to_string(v.cardinality) + " states but " + source + " has " +
                            std::to_string(space.variable(c).cardinality));
    }
    column[i] = c;
  }
  TwoSliceStructure s({},
                      std::vector<int>(space.cardinalities().begin(), space.cardinalities().end()));
  const auto& g = net.network.structure();
  for (int j : g.topological_order()) {
    std::vector<int> ps;
    for (int p : g.parents(j)) ps.push_back(column[p]);
    s.set_parents(column[j], ps);
  }
  return s;
}

nlohmann::ordered_json parents_json(const TwoSliceStructure& s, const FactoredSpace& space) {
  nlohmann::ordered_json parents = nlohmann::ordered_json::object();
  for (int c = 0; c < s.num_outputs(); ++c) {
    auto list = nlohmann::ordered_json::array();
    for (int p : s.parents(c)) list.push_back(space.variable(p).name);
    parents[space.variable(c).name] = list;
  }
  return parents;
}

void run_learn(const LearnOptions& o) {
  std::optional<BayesNet> prior_net;
  if (!o.prior.empty()) prior_net = read_bif(o.prior);
  const Dataset data = read_csv(o.data, prior_net ? &prior_net->space : nullptr);
  const int n = data.num_columns();
  const PriorCounts counts = make_prior(o.score, o.ess, prior_net ? &*prior_net : nullptr);
  BDScore score(data, counts);
  StructurePrior prior(0, n);
  if (o.max_parents >= 0) prior.set_max_in_degree(o.max_parents);
  if (!o.blacklist.empty()) {
    for (const auto& [f, t] : read_edge_list(o.blacklist, data.space)) prior.forbid_edge(f, t);
  }
  if (!o.whitelist.empty()) {
    for (const auto& [f, t] : read_edge_list(o.whitelist, data.space)) {
      if (prior.edge_probability(f, t) == 0.0) {
        throw InvalidArgument("edge " + data.space.variable(f).name + " -> " +
                              data.space.variable(t).name + " is both whitelisted and blacklisted");
      }
      prior.require_edge(f, t);
    }
  }
  std::optional<TwoSliceStructure> start;
  if (!o.start.empty()) start = read_structure(o.start, data.space);
  SearchResult r;
  if (o.method == "hc") {
    HillClimbOptions options;
    options.start = start;
    options.restarts = o.restarts;
    options.perturbation = o.perturbation;
    Rng rng(o.seed);
    r = hill_climb(score, prior, options, rng);
  } else {
    TabuOptions options;
    options.start = start;
    options.tabu_length = o.tabu_length;
    options.patience = o.patience;
    r = tabu_search(score, prior, options);
  }
  std::string format = o.format;
  if (format.empty()) {
    const auto ext = std::filesystem::path(o.output).extension().string();
    format = ext == ".bif" || ext == ".BIF" ? "bif" : "parents";
  }
  const std::string method = o.method == "hc" ? "hill climbing" : "tabu search";
  std::string text;
  if (format == "bif") {
    BayesNet fitted;
    fitted.name = "learned";
    fitted.space = data.space;
    fitted.network = fit_network(data, r.structure, counts);
    text = to_bif(fitted);
  } else {
    text = "# " + method + ", " + o.score + " score " + apps::format(r.score) + "\n" +
           to_parent_list(r.structure, data.space);
  }
  if (!o.output.empty()) write_file_atomically(o.output, text);
  if (o.json) {
    nlohmann::ordered_json j;
    j["method"] = o.method;
    j["score_kind"] = o.score;
    j["score"] = json_number(r.score);
    j["log_posterior"] = json_number(r.objective);
    j["edges"] = r.structure.num_edges();
    j["moves"] = r.moves;
    j["climbs"] = r.climbs;
    j["parents"] = parents_json(r.structure, data.space);
    if (!o.output.empty()) j["output"] = o.output;
    std::cout << j.dump(2) << '\n';
  } else if (o.output.empty()) {
    std::cout << text;
  } else {
    std::cout << "# " << method << ": score " << apps::format(r.score) << ", "
              << r.structure.num_edges() << " edges, written to " << o.output << '\n';
  }
}

void run_compare(const CompareOptions& o) {
  // The variables come from whichever file is BIF, else from the data's header.
  FactoredSpace space;
  bool have_space = false;
  std::string source;
  for (const std::string* path : {&o.a, &o.b}) {
    const std::string text = bn::read_text_file(*path);
    if (looks_like_bif(*path, text)) {
      space = parse_bif(text, *path).space;
      have_space = true;
      source = "'" + *path + "'";
      break;
    }
  }
  if (!o.data.empty()) {
    const Dataset data = read_csv(o.data, have_space ? &space : nullptr);
    space = data.space;
    have_space = true;
    source = "the data ('" + o.data + "')";
  }
  if (!have_space) {
    throw InvalidArgument("compare: two parent lists need --data D.csv to name the variables");
  }
  const TwoSliceStructure a = read_structure(o.a, space, source);
  const TwoSliceStructure b = read_structure(o.b, space, source);
  const StructureDifference d = compare_structures(a, b);
  const int cpdag_shd = cpdag_hamming_distance(a, b);
  const bool equivalent = cpdag_shd == 0;
  if (o.json) {
    nlohmann::ordered_json j;
    j["shd"] = d.shd();
    j["extra"] = d.extra;
    j["missing"] = d.missing;
    j["reversed"] = d.reversed;
    j["cpdag_shd"] = cpdag_shd;
    j["markov_equivalent"] = equivalent;
    j["edges_a"] = a.num_edges();
    j["edges_b"] = b.num_edges();
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::cout << "shd " << d.shd() << " (extra " << d.extra << ", missing " << d.missing
            << ", reversed " << d.reversed << ")\n";
  std::cout << "cpdag shd " << cpdag_shd << '\n';
  std::cout << "markov equivalent " << (equivalent ? "yes" : "no") << '\n';
}

}  // namespace

StructureMcmcResult run_order_sampler(BDScore& score, const StructurePrior& prior,
                                      const StructureMcmcOptions& options, int max_parents,
                                      Rng& rng) {
  if (options.iterations == 0) {
    throw InvalidArgument("--sampler order records nothing with --iterations 0");
  }
  OrderMcmcOptions o;
  o.max_parents = max_parents < 0 ? 3 : max_parents;
  o.iterations = options.iterations;
  o.burn_in = options.burn_in;
  o.thin = options.thin;
  return as_structure_mcmc_result(run_order_mcmc(score, prior, o, rng));
}

void add_bn_learn_commands(CLI::App& bn) {
  auto lo = std::make_shared<LearnOptions>();
  CLI::App* learn =
      bn.add_subcommand("learn", "score-based structure search (hill climbing, tabu)");
  learn->add_option("--data", lo->data, "CSV dataset (header = variable names)")->required();
  learn->add_option("--method", lo->method, "hc (hill climbing) or tabu")
      ->check(CLI::IsMember({"hc", "tabu"}));
  learn->add_option("--score", lo->score, "prior counts: bdeu, k2 or bde")
      ->check(CLI::IsMember({"bdeu", "k2", "bde"}));
  learn->add_option("--ess", lo->ess, "equivalent sample size (bdeu, bde)");
  learn->add_option("--prior", lo->prior, "BIF prior network (bde)");
  learn->add_option("--max-parents", lo->max_parents, "maximum parents per node")
      ->check(whole_number(0, std::numeric_limits<int>::max()));
  learn->add_option("--restarts", lo->restarts, "hc: restarts from the perturbed best graph")
      ->check(whole_number(0, std::numeric_limits<int>::max()));
  learn->add_option("--perturbation", lo->perturbation, "hc: random moves before each restart")
      ->check(whole_number(1, std::numeric_limits<int>::max()));
  learn->add_option("--tabu-length", lo->tabu_length, "tabu: graphs remembered")
      ->check(whole_number(1, std::numeric_limits<int>::max()));
  learn->add_option("--patience", lo->patience, "tabu: moves without a new best before stopping")
      ->check(whole_number(1, std::numeric_limits<int>::max()));
  learn->add_option("--whitelist", lo->whitelist, "edges every result must have ('a -> b' lines)");
  learn->add_option("--blacklist", lo->blacklist, "edges no result may have ('a -> b' lines)");
  learn->add_option("--start", lo->start, "starting graph: BIF or parent list");
  learn->add_option("--seed", lo->seed, "random seed (hc restarts)");
  learn->add_option("--output", lo->output, "write the structure here (atomically)");
  learn
      ->add_option("--format", lo->format,
                   "parents (parent list) or bif (with posterior-mean CPTs); default from the "
                   "--output extension")
      ->check(CLI::IsMember({"parents", "bif"}));
  learn->add_flag("--json", lo->json, "print the score and parents as JSON");
  learn->callback([lo] { run_learn(*lo); });

  auto co = std::make_shared<CompareOptions>();
  CLI::App* compare = bn.add_subcommand("compare", "structural Hamming distance of two structures");
  compare->add_option("A", co->a, "reference structure (BIF or parent list)")->required();
  compare->add_option("B", co->b, "structure compared with it")->required();
  compare->add_option("--data", co->data, "CSV whose header names the variables (parent lists)");
  compare->add_flag("--json", co->json, "print the result as JSON");
  compare->callback([co] { run_compare(*co); });
}

}  // namespace fbrl::apps
