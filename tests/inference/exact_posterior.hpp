// The exact posterior of a tiny factored Bayes-adaptive model given a history, by enumeration:
// an oracle for the importance-sampling filter and the MH-within-Gibbs reinvigoration.
//
// The target is p(current state, graphs | history) with the CPT parameters integrated out:
//
//   p(G, sequences, history) = p(G) prod_episodes start(s_0)
//                              prod_steps [known CPT entries] [evidence factor]
//                              prod_learned families DM(counts of the family | prior(G)),
//
// where DM is the Dirichlet-multinomial marginal likelihood, computed here directly from the
// Gamma-function ratio (std::lgamma) of the BD score:
//
//   DM = prod_e Gamma(a_e) / Gamma(a_e + N_e) prod_v Gamma(a_ev + N_ev) / Gamma(a_ev),
//
// with a cell of prior 0 contributing 1 without data and 0 with data, and a row of prior total 0
// read as the a -> 0 limit (1 without data, 1/K when its data share one value, 0 otherwise).
// Every joint state sequence of every non-empty episode and every combination of per-action
// graphs admitted by the structure priors is enumerated, so keep it tiny: |S|^(sum of episode
// lengths + 1) sequences times the number of graphs.
//
// The current state is the last state of the last episode, or a start draw (independent of the
// rest) when the last episode is empty. This file deliberately re-derives everything (counting,
// CPT lookups, the score) instead of calling the code under test; only the spec's callbacks
// (prior counts, evidence) and the networks' structures are shared.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/table.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"

namespace fbrl::testing {

/// One combination of per-action graphs and its (unnormalised) log prior.
struct GraphSet {
  std::vector<bn::TwoSliceStructure> graphs;
  double log_prior = 0.0;
};

/// Every combination of per-action graphs the structure priors admit: the required edges plus
/// each subset of the candidate edges (acyclic and within the in-degree bound).
inline std::vector<GraphSet> enumerate_graph_sets(const inference::BayesAdaptiveModel& model) {
  std::vector<std::vector<bn::TwoSliceStructure>> per_action(model.num_actions());
  for (int a = 0; a < model.num_actions(); ++a) {
    const auto& prior = model.spec().structure_prior[a];
    const auto candidates = prior.candidates();
    if (candidates.size() > 16)
      throw std::invalid_argument("too many candidate edges to enumerate");
    for (std::uint32_t mask = 0; mask < (1u << candidates.size()); ++mask) {
      std::vector<std::vector<int>> parents(model.num_outputs());
      for (const auto& e : prior.required()) parents[e.child].push_back(e.parent);
      for (std::size_t c = 0; c < candidates.size(); ++c) {
        if (mask & (1u << c)) parents[candidates[c].child].push_back(candidates[c].parent);
      }
      bn::TwoSliceStructure s = model.empty_structure();
      bool ok = true;
      for (int j = 0; j < model.num_outputs() && ok; ++j) {
        try {
          s.set_parents(j, parents[j]);
        } catch (const std::exception&) {
          ok = false;
        }
      }
      if (ok && prior.admits(s)) per_action[a].push_back(std::move(s));
    }
  }
  std::vector<GraphSet> out(1);
  for (int a = 0; a < model.num_actions(); ++a) {
    std::vector<GraphSet> next;
    for (const auto& partial : out) {
      for (const auto& g : per_action[a]) {
        GraphSet gs = partial;
        gs.graphs.push_back(g);
        gs.log_prior += model.spec().structure_prior[a].log_prior(g);
        next.push_back(std::move(gs));
      }
    }
    out = std::move(next);
  }
  return out;
}

/// The index in `sets` of the graphs of a particle (or of a list of graphs); -1 when absent.
inline int graph_set_index(const std::vector<GraphSet>& sets,
                           std::span<const bn::TwoSliceStructure> graphs) {
  for (std::size_t i = 0; i < sets.size(); ++i) {
    bool same = true;
    for (std::size_t a = 0; a < graphs.size() && same; ++a) same = sets[i].graphs[a] == graphs[a];
    if (same) return static_cast<int>(i);
  }
  return -1;
}
inline int graph_set_index(const std::vector<GraphSet>& sets,
                           const inference::BayesAdaptiveParticle& x) {
  std::vector<bn::TwoSliceStructure> g;
  for (int a = 0; a < x.num_actions(); ++a) g.push_back(x.graph(a));
  return graph_set_index(sets, g);
}

/// Total-variation distance 0.5 sum |p - q|.
inline double total_variation(std::span<const double> p, std::span<const double> q) {
  double d = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) d += std::abs(p[i] - q[i]);
  return 0.5 * d;
}

/// A 5-sigma bound on the total-variation distance between the exact p and an estimate whose
/// cell k has an error of variance variances[k]. For independent normal cell errors with sd s_k,
/// TV = 0.5 sum |e_k| has mean 0.5 sqrt(2/pi) sum s_k and variance 0.25 (1 - 2/pi) sum s_k^2;
/// the bound is mean + 5 sd.
inline double variance_tv_bound(std::span<const double> variances) {
  double sum_s = 0.0, sum_s2 = 0.0;
  for (double var : variances) {
    sum_s += std::sqrt(var);
    sum_s2 += var;
  }
  const double pi = 3.14159265358979323846;
  return 0.5 * std::sqrt(2.0 / pi) * sum_s + 2.5 * std::sqrt((1.0 - 2.0 / pi) * sum_s2);
}

/// variance_tv_bound for an estimate from `total` correlated draws (weighted resampled
/// particles, chain states) whose cell variances are design p_k (1 - p_k) / total: `design` is
/// the variance inflation over independent draws (the design effect).
inline double design_effect_tv_bound(std::span<const double> p, double total, double design) {
  std::vector<double> variances;
  variances.reserve(p.size());
  for (double q : p) variances.push_back(design * q * (1.0 - q) / total);
  return variance_tv_bound(variances);
}

/// log DM of one family's counts (row-major [config][value]) under prior counts.
inline double exact_log_dm(const bn::CountTable& prior, const std::vector<double>& counts) {
  const double neg_inf = -std::numeric_limits<double>::infinity();
  const int k = prior.cardinality();
  double s = 0.0;
  for (int e = 0; e < prior.num_configs(); ++e) {
    double a_e = 0.0, n_e = 0.0;
    int nonzero = 0;
    for (int v = 0; v < k; ++v) {
      a_e += prior.count(e, v);
      n_e += counts[e * k + v];
      nonzero += counts[e * k + v] > 0 ? 1 : 0;
    }
    if (n_e == 0) continue;
    if (a_e == 0) {
      if (nonzero > 1) return neg_inf;
      s += -std::log(static_cast<double>(k));
      continue;
    }
    s += std::lgamma(a_e) - std::lgamma(a_e + n_e);
    for (int v = 0; v < k; ++v) {
      const double a = prior.count(e, v), n = counts[e * k + v];
      if (n == 0) continue;
      if (a == 0) return neg_inf;
      s += std::lgamma(a + n) - std::lgamma(a);
    }
  }
  return s;
}

/// The exact posterior over (graph set, current flat state).
struct ExactPosterior {
  int num_states = 0;
  std::vector<GraphSet> graph_sets;
  /// joint[g * num_states + s] = p(graphs = graph_sets[g], current state = s | history).
  std::vector<double> joint;
  /// log p(history) (up to the graph prior's normalising constant).
  double log_evidence = 0.0;

  [[nodiscard]] double graph_marginal(int g) const {
    double p = 0.0;
    for (int s = 0; s < num_states; ++s) p += joint[g * num_states + s];
    return p;
  }
};

namespace detail {
inline double log_add_exp(double a, double b) {
  if (a < b) std::swap(a, b);
  if (a == -std::numeric_limits<double>::infinity()) return a;
  return a + std::log1p(std::exp(b - a));
}
inline double expected_cpt(const bn::CountTable& t, int config, int value) {
  const double total = t.total(config);
  return total > 0 ? t.count(config, value) / total : 1.0 / t.cardinality();
}
}  // namespace detail

inline ExactPosterior exact_posterior(const inference::BayesAdaptiveModel& model,
                                      const inference::History& history) {
  const double neg_inf = -std::numeric_limits<double>::infinity();
  const int n = model.num_state_features();
  const int m = model.num_observation_features();
  const int A = model.num_actions();
  const auto cards = model.state_cardinalities();
  int S = 1;
  for (int c : cards) S *= c;
  const auto decode = [&](int s, int* out) {
    for (int i = n - 1; i >= 0; --i) {
      out[i] = s % cards[i];
      s /= cards[i];
    }
  };

  ExactPosterior result;
  result.num_states = S;
  result.graph_sets = enumerate_graph_sets(model);
  const int G = static_cast<int>(result.graph_sets.size());

  // Slots: the hidden states of the non-empty episodes.
  struct Ep {
    std::int64_t begin;
    int steps;
    int slot;
  };
  std::vector<Ep> eps;
  int slots = 0;
  for (int e = 0; e < history.num_episodes(); ++e) {
    const int T = static_cast<int>(history.episode_length(e));
    if (T == 0) continue;
    eps.push_back({history.episode_begin(e), T, slots});
    slots += T + 1;
  }
  const bool last_empty =
      history.num_episodes() == 0 || history.episode_length(history.num_episodes() - 1) == 0;

  // Start distribution over flat states.
  std::vector<double> start(S);
  {
    std::vector<int> v(n);
    for (int s = 0; s < S; ++s) {
      decode(s, v.data());
      double p = 1.0;
      const auto& st = model.spec().start.structure();
      for (int j = 0; j < n; ++j) {
        p *= detail::expected_cpt(model.spec().start.table(j), st.parent_config(j, v), v[j]);
      }
      start[s] = p;
    }
  }

  // Known (unlearned) tables: fixed parents = the required graph.
  std::vector<bn::Network> known;
  for (int a = 0; a < A; ++a) known.push_back(model.prior_network(a, model.required_structure(a)));

  // Prior tables per (action, output, parents), computed on demand.
  std::map<std::pair<int, std::vector<int>>, bn::CountTable> priors;
  const auto prior_of = [&](int a, int j, std::span<const int> ps) -> const bn::CountTable& {
    auto key = std::make_pair(a * 1000 + j, std::vector<int>(ps.begin(), ps.end()));
    auto it = priors.find(key);
    if (it == priors.end()) {
      bn::CountTable t;
      model.prior_counts(a, j, ps, t);
      it = priors.emplace(std::move(key), std::move(t)).first;
    }
    return it->second;
  };

  // Every distinct learned family (action, output, parents) of any graph set gets an id; each
  // graph set lists the ids of its families, so the enumeration needs no lookups.
  struct Family {
    int action;
    int output;
    std::vector<int> parents;
    const bn::CountTable* prior;
  };
  std::vector<Family> families;
  std::vector<std::vector<int>> family_ids(G);
  for (int gi = 0; gi < G; ++gi) {
    for (int a = 0; a < A; ++a) {
      for (int j : model.learned_outputs(a)) {
        const auto ps = result.graph_sets[gi].graphs[a].parents(j);
        int id = -1;
        for (std::size_t f = 0; f < families.size() && id < 0; ++f) {
          if (families[f].action == a && families[f].output == j &&
              std::equal(ps.begin(), ps.end(), families[f].parents.begin(),
                         families[f].parents.end())) {
            id = static_cast<int>(f);
          }
        }
        if (id < 0) {
          id = static_cast<int>(families.size());
          families.push_back({a, j, std::vector<int>(ps.begin(), ps.end()), &prior_of(a, j, ps)});
        }
        family_ids[gi].push_back(id);
      }
    }
  }

  std::vector<double> log_joint(static_cast<std::size_t>(G) * S, neg_inf);
  std::vector<int> seq(slots, 0);
  // Decoded nodes [s, s', o] of every step of the joint sequence, and its action.
  std::vector<int> nodes;
  std::vector<int> node_action;
  std::vector<int> node(2 * n + m);
  const std::int64_t total_seqs = [&] {
    std::int64_t t = 1;
    for (int i = 0; i < slots; ++i) t *= S;
    return t;
  }();
  std::vector<double> counts;
  std::vector<double> family_score(families.size());

  for (std::int64_t idx = 0; idx < total_seqs; ++idx) {
    {
      std::int64_t r = idx;
      for (int i = slots - 1; i >= 0; --i) {
        seq[i] = static_cast<int>(r % S);
        r /= S;
      }
    }
    // Graph-independent part, and the decoded steps.
    double base = 0.0;
    nodes.clear();
    node_action.clear();
    for (const auto& ep : eps) {
      base += std::log(start[seq[ep.slot]]);
      for (int i = 1; i <= ep.steps && base > neg_inf; ++i) {
        const std::int64_t g = ep.begin + i - 1;
        const int a = history.action(g);
        decode(seq[ep.slot + i - 1], node.data());
        decode(seq[ep.slot + i], node.data() + n);
        const auto o = history.observation(g);
        for (int k = 0; k < m; ++k) node[2 * n + k] = o[k];
        const auto& st = known[a].structure();
        for (int j = 0; j < n + m; ++j) {
          if (model.is_learned(a, j)) continue;
          base += std::log(
              detail::expected_cpt(known[a].table(j), st.parent_config(j, node), node[n + j]));
        }
        if (model.spec().evidence) {
          base += std::log(model.spec().evidence(std::span<const int>(node.data(), n), a,
                                                 std::span<const int>(node.data() + n, n),
                                                 history.reward(g), history.terminal(g)));
        }
        nodes.insert(nodes.end(), node.begin(), node.end());
        node_action.push_back(a);
      }
    }
    if (!(base > neg_inf)) continue;
    for (std::size_t f = 0; f < families.size(); ++f) {
      const Family& fam = families[f];
      const int k = fam.prior->cardinality();
      counts.assign(static_cast<std::size_t>(fam.prior->num_configs()) * k, 0.0);
      for (std::size_t t = 0; t < node_action.size(); ++t) {
        if (node_action[t] != fam.action) continue;
        const int* v = nodes.data() + t * (2 * n + m);
        int config = 0;
        for (int p : fam.parents) {
          const int card = p < 2 * n ? cards[p % n] : model.observation_cardinalities()[p - 2 * n];
          config = config * card + v[p];
        }
        counts[static_cast<std::size_t>(config) * k + v[n + fam.output]] += 1.0;
      }
      family_score[f] = exact_log_dm(*fam.prior, counts);
    }
    const int current = last_empty ? -1 : seq[slots - 1];
    for (int gi = 0; gi < G; ++gi) {
      double lp = base + result.graph_sets[gi].log_prior;
      for (int f : family_ids[gi]) lp += family_score[f];
      if (!(lp > neg_inf)) continue;
      if (current >= 0) {
        double& cell = log_joint[static_cast<std::size_t>(gi) * S + current];
        cell = detail::log_add_exp(cell, lp);
      } else {
        for (int s = 0; s < S; ++s) {
          if (start[s] <= 0) continue;
          double& cell = log_joint[static_cast<std::size_t>(gi) * S + s];
          cell = detail::log_add_exp(cell, lp + std::log(start[s]));
        }
      }
    }
  }
  double z = neg_inf;
  for (double v : log_joint) z = detail::log_add_exp(z, v);
  result.log_evidence = z;
  result.joint.assign(log_joint.size(), 0.0);
  if (z > neg_inf) {
    for (std::size_t i = 0; i < log_joint.size(); ++i) result.joint[i] = std::exp(log_joint[i] - z);
  }
  return result;
}

/// exact_posterior memoised by a caller-chosen key (the enumeration is the slow part of the
/// tests; several tests of one executable ask for the same posterior).
inline const ExactPosterior& cached_exact_posterior(const std::string& key,
                                                    const inference::BayesAdaptiveModel& model,
                                                    const inference::History& history) {
  static std::map<std::string, ExactPosterior> cache;
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, exact_posterior(model, history)).first;
  return it->second;
}

// ---- A tiny problem ----------------------------------------------------------------------
//
// Two binary state features f0, f1, one binary observation o, two actions. Node ids: 0 f0,
// 1 f1, 2 f0', 3 f1', 4 o (outputs 0 f0', 1 f1', 2 o).
//   action 0 ("look"): f0' | {f0} and f1' | {f1} required, f0 -> f1' a candidate (p 1/2); o has
//     the candidates f0' (p 1/2) and f1' (p 0.4). Everything is learned.
//   action 1 ("reset"): f0' and f1' have no parents (the transition ignores the state, which
//     exercises the segment split); o has the candidate f0' (p 1/2). f0' and o are learned, f1'
//     is known (uniform).
// Prior counts depend on the parent set the way a domain's would (rows keyed by the informative
// parent, replicated for extra parents). With `zero_counts`, some learned cells are structural
// zeros and some rows are all zero (improper). With `evidence`, the reward of action 0 is f1'
// and action 1 always ends the episode.
struct TinyOptions {
  bool evidence = false;
  bool zero_counts = false;
};

inline inference::BayesAdaptiveSpec tiny_spec(const TinyOptions& options = {}) {
  inference::BayesAdaptiveSpec spec;
  const std::vector<int> two{2, 2};
  spec.state_space = bn::FactoredSpace::from_cardinalities(two, "f");
  spec.observation_space = bn::FactoredSpace::from_cardinalities(std::vector<int>{2}, "o");
  spec.num_actions = 2;
  spec.start = bn::Network(bn::TwoSliceStructure({}, two));
  spec.start.table(0).set_row(0, std::vector<double>{1.0, 1.0});
  spec.start.table(1).set_row(0, std::vector<double>{3.0, 1.0});

  bn::StructurePrior look(2, 3, 0.0, false);
  look.require_edge(0, 0);
  look.require_edge(1, 1);
  look.set_edge_probability(0, 1, 0.5);
  look.set_edge_probability(2, 2, 0.5);
  look.set_edge_probability(3, 2, 0.4);
  bn::StructurePrior reset(2, 3, 0.0, false);
  reset.set_edge_probability(2, 2, 0.5);
  spec.structure_prior = {look, reset};
  spec.learned = {{true, true, true}, {true, false, true}};

  const bool zeros = options.zero_counts;
  spec.prior_counts = [zeros](int a, int j, std::span<const int> parents, bn::CountTable& out) {
    const auto find = [&](int node) {
      for (std::size_t k = 0; k < parents.size(); ++k) {
        if (parents[k] == node) return static_cast<int>(k);
      }
      return -1;
    };
    // Value of the parent at position k in configuration c (first parent most significant,
    // every node binary).
    const auto digit = [&](int c, int k) {
      return (c >> (static_cast<int>(parents.size()) - 1 - k)) & 1;
    };
    for (int c = 0; c < out.num_configs(); ++c) {
      double r0 = 1.0, r1 = 1.0;
      if (a == 0 && j == 0) {
        const int k = find(0);
        r0 = k < 0 ? 2.5 : (digit(c, k) == 0 ? 4.0 : 1.0);
        r1 = 5.0 - r0;
      } else if (a == 0 && j == 1) {
        const int k = find(1);
        r0 = k < 0 ? 2.0 : (digit(c, k) == 0 ? 3.0 : 1.0);
        r1 = 4.0 - r0;
      } else if (a == 0 && j == 2) {
        const int k = find(2);
        if (k >= 0) {
          r0 = digit(c, k) == 0 ? 3.0 : 1.0;
          r1 = 4.0 - r0;
        } else {
          r0 = 2.0;
          r1 = zeros ? 0.0 : 2.0;  // without f0', o = 1 is ruled out
        }
      } else if (a == 1 && j == 0) {
        r0 = zeros ? 0.0 : 2.0;  // with zeros, reset always gives f0' = 1
        r1 = 3.0;
      } else if (a == 1 && j == 1) {
        r0 = r1 = 500.0;
      } else if (a == 1 && j == 2) {
        const int k = find(2);
        if (k >= 0 && digit(c, k) == 1) {
          r0 = 1.0;
          r1 = zeros ? 0.0 : 2.0;
        } else {
          r0 = zeros ? 0.0 : 1.0;  // improper all-zero row with zeros
          r1 = zeros ? 0.0 : 1.0;
        }
      }
      out.set(c, 0, r0);
      out.set(c, 1, r1);
    }
  };
  if (options.evidence) {
    spec.evidence = inference::reward_terminal_evidence(
        [](std::span<const int>, int a, std::span<const int> s_next) {
          return a == 0 ? static_cast<double>(s_next[1]) : 0.0;
        },
        [](std::span<const int>, int a, std::span<const int>) { return a == 1; });
  }
  return spec;
}

/// One step of a tiny history.
struct TinyStep {
  int action;
  int observation;
  double reward = 0.0;
};

/// A history from episodes of steps (terminal set on action-1 steps, as the evidence expects).
inline inference::History make_history(const std::vector<std::vector<TinyStep>>& episodes) {
  inference::History h(1);
  for (const auto& ep : episodes) {
    h.begin_episode();
    for (const auto& st : ep) {
      const int o = st.observation;
      h.add(st.action, inference::Percept{std::span<const int>(&o, 1), st.reward, st.action == 1});
    }
  }
  return h;
}

/// The default tiny history: two episodes, the first ended by a reset.
inline inference::History tiny_history() {
  return make_history({{{0, 0, 0.0}, {0, 0, 1.0}, {1, 1}}, {{0, 1, 1.0}, {0, 1, 1.0}}});
}

}  // namespace fbrl::testing
