// A generic Metropolis-Hastings kernel, shared by the Bayes-net structure MCMC and the belief
// reinvigoration.
//
// To sample a target p(x) known up to a constant, one MH step from the current x:
//
//   1. propose an edit e ~ q(. | x) that would turn x into x' (an edit may be the whole x');
//   2. compute log alpha = [log p(x') - log p(x)] + [log q(x | x') - log q(x' | x)];
//   3. accept (apply e, x <- x') with probability min(1, exp(log alpha)); otherwise keep x.
//
// The chain has p as its stationary distribution when q can reach the whole support. Edits make
// local moves cheap: a structure move changes one family, so the log-target difference is one
// family's score change and nothing is copied unless the move is accepted.
//
// A move object M supplies the three pieces (concept MhMove):
//
//     struct MyMove {
//       using edit_type = Edit;
//       MhProposal<Edit> propose(const State& x, fbrl::bn::Rng& rng);    // e, log q-ratio, valid
//       double log_target_delta(const State& x, const Edit& e);          // log p(x') - log p(x)
//       void apply(State& x, const Edit& e);                             // x <- x'
//     };
//
// Conventions and corner cases:
//  * log_proposal_ratio is log q(x | x') - log q(x' | x): 0 for a symmetric proposal.
//  * An invalid proposal (valid = false: an edit outside the support, e.g. an edge that would
//    make a cycle) is a rejection: the target is not evaluated and x stays. This is exact when
//    the invalid edits are counted in q (the target is zero there).
//  * log_target_delta may be -inf (x' impossible: always rejected) or +inf (x impossible and x'
//    possible: always accepted). Use log_ratio(new, old) to form it from two log-targets; it
//    defines -inf - -inf as 0. A NaN log acceptance ratio is a bug in the move:
//    fbrl::NumericalError.
//  * One uniform draw per evaluated proposal (also when log alpha >= 0), so the number of draws
//    does not depend on the target: chains stay in step for common-random-number comparisons.
#pragma once

#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/inference/log_math.hpp"

namespace fbrl::inference {

/// A proposed edit with its log proposal ratio log q(x | x') - log q(x' | x).
template <class Edit>
struct MhProposal {
  /// The proposed edit.
  Edit edit{};
  /// log q(x | x') - log q(x' | x).
  double log_proposal_ratio = 0.0;
  /// False when the edit leaves the support (the step is then a rejection).
  bool valid = true;
};

/// The outcome of one step.
enum class MhOutcome { accepted, rejected, invalid };

/// Counts of a chain's steps. accepted + rejected + invalid = proposed.
struct MhStatistics {
  /// Steps made.
  std::uint64_t proposed = 0;
  /// Steps accepted.
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;  ///< evaluated and rejected
  std::uint64_t invalid = 0;   ///< proposals outside the support

  /// accepted / proposed (0 before the first step).
  [[nodiscard]] double acceptance_rate() const noexcept {
    return proposed == 0 ? 0.0 : static_cast<double>(accepted) / static_cast<double>(proposed);
  }
  /// accepted / (accepted + rejected): the rate among valid proposals.
  [[nodiscard]] double valid_acceptance_rate() const noexcept {
    const std::uint64_t v = accepted + rejected;
    return v == 0 ? 0.0 : static_cast<double>(accepted) / static_cast<double>(v);
  }
  /// Counts one step's outcome.
  void record(MhOutcome o) noexcept {
    ++proposed;
    if (o == MhOutcome::accepted) ++accepted;
    if (o == MhOutcome::rejected) ++rejected;
    if (o == MhOutcome::invalid) ++invalid;
  }
  /// Adds another chain's counts.
  MhStatistics& operator+=(const MhStatistics& o) noexcept {
    proposed += o.proposed;
    accepted += o.accepted;
    rejected += o.rejected;
    invalid += o.invalid;
    return *this;
  }
  /// Sets every count to 0.
  void reset() noexcept { *this = MhStatistics{}; }
};

/// The accept/reject test: true with probability min(1, exp(log_alpha)). -inf is never
/// accepted, +inf always; NaN throws fbrl::NumericalError. Always consumes one uniform draw.
[[nodiscard]] inline bool metropolis_accept(double log_alpha, fbrl::bn::Rng& rng) {
  const double u = rng.uniform();
  if (std::isnan(log_alpha)) {
    throw NumericalError(
        "metropolis_accept: the log acceptance ratio is NaN (a log-target or log proposal "
        "ratio is +inf - inf or NaN)");
  }
  if (log_alpha >= 0.0) return true;
  return u < std::exp(log_alpha);  // exp(-inf) = 0: never accepted
}

/// The move concept (see the file comment).
template <class M, class State>
concept MhMove = requires(M& m, const State& cx, State& x, fbrl::bn::Rng& rng,
                          const typename M::edit_type& e) {
  typename M::edit_type;
  { m.propose(cx, rng) } -> std::same_as<MhProposal<typename M::edit_type>>;
  { m.log_target_delta(cx, e) } -> std::convertible_to<double>;
  m.apply(x, e);
};

/// A move over whole states, from a proposal and a log-target function:
///   propose(const State& x, State& x_new, Rng&) -> double   writes x' and returns
///                                                           log q(x | x') - log q(x' | x)
///   log_target(const State& x) -> double                     log p(x) up to a constant (-inf ok)
/// The edit is the proposed state itself. The log-target of the current state is cached, so each
/// step evaluates log_target once (call reset_cache() if x is changed behind the move's back).
template <class State, class Propose, class LogTarget>
class StateProposalMove {
 public:
  /// The edit is the proposed state.
  using edit_type = State;

  /// A move from a proposal and a log-target function (see the class comment).
  StateProposalMove(Propose propose, LogTarget log_target)
      : propose_(std::move(propose)), log_target_(std::move(log_target)) {}

  /// Draws x' and its log proposal ratio.
  MhProposal<State> propose(const State& x, fbrl::bn::Rng& rng) {
    MhProposal<State> p;
    p.edit = x;
    p.log_proposal_ratio = static_cast<double>(propose_(x, p.edit, rng));
    return p;
  }
  /// log p(x') - log p(x) (the current state's log-target cached).
  double log_target_delta(const State& x, const State& proposed) {
    if (!cached_) {
      current_ = static_cast<double>(log_target_(x));
      cached_ = true;
    }
    pending_ = static_cast<double>(log_target_(proposed));
    return log_ratio(pending_, current_);
  }
  /// Moves to x'.
  void apply(State& x, const State& proposed) {
    x = proposed;
    current_ = pending_;
  }
  /// Forgets the cached log-target (after x changed behind the move's back).
  void reset_cache() noexcept { cached_ = false; }

 private:
  Propose propose_;
  LogTarget log_target_;
  bool cached_ = false;
  double current_ = 0.0;
  double pending_ = 0.0;
};

/// One Metropolis-Hastings step of `move` on `x`; records the outcome in `stats`.
template <class State, MhMove<State> Move>
MhOutcome metropolis_hastings_step(State& x, Move& move, fbrl::bn::Rng& rng, MhStatistics& stats) {
  auto proposal = move.propose(static_cast<const State&>(x), rng);
  MhOutcome outcome = MhOutcome::invalid;
  if (proposal.valid) {
    const double delta =
        static_cast<double>(move.log_target_delta(static_cast<const State&>(x), proposal.edit));
    // +inf + -inf (target impossible -> possible, proposal impossible back) is NaN: a bug.
    const double log_alpha = delta + proposal.log_proposal_ratio;
    if (metropolis_accept(log_alpha, rng)) {
      move.apply(x, proposal.edit);
      outcome = MhOutcome::accepted;
    } else {
      outcome = MhOutcome::rejected;
    }
  }
  stats.record(outcome);
  return outcome;
}

/// `steps` Metropolis-Hastings steps; returns the number accepted.
template <class State, MhMove<State> Move>
std::uint64_t metropolis_hastings_run(State& x, Move& move, std::uint64_t steps, fbrl::bn::Rng& rng,
                                      MhStatistics& stats) {
  std::uint64_t accepted = 0;
  for (std::uint64_t i = 0; i < steps; ++i) {
    if (metropolis_hastings_step(x, move, rng, stats) == MhOutcome::accepted) ++accepted;
  }
  return accepted;
}

}  // namespace fbrl::inference
