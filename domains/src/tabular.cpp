#include "fbrl/domains/tabular.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "build_util.hpp"
#include "fbrl/bn/error.hpp"

namespace fbrl::domains {

double SparseCounts::at(std::int64_t row, std::int64_t col) const {
  const auto cols = columns(row);
  const auto it = std::lower_bound(cols.begin(), cols.end(), col);
  if (it == cols.end() || *it != col) return 0.0;
  return counts(row)[static_cast<std::size_t>(it - cols.begin())];
}

void SparseCounts::scatter(std::int64_t row, std::span<double> dense) const {
  if (static_cast<std::int64_t>(dense.size()) != num_columns) {
    throw InvalidArgument("sparse row scatter: the dense row has " + std::to_string(dense.size()) +
                          " entries, expected " + std::to_string(num_columns));
  }
  std::fill(dense.begin(), dense.end(), 0.0);
  const auto cols = columns(row);
  const auto cnts = counts(row);
  for (std::size_t k = 0; k < cols.size(); ++k) dense[static_cast<std::size_t>(cols[k])] = cnts[k];
}

FlatRewardTerminal::FlatRewardTerminal(const FactoredDomain& domain)
    : space_(domain.state_space), reward_(domain.reward), terminal_(domain.terminal) {
  if (space_.num_variables() > kMaxFeatures) {
    throw InvalidArgument("domain '" + domain.name + "' has more than " +
                          std::to_string(kMaxFeatures) + " state features");
  }
}

double FlatRewardTerminal::reward(std::int64_t s, int a, std::int64_t s_next) const {
  std::array<int, 2 * kMaxFeatures> buf{};
  const auto n = static_cast<std::size_t>(space_.num_variables());
  const std::span<int> cur(buf.data(), n), next(buf.data() + n, n);
  space_.decode(s, cur);
  space_.decode(s_next, next);
  return reward_(cur, a, next);
}

bool FlatRewardTerminal::terminal(std::int64_t s, int a, std::int64_t s_next) const {
  std::array<int, 2 * kMaxFeatures> buf{};
  const auto n = static_cast<std::size_t>(space_.num_variables());
  const std::span<int> cur(buf.data(), n), next(buf.data() + n, n);
  space_.decode(s, cur);
  space_.decode(s_next, next);
  return terminal_(cur, a, next);
}

void SparseCounts::push_row(std::span<const std::int64_t> cols, std::span<const double> cnts) {
  if (cols.size() != cnts.size()) throw InvalidArgument("sparse row: size mismatch");
  double total = 0.0;
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (cols[i] < 0 || cols[i] >= num_columns || (i > 0 && cols[i - 1] >= cols[i])) {
      throw InvalidArgument("sparse row " + std::to_string(num_rows()) +
                            ": columns must be ascending and in range");
    }
    if (!(cnts[i] >= 0.0) || !std::isfinite(cnts[i])) {
      throw InvalidArgument("sparse row " + std::to_string(num_rows()) + ": bad count");
    }
    total += cnts[i];
  }
  column.insert(column.end(), cols.begin(), cols.end());
  count.insert(count.end(), cnts.begin(), cnts.end());
  row_total.push_back(total);
  row_begin.push_back(static_cast<std::int64_t>(column.size()));
}

namespace {

/// Enumerates the joint support of the output nodes `order` (a topological order of a block of
/// outputs) of `net`, read from `tables`, given the values already in `values`, calling
/// emit(probability, minimum row total) for every joint value with probability > 0.
template <class Emit>
void enumerate_block(const bn::Network& net, const std::vector<bn::CountTable>& tables,
                     const std::vector<int>& order, std::size_t pos, std::span<int> values,
                     double prob, double min_total, Emit& emit) {
  if (pos == order.size()) {
    emit(prob, min_total);
    return;
  }
  const bn::TwoSliceStructure& st = net.structure();
  const int j = order[pos];
  const bn::CountTable& t = tables[static_cast<std::size_t>(j)];
  const int config = st.parent_config(j, values);
  const double total = t.total(config);
  const int node = st.output_node(j);
  for (int v = 0; v < t.cardinality(); ++v) {
    const double q = t.expected(config, v);
    if (!(q > 0.0)) continue;
    values[node] = v;
    enumerate_block(net, tables, order, pos + 1, values, prob * q, std::min(min_total, total),
                    emit);
  }
}

TabularPrior flatten(const FactoredDomain& d, const TabularPriorOptions& options, bool truth) {
  const int n = d.num_state_features();
  const int m = d.num_observation_features();
  TabularPrior out;
  out.num_states = d.state_space.size();
  out.num_observations = d.observation_space.size();
  out.num_actions = d.num_actions;
  if (out.num_states > std::numeric_limits<std::int32_t>::max() ||
      out.num_observations > std::numeric_limits<std::int32_t>::max()) {
    throw InvalidArgument("tabular prior of '" + d.name + "': flat spaces too large");
  }
  out.transitions.num_columns = out.num_states;
  out.observations.num_columns = out.num_observations;

  std::vector<int> values(static_cast<std::size_t>(d.num_nodes()), 0);
  const std::span<int> vs(values);
  std::vector<std::pair<std::int64_t, double>> row;
  std::vector<std::int64_t> cols;
  std::vector<double> cnts;
  auto flush = [&](SparseCounts& target) {
    std::sort(row.begin(), row.end());
    cols.clear();
    cnts.clear();
    for (const auto& [c, x] : row) {
      if (!cols.empty() && cols.back() == c) {
        cnts.back() += x;
      } else {
        cols.push_back(c);
        cnts.push_back(x);
      }
    }
    target.push_row(cols, cnts);
    if (target.num_entries() > options.max_entries) {
      throw InvalidArgument("tabular prior of '" + d.name + "' exceeds " +
                            std::to_string(options.max_entries) + " entries");
    }
    row.clear();
  };

  // Per action: the tables (prior counts under the true structure, or the truth) and the
  // topological order of the next-state block and of the observation block.
  std::vector<std::vector<bn::CountTable>> tables(static_cast<std::size_t>(d.num_actions));
  std::vector<std::vector<int>> state_order(tables.size()), obs_order(tables.size());
  for (int a = 0; a < d.num_actions; ++a) {
    const bn::Network& net = d.true_model[a];
    const bn::TwoSliceStructure& st = net.structure();
    for (int j = 0; j < n + m; ++j) {
      tables[a].push_back(truth ? net.table(j) : prior_table(d, a, j, st.parents(j)));
      const bn::CountTable& t = tables[a].back();
      if (t.num_configs() != st.num_parent_configs(j) ||
          t.cardinality() != st.cardinality(st.output_node(j))) {
        throw InvalidArgument("tabular prior of '" + d.name + "': the prior counts of action " +
                              std::to_string(a) + ", output " + std::to_string(j) +
                              " have the wrong shape");
      }
    }
    for (int j : st.topological_order()) (j < n ? state_order : obs_order)[a].push_back(j);
  }

  const auto s_next = vs.subspan(static_cast<std::size_t>(n), static_cast<std::size_t>(n));
  const auto obs = vs.subspan(static_cast<std::size_t>(2 * n), static_cast<std::size_t>(m));
  for (std::int64_t s = 0; s < out.num_states; ++s) {
    d.state_space.decode(s, vs.first(static_cast<std::size_t>(n)));
    for (int a = 0; a < d.num_actions; ++a) {
      auto emit = [&](double prob, double total) {
        row.emplace_back(d.state_space.encode(s_next), (truth ? 1.0 : total) * prob);
      };
      enumerate_block(d.true_model[a], tables[a], state_order[a], 0, vs, 1.0,
                      std::numeric_limits<double>::infinity(), emit);
      flush(out.transitions);
    }
  }
  for (int a = 0; a < d.num_actions; ++a) {
    for (std::int64_t sn = 0; sn < out.num_states; ++sn) {
      d.state_space.decode(sn, s_next);
      auto emit = [&](double prob, double total) {
        row.emplace_back(d.observation_space.encode(obs), (truth ? 1.0 : total) * prob);
      };
      enumerate_block(d.true_model[a], tables[a], obs_order[a], 0, vs, 1.0,
                      std::numeric_limits<double>::infinity(), emit);
      flush(out.observations);
    }
  }

  out.start.assign(static_cast<std::size_t>(out.num_states), 0.0);
  std::vector<int> sv(static_cast<std::size_t>(n), 0);
  for (std::int64_t s = 0; s < out.num_states; ++s) {
    d.state_space.decode(s, sv);
    out.start[static_cast<std::size_t>(s)] = d.start.probability(sv);
  }
  return out;
}

}  // namespace

TabularPrior make_tabular_prior(const FactoredDomain& domain, const TabularPriorOptions& options) {
  return flatten(domain, options, false);
}

TabularPrior make_tabular_truth(const FactoredDomain& domain, const TabularPriorOptions& options) {
  return flatten(domain, options, true);
}

TabularPrior make_tabular_prior(const FlatPomdp& mean, double total_count) {
  if (!(total_count > 0.0) || !std::isfinite(total_count)) {
    throw InvalidArgument("make_tabular_prior: the total count must be finite and > 0, got " +
                          std::to_string(total_count));
  }
  TabularPrior prior;
  prior.num_states = mean.num_states();
  prior.num_actions = mean.num_actions();
  prior.num_observations = mean.num_observations();
  prior.transitions.num_columns = prior.num_states;
  prior.observations.num_columns = prior.num_observations;
  std::vector<std::int64_t> cols;
  std::vector<double> counts;
  auto push = [&](SparseCounts& table, FlatPomdp::SparseRow row) {
    cols.assign(row.ids.begin(), row.ids.end());
    counts.resize(row.probabilities.size());
    for (std::size_t k = 0; k < counts.size(); ++k) counts[k] = total_count * row.probabilities[k];
    table.push_row(cols, counts);
  };
  for (int s = 0; s < mean.num_states(); ++s) {
    for (int a = 0; a < mean.num_actions(); ++a) push(prior.transitions, mean.transitions(s, a));
  }
  for (int a = 0; a < mean.num_actions(); ++a) {
    for (int s = 0; s < mean.num_states(); ++s) push(prior.observations, mean.observations(a, s));
  }
  const auto start = mean.start_distribution();
  prior.start.assign(start.begin(), start.end());
  return prior;
}

}  // namespace fbrl::domains
