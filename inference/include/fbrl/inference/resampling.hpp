// Resampling: draw ancestor indices from a weighted particle set.
//
// Given non-negative weights w_1..w_N (normalised or not; W = sum_i w_i > 0) a scheme draws M
// ancestor indices a_1..a_M such that the number of copies c_i of particle i has expectation
// E[c_i] = M w_i / W (every scheme here is unbiased). They differ in the variance of c_i:
//
//  * multinomial: M independent draws from the categorical distribution w / W.
//      Var c_i = M p_i (1 - p_i). The textbook scheme (the paper's Algorithm "Importance
//      Sampling" resamples this way). Implemented in O(N + M) with sorted uniforms (normalised
//      exponential spacings), so no sort and no binary search.
//  * stratified: one uniform in each stratum [(k-1)/M, k/M). Var c_i <= multinomial.
//  * systematic: a single uniform u in [0, 1/M) and the points u + (k-1)/M. c_i is always
//      floor(M p_i) or ceil(M p_i); the lowest variance here and the cheapest (one draw).
//
// All schemes write the ancestors in non-decreasing order, never select an index of weight
// zero, and allocate nothing. They are usable on their own (outside ParticleFilter).
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"

namespace fbrl::inference {

enum class ResamplingScheme { multinomial, stratified, systematic };

/// "multinomial", "stratified" or "systematic".
[[nodiscard]] std::string_view to_string(ResamplingScheme scheme) noexcept;

/// The scheme called `name` (as printed by to_string); throws fbrl::InvalidArgument naming the
/// accepted values otherwise.
[[nodiscard]] ResamplingScheme parse_resampling_scheme(std::string_view name);

/// Draws ancestors.size() ancestor indices from `weights` by `scheme` into `ancestors`, in
/// non-decreasing order.
///
/// Throws fbrl::InvalidArgument when `weights` is empty, and fbrl::NumericalError when a weight is
/// negative or not finite or when all weights are zero (there is nothing to resample from; a
/// particle filter reports that case before it gets here). `ancestors` may be empty (nothing is
/// drawn). Consumes rng draws: multinomial M + 1, stratified M, systematic 1.
void resample(ResamplingScheme scheme, std::span<const double> weights,
              std::span<std::uint32_t> ancestors, fbrl::bn::Rng& rng);

/// The same, with a caller workspace of at least ancestors.size() + 1 doubles, which makes
/// multinomial resampling about twice as fast (each exponential spacing is drawn once instead of
/// twice). Identical results and engine state as the overload without workspace. Throws
/// fbrl::InvalidArgument if the workspace is too small.
void resample(ResamplingScheme scheme, std::span<const double> weights,
              std::span<std::uint32_t> ancestors, fbrl::bn::Rng& rng, std::span<double> workspace);

/// Converts ancestor indices into offspring counts: counts[i] = number of k with ancestors[k] == i.
/// `counts` must have one entry per particle; indices outside it throw fbrl::InvalidArgument.
void offspring_counts(std::span<const std::uint32_t> ancestors, std::span<std::uint32_t> counts);

}  // namespace fbrl::inference

namespace fbrl::inference {

/// Rearranges `items` in place so that, as a multiset, it holds c_i copies of the original
/// items[i], where c_i is the number of times i occurs in `ancestors` (ancestors.size() ==
/// items.size(), as from resample()). The resulting order is unspecified.
///
/// An item with at least one offspring stays in its slot untouched; only the slots of items
/// without offspring are overwritten, by copy-assignment from an item with surplus copies. So at
/// most N - (number of distinct ancestors) copies are made, no element is constructed or
/// destroyed, and element storage (a vector member's capacity, say) is reused.
///
/// `counts` and `free_slots` are caller-provided workspaces of items.size() entries each.
/// Returns the number of copy-assignments performed. Throws fbrl::InvalidArgument on mismatched
/// sizes or an ancestor index out of range.
template <class T>
std::size_t resample_in_place(std::span<T> items, std::span<const std::uint32_t> ancestors,
                              std::span<std::uint32_t> counts,
                              std::span<std::uint32_t> free_slots) {
  const std::size_t n = items.size();
  if (ancestors.size() != n || counts.size() < n || free_slots.size() < n) {
    throw InvalidArgument(
        "resample_in_place: ancestors and workspaces must have one entry per item");
  }
  offspring_counts(ancestors, counts.first(n));
  std::size_t num_free = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (counts[i] == 0) free_slots[num_free++] = static_cast<std::uint32_t>(i);
  }
  std::size_t next_free = 0;
  for (std::size_t i = 0; i < n && next_free < num_free; ++i) {
    for (std::uint32_t c = counts[i]; c > 1; --c) items[free_slots[next_free++]] = items[i];
  }
  return num_free;
}

}  // namespace fbrl::inference
