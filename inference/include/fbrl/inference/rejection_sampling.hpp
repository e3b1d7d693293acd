// Rejection-sampling belief: the classic POMCP belief update, kept for comparison with importance
// sampling.
//
// The belief is an unweighted set of particles. After action a and real observation o, update()
// repeats: pick a current particle uniformly at random, copy it, simulate one step with a (the
// simulator samples the particle forward in place and returns the simulated observation), and
// keep the copy if the simulated observation equals o, until the target number of particles is
// accepted or the attempt budget is spent. When the current particles are an exact sample of the
// belief, the accepted particles are exact, independent samples of the updated belief
//     b'(x') proportional to sum_x b(x) p(x', o | x, a),
// so no weights are needed; the price is the rejection rate 1 - p(o | b, a), which makes the
// method impractical for unlikely observations or large observation spaces.
//
// Failure modes (typed, never an exception for an unlucky run):
//  * RejectionStatus::failed: no simulated observation matched within the budget. The belief is
//    left exactly as it was before the update (the new particles are built in a second buffer).
//  * RejectionStatus::partial: fewer than the target were accepted; the belief holds the accepted
//    ones (size() shrinks). The next update draws from them and refills up to the target.
// The acceptance rate accepted / attempts estimates p(o | b, a); its log is reported as
// log_likelihood (-inf when nothing was accepted), usable with a LikelihoodTrigger.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/log_math.hpp"

namespace fbrl::inference {

/// The simulator concept: `s(particle, action, rng)` samples `particle` forward in place and
/// returns the simulated observation, which is compared with the real one by `==`. For a
/// Bayes-adaptive particle the simulator also updates the particle's counts with the simulated
/// transition and observation (equal to the real one whenever the particle is kept).
template <class S, class Particle, class Action, class Observation>
concept ObservationSimulator = requires(S& s, Particle& x, const Action& a, fbrl::bn::Rng& rng) {
  requires std::equality_comparable_with <
      std::invoke_result_t<S&, Particle&, const Action&, fbrl::bn::Rng&>,
  const Observation& > ;
};

/// Options of a RejectionBelief.
struct RejectionOptions {
  /// Particles wanted after an update; 0 keeps the belief's size at its last assignment.
  std::size_t num_particles = 0;
  /// The budget is max_attempts_per_particle * target simulations per update (>= 1).
  std::size_t max_attempts_per_particle = 100;
};

enum class RejectionStatus {
  ok,       ///< the target number of particles was accepted
  partial,  ///< some, but fewer than the target, were accepted before the budget ran out
  failed,   ///< none was accepted; the belief is unchanged
};

/// What a rejection-sampling update did.
struct RejectionResult {
  /// Whether the target, some or no particles were accepted.
  RejectionStatus status = RejectionStatus::ok;
  /// Particles accepted (the belief's new size when any).
  std::size_t accepted = 0;
  /// Simulations made.
  std::size_t attempts = 0;
  /// log(accepted / attempts), an estimate of log p(o | b, a); -inf when none was accepted.
  double log_likelihood = 0.0;

  /// The target number was accepted.
  [[nodiscard]] bool ok() const noexcept { return status == RejectionStatus::ok; }
  /// ok().
  explicit operator bool() const noexcept { return ok(); }
};

/// An unweighted particle belief updated by rejection sampling (see the file comment).
template <std::copyable Particle, class Simulator>
class RejectionBelief {
 public:
  /// The particle type.
  using particle_type = Particle;

  /// An empty belief: set its particles with initialize() or assign().
  explicit RejectionBelief(Simulator simulator, RejectionOptions options = {})
      : simulator_(std::move(simulator)), options_(options) {
    check_options(options_);
  }

  /// Replaces the particles; the target size becomes particles.size() unless the options fix it.
  void assign(std::vector<Particle> particles) {
    particles_ = std::move(particles);
    size_ = particles_.size();
    assigned_size_ = size_;
  }

  /// Resizes to n particles drawn with draw(Particle&, Rng&) (copy-assigned into existing ones).
  template <class Draw>
  requires std::default_initializable<Particle> && std::invocable<Draw&, Particle&, fbrl::bn::Rng&>
  void initialize(std::size_t n, Draw&& draw, fbrl::bn::Rng& rng) {
    particles_.resize(std::max(n, particles_.size()));
    for (std::size_t i = 0; i < n; ++i) draw(particles_[i], rng);
    size_ = n;
    assigned_size_ = n;
  }

  /// The number of particles.
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// Whether there is no particle.
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  /// The particles.
  [[nodiscard]] std::span<const Particle> particles() const noexcept {
    return std::span<const Particle>(particles_).first(size_);
  }
  /// The particles, writable.
  [[nodiscard]] std::span<Particle> mutable_particles() noexcept {
    return std::span<Particle>(particles_).first(size_);
  }
  /// The number of particles update() aims for.
  [[nodiscard]] std::size_t target_size() const noexcept {
    return options_.num_particles > 0 ? options_.num_particles : assigned_size_;
  }

  /// A particle drawn uniformly at random (POMCP root sampling).
  [[nodiscard]] const Particle& sample(fbrl::bn::Rng& rng) const {
    if (size_ == 0) throw InvalidArgument("RejectionBelief::sample: the belief is empty");
    return particles_[rng.below(size_)];
  }
  /// Copies a particle drawn uniformly at random into `out`.
  void sample(Particle& out, fbrl::bn::Rng& rng) const { out = sample(rng); }

  /// One rejection-sampling update with the real observation (see the file comment).
  template <class Action, class Observation>
  requires ObservationSimulator<Simulator, Particle, Action, Observation> RejectionResult
  update(const Action& action, const Observation& observation, fbrl::bn::Rng& rng) {
    if (size_ == 0) throw InvalidArgument("RejectionBelief::update: the belief is empty");
    const std::size_t target = target_size();
    const std::size_t budget = options_.max_attempts_per_particle * target;
    if (next_.size() < target) next_.resize(target, particles_[0]);
    RejectionResult r;
    std::size_t k = 0;
    while (k < target && r.attempts < budget) {
      next_[k] = particles_[rng.below(size_)];
      ++r.attempts;
      if (std::invoke(simulator_, next_[k], action, rng) == observation) ++k;
    }
    r.accepted = k;
    r.log_likelihood =
        k == 0 ? kLogZero : std::log(static_cast<double>(k) / static_cast<double>(r.attempts));
    if (k == 0) {
      r.status = RejectionStatus::failed;
      return r;
    }
    r.status = k == target ? RejectionStatus::ok : RejectionStatus::partial;
    std::swap(particles_, next_);
    size_ = k;
    return r;
  }

  /// The options.
  [[nodiscard]] const RejectionOptions& options() const noexcept { return options_; }
  /// Replaces the options (checked first; InvalidArgument).
  void set_options(const RejectionOptions& options) {
    check_options(options);
    options_ = options;
  }
  /// The simulator.
  [[nodiscard]] Simulator& simulator() noexcept { return simulator_; }

 private:
  static void check_options(const RejectionOptions& o) {
    if (o.max_attempts_per_particle == 0) {
      throw InvalidArgument("RejectionOptions::max_attempts_per_particle must be at least 1");
    }
  }

  Simulator simulator_;
  RejectionOptions options_;
  std::vector<Particle> particles_;  // the first size_ are the belief
  std::vector<Particle> next_;       // the second buffer the update fills
  std::size_t size_ = 0;
  std::size_t assigned_size_ = 0;
};

}  // namespace fbrl::inference
