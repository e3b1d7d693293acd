#include "fbrl/inference/exact_posterior.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>

#include "fbrl/bn/error.hpp"
#include "fbrl/inference/log_math.hpp"

namespace fbrl::inference {

namespace {

[[noreturn]] void refuse(const std::string& what) {
  throw InvalidArgument("exact_parent_posterior: " + what);
}

// log DM of one row of counts under prior row `alpha` (the chain's conventions: a zero prior
// cell with data is impossible; an all-zero prior row is its a -> 0 limit).
double log_dm_row(std::span<const double> alpha, std::span<const int> counts) {
  double a_total = 0.0;
  int n_total = 0;
  for (std::size_t v = 0; v < alpha.size(); ++v) {
    a_total += alpha[v];
    n_total += counts[v];
  }
  if (n_total == 0) return 0.0;
  if (!(a_total > 0.0)) {
    int nonzero = 0;
    for (int c : counts) nonzero += c > 0 ? 1 : 0;
    return nonzero == 1 ? -std::log(static_cast<double>(alpha.size())) : kLogZero;
  }
  double out = std::lgamma(a_total) - std::lgamma(a_total + n_total);
  for (std::size_t v = 0; v < alpha.size(); ++v) {
    if (counts[v] == 0) continue;
    if (!(alpha[v] > 0.0)) return kLogZero;
    out += std::lgamma(alpha[v] + counts[v]) - std::lgamma(alpha[v]);
  }
  return out;
}

struct VectorHash {
  std::size_t operator()(const std::vector<int>& v) const noexcept {
    std::uint64_t h = 1469598103934665603ULL;
    for (int x : v) {
      h ^= static_cast<std::uint32_t>(x);
      h *= 1099511628211ULL;
    }
    return static_cast<std::size_t>(h);
  }
};

// log M(S) of the file comment for a family with `configs` parent configurations and prior
// `prior`, from the per-episode counts.
double log_marginal(const bn::CountTable& prior, const std::vector<std::vector<int>>& episodes,
                    const std::vector<int>& totals, std::size_t max_states) {
  const int configs = prior.num_configs();
  const int k = prior.cardinality();
  const auto width = static_cast<std::size_t>(configs - 1) * static_cast<std::size_t>(k);
  const double log_c = std::log(static_cast<double>(configs));
  std::unordered_map<std::vector<int>, double, VectorHash> states, next;
  states.emplace(std::vector<int>(width, 0), 0.0);
  std::vector<int> key;
  for (const auto& c : episodes) {
    next.clear();
    for (const auto& [n, lp] : states) {
      for (int x = 0; x < configs; ++x) {
        key = n;
        if (x < configs - 1) {
          for (int v = 0; v < k; ++v) key[static_cast<std::size_t>(x * k + v)] += c[v];
        }
        auto [it, fresh] = next.emplace(key, lp - log_c);
        if (!fresh) it->second = log_add(it->second, lp - log_c);
      }
    }
    states.swap(next);
    if (states.size() > max_states) {
      refuse("the dynamic program for " + std::to_string(configs) +
             " parent configurations needs more than " + std::to_string(max_states) +
             " states on this history (raise max_states or lower max_parents)");
    }
  }
  double out = kLogZero;
  std::vector<int> row(static_cast<std::size_t>(k));
  for (const auto& [n, lp] : states) {
    double l = lp;
    std::vector<int> last(totals);
    for (int x = 0; x < configs && l > kLogZero; ++x) {
      for (int v = 0; v < k; ++v) {
        row[static_cast<std::size_t>(v)] =
            x < configs - 1 ? n[static_cast<std::size_t>(x * k + v)] : last[v];
        if (x < configs - 1) last[v] -= row[static_cast<std::size_t>(v)];
      }
      l += log_dm_row(prior.row(x), row);
    }
    out = log_add(out, l);
  }
  return out;
}

}  // namespace

double ExactParentPosterior::edge_probability(int parent) const {
  double p = 0.0;
  for (const auto& s : sets) {
    if (std::find(s.parents.begin(), s.parents.end(), parent) != s.parents.end()) {
      p += s.probability;
    }
  }
  return p;
}

ExactParentPosterior exact_parent_posterior(const BayesAdaptiveModel& model, const History& history,
                                            int action, int output,
                                            const ExactPosteriorOptions& options) {
  const int n = model.num_state_features();
  const int num_outputs = model.num_outputs();
  if (action < 0 || action >= model.num_actions()) refuse("no action " + std::to_string(action));
  if (output < n || output >= num_outputs) {
    refuse("output " + std::to_string(output) + " is not an observation output (" +
           std::to_string(n) + ".." + std::to_string(num_outputs - 1) + ")");
  }
  if (!model.is_learned(action, output)) refuse("the node is not learned");
  if (model.spec().evidence) refuse("the spec conditions on rewards (evidence is on)");
  if (history.num_observation_features() != model.num_observation_features()) {
    refuse("the history's observations do not match the model");
  }
  const bn::StructurePrior& prior = model.spec().structure_prior[action];
  const int node = n + output;  // o's node id
  // The candidate features and the checks of the file comment.
  std::vector<int> candidates;  // node ids n + j
  for (const bn::Edge& e : prior.candidates()) {
    if (e.child == output) candidates.push_back(e.parent);
  }
  for (const bn::Edge& e : prior.required()) {
    if (e.child == output) refuse("the node has a required parent");
  }
  if (candidates.empty()) refuse("the node has no candidate parents");
  if (candidates.size() > 20) refuse("more than 20 candidate parents");
  std::vector<char> feature(static_cast<std::size_t>(n), 0);
  for (int p : candidates) {
    if (p < n || p >= 2 * n) refuse("candidate parent " + std::to_string(p) + " is not f'_j");
    feature[static_cast<std::size_t>(p - n)] = 1;
  }
  const bn::Network& start = model.spec().start;
  for (int j = 0; j < n; ++j) {
    if (!feature[static_cast<std::size_t>(j)]) continue;
    const std::string name = "feature " + model.spec().state_space.variable(j).name;
    if (!start.structure().parents(j).empty()) refuse(name + " has parents in the start network");
    const bn::CountTable& t = start.table(j);
    for (int v = 1; v < t.cardinality(); ++v) {
      if (std::abs(t.count(0, v) - t.count(0, 0)) > 1e-12 * t.total(0)) {
        refuse(name + " does not start uniform");
      }
    }
    for (int i = 0; i < n; ++i) {
      const auto ps = start.structure().parents(i);
      if (std::find(ps.begin(), ps.end(), j) != ps.end()) refuse(name + " is read at the start");
    }
  }
  const auto reads_feature = [&](int parent) {
    if (parent < n) return feature[static_cast<std::size_t>(parent)] != 0;
    if (parent < 2 * n) return feature[static_cast<std::size_t>(parent - n)] != 0;
    return parent == node;  // o itself as a parent
  };
  // identity[a][j]: the known transition of feature j under action a is the identity.
  std::vector<std::vector<char>> identity(static_cast<std::size_t>(model.num_actions()));
  for (int a = 0; a < model.num_actions(); ++a) {
    const bn::StructurePrior& sp = model.spec().structure_prior[a];
    const bn::Network& known = model.known_network(a);
    identity[a].assign(static_cast<std::size_t>(n), 0);
    for (int j = 0; j < num_outputs; ++j) {
      const bool own = j < n && feature[static_cast<std::size_t>(j)];
      if (a == action && j == output) continue;
      if (own) {
        if (model.is_learned(a, j)) refuse("a feature's transition is learned");
        const auto ps = known.structure().parents(j);
        bool id = ps.size() == 1 && ps[0] == j;
        const bn::CountTable& t = known.table(j);
        for (int c = 0; id && c < t.num_configs(); ++c) {
          for (int v = 0; v < t.cardinality(); ++v) {
            if ((v == c) != (t.count(c, v) > 0.0)) id = false;
          }
        }
        identity[a][static_cast<std::size_t>(j)] = id ? 1 : 0;
        continue;
      }
      for (const bn::Edge& e : sp.candidates()) {
        if (e.child == j && reads_feature(e.parent)) {
          refuse("output " + std::to_string(j) + " of action " + std::to_string(a) +
                 " may read a candidate feature");
        }
      }
      for (int p : known.structure().parents(j)) {
        if (reads_feature(p)) {
          refuse("output " + std::to_string(j) + " of action " + std::to_string(a) +
                 " reads a candidate feature");
        }
      }
    }
  }
  // Per-episode counts of o at the a-steps; static features between them.
  const int k = model.observation_cardinalities()[static_cast<std::size_t>(output - n)];
  std::vector<std::vector<int>> episodes;
  std::vector<int> totals(static_cast<std::size_t>(k), 0);
  for (int e = 0; e < history.num_episodes(); ++e) {
    std::vector<int> c(static_cast<std::size_t>(k), 0);
    std::int64_t last = -1;
    for (std::int64_t t = history.episode_begin(e); t < history.episode_end(e); ++t) {
      if (history.action(t) == action) last = t;
    }
    for (std::int64_t t = history.episode_begin(e); t <= last; ++t) {
      const int a = history.action(t);
      if (t < last) {
        for (int j = 0; j < n; ++j) {
          if (feature[static_cast<std::size_t>(j)] && !identity[a][static_cast<std::size_t>(j)]) {
            refuse("episode " + std::to_string(e) + ": action " + std::to_string(a) +
                   " changes a candidate feature before a later step of action " +
                   std::to_string(action));
          }
        }
      }
      if (a == action) {
        const int v = history.observation(t)[static_cast<std::size_t>(output - n)];
        ++c[static_cast<std::size_t>(v)];
        ++totals[static_cast<std::size_t>(v)];
      }
    }
    if (last >= 0) episodes.push_back(std::move(c));
  }
  // Enumerate the admissible parent sets.
  ExactParentPosterior out;
  bn::TwoSliceStructure graph = model.required_structure(action);
  std::map<std::pair<std::vector<double>, int>, double> cache;  // prior table -> log M
  bn::CountTable table;
  const std::uint32_t subsets = std::uint32_t{1} << candidates.size();
  for (std::uint32_t mask = 0; mask < subsets; ++mask) {
    std::vector<int> parents;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      if (mask & (std::uint32_t{1} << i)) parents.push_back(candidates[i]);
    }
    graph.set_parents(output, parents);
    const double log_prior = prior.log_prior(graph);
    if (!(log_prior > kLogZero)) continue;
    if (options.max_parents >= 0 && static_cast<int>(parents.size()) > options.max_parents) {
      out.complete = false;
      continue;
    }
    model.prior_counts(action, output, parents, table);
    std::vector<double> cells;
    for (int c = 0; c < table.num_configs(); ++c) {
      for (double x : table.row(c)) cells.push_back(x);
    }
    auto key = std::make_pair(std::move(cells), table.num_configs());
    auto it = cache.find(key);
    if (it == cache.end()) {
      it = cache.emplace(std::move(key), log_marginal(table, episodes, totals, options.max_states))
               .first;
    }
    out.sets.push_back(ParentSetPosterior{parents, log_prior + it->second, 0.0});
  }
  double total = kLogZero;
  for (const auto& s : out.sets) total = log_add(total, s.log_weight);
  if (!(total > kLogZero)) refuse("the history has probability zero under every parent set");
  for (auto& s : out.sets) s.probability = std::exp(s.log_weight - total);
  std::sort(out.sets.begin(), out.sets.end(), [](const auto& a, const auto& b) {
    return a.probability != b.probability ? a.probability > b.probability : a.parents < b.parents;
  });
  return out;
}

}  // namespace fbrl::inference
