// The published reinvigoration sampler's bookkeeping, as an ablation (McmcVariant::original):
// what the original implementation of the FBA-POMDP paper did, with its importance-sampling
// defect fixed (the particles count the real observation). It lets users reproduce the
// published learning curves and compare them with the exact sampler side by side.
//
//   * one chain, started from one particle drawn from the current belief (by weight), with the
//     expected CPTs of its counts; no burn-in;
//   * each iteration (BayesAdaptiveGibbs::iterate_original): the CPTs are the expected CPTs of
//     the chain's counts, which include the current sequences; one graph move is proposed;
//     an accepted move makes a particle (the new graphs, prior + the counts of the current
//     sequences, their last state), a rejected one makes none; then the sequences of a block of
//     episodes (GibbsOptions::episodes_per_iteration; 0 = all, as the original did) are redrawn
//     by FFBS under those CPTs, i.e. under the graphs from before the move;
//   * it stops after as many accepted moves as particles are wanted.
// Guard: a chain that accepts nothing (a structure prior without candidates, or data that pin
// the graph) would never stop. After kOriginalIterationsPerParticle iterations per wanted
// particle the remaining particles are made from the chain's state as it is then (counted in
// ReinvigorationResult::padded_particles).
//
// What is biased about it (docs/inference.md discusses it): the particles are the states
// right after accepted moves only, so graphs the chain leaves easily are over-represented and
// graphs it stays in are under-represented (a rejected move would have repeated the current
// state, and MCMC averages need those repeats); one short chain from one particle refills the
// whole belief, so the new belief is concentrated near that particle; and the sequences are
// drawn under counts that include the sequences themselves (ParameterUpdate::expected_counts),
// which favours self-consistent explanations.
#pragma once

#include <span>

#include "fbrl/bn/random.hpp"
#include "fbrl/inference/bayes_adaptive.hpp"
#include "fbrl/inference/dbn_hmm.hpp"
#include "fbrl/inference/reinvigoration.hpp"

namespace fbrl::inference {

/// Iterations per wanted particle after which the original sampler stops looking for accepted
/// moves (see the file comment).
inline constexpr int kOriginalIterationsPerParticle = 100;

/// The original sampler (see the file comment). Uses options.num_particles (0 = as many as
/// `current`), options.gibbs.episodes_per_iteration and the structure proposal of the model;
/// ignores chains, burn-in, thinning, draws per iteration and persistence. Status impossible
/// (no particles) when no starting point fits the history.
[[nodiscard]] ReinvigorationResult reinvigorate_original(
    const BayesAdaptiveModel& model, const History& history,
    std::span<const BayesAdaptiveParticle> current, std::span<const double> weights,
    const ReinvigorationOptions& options, bn::Rng& rng);

}  // namespace fbrl::inference
