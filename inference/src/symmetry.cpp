#include "fbrl/inference/symmetry.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"

namespace fbrl::inference {

namespace {

StateSymmetry identity_symmetry(std::span<const int> cards) {
  StateSymmetry s;
  const auto n = cards.size();
  s.feature_map.resize(n);
  std::iota(s.feature_map.begin(), s.feature_map.end(), 0);
  s.value_map.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.value_map[i].resize(static_cast<std::size_t>(cards[i]));
    std::iota(s.value_map[i].begin(), s.value_map[i].end(), 0);
  }
  return s;
}

// The node a node id of a network with `ni` inputs maps to, and the value map of that node
// (null for an observation node: identity).
int map_node(const StateSymmetry& sym, int ni, int n, int node) {
  if (node < ni) return sym.feature_map[static_cast<std::size_t>(node)];
  const int j = node - ni;
  return j < n ? ni + sym.feature_map[static_cast<std::size_t>(j)] : node;
}
const std::vector<int>* node_values(const StateSymmetry& sym, int ni, int n, int node) {
  if (node < ni) return &sym.value_map[static_cast<std::size_t>(node)];
  const int j = node - ni;
  return j < n ? &sym.value_map[static_cast<std::size_t>(j)] : nullptr;
}

constexpr double kTolerance = 1e-12;

// The tables of `outputs` of `net` (ni inputs) are mapped onto the tables of `net` itself.
bool network_invariant(const StateSymmetry& sym, const bn::Network& net, int ni, int n,
                       std::span<const int> outputs) {
  const auto& st = net.structure();
  FamilyImage image;
  for (int c : outputs) {
    map_family(sym, ni, n, st.cardinalities(), c, st.parents(c), image);
    const auto target = st.parents(image.child);
    if (!std::equal(target.begin(), target.end(), image.parents.begin(), image.parents.end())) {
      return false;
    }
    const bn::CountTable& from = net.table(c);
    const bn::CountTable& to = net.table(image.child);
    const int card = from.cardinality();
    for (int config = 0; config < from.num_configs(); ++config) {
      for (int v = 0; v < card; ++v) {
        const int cell = image.cell_map[static_cast<std::size_t>(config) * card + v];
        if (std::abs(from.expected(config, v) - to.expected(cell / card, cell % card)) >
            kTolerance) {
          return false;
        }
      }
    }
  }
  return true;
}

bool invariant(const StateSymmetry& sym, const BayesAdaptiveModel& model,
               const SymmetryFinderOptions& options) {
  const int n = model.num_state_features();
  const int outputs = model.num_outputs();
  const auto& spec = model.spec();
  // The start distribution: a network without inputs over the state features.
  std::vector<int> all(static_cast<std::size_t>(n));
  std::iota(all.begin(), all.end(), 0);
  if (!network_invariant(sym, spec.start, 0, n, all)) return false;
  std::vector<int> known;
  for (int a = 0; a < model.num_actions(); ++a) {
    known.clear();
    for (int c = 0; c < outputs; ++c) {
      const int image = c < n ? sym.feature_map[static_cast<std::size_t>(c)] : c;
      if (model.is_learned(a, c) != model.is_learned(a, image)) return false;
      if (!model.is_learned(a, c)) known.push_back(c);
    }
    if (!network_invariant(sym, model.known_network(a), n, n, known)) return false;
    const bn::StructurePrior& prior = spec.structure_prior[static_cast<std::size_t>(a)];
    for (int p = 0; p < prior.num_nodes(); ++p) {
      for (int c = 0; c < outputs; ++c) {
        const int pc = c < n ? sym.feature_map[static_cast<std::size_t>(c)] : c;
        if (prior.edge_probability(p, c) != prior.edge_probability(map_node(sym, n, n, p), pc)) {
          return false;
        }
      }
    }
  }
  if (spec.evidence && !options.evidence_probes.empty()) {
    const auto cards = model.state_cardinalities();
    double states = 1.0;
    for (int k : cards) states *= k;
    const double transitions = states * states * model.num_actions();
    const bool all_of_them = transitions <= options.evidence_samples;
    const auto count = all_of_them ? static_cast<std::int64_t>(transitions)
                                   : static_cast<std::int64_t>(options.evidence_samples);
    bn::Rng rng(options.seed);
    std::vector<int> s(static_cast<std::size_t>(n)), s2(s), ts(s), ts2(s);
    for (std::int64_t t = 0; t < count; ++t) {
      int a = 0;
      if (all_of_them) {
        std::int64_t rest = t;
        for (int i = 0; i < n; ++i) {
          s[i] = static_cast<int>(rest % cards[i]);
          rest /= cards[i];
        }
        for (int i = 0; i < n; ++i) {
          s2[i] = static_cast<int>(rest % cards[i]);
          rest /= cards[i];
        }
        a = static_cast<int>(rest);
      } else {
        for (int i = 0; i < n; ++i) {
          s[i] = static_cast<int>(rng.below(static_cast<std::uint64_t>(cards[i])));
          s2[i] = static_cast<int>(rng.below(static_cast<std::uint64_t>(cards[i])));
        }
        a = static_cast<int>(rng.below(static_cast<std::uint64_t>(model.num_actions())));
      }
      sym.apply(s, ts);
      sym.apply(s2, ts2);
      for (const EvidenceProbe& probe : options.evidence_probes) {
        if (spec.evidence(s, a, s2, probe.reward, probe.terminal) !=
            spec.evidence(ts, a, ts2, probe.reward, probe.terminal)) {
          return false;
        }
      }
    }
  }
  return true;
}

}  // namespace

std::string StateSymmetry::describe(const bn::FactoredSpace& space) const {
  if (kind == Kind::swap_features) {
    return "swap " + space.variable(first).name + "<->" + space.variable(second).name;
  }
  const bn::Variable& v = space.variable(feature);
  return "relabel " + v.name + " " + v.state_name(first) + "<->" + v.state_name(second);
}

StateSymmetry relabel_values_symmetry(std::span<const int> cardinalities, int feature, int a,
                                      int b) {
  const int n = static_cast<int>(cardinalities.size());
  if (feature < 0 || feature >= n || a < 0 || b < 0 || a == b ||
      a >= cardinalities[static_cast<std::size_t>(feature)] ||
      b >= cardinalities[static_cast<std::size_t>(feature)]) {
    throw InvalidArgument("relabel_values_symmetry: feature " + std::to_string(feature) +
                          ", values " + std::to_string(a) + " and " + std::to_string(b) +
                          " are not two distinct values of a feature");
  }
  StateSymmetry s = identity_symmetry(cardinalities);
  s.kind = StateSymmetry::Kind::relabel_values;
  s.feature = feature;
  s.first = std::min(a, b);
  s.second = std::max(a, b);
  std::swap(s.value_map[static_cast<std::size_t>(feature)][static_cast<std::size_t>(a)],
            s.value_map[static_cast<std::size_t>(feature)][static_cast<std::size_t>(b)]);
  return s;
}

StateSymmetry swap_features_symmetry(std::span<const int> cardinalities, int i, int j) {
  const int n = static_cast<int>(cardinalities.size());
  if (i < 0 || j < 0 || i >= n || j >= n || i == j ||
      cardinalities[static_cast<std::size_t>(i)] != cardinalities[static_cast<std::size_t>(j)]) {
    throw InvalidArgument("swap_features_symmetry: features " + std::to_string(i) + " and " +
                          std::to_string(j) + " are not two distinct features of equal size");
  }
  StateSymmetry s = identity_symmetry(cardinalities);
  s.kind = StateSymmetry::Kind::swap_features;
  s.feature = -1;
  s.first = std::min(i, j);
  s.second = std::max(i, j);
  std::swap(s.feature_map[static_cast<std::size_t>(i)], s.feature_map[static_cast<std::size_t>(j)]);
  return s;
}

void map_family(const StateSymmetry& sym, int num_inputs, int num_state_features,
                std::span<const int> node_cards, int child, std::span<const int> parents,
                FamilyImage& out) {
  const int ni = num_inputs;
  const int n = num_state_features;
  out.child = child < n ? sym.feature_map[static_cast<std::size_t>(child)] : child;
  const std::size_t r = parents.size();
  out.parents.resize(r);
  for (std::size_t k = 0; k < r; ++k) out.parents[k] = map_node(sym, ni, n, parents[k]);
  std::sort(out.parents.begin(), out.parents.end());
  // Strides of the image's parents (first most significant) and, per original parent, the
  // stride of its image.
  std::vector<int> image_stride(r);
  {
    int s = 1;
    for (std::size_t k = r; k-- > 0;) {
      image_stride[k] = s;
      s *= node_cards[static_cast<std::size_t>(out.parents[k])];
    }
  }
  std::vector<int> stride_of(r);
  std::vector<const std::vector<int>*> values(r);
  int configs = 1;
  for (std::size_t k = 0; k < r; ++k) {
    const int image = map_node(sym, ni, n, parents[k]);
    const auto pos = static_cast<std::size_t>(
        std::lower_bound(out.parents.begin(), out.parents.end(), image) - out.parents.begin());
    stride_of[k] = image_stride[pos];
    values[k] = node_values(sym, ni, n, parents[k]);
    configs *= node_cards[static_cast<std::size_t>(parents[k])];
  }
  const int card = node_cards[static_cast<std::size_t>(ni + child)];
  const std::vector<int>* child_values = node_values(sym, ni, n, ni + child);
  out.cell_map.resize(static_cast<std::size_t>(configs) * card);
  for (int config = 0; config < configs; ++config) {
    int rest = config;
    int image_config = 0;
    for (std::size_t k = r; k-- > 0;) {
      const int pc = node_cards[static_cast<std::size_t>(parents[k])];
      const int u = rest % pc;
      rest /= pc;
      image_config += (values[k] ? (*values[k])[static_cast<std::size_t>(u)] : u) * stride_of[k];
    }
    for (int v = 0; v < card; ++v) {
      const int image_v = child_values ? (*child_values)[static_cast<std::size_t>(v)] : v;
      out.cell_map[static_cast<std::size_t>(config) * card + v] = image_config * card + image_v;
    }
  }
}

bn::TwoSliceStructure map_structure(const StateSymmetry& sym, const bn::TwoSliceStructure& s,
                                    int num_state_features) {
  const int ni = s.num_inputs();
  const auto cards = s.cardinalities();
  std::vector<int> in(cards.begin(), cards.begin() + ni);
  std::vector<int> out(cards.begin() + ni, cards.end());
  bn::TwoSliceStructure image(std::move(in), std::move(out));
  for (int c = 0; c < s.num_outputs(); ++c) {
    const int child = c < num_state_features ? sym.feature_map[static_cast<std::size_t>(c)] : c;
    std::vector<int> parents;
    for (int p : s.parents(c)) parents.push_back(map_node(sym, ni, num_state_features, p));
    std::sort(parents.begin(), parents.end());
    image.set_parents(child, std::move(parents));
  }
  return image;
}

std::vector<StateSymmetry> find_symmetries(const BayesAdaptiveModel& model,
                                           const SymmetryFinderOptions& options) {
  const auto cards = model.state_cardinalities();
  const int n = model.num_state_features();
  std::vector<StateSymmetry> found;
  for (int f = 0; f < n; ++f) {
    const int k = cards[static_cast<std::size_t>(f)];
    if (k > options.max_relabel_cardinality) continue;
    for (int a = 0; a < k; ++a) {
      for (int b = a + 1; b < k; ++b) {
        StateSymmetry s = relabel_values_symmetry(cards, f, a, b);
        if (invariant(s, model, options)) found.push_back(std::move(s));
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (cards[static_cast<std::size_t>(i)] != cards[static_cast<std::size_t>(j)]) continue;
      StateSymmetry s = swap_features_symmetry(cards, i, j);
      if (invariant(s, model, options)) found.push_back(std::move(s));
    }
  }
  return found;
}

}  // namespace fbrl::inference
