#include "fbrl/planning/rollout.hpp"

#include <array>
#include <string>

namespace fbrl::planning {

namespace {
constexpr std::array<std::string_view, 3> kRolloutNames{"uniform", "preferred", "value"};
}  // namespace

std::string_view to_string(RolloutKind kind) noexcept {
  return kRolloutNames[static_cast<std::size_t>(kind)];
}

RolloutKind parse_rollout_kind(std::string_view name) {
  for (std::size_t i = 0; i < kRolloutNames.size(); ++i) {
    if (name == kRolloutNames[i]) return static_cast<RolloutKind>(i);
  }
  throw InvalidArgument("unknown rollout policy '" + std::string(name) +
                        "' (known: uniform, preferred, value)");
}

std::span<const std::string_view> rollout_names() noexcept { return kRolloutNames; }

InvalidArgument no_preferred_actions(const std::string& domain) {
  return InvalidArgument("rollout 'preferred': the domain '" + domain +
                         "' has no preferred actions (use rollout 'uniform')");
}

InvalidArgument no_leaf_value(const std::string& domain) {
  return InvalidArgument("rollout 'value': the domain '" + domain +
                         "' has no leaf value (use rollout 'uniform')");
}

DomainRollout::DomainRollout(LeafValueFn value, bn::FactoredSpace state_space)
    : value_(std::move(value)), space_(std::move(state_space)) {
  if (!value_) throw InvalidArgument("DomainRollout: no leaf-value function");
  values_.resize(static_cast<std::size_t>(space_.num_variables()));
}

DomainRollout::DomainRollout(PreferredActionsFn preferred, bn::FactoredSpace state_space,
                             int num_actions)
    : preferred_(std::move(preferred)), space_(std::move(state_space)) {
  if (!preferred_) throw InvalidArgument("DomainRollout: no preferred-actions function");
  if (num_actions < 1) {
    throw InvalidArgument("DomainRollout: " + std::to_string(num_actions) +
                          " actions; it needs at least one");
  }
  values_.resize(static_cast<std::size_t>(space_.num_variables()));
  actions_.resize(static_cast<std::size_t>(num_actions));
}

}  // namespace fbrl::planning
