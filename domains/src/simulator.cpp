#include "fbrl/domains/simulator.hpp"

#include <algorithm>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::domains {

FactoredSimulator::FactoredSimulator(const FactoredDomain& domain)
    : domain_(&domain),
      n_(static_cast<std::size_t>(domain.num_state_features())),
      m_(static_cast<std::size_t>(domain.num_observation_features())) {
  validate(domain);
  for (const bn::Network& net : domain.true_model) {
    std::vector<int> order;
    for (int j : net.structure().topological_order()) {
      if (j < static_cast<int>(n_)) order.push_back(j);
    }
    state_order_.push_back(std::move(order));
  }
}

FactoredSimulator::State FactoredSimulator::make_state() const {
  return State{std::vector<int>(2 * n_ + m_, 0)};
}

void FactoredSimulator::set_state(State& s, std::int64_t index) const {
  if (index < 0 || index >= domain_->state_space.size()) {
    throw InvalidArgument("domain '" + domain_->name + "': state index " + std::to_string(index) +
                          " out of range");
  }
  if (s.values.size() != 2 * n_ + m_) s = make_state();
  domain_->state_space.decode(index, std::span<int>(s.values).first(n_));
}

std::int64_t FactoredSimulator::state_index(const State& s) const {
  return domain_->state_space.encode(s.features(n_));
}

DomainEnvironment::DomainEnvironment(const FactoredDomain& domain)
    : domain_(&domain),
      n_(static_cast<std::size_t>(domain.num_state_features())),
      m_(static_cast<std::size_t>(domain.num_observation_features())),
      values_(2 * n_ + m_, 0) {}

void DomainEnvironment::reset(bn::Rng& rng) {
  sample_start(*domain_, std::span<int>(values_).first(n_), rng);
  std::fill(values_.begin() + static_cast<std::ptrdiff_t>(n_), values_.end(), 0);
}

ObservedStep DomainEnvironment::step(int action, bn::Rng& rng) {
  if (action < 0 || action >= domain_->num_actions) {
    throw InvalidArgument("domain '" + domain_->name + "': action " + std::to_string(action) +
                          " out of range (0.." + std::to_string(domain_->num_actions - 1) + ")");
  }
  const StepOutcome out = domains::step(*domain_, action, values_, rng);
  std::copy(values_.begin() + static_cast<std::ptrdiff_t>(n_),
            values_.begin() + static_cast<std::ptrdiff_t>(2 * n_), values_.begin());
  return {observation_index(), out.reward, out.terminal};
}

std::int64_t DomainEnvironment::observation_index() const {
  return domain_->observation_space.encode(observation());
}

std::int64_t DomainEnvironment::state_index() const { return domain_->state_space.encode(state()); }

}  // namespace fbrl::domains
