// Importance-sampling particle filter (sequential importance resampling) over any particle type.
//
// The belief is a set of particles x_1..x_N with normalised weights w_1..w_N. After an action a
// and a real observation o, update() does, for every particle,
//
//     x_i' ~ q(. | x_i, a, o)        (the propagator samples the particle forward, in place)
//     l_i  = the weight factor       (returned by the propagator; for the bootstrap filter the
//                                     likelihood p(o | x_i, a, x_i'))
//     w_i' = w_i l_i / L,   L = sum_j w_j l_j,
//
// and returns log L, the log of the update's marginal likelihood (with uniform prior weights,
// the log of the mean weight factor: the paper's log L_t). The product of the L's over a history
// is an unbiased estimate of the history's likelihood under the prior belief. Afterwards the
// particles are resampled (every step, when the effective sample size falls below a fraction of
// N, or never), which resets the weights to 1/N.
//
// The particle type is the caller's: a flat state, or a Bayes-adaptive hyper-state (state, graph,
// Dirichlet counts). What happens in a step is entirely the propagator's business, e.g. for a
// Bayes-adaptive particle: sample s' from the particle's expected model, take as weight factor
// the probability of the real observation under the counts before the update, then add the
// transition and the real observation to the counts. Evidence about rewards or termination can
// be folded into the observation type and the weight factor the same way.
//
// Failure modes:
//  * Every weight factor is zero (the observation is impossible under every particle): update()
//    returns UpdateStatus::all_weights_zero and log_likelihood = -inf, never NaN. The particles
//    are left as propagated (each is a valid object; none is consistent with the observation),
//    the weights are reset to uniform, and the accumulated log-likelihood becomes -inf, so a
//    likelihood trigger fires; the caller should reinvigorate or restart from the prior.
//  * Particle depletion: after many steps with resampling, few distinct particles remain and the
//    belief cannot represent the posterior's spread (in a Bayes-adaptive filter the graphs and
//    counts are never rejuvenated). The accumulated log-likelihood falling below a threshold is
//    the usual trigger for reinvigoration.
//  * A negative, NaN or infinite weight factor is a bug in the propagator: fbrl::NumericalError
//    naming the particle. After an exception the particles are valid but unspecified.
//
// Storage: particles live in one std::vector for the filter's lifetime. Resampling is in place
// (resample_in_place): surviving particles stay where they are and the slots of particles without
// offspring are overwritten by copy-assignment, so no particle is constructed or destroyed after
// the first update and, for a particle holding vectors, their capacity is reused.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/log_math.hpp"
#include "fbrl/inference/resampling.hpp"

#if defined(FBRL_WITH_TBB)
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#endif

namespace fbrl::inference {

/// A weight factor given by its logarithm. A propagator returns this instead of a plain double
/// when its factors may underflow (many observation nodes, densities); the filter then works in
/// log space for that update (one log and one exp per particle more).
struct LogWeight {
  /// log of the weight factor (-inf: weight 0).
  double value = kLogZero;
};

/// The propagator concept: `p(particle, action, observation, rng)` samples `particle` forward in
/// place given the action and the real observation, and returns the weight factor: a double
/// l >= 0 (a likelihood, not its log) or a LogWeight. It may keep state (a reference to a model,
/// scratch buffers); it is called once per particle per update, in particle order, unless
/// ParticleFilterOptions::parallel_block is set.
template <class P, class Particle, class Action, class Observation>
concept ParticlePropagator = requires(P& p, Particle& x, const Action& a, const Observation& o,
                                      fbrl::bn::Rng& rng) {
  requires std::same_as<
      std::invoke_result_t<P&, Particle&, const Action&, const Observation&, fbrl::bn::Rng&>,
      LogWeight> || std::convertible_to <
      std::invoke_result_t<P&, Particle&, const Action&, const Observation&, fbrl::bn::Rng&>,
  double > ;
};

/// Optional: a propagator with a member `session(bool copies)` hands the filter, for each block
/// of one update, a callable with the propagator's signature that it calls for the block's
/// particles in order and destroys before resampling. `copies` says whether the particles may
/// hold copies made since the last update (a resampling, or particles set from outside). A
/// session may remember what it did to earlier particles of its block: BayesAdaptivePropagator's
/// lets such copies share their new counts.
template <class P>
concept SessionPropagator = requires(P& p, bool copies) {
  p.session(copies);
};

/// When update() resamples.
enum class ResampleWhen {
  every_step,  ///< after every update (the paper's Algorithm "Importance Sampling")
  ess_below,   ///< when ESS < ess_threshold * N (weights carry over otherwise)
  never,       ///< never (sequential importance sampling; weights degenerate over time)
};

/// Options of a ParticleFilter. Defaults follow the paper: multinomial resampling every step.
struct ParticleFilterOptions {
  /// How the particles are resampled.
  ResamplingScheme scheme = ResamplingScheme::multinomial;
  /// When the particles are resampled.
  ResampleWhen when = ResampleWhen::every_step;
  /// Fraction of N below which the effective sample size triggers resampling (ess_below only).
  double ess_threshold = 0.5;
  /// 0: the propagator is called serially with the caller's engine. k > 0: particles are split
  /// into fixed blocks of k; block b gets its own engine seeded derive_seed(r, b), r one draw of
  /// the caller's engine, and blocks run in parallel on TBB when fbrl is built with it (serially
  /// otherwise, with the same result). The outcome depends only on k, not on the thread count.
  /// The propagator must then be safe to call concurrently on different particles.
  std::size_t parallel_block = 0;
};

enum class UpdateStatus {
  ok,                ///< weights are a normalised distribution
  all_weights_zero,  ///< every weight factor was zero; weights were reset to uniform
};

/// What an update did.
struct UpdateResult {
  /// Whether some particle had a positive weight.
  UpdateStatus status = UpdateStatus::ok;
  /// log L = log sum_i w_i l_i (w normalised before the update); -inf when all weights are zero.
  double log_likelihood = 0.0;
  /// Effective sample size 1 / sum_i w_i'^2 of the weights after weighting, before resampling
  /// (0 when all weights are zero).
  double effective_sample_size = 0.0;
  /// Whether the particles were resampled.
  bool resampled = false;
  /// Copy-assignments done by resampling (particles without offspring overwritten).
  std::size_t copies = 0;

  /// Some particle had a positive weight.
  [[nodiscard]] bool ok() const noexcept { return status == UpdateStatus::ok; }
  /// ok().
  explicit operator bool() const noexcept { return ok(); }
};

/// Accumulates log-likelihoods since the last reset and fires when the sum falls below a
/// threshold (the reinvigoration trigger: the paper resamples the belief from the history
/// whenever the log-likelihood of the observations since the last time drops below, e.g., -10).
/// -inf contributions are allowed and make it fire until reset.
class LikelihoodTrigger {
 public:
  /// A trigger that fires below `threshold`.
  explicit LikelihoodTrigger(double threshold = -10.0) : threshold_(threshold) {}
  /// Adds one update's log-likelihood.
  void add(double log_likelihood) noexcept { accumulated_ += log_likelihood; }
  /// Whether the accumulated log-likelihood is below the threshold.
  [[nodiscard]] bool fired() const noexcept { return accumulated_ < threshold_; }
  /// The log-likelihood accumulated since the last reset.
  [[nodiscard]] double accumulated() const noexcept { return accumulated_; }
  /// The threshold.
  [[nodiscard]] double threshold() const noexcept { return threshold_; }
  /// Sets the threshold (the accumulated sum is kept).
  void set_threshold(double threshold) noexcept { threshold_ = threshold; }
  /// Starts accumulating from 0 again.
  void reset() noexcept { accumulated_ = 0.0; }

 private:
  double threshold_;
  double accumulated_ = 0.0;
};

/// The importance-sampling particle filter. `Particle` is any copyable type; `Propagator` is a
/// callable satisfying ParticlePropagator for the Action and Observation types passed to update()
/// (checked there, so one propagator may serve several action/observation types).
///
/// Example (a bootstrap filter on a flat state):
///
///     auto step = [&](int& s, const int& a, const int& o, fbrl::bn::Rng& rng) {
///       s = model.sample_next(s, a, rng);
///       return model.observation_probability(a, s, o);
///     };
///     fbrl::inference::ParticleFilter<int, decltype(step)> belief(step);
///     belief.initialize(1000, [&](int& s, fbrl::bn::Rng& r) { s = model.sample_start(r); }, rng);
///     auto r = belief.update(action, observation, rng);
///     if (!r) { /* impossible observation: reinvigorate or reset */ }
///     int root_state = belief.sample(rng);   // POMCP root sampling
template <std::copyable Particle, class Propagator>
class ParticleFilter {
 public:
  /// The particle type.
  using particle_type = Particle;
  /// The propagator type.
  using propagator_type = Propagator;

  /// An empty filter: set its particles with initialize() or assign().
  explicit ParticleFilter(Propagator propagator, ParticleFilterOptions options = {})
      : propagator_(std::move(propagator)), options_(options) {
    check_options(options_);
  }

  // ---- Setting the particles -------------------------------------------------------------

  /// Replaces the particles (uniform weights) and resets the accumulated log-likelihood.
  void assign(std::vector<Particle> particles) {
    particles_ = std::move(particles);
    after_assign();
  }

  /// Replaces the particles with copies of [first, last), copy-assigning into the existing
  /// particles where possible (no reallocation when the size does not grow). Uniform weights;
  /// resets the accumulated log-likelihood. For reinvigoration: refill the belief from samples.
  template <std::forward_iterator It>
  void assign(It first, It last) {
    particles_.assign(first, last);
    after_assign();
  }

  /// Resizes to n particles and draws each with `draw(Particle&, Rng&)` (copy-assign into the
  /// existing objects, so calling it again reuses storage). Uniform weights; resets the
  /// accumulated log-likelihood.
  template <class Draw>
  requires std::default_initializable<Particle> && std::invocable<Draw&, Particle&, fbrl::bn::Rng&>
  void initialize(std::size_t n, Draw&& draw, fbrl::bn::Rng& rng) {
    particles_.resize(n);
    for (auto& x : particles_) draw(x, rng);
    after_assign();
  }

  /// Sets the weights (non-negative, finite, not all zero; normalised here). Throws
  /// fbrl::InvalidArgument on a size mismatch or a bad weight.
  void set_weights(std::span<const double> weights) {
    if (weights.size() != particles_.size()) {
      throw InvalidArgument("ParticleFilter::set_weights: " + std::to_string(weights.size()) +
                            " weights for " + std::to_string(particles_.size()) + " particles");
    }
    double total = 0.0;
    for (std::size_t i = 0; i < weights.size(); ++i) {
      if (!(weights[i] >= 0.0) || !std::isfinite(weights[i])) {
        throw InvalidArgument("ParticleFilter::set_weights: weight " + std::to_string(i) + " is " +
                              std::to_string(weights[i]));
      }
      total += weights[i];
    }
    if (!(total > 0.0)) throw InvalidArgument("ParticleFilter::set_weights: all weights are zero");
    for (std::size_t i = 0; i < weights.size(); ++i) weights_[i] = weights[i] / total;
    uniform_ = false;
    rebuild_cumulative();
  }

  /// Sets every weight to 1/N.
  void set_uniform_weights() {
    std::fill(weights_.begin(), weights_.end(), 1.0 / static_cast<double>(weights_.size()));
    uniform_ = true;
  }

  // ---- Reading the belief ----------------------------------------------------------------

  /// The number of particles N.
  [[nodiscard]] std::size_t size() const noexcept { return particles_.size(); }
  /// Whether there is no particle.
  [[nodiscard]] bool empty() const noexcept { return particles_.empty(); }
  /// The particles.
  [[nodiscard]] std::span<const Particle> particles() const noexcept { return particles_; }
  /// Mutable access (e.g. to edit particles in place); weights are unaffected.
  [[nodiscard]] std::span<Particle> mutable_particles() noexcept {
    copies_ = true;  // the caller may copy particles into the span
    return particles_;
  }
  /// Particle i.
  [[nodiscard]] const Particle& particle(std::size_t i) const { return particles_[i]; }
  /// Normalised weights (sum 1), parallel to particles().
  [[nodiscard]] std::span<const double> weights() const noexcept { return weights_; }
  /// The weight of particle i.
  [[nodiscard]] double weight(std::size_t i) const { return weights_[i]; }
  /// True when every weight is exactly 1/N (right after resampling or assignment).
  [[nodiscard]] bool has_uniform_weights() const noexcept { return uniform_; }
  /// 1 / sum_i w_i^2 (N with uniform weights).
  [[nodiscard]] double effective_sample_size() const noexcept {
    return uniform_ ? static_cast<double>(size())
                    : fbrl::inference::effective_sample_size(weights_);
  }

  /// Calls f(particle, weight) for every particle.
  template <class F>
  void for_each_weighted(F&& f) const {
    for (std::size_t i = 0; i < particles_.size(); ++i) f(particles_[i], weights_[i]);
  }

  /// sum_i w_i f(x_i): the belief's expectation of f.
  template <class F>
  [[nodiscard]] double expectation(F&& f) const {
    double s = 0.0;
    for (std::size_t i = 0; i < particles_.size(); ++i) {
      s += weights_[i] * static_cast<double>(f(particles_[i]));
    }
    return s;
  }

  /// The index of a particle drawn with probability equal to its weight: O(1) with uniform
  /// weights, O(log N) otherwise. Never returns a particle of weight zero. One engine draw.
  [[nodiscard]] std::size_t sample_index(fbrl::bn::Rng& rng) const {
    if (particles_.empty()) throw InvalidArgument("ParticleFilter::sample: the filter is empty");
    if (uniform_) return static_cast<std::size_t>(rng.below(particles_.size()));
    const std::size_t n = particles_.size();
    const double target = rng.uniform() * cumulative_[n - 1];
    const auto first = cumulative_.begin();
    const auto it = std::upper_bound(first, first + static_cast<std::ptrdiff_t>(n), target);
    std::size_t i = static_cast<std::size_t>(it - first);
    if (i >= particles_.size() || weights_[i] == 0.0) i = last_positive_;
    return i;
  }

  /// A particle drawn by weight (POMCP root sampling).
  [[nodiscard]] const Particle& sample(fbrl::bn::Rng& rng) const {
    return particles_[sample_index(rng)];
  }

  /// Copy-assigns a particle drawn by weight into `out` (reusing out's storage).
  void sample(Particle& out, fbrl::bn::Rng& rng) const { out = particles_[sample_index(rng)]; }

  // ---- Updating --------------------------------------------------------------------------

  /// Propagates and weighs every particle with the action and the real observation, then
  /// resamples according to the options. Returns the log marginal likelihood of the update and
  /// adds it to log_likelihood(). See the file comment for the failure modes.
  template <class Action, class Observation>
  requires ParticlePropagator<Propagator, Particle, Action, Observation> UpdateResult
  update(const Action& action, const Observation& observation, fbrl::bn::Rng& rng) {
    using Result = std::invoke_result_t<Propagator&, Particle&, const Action&, const Observation&,
                                        fbrl::bn::Rng&>;
    constexpr bool kLogMode = std::same_as<Result, LogWeight>;
    const std::size_t n = particles_.size();
    if (n == 0) throw InvalidArgument("ParticleFilter::update: the filter has no particles");

    // 1. Propagate and weigh: weights_[i] <- w_i l_i (linear) or log w_i + log l_i (log mode).
    auto body = [&](std::size_t begin, std::size_t end, fbrl::bn::Rng& engine) {
      auto session = [this]() -> decltype(auto) {
        if constexpr (SessionPropagator<Propagator>) {
          return propagator_.session(copies_);
        } else {
          return std::ref(propagator_);
        }
      }();
      for (std::size_t i = begin; i < end; ++i) {
        if constexpr (kLogMode) {
          const LogWeight lw = std::invoke(session, particles_[i], action, observation, engine);
          if (std::isnan(lw.value) || lw.value == std::numeric_limits<double>::infinity()) {
            bad_factor(i, lw.value);
          }
          weights_[i] = safe_log(weights_[i]) + lw.value;
        } else {
          const double l =
              static_cast<double>(std::invoke(session, particles_[i], action, observation, engine));
          if (!(l >= 0.0) || l == std::numeric_limits<double>::infinity()) bad_factor(i, l);
          weights_[i] *= l;
        }
      }
    };
    try {
      run_blocks(n, body, rng);
    } catch (...) {
      set_uniform_weights();  // weights_ may hold partial products or logs: make them valid
      throw;
    }

    // 2. Normalise. In log mode the maximum is factored out first.
    double shift = 0.0;
    if constexpr (kLogMode) {
      double m = kLogZero;
      for (double v : weights_) m = std::max(m, v);
      shift = m;
      if (m == kLogZero) {
        std::fill(weights_.begin(), weights_.end(), 0.0);
      } else {
        for (double& v : weights_) v = std::exp(v - m);
      }
    }
    double total = 0.0;
    for (double v : weights_) total += v;
    UpdateResult result;
    if (!(total > 0.0)) {
      set_uniform_weights();
      result.status = UpdateStatus::all_weights_zero;
      result.log_likelihood = kLogZero;
      log_likelihood_ = kLogZero;
      return result;
    }
    if (!std::isfinite(total)) {
      throw NumericalError("ParticleFilter::update: the sum of the weights overflows");
    }
    result.log_likelihood = shift + std::log(total);
    log_likelihood_ += result.log_likelihood;
    const double inv = 1.0 / total;
    double sum_sq = 0.0;
    for (double& v : weights_) {
      v *= inv;
      sum_sq += v * v;
    }
    result.effective_sample_size = 1.0 / sum_sq;
    uniform_ = false;

    // 3. Resample.
    const bool resample_now =
        options_.when == ResampleWhen::every_step ||
        (options_.when == ResampleWhen::ess_below &&
         result.effective_sample_size < options_.ess_threshold * static_cast<double>(n));
    if (resample_now) {
      result.copies = resample(rng);
      result.resampled = true;
    } else {
      rebuild_cumulative();
      copies_ = false;
    }
    return result;
  }

  /// Resamples now with the configured scheme (weights become uniform). Returns the number of
  /// particles overwritten. Throws fbrl::InvalidArgument when the filter is empty.
  std::size_t resample(fbrl::bn::Rng& rng) {
    const std::size_t n = particles_.size();
    if (n == 0) throw InvalidArgument("ParticleFilter::resample: the filter has no particles");
    std::size_t copies = 0;
    if (!uniform_ || options_.scheme == ResamplingScheme::multinomial) {
      // (Uniform weights under systematic/stratified resampling would copy nothing: skip.)
      fbrl::inference::resample(options_.scheme, weights_, ancestors_, rng, cumulative_);
      copies = resample_in_place(std::span<Particle>(particles_), ancestors_, counts_, free_);
      resample_in_place(std::span<std::uint32_t>(lineage_), ancestors_, counts_, free_);
      count_lineages();
    }
    copies_ = true;
    set_uniform_weights();
    return copies;
  }

  // ---- Log-likelihood since the last reset (the reinvigoration trigger) ------------------

  /// Sum of the update log-likelihoods since the last reset (assignment resets it too); -inf
  /// after an all-weights-zero update.
  [[nodiscard]] double log_likelihood() const noexcept { return log_likelihood_; }
  /// Starts accumulating the log-likelihood from 0 again.
  void reset_log_likelihood() noexcept { log_likelihood_ = 0.0; }

  // ---- Lineages since the last assignment (a degeneracy trigger) -------------------------

  /// How many of the particles of the last assignment (or reset_lineages()) still have a
  /// descendant among the current particles: N right after it, falling as resampling copies some
  /// particles over others. Resampling never creates a lineage, so once the particles descend
  /// from a few, everything the propagator does not change (in a Bayes-adaptive belief: the
  /// graphs and most of the counts) is down to those few. Copies made through
  /// mutable_particles() are not tracked.
  [[nodiscard]] std::size_t distinct_lineages() const noexcept { return distinct_lineages_; }
  /// Makes every current particle the root of its own lineage again.
  void reset_lineages() {
    std::iota(lineage_.begin(), lineage_.end(), std::uint32_t{0});
    distinct_lineages_ = lineage_.size();
  }

  // ---- Options and propagator ------------------------------------------------------------

  /// The options.
  [[nodiscard]] const ParticleFilterOptions& options() const noexcept { return options_; }
  /// Replaces the options (checked first; InvalidArgument).
  void set_options(const ParticleFilterOptions& options) {
    check_options(options);
    options_ = options;
  }
  /// The propagator.
  [[nodiscard]] Propagator& propagator() noexcept { return propagator_; }
  /// The propagator, read-only.
  [[nodiscard]] const Propagator& propagator() const noexcept { return propagator_; }

 private:
  static void check_options(const ParticleFilterOptions& o) {
    if (!(o.ess_threshold >= 0.0 && o.ess_threshold <= 1.0)) {
      throw InvalidArgument("ParticleFilterOptions::ess_threshold must be in [0, 1], got " +
                            std::to_string(o.ess_threshold));
    }
  }

  [[noreturn]] static void bad_factor(std::size_t i, double v) {
    throw NumericalError("ParticleFilter::update: the propagator returned weight factor " +
                         std::to_string(v) + " for particle " + std::to_string(i) +
                         " (factors must be finite and non-negative)");
  }

  void after_assign() {
    const std::size_t n = particles_.size();
    weights_.assign(n, n > 0 ? 1.0 / static_cast<double>(n) : 0.0);
    cumulative_.resize(n + 1);  // also the multinomial resampling workspace (n + 1 doubles)
    ancestors_.resize(n);
    counts_.resize(n);
    free_.resize(n);
    lineage_.resize(n);
    reset_lineages();
    uniform_ = true;
    copies_ = true;
    log_likelihood_ = 0.0;
  }

  // Counts the distinct values of lineage_ (counts_ is free after resampling: its marks).
  void count_lineages() {
    std::fill(counts_.begin(), counts_.end(), 0U);
    std::size_t distinct = 0;
    for (const std::uint32_t root : lineage_) {
      if (counts_[root] == 0U) {
        counts_[root] = 1U;
        ++distinct;
      }
    }
    distinct_lineages_ = distinct;
  }

  void rebuild_cumulative() {
    double c = 0.0;
    for (std::size_t i = 0; i < weights_.size(); ++i) {
      c += weights_[i];
      cumulative_[i] = c;
      if (weights_[i] > 0.0) last_positive_ = i;
    }
  }

  template <class Body>
  void run_blocks(std::size_t n, Body& body, fbrl::bn::Rng& rng) {
    const std::size_t block = options_.parallel_block;
    if (block == 0 || n <= block) {
      if (block == 0) {
        body(0, n, rng);
      } else {
        fbrl::bn::Rng engine(fbrl::bn::derive_seed(rng(), 0));
        body(0, n, engine);
      }
      return;
    }
    const std::uint64_t root = rng();
    const std::size_t num_blocks = (n + block - 1) / block;
    auto run = [&](std::size_t b) {
      fbrl::bn::Rng engine(fbrl::bn::derive_seed(root, b));
      body(b * block, std::min(n, (b + 1) * block), engine);
    };
#if defined(FBRL_WITH_TBB)
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, num_blocks),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t b = r.begin(); b != r.end(); ++b) run(b);
                      });
#else
    for (std::size_t b = 0; b < num_blocks; ++b) run(b);
#endif
  }

  Propagator propagator_;
  ParticleFilterOptions options_;
  std::vector<Particle> particles_;
  std::vector<double> weights_;
  std::vector<double> cumulative_;  // n + 1: cumulative weights, resampling workspace
  std::vector<std::uint32_t> ancestors_;
  std::vector<std::uint32_t> counts_;
  std::vector<std::uint32_t> free_;
  std::vector<std::uint32_t> lineage_;  // root (index at the last assignment) of each particle
  std::size_t distinct_lineages_ = 0;
  std::size_t last_positive_ = 0;
  bool uniform_ = true;
  bool copies_ = true;  // resampled or set from outside since the last update
  double log_likelihood_ = 0.0;
};

}  // namespace fbrl::inference
