#include "fbrl/inference/state_sampler.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <utility>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/table.hpp"

namespace fbrl::inference {

const char* state_sampler_name(StateSamplerKind kind) noexcept {
  switch (kind) {
    case StateSamplerKind::flat:
      return "flat";
    case StateSamplerKind::blocked:
      return "blocked";
    case StateSamplerKind::pgas:
      return "pgas";
    case StateSamplerKind::automatic:
      return "auto";
  }
  return "?";
}

StateSamplerKind parse_state_sampler(std::string_view text) {
  if (text == "flat") return StateSamplerKind::flat;
  if (text == "blocked") return StateSamplerKind::blocked;
  if (text == "pgas") return StateSamplerKind::pgas;
  if (text == "auto") return StateSamplerKind::automatic;
  throw InvalidArgument("--mcmc-state-sampler: '" + std::string(text) +
                        "' is not one of flat, blocked, pgas, auto");
}

namespace {

// Union-find over features (path halving).
int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

bool has_deterministic_row(const bn::CountTable& t) {
  for (int c = 0; c < t.num_configs(); ++c) {
    if (!(t.total(c) > 0.0)) continue;
    int nonzero = 0;
    for (int v = 0; v < t.cardinality(); ++v) nonzero += t.count(c, v) > 0.0 ? 1 : 0;
    if (nonzero == 1) return true;
  }
  return false;
}

// The state feature a node of a 2-slice network with n state features stands for, or -1 for an
// observation node. Inputs 0..n-1 are x_{t-1}, outputs n..2n-1 are x_t.
int feature_of(int node, int n, bool has_inputs) {
  if (!has_inputs) return node < n ? node : -1;
  return node < 2 * n ? node % n : -1;
}

// log p(x, o [, evidence] | networks) of an episode's sequence, node_ a scratch of 2n + m.
double sequence_log_joint(const bn::Network& start, std::span<const bn::Network> networks,
                          const History& h, const TransitionEvidenceFn& evidence, int n,
                          int episode, std::span<const int> values, std::vector<int>& node) {
  const auto un = static_cast<std::size_t>(n);
  const std::int64_t steps = h.episode_length(episode);
  const std::int64_t g0 = h.episode_begin(episode);
  double lp = 0.0;
  std::copy(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(un), node.begin());
  const auto& st = start.structure();
  for (int j = 0; j < st.num_outputs(); ++j) {
    lp += std::log(start.table(j).expected(st.parent_config(j, node), node[j]));
  }
  for (std::int64_t t = 1; t <= steps && lp > -std::numeric_limits<double>::infinity(); ++t) {
    const std::int64_t g = g0 + t - 1;
    const int a = h.action(g);
    const bn::Network& net = networks[static_cast<std::size_t>(a)];
    const auto& ns = net.structure();
    std::copy(values.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(t - 1) * un),
              values.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(t + 1) * un),
              node.begin());
    const auto o = h.observation(g);
    std::copy(o.begin(), o.end(), node.begin() + static_cast<std::ptrdiff_t>(2 * un));
    for (int j = 0; j < net.num_outputs(); ++j) {
      lp += std::log(net.table(j).expected(ns.parent_config(j, node),
                                           node[static_cast<std::size_t>(ns.output_node(j))]));
    }
    if (evidence) {
      lp += std::log(evidence(std::span<const int>(node.data(), un), a,
                              std::span<const int>(node.data() + un, un), h.reward(g),
                              h.terminal(g)));
    }
  }
  return lp;
}

}  // namespace

std::vector<std::vector<int>> derive_state_blocks(int num_state_features, const bn::Network& start,
                                                  std::span<const bn::Network* const> networks,
                                                  std::span<const int> linked) {
  const int n = num_state_features;
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  const auto merge_family = [&](const bn::Network& net, int output) {
    const auto& st = net.structure();
    const bool inputs = st.num_inputs() > 0;
    const int child = feature_of(st.output_node(output), n, inputs);
    int root = child >= 0 ? find_root(parent, child) : -1;
    for (int p : st.parents(output)) {
      const int f = feature_of(p, n, inputs);
      if (f < 0) continue;
      const int r = find_root(parent, f);
      if (root < 0) {
        root = r;
      } else if (r != root) {
        parent[r] = root;
      }
    }
  };
  for (int j = 0; j < start.num_outputs(); ++j) {
    if (has_deterministic_row(start.table(j))) merge_family(start, j);
  }
  for (const bn::Network* net : networks) {
    if (net == nullptr) continue;
    for (int j = 0; j < net->num_outputs(); ++j) {
      if (has_deterministic_row(net->table(j))) merge_family(*net, j);
    }
  }
  for (int f : linked) {
    if (f < 0 || f >= n) {
      throw InvalidArgument("derive_state_blocks: linked feature " + std::to_string(f) +
                            " out of range");
    }
    const int r = find_root(parent, f);
    const int r0 = find_root(parent, linked[0]);
    if (r != r0) parent[r] = r0;
  }
  std::vector<std::vector<int>> blocks;
  std::vector<int> index(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    const int r = find_root(parent, i);
    if (index[r] < 0) {
      index[r] = static_cast<int>(blocks.size());
      blocks.emplace_back();
    }
    blocks[static_cast<std::size_t>(index[r])].push_back(i);
  }
  return blocks;
}

std::int64_t block_values(std::span<const int> cardinalities, std::span<const int> block) {
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  std::int64_t k = 1;
  for (int f : block) {
    const std::int64_t c = cardinalities[static_cast<std::size_t>(f)];
    if (k > kMax / c) return kMax;
    k *= c;
  }
  return k;
}

double flat_kernel_nonzeros(std::span<const int> cardinalities,
                            std::span<const bn::Network* const> networks) {
  double states = 1.0;
  for (int c : cardinalities) states *= c;
  if (states > 2147483647.0) return std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(cardinalities.size());
  double total = 0.0;
  for (const bn::Network* net : networks) {
    if (net == nullptr) continue;
    double successors = 1.0;
    for (int j = 0; j < n; ++j) {
      // The most values one row allows (an empty row reads as uniform: all of them).
      const bn::CountTable& t = net->table(j);
      int support = 0;
      for (int c = 0; c < t.num_configs(); ++c) {
        int row = 0;
        for (int v = 0; v < t.cardinality(); ++v) {
          row += !(t.total(c) > 0.0) || t.count(c, v) > 0.0 ? 1 : 0;
        }
        support = std::max(support, row);
      }
      successors *= std::max(support, 1);
    }
    total += states * successors;
  }
  return total;
}

std::vector<std::vector<int>> model_state_blocks(const BayesAdaptiveModel& model) {
  std::vector<const bn::Network*> ptrs;
  for (int a = 0; a < model.num_actions(); ++a) ptrs.push_back(&model.known_network(a));
  std::vector<int> linked;
  if (model.spec().evidence) {
    linked.resize(static_cast<std::size_t>(model.num_state_features()));
    std::iota(linked.begin(), linked.end(), 0);
  }
  return derive_state_blocks(model.num_state_features(), model.spec().start, ptrs, linked);
}

StateSamplerKind choose_state_sampler(const BayesAdaptiveModel& model, StateSamplerKind requested) {
  const auto cards = model.state_cardinalities();
  // The first block above kMaxBlockValues: its features and joint values (0 when none).
  std::size_t worst_features = 0;
  std::int64_t worst = 0;
  const auto blocks_fit = [&] {
    for (const auto& block : model_state_blocks(model)) {
      const std::int64_t k = block_values(cards, block);
      if (k > kMaxBlockValues) {
        worst_features = block.size();
        worst = k;
        return false;
      }
    }
    return true;
  };
  const auto known_networks = [&] {
    std::vector<const bn::Network*> ptrs;
    for (int a = 0; a < model.num_actions(); ++a) ptrs.push_back(&model.known_network(a));
    return ptrs;
  };
  double states = 1.0;
  for (int c : cards) states *= c;
  switch (requested) {
    case StateSamplerKind::flat:
      if (states > 2147483647.0) {
        throw InvalidArgument("--mcmc-state-sampler flat: the model has " + std::to_string(states) +
                              " joint states, above the flat index's 2^31 - 1; use blocked, pgas "
                              "or auto");
      }
      if (const double nnz = flat_kernel_nonzeros(cards, known_networks());
          nnz > kFlatKernelLimit) {
        throw InvalidArgument(
            "--mcmc-state-sampler flat: the joint-state kernels would hold about " +
            std::to_string(static_cast<long long>(nnz)) + " nonzeros (about " +
            std::to_string(static_cast<long long>(nnz * 28.0 / 1048576.0)) +
            " MB per chain), above the limit of 2^23; use blocked, pgas or auto");
      }
      return requested;
    case StateSamplerKind::blocked:
      if (!blocks_fit()) {
        throw InvalidArgument(
            "--mcmc-state-sampler blocked: a block of " + std::to_string(worst_features) +
            " linked state features (deterministic rows" +
            (model.spec().evidence ? std::string(" or rewards as evidence") : std::string()) +
            ") has " +
            (worst == std::numeric_limits<std::int64_t>::max() ? std::string("more than 2^63")
                                                               : std::to_string(worst)) +
            " joint values, above the bound of " + std::to_string(kMaxBlockValues) +
            "; use pgas or auto");
      }
      return requested;
    case StateSamplerKind::pgas:
      return requested;
    case StateSamplerKind::automatic:
      break;
  }
  if (states <= 2147483647.0 &&
      flat_kernel_nonzeros(cards, known_networks()) <= kFlatKernelBudget) {
    return StateSamplerKind::flat;
  }
  return blocks_fit() ? StateSamplerKind::blocked : StateSamplerKind::pgas;
}

// ---- BlockedStateSampler ----------------------------------------------------------------

BlockedStateSampler::BlockedStateSampler(std::span<const int> state_cardinalities,
                                         const bn::Network& start, const History& history,
                                         TransitionEvidenceFn evidence,
                                         std::vector<std::vector<int>> blocks,
                                         std::int64_t max_block_values)
    : n_(static_cast<int>(state_cardinalities.size())),
      m_(history.num_observation_features()),
      cards_(state_cardinalities.begin(), state_cardinalities.end()),
      start_(&start),
      history_(&history),
      evidence_(std::move(evidence)),
      blocks_(std::move(blocks)) {
  block_of_.assign(static_cast<std::size_t>(n_), -1);
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    auto& block = blocks_[b];
    std::sort(block.begin(), block.end());
    if (block.empty()) throw InvalidArgument("BlockedStateSampler: an empty block");
    for (int f : block) {
      if (f < 0 || f >= n_ || block_of_[static_cast<std::size_t>(f)] >= 0) {
        throw InvalidArgument("BlockedStateSampler: the blocks do not partition the " +
                              std::to_string(n_) + " state features (feature " + std::to_string(f) +
                              ")");
      }
      block_of_[static_cast<std::size_t>(f)] = static_cast<int>(b);
    }
    const std::int64_t k = block_values(cards_, block);
    if (k > max_block_values) {
      throw InvalidArgument(
          "--mcmc-state-sampler blocked: a block of " + std::to_string(block.size()) +
          " deterministically linked state features has " +
          (k == std::numeric_limits<std::int64_t>::max() ? std::string("> 2^63")
                                                         : std::to_string(k)) +
          " joint values, above the bound of " + std::to_string(max_block_values) + "; use pgas");
    }
    block_k_.push_back(k);
    // The block's joint values, first feature most significant.
    std::vector<int> vals(static_cast<std::size_t>(k) * block.size());
    for (std::int64_t v = 0; v < k; ++v) {
      std::int64_t r = v;
      for (std::size_t i = block.size(); i-- > 0;) {
        const int c = cards_[static_cast<std::size_t>(block[i])];
        vals[static_cast<std::size_t>(v) * block.size() + i] = static_cast<int>(r % c);
        r /= c;
      }
    }
    block_vals_.push_back(std::move(vals));
  }
  for (int f = 0; f < n_; ++f) {
    if (block_of_[static_cast<std::size_t>(f)] < 0) {
      throw InvalidArgument("BlockedStateSampler: state feature " + std::to_string(f) +
                            " is in no block");
    }
  }
  // Start factors: the start outputs whose family reads the block.
  start_factors_.resize(blocks_.size());
  const auto& st = start.structure();
  for (int j = 0; j < st.num_outputs(); ++j) {
    stamp_.assign(blocks_.size(), 0);
    const auto touch = [&](int f) {
      const int b = block_of_[static_cast<std::size_t>(f)];
      if (stamp_[static_cast<std::size_t>(b)] == 0) {
        stamp_[static_cast<std::size_t>(b)] = 1;
        start_factors_[static_cast<std::size_t>(b)].push_back(j);
      }
    };
    touch(j);
    for (int p : st.parents(j)) touch(p);
  }
  stamp_.assign(blocks_.size(), 0);
  node_.resize(static_cast<std::size_t>(2 * n_ + m_));
}

void BlockedStateSampler::set_networks(std::span<const bn::Network> networks) {
  networks_ = networks;
  const std::size_t nb = blocks_.size();
  factors_.resize(nb);
  for (auto& per_action : factors_) {
    per_action.resize(networks.size());
    for (auto& f : per_action) {
      f.paired.clear();
      f.unary.clear();
    }
  }
  // For each node: the blocks it reads at t - 1 make it paired for them; the blocks it reads at
  // t only (its own feature's, or a parent in x_t) make it unary. stamp_ per block: 0 untouched,
  // 1 at t only, 2 at t - 1; order_ lists the blocks touched, to reset them.
  std::fill(stamp_.begin(), stamp_.end(), 0);
  for (std::size_t a = 0; a < networks.size(); ++a) {
    const auto& st = networks[a].structure();
    for (int j = 0; j < st.num_outputs(); ++j) {
      order_.clear();
      const auto mark = [&](int feature, int level) {
        int& s = stamp_[static_cast<std::size_t>(block_of_[static_cast<std::size_t>(feature)])];
        if (s == 0) order_.push_back(block_of_[static_cast<std::size_t>(feature)]);
        s = std::max(s, level);
      };
      if (j < n_) mark(j, 1);
      for (int p : st.parents(j)) {
        if (p < n_) {
          mark(p, 2);
        } else if (p < 2 * n_) {
          mark(p - n_, 1);
        }
      }
      for (int b : order_) {
        auto& f = factors_[static_cast<std::size_t>(b)][a];
        (stamp_[static_cast<std::size_t>(b)] == 2 ? f.paired : f.unary).push_back(j);
        stamp_[static_cast<std::size_t>(b)] = 0;
      }
    }
  }
}

double BlockedStateSampler::node_probability(const bn::Network& net, int output) const {
  const auto& st = net.structure();
  return net.table(output).expected(st.parent_config(output, node_),
                                    node_[static_cast<std::size_t>(st.output_node(output))]);
}

bool BlockedStateSampler::sweep(int episode, std::span<int> values, bn::Rng& rng,
                                bool random_order) {
  const History& h = *history_;
  if (values.size() != static_cast<std::size_t>((h.episode_length(episode) + 1) * n_)) {
    throw InvalidArgument("BlockedStateSampler::sweep: " + std::to_string(values.size()) +
                          " values for an episode of " + std::to_string(h.episode_length(episode)) +
                          " steps and " + std::to_string(n_) + " features");
  }
  if (networks_.empty() && h.episode_length(episode) > 0) {
    throw InvalidArgument("BlockedStateSampler::sweep: no networks set");
  }
  const int nb = static_cast<int>(blocks_.size());
  order_.resize(static_cast<std::size_t>(nb));
  std::iota(order_.begin(), order_.end(), 0);
  if (random_order) {
    for (int i = nb - 1; i > 0; --i) {
      const auto j = static_cast<std::size_t>(rng.below(static_cast<std::uint64_t>(i + 1)));
      std::swap(order_[static_cast<std::size_t>(i)], order_[j]);
    }
  }
  for (int b : order_) {
    if (!update_block(b, episode, values, rng)) return false;
  }
  return true;
}

bool BlockedStateSampler::update_block(int b, int episode, std::span<int> values, bn::Rng& rng) {
  const History& h = *history_;
  const auto& block = blocks_[static_cast<std::size_t>(b)];
  const std::size_t size = block.size();
  const auto k = static_cast<std::size_t>(block_k_[static_cast<std::size_t>(b)]);
  const int* vals = block_vals_[static_cast<std::size_t>(b)].data();
  const std::int64_t steps = h.episode_length(episode);
  const std::int64_t g0 = h.episode_begin(episode);
  const auto n = static_cast<std::size_t>(n_);
  const auto T = static_cast<std::size_t>(steps);
  if (alpha_.size() < (T + 1) * k) alpha_.resize((T + 1) * k);
  if (psi_.size() < T * k * k) psi_.resize(T * k * k);
  if (phi_.size() < k) phi_.resize(k);
  if (weights_.size() < k) weights_.resize(k);
  const auto write = [&](int* x, std::size_t v) {
    for (std::size_t i = 0; i < size; ++i) x[block[i]] = vals[v * size + i];
  };

  // t = 0: the start factors reading the block. The start network's node ids are its outputs.
  {
    int* x = node_.data();
    std::copy(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n), x);
    const auto& st = start_->structure();
    double total = 0.0;
    for (std::size_t v = 0; v < k; ++v) {
      write(x, v);
      double p = 1.0;
      for (int j : start_factors_[static_cast<std::size_t>(b)]) {
        p *= start_->table(j).expected(st.parent_config(j, node_), x[j]);
      }
      evaluations_ += static_cast<std::int64_t>(start_factors_[static_cast<std::size_t>(b)].size());
      alpha_[v] = p;
      total += p;
    }
    if (!(total > 0.0)) return false;
    for (std::size_t v = 0; v < k; ++v) alpha_[v] /= total;
  }
  // Forward: alpha_t(v) ∝ sum_u alpha_{t-1}(u) psi_t(u, v).
  for (std::size_t t = 1; t <= T; ++t) {
    const std::int64_t g = g0 + static_cast<std::int64_t>(t) - 1;
    const int a = h.action(g);
    const bn::Network& net = networks_[static_cast<std::size_t>(a)];
    const Factors& f = factors_[static_cast<std::size_t>(b)][static_cast<std::size_t>(a)];
    int* prev = node_.data();
    int* cur = node_.data() + n;
    std::copy(values.begin() + static_cast<std::ptrdiff_t>((t - 1) * n),
              values.begin() + static_cast<std::ptrdiff_t>((t + 1) * n), prev);
    const auto o = h.observation(g);
    std::copy(o.begin(), o.end(), node_.begin() + static_cast<std::ptrdiff_t>(2 * n));
    for (std::size_t v = 0; v < k; ++v) {
      write(cur, v);
      double p = 1.0;
      for (int j : f.unary) p *= node_probability(net, j);
      phi_[v] = p;
    }
    evaluations_ += static_cast<std::int64_t>(k * f.unary.size());
    double* psi = psi_.data() + (t - 1) * k * k;
    const double* alpha_prev = alpha_.data() + (t - 1) * k;
    double* alpha = alpha_.data() + t * k;
    std::fill(alpha, alpha + k, 0.0);
    const bool pairwise = !f.paired.empty() || static_cast<bool>(evidence_);
    for (std::size_t u = 0; u < k; ++u) {
      write(prev, u);
      for (std::size_t v = 0; v < k; ++v) {
        double p = phi_[v];
        if (pairwise && p > 0.0) {
          write(cur, v);
          for (int j : f.paired) p *= node_probability(net, j);
          if (evidence_ && p > 0.0) {
            p *= evidence_(std::span<const int>(prev, n), a, std::span<const int>(cur, n),
                           h.reward(g), h.terminal(g));
            ++evaluations_;
          }
        }
        psi[u * k + v] = p;
        alpha[v] += alpha_prev[u] * p;
      }
    }
    evaluations_ += static_cast<std::int64_t>(k * k * f.paired.size());
    double total = 0.0;
    for (std::size_t v = 0; v < k; ++v) total += alpha[v];
    if (!(total > 0.0)) return false;
    for (std::size_t v = 0; v < k; ++v) alpha[v] /= total;
  }
  // Backward: x^B_T ~ alpha_T, then x^B_{t-1} ∝ alpha_{t-1}(u) psi_t(u, x^B_t).
  double total = 0.0;
  for (std::size_t v = 0; v < k; ++v) total += alpha_[T * k + v];
  std::size_t v = static_cast<std::size_t>(
      bn::sample_cell(alpha_.data() + T * k, static_cast<int>(k), total, rng));
  write(values.data() + T * n, v);
  for (std::size_t t = T; t >= 1; --t) {
    const double* psi = psi_.data() + (t - 1) * k * k;
    const double* alpha_prev = alpha_.data() + (t - 1) * k;
    double sum = 0.0;
    for (std::size_t u = 0; u < k; ++u) {
      weights_[u] = alpha_prev[u] * psi[u * k + v];
      sum += weights_[u];
    }
    if (!(sum > 0.0)) return false;
    v = static_cast<std::size_t>(bn::sample_cell(weights_.data(), static_cast<int>(k), sum, rng));
    write(values.data() + (t - 1) * n, v);
  }
  return true;
}

double BlockedStateSampler::log_joint(int episode, std::span<const int> values) const {
  return sequence_log_joint(*start_, networks_, *history_, evidence_, n_, episode, values, node_);
}

// ---- PgasStateSampler -------------------------------------------------------------------

PgasStateSampler::PgasStateSampler(std::span<const int> state_cardinalities,
                                   const bn::Network& start, const History& history,
                                   TransitionEvidenceFn evidence, int particles)
    : n_(static_cast<int>(state_cardinalities.size())),
      m_(history.num_observation_features()),
      particles_(particles),
      cards_(state_cardinalities.begin(), state_cardinalities.end()),
      start_(&start),
      history_(&history),
      evidence_(std::move(evidence)) {
  if (particles < 2) {
    throw InvalidArgument("--mcmc-pgas-particles must be >= 2 (one is the reference), got " +
                          std::to_string(particles));
  }
  node_.resize(static_cast<std::size_t>(2 * n_ + m_));
  weights_.resize(static_cast<std::size_t>(particles));
  scratch_.resize(static_cast<std::size_t>(particles));
}

double PgasStateSampler::log_joint(int episode, std::span<const int> values) const {
  return sequence_log_joint(*start_, networks_, *history_, evidence_, n_, episode, values, node_);
}

bool PgasStateSampler::sweep(int episode, std::span<int> values, bn::Rng& rng) {
  return pass(episode, 0, values, rng, true) > -std::numeric_limits<double>::infinity();
}

double PgasStateSampler::extend(int episode, std::int64_t from, std::span<int> values,
                                bn::Rng& rng) {
  return pass(episode, from, values, rng, false);
}

double PgasStateSampler::pass(int episode, std::int64_t from, std::span<int> values, bn::Rng& rng,
                              bool conditional) {
  constexpr double kNone = -std::numeric_limits<double>::infinity();
  const History& h = *history_;
  const std::int64_t steps = h.episode_length(episode);
  const auto n = static_cast<std::size_t>(n_);
  if (values.size() != static_cast<std::size_t>(steps + 1) * n || from < 0 || from > steps) {
    throw InvalidArgument("PgasStateSampler: " + std::to_string(values.size()) +
                          " values for an episode of " + std::to_string(steps) + " steps and " +
                          std::to_string(n_) + " features (from step " + std::to_string(from) +
                          ")");
  }
  if (networks_.empty() && steps > 0) throw InvalidArgument("PgasStateSampler: no networks set");
  const auto N = static_cast<std::size_t>(particles_);
  const std::size_t ref = conditional ? N - 1 : N;  // N: no reference
  const auto T = static_cast<std::size_t>(steps);
  const auto t0 = static_cast<std::size_t>(from);
  if (states_.size() < (T + 1) * N * n) states_.resize((T + 1) * N * n);
  if (ancestors_.size() < (T + 1) * N) ancestors_.resize((T + 1) * N);
  const auto state = [&](std::size_t t, std::size_t i) { return states_.data() + (t * N + i) * n; };
  const std::int64_t g0 = h.episode_begin(episode);
  double log_z = 0.0;

  // t = from: start draws (from = 0, the reference's start kept) or the given state; equal
  // weights (no observation at t = 0).
  const auto& ss = start_->structure();
  for (std::size_t i = 0; i < N; ++i) {
    int* x = state(t0, i);
    if (i == ref || t0 > 0) {
      std::copy(values.begin() + static_cast<std::ptrdiff_t>(t0 * n),
                values.begin() + static_cast<std::ptrdiff_t>((t0 + 1) * n), x);
    } else {
      for (int j : ss.topological_order()) {
        x[j] = start_->table(j).sample(ss.parent_config(j, std::span<const int>(x, n)), rng);
      }
    }
    weights_[i] = 1.0;
  }
  evaluations_ += static_cast<std::int64_t>((N - 1) * n);
  for (std::size_t t = t0 + 1; t <= T; ++t) {
    const std::int64_t g = g0 + static_cast<std::int64_t>(t) - 1;
    const int a = h.action(g);
    const bn::Network& net = networks_[static_cast<std::size_t>(a)];
    const auto& st = net.structure();
    const auto o = h.observation(g);
    std::copy(o.begin(), o.end(), node_.begin() + static_cast<std::ptrdiff_t>(2 * n));
    double total = 0.0;
    for (std::size_t i = 0; i < N; ++i) total += weights_[i];
    if (!(total > 0.0)) return kNone;
    if (t > t0 + 1) log_z += std::log(total / static_cast<double>(N));
    int* anc = ancestors_.data() + t * N;
    // Ancestors of the free particles by multinomial resampling, their next states from the
    // action's next-state CPTs.
    for (std::size_t i = 0; i < N; ++i) {
      if (i == ref) continue;
      anc[i] = bn::sample_cell(weights_.data(), static_cast<int>(N), total, rng);
      const int* prev = state(t - 1, static_cast<std::size_t>(anc[i]));
      int* x = state(t, i);
      std::copy(prev, prev + n, node_.begin());
      for (int j : st.topological_order()) {
        if (j >= n_) continue;
        node_[n + static_cast<std::size_t>(j)] =
            net.table(j).sample(st.parent_config(j, node_), rng);
      }
      std::copy(node_.begin() + static_cast<std::ptrdiff_t>(n),
                node_.begin() + static_cast<std::ptrdiff_t>(2 * n), x);
    }
    evaluations_ += static_cast<std::int64_t>((N - 1) * n);
    // The reference: x'_t kept, its ancestor drawn by w_{t-1}^i p(x'_t | x_{t-1}^i) ev.
    if (conditional) {
      int* x = state(t, ref);
      std::copy(values.begin() + static_cast<std::ptrdiff_t>(t * n),
                values.begin() + static_cast<std::ptrdiff_t>((t + 1) * n), x);
      std::copy(x, x + n, node_.begin() + static_cast<std::ptrdiff_t>(n));
      double sum = 0.0;
      for (std::size_t i = 0; i < N; ++i) {
        double p = weights_[i];
        if (p > 0.0) {
          const int* prev = state(t - 1, i);
          std::copy(prev, prev + n, node_.begin());
          for (int j = 0; j < n_ && p > 0.0; ++j) {
            p *= net.table(j).expected(st.parent_config(j, node_),
                                       node_[n + static_cast<std::size_t>(j)]);
          }
          if (evidence_ && p > 0.0) {
            p *= evidence_(std::span<const int>(node_.data(), n), a,
                           std::span<const int>(node_.data() + n, n), h.reward(g), h.terminal(g));
          }
        }
        scratch_[i] = p;
        sum += p;
      }
      evaluations_ += static_cast<std::int64_t>(N * n);
      if (!(sum > 0.0)) return kNone;
      anc[ref] = bn::sample_cell(scratch_.data(), static_cast<int>(N), sum, rng);
    }
    // Weights: the observation CPTs and the evidence at the new states.
    for (std::size_t i = 0; i < N; ++i) {
      const int* prev = state(t - 1, static_cast<std::size_t>(anc[i]));
      const int* x = state(t, i);
      std::copy(prev, prev + n, node_.begin());
      std::copy(x, x + n, node_.begin() + static_cast<std::ptrdiff_t>(n));
      double w = 1.0;
      for (int j = n_; j < n_ + m_ && w > 0.0; ++j) {
        w *= net.table(j).expected(st.parent_config(j, node_),
                                   node_[static_cast<std::size_t>(st.output_node(j))]);
      }
      if (evidence_ && w > 0.0) {
        w *= evidence_(std::span<const int>(node_.data(), n), a,
                       std::span<const int>(node_.data() + n, n), h.reward(g), h.terminal(g));
      }
      weights_[i] = w;
    }
    evaluations_ += static_cast<std::int64_t>(N * static_cast<std::size_t>(m_));
  }
  double total = 0.0;
  for (std::size_t i = 0; i < N; ++i) total += weights_[i];
  if (!(total > 0.0)) return kNone;
  if (T > t0) log_z += std::log(total / static_cast<double>(N));
  auto k =
      static_cast<std::size_t>(bn::sample_cell(weights_.data(), static_cast<int>(N), total, rng));
  for (std::size_t t = T + 1; t-- > t0;) {
    const int* x = state(t, k);
    std::copy(x, x + n, values.begin() + static_cast<std::ptrdiff_t>(t * n));
    if (t > t0) k = static_cast<std::size_t>(ancestors_[t * N + k]);
  }
  return log_z;
}

}  // namespace fbrl::inference
