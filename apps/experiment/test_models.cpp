#include "test_models.hpp"

#include <cmath>

#include "fbrl/bn/error.hpp"

namespace fbrl::apps::experiment {
namespace {

class CoinEnvironment final : public planning::Environment {
 public:
  explicit CoinEnvironment(const Params& p)
      : bias_(p.coin_bias), flips_(p.coin_flips), discount_(p.discount) {}
  void reset(bn::Rng&) override { t_ = 0; }
  planning::EnvironmentStep step(int action, bn::Rng& rng) override {
    if (action < 0 || action > 1)
      throw InvalidArgument("coin: action " + std::to_string(action) + " is not 0 or 1");
    const int flip = rng.uniform() < bias_ ? 0 : 1;
    ++t_;
    return {flip, action == flip ? 1.0 : -1.0, t_ >= flips_};
  }
  [[nodiscard]] int num_actions() const override { return 2; }
  [[nodiscard]] double discount() const override { return discount_; }

 private:
  double bias_;
  std::int64_t flips_;
  double discount_;
  std::int64_t t_ = 0;
};

class RandomAgent final : public planning::Agent {
 public:
  explicit RandomAgent(int num_actions) : num_actions_(num_actions) {
    if (num_actions < 1) throw InvalidArgument("random agent: the domain has no actions");
  }
  int act(bn::Rng& rng) override {
    return static_cast<int>(rng.below(static_cast<std::uint64_t>(num_actions_)));
  }
  void observe(int, std::int64_t, double, bool, bn::Rng&) override {}
  void end_episode(bn::Rng&) override {}
  [[nodiscard]] planning::AgentStats stats() const override { return {}; }

 private:
  int num_actions_;
};

class BayesCoinAgent final : public planning::Agent {
 public:
  explicit BayesCoinAgent(const Params& p) : threshold_(p.threshold) {}
  int act(bn::Rng& rng) override {
    const double explore = 1.0 / std::sqrt(1.0 + seen_);
    if (rng.uniform() < explore || counts_[0] == counts_[1]) return static_cast<int>(rng.below(2));
    return counts_[0] > counts_[1] ? 0 : 1;
  }
  void observe(int, std::int64_t observation, double, bool, bn::Rng&) override {
    const auto o = static_cast<std::size_t>(observation & 1);
    log_likelihood_ += std::log(counts_[o] / (counts_[0] + counts_[1]));
    counts_[o] += 1.0;
    seen_ += 1.0;
    if (log_likelihood_ < threshold_) {
      ++stats_.reinvigorations;
      log_likelihood_ = 0.0;
    }
  }
  void end_episode(bn::Rng&) override {}
  [[nodiscard]] planning::AgentStats stats() const override { return stats_; }

 private:
  double threshold_;
  double counts_[2] = {1.0, 1.0};
  double seen_ = 0.0;
  double log_likelihood_ = 0.0;
  planning::AgentStats stats_;
};

}  // namespace

std::unique_ptr<planning::Environment> make_coin_environment(const Params& params) {
  return std::make_unique<CoinEnvironment>(params);
}

std::unique_ptr<planning::Agent> make_random_agent(int num_actions) {
  return std::make_unique<RandomAgent>(num_actions);
}

std::unique_ptr<planning::Agent> make_bayes_coin_agent(const Params& params) {
  return std::make_unique<BayesCoinAgent>(params);
}

}  // namespace fbrl::apps::experiment
