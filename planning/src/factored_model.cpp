#include "fbrl/planning/factored_model.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace fbrl::planning {

FactoredModel::FactoredModel(FactoredModelSpec spec) : spec_(std::move(spec)) {
  n_ = spec_.state_space.num_variables();
  m_ = spec_.observation_space.num_variables();
  if (n_ < 1) throw InvalidArgument("FactoredModel: the state space has no features");
  if (spec_.dynamics.empty())
    throw InvalidArgument("FactoredModel: no actions (dynamics is empty)");
  if (!(spec_.discount >= 0.0 && spec_.discount <= 1.0)) {
    throw InvalidArgument("FactoredModel: discount must be in [0, 1], got " +
                          std::to_string(spec_.discount));
  }
  if (!spec_.reward) throw InvalidArgument("FactoredModel: the reward function is not set");
  if (!spec_.terminal) throw InvalidArgument("FactoredModel: the terminal function is not set");

  // Observation strides (feature 0 most significant).
  observation_strides_.assign(static_cast<std::size_t>(m_), 1);
  num_observations_ = 1;
  for (int k = m_ - 1; k >= 0; --k) {
    observation_strides_[k] = num_observations_;
    const auto card = static_cast<std::int64_t>(spec_.observation_space.cardinality(k));
    if (num_observations_ > std::numeric_limits<std::int64_t>::max() / card) {
      throw InvalidArgument("FactoredModel: the observation space has more than 2^63 values");
    }
    num_observations_ *= card;
  }

  const auto& start = spec_.start.structure();
  if (start.num_inputs() != 0 || start.num_outputs() != n_) {
    throw InvalidArgument("FactoredModel: the start network must have no inputs and " +
                          std::to_string(n_) + " outputs; it has " +
                          std::to_string(start.num_inputs()) + " inputs and " +
                          std::to_string(start.num_outputs()) + " outputs");
  }
  for (int i = 0; i < n_; ++i) {
    if (start.cardinality(i) != spec_.state_space.cardinality(i)) {
      throw InvalidArgument("FactoredModel: start output " + std::to_string(i) +
                            " has cardinality " + std::to_string(start.cardinality(i)) +
                            ", state feature '" + spec_.state_space.variable(i).name + "' has " +
                            std::to_string(spec_.state_space.cardinality(i)));
    }
  }

  state_order_.assign(spec_.dynamics.size(), {});
  for (std::size_t a = 0; a < spec_.dynamics.size(); ++a) {
    const std::string where = "FactoredModel: the network of action " + std::to_string(a);
    const auto& st = spec_.dynamics[a].structure();
    if (st.num_inputs() != n_ || st.num_outputs() != n_ + m_) {
      throw InvalidArgument(where + " has " + std::to_string(st.num_inputs()) + " inputs and " +
                            std::to_string(st.num_outputs()) + " outputs; want " +
                            std::to_string(n_) + " and " + std::to_string(n_ + m_));
    }
    for (int node = 0; node < 2 * n_ + m_; ++node) {
      const int want = node < n_       ? spec_.state_space.cardinality(node)
                       : node < 2 * n_ ? spec_.state_space.cardinality(node - n_)
                                       : spec_.observation_space.cardinality(node - 2 * n_);
      if (st.cardinality(node) != want) {
        throw InvalidArgument(where + ": node " + std::to_string(node) + " has cardinality " +
                              std::to_string(st.cardinality(node)) + ", want " +
                              std::to_string(want));
      }
    }
    for (int j = 0; j < n_; ++j) {
      for (int p : st.parents(j)) {
        if (p >= 2 * n_) {
          throw InvalidArgument(where + ": next-state output " + std::to_string(j) +
                                " has the observation node " + std::to_string(p) +
                                " as a parent (rollouts skip observation nodes)");
        }
      }
    }
    for (int j : st.topological_order()) {
      if (j < n_) state_order_[a].push_back(j);
    }
  }

  // Deterministic rows: every cell but one is zero (and the row is not empty).
  deterministic_begin_.assign(spec_.dynamics.size(), {});
  for (std::size_t a = 0; a < spec_.dynamics.size(); ++a) {
    const bn::Network& net = spec_.dynamics[a];
    for (int j = 0; j < n_ + m_; ++j) {
      deterministic_begin_[a].push_back(deterministic_.size());
      const bn::CountTable& t = net.table(j);
      for (int c = 0; c < t.num_configs(); ++c) {
        int value = -1;
        int nonzero = 0;
        for (int x = 0; x < t.cardinality(); ++x) {
          if (t.count(c, x) > 0.0) {
            ++nonzero;
            value = x;
          }
        }
        deterministic_.push_back(nonzero == 1 ? value : -1);
      }
    }
  }
}

}  // namespace fbrl::planning
