// libFuzzer target for the PomdpX reader.
//
// Contract under test: for ANY input, read_pomdpx_string either returns a valid FactoredDomain
// or throws an fbrl::Error (in practice a ParseError). Any other exception escapes and is
// reported by libFuzzer as a crash; so are sanitizer findings and the checks below, which
// simulate a few steps of every accepted model, and write it back and read it again.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/domains/factored_domain.hpp"
#include "fbrl/domains/pomdpx.hpp"

namespace {

void check(bool condition) {
  if (!condition) __builtin_trap();
}

void exercise(const fbrl::domains::FactoredDomain& d, std::uint64_t seed) {
  fbrl::domains::validate(d);  // throws (a crash here) if the reader built something invalid
  fbrl::bn::Rng rng(seed);
  const auto n = static_cast<std::size_t>(d.num_state_features());
  std::vector<int> values(static_cast<std::size_t>(d.num_nodes()), 0);
  fbrl::domains::sample_start(d, std::span<int>(values).first(n), rng);
  for (int k = 0; k < 16; ++k) {
    const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(d.num_actions)));
    const auto outcome = fbrl::domains::step(d, a, values, rng);
    check(std::isfinite(outcome.reward));
    for (int j = 0; j < d.num_nodes(); ++j) {
      check(values[static_cast<std::size_t>(j)] >= 0 &&
            values[static_cast<std::size_t>(j)] < d.true_model[0].structure().cardinality(j));
    }
    for (std::size_t i = 0; i < n; ++i) values[i] = values[n + i];
  }
  // The writer accepts what the reader built (small models only: it enumerates (s, a, s')).
  fbrl::domains::PomdpxWriteOptions write;
  write.max_enumeration = 1 << 14;
  try {
    const std::string text = fbrl::domains::pomdpx_string(d, write);
    const auto back = fbrl::domains::read_pomdpx_string(text, "again");
    check(back.true_model == d.true_model && back.start == d.start);
  } catch (const fbrl::InvalidArgument&) {
    // Too large to tabulate.
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fbrl::domains::PomdpxReadOptions options;
  options.discount = 0.95;        // so that files without <Discount> get further
  options.max_entries = 1 << 16;  // keeps every input fast and small
  try {
    const auto model = fbrl::domains::read_pomdpx_string(text, "fuzz", options);
    exercise(model, size);
  } catch (const fbrl::ParseError&) {
    // A rejection: expected for most inputs.
  }
  return 0;
}
