#include "fbrl/planning/fba_pomcp.hpp"

#include <string>

namespace fbrl::planning {

std::string_view to_string(FbaCounts counts) noexcept {
  switch (counts) {
    case FbaCounts::incremental:
      return "incremental";
    case FbaCounts::frozen:
      return "frozen";
    case FbaCounts::root_sample:
      return "root-sample";
  }
  return "incremental";
}

FbaCounts parse_fba_counts(std::string_view name) {
  if (name == "incremental") return FbaCounts::incremental;
  if (name == "frozen") return FbaCounts::frozen;
  if (name == "root-sample" || name == "root_sample") return FbaCounts::root_sample;
  throw InvalidArgument("unknown counts mode '" + std::string(name) +
                        "' (known: incremental, frozen, root-sample)");
}

FbaModel::FbaModel(std::shared_ptr<const inference::BayesAdaptiveModel> model,
                   inference::RewardFn reward, inference::TerminalFn terminal, double discount,
                   FbaOptions options)
    : model_(std::move(model)),
      reward_(std::move(reward)),
      terminal_(std::move(terminal)),
      discount_(discount),
      options_(options) {
  if (!model_) throw InvalidArgument("FbaModel: null BayesAdaptiveModel");
  if (!reward_) throw InvalidArgument("FbaModel: the reward function is not set");
  if (!terminal_) throw InvalidArgument("FbaModel: the terminal function is not set");
  if (!(discount >= 0.0 && discount <= 1.0)) {
    throw InvalidArgument("FbaModel: discount must be in [0, 1], got " + std::to_string(discount));
  }
  (void)model_->spec().observation_space.size();  // throws when the joint size overflows
  n_ = model_->num_state_features();
  m_ = model_->num_observation_features();
  num_actions_ = model_->num_actions();
  const auto cards = model_->observation_cardinalities();
  observation_strides_.assign(static_cast<std::size_t>(m_), 1);
  std::int64_t stride = 1;
  for (int k = m_ - 1; k >= 0; --k) {
    observation_strides_[k] = stride;
    stride *= cards[k];
  }
}

}  // namespace fbrl::planning
