// libFuzzer target for the Cassandra .pomdp reader.
//
// Contract under test: for ANY input, read_pomdp_string either returns a valid FlatPomdp or
// throws an fbrl::Error (in practice a ParseError). Any other exception escapes and is reported
// by libFuzzer as a crash; so are sanitizer findings and the invariant checks below, which
// simulate a few steps of every accepted model and check what they return against the tables.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/domains/flat_pomdp.hpp"
#include "fbrl/domains/pomdp_reader.hpp"

namespace {

void check(bool condition) {
  if (!condition) __builtin_trap();
}

void exercise(const fbrl::domains::FlatPomdp& m, std::uint64_t seed) {
  check(m.num_states() >= 1 && m.num_actions() >= 1 && m.num_observations() >= 1);
  check(m.discount() >= 0.0 && m.discount() <= 1.0);
  fbrl::bn::Rng rng(seed);
  int s = m.sample_start(rng);
  check(s >= 0 && s < m.num_states() && m.start_probability(s) > 0.0);
  for (int k = 0; k < 32; ++k) {
    const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(m.num_actions())));
    const int before = s;
    const auto r = m.step(s, a, rng);
    check(s >= 0 && s < m.num_states());
    check(r.observation >= 0 && r.observation < m.num_observations());
    check(m.transition_probability(before, a, s) > 0.0);
    check(m.observation_probability(a, s, r.observation) > 0.0);
    check(std::isfinite(r.reward) && r.reward == m.reward(before, a, s, r.observation));
    check(r.reward >= m.min_reward() && r.reward <= m.max_reward());
    check(r.terminal == m.terminal(before, a, s));
    double sum = 0.0;
    for (double p : m.transitions(before, a).probabilities) sum += p;
    check(std::abs(sum - 1.0) < 1e-9);
    if (r.terminal) s = m.sample_start(rng);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fbrl::domains::PomdpReadOptions options;
  options.discount = 0.95;        // so that files without `discount:` get further
  options.max_entries = 1 << 16;  // keeps every input fast and small
  try {
    const auto model = fbrl::domains::read_pomdp_string(text, "fuzz", options);
    exercise(model, size);
  } catch (const fbrl::Error&) {
    // A rejection: expected for most inputs.
  }
  return 0;
}
