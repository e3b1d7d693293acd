// A reader of Tony Cassandra's `.pomdp` format (the input of pomdp-solve), producing a FlatPomdp.
//
// The accepted language, in short (docs/pomdp-format.md has the full description):
//
//   discount: 0.95                      # in [0, 1]
//   values: reward                      # or cost (costs become negative rewards); `rewards` too
//   states: 2                           # a count, or names: states: tiger-left tiger-right
//   actions: listen open-left open-right
//   observations: 2
//   start: 0.5 0.5                      # or: start: uniform | start: <state name or index>
//                                       #     start include: <states> | start exclude: <states>
//   T: listen identity                  # T: a [: s [: s' p]] with a matrix / row / single value
//   T: open-left uniform                # `*` matches every action, state or observation
//   O: listen : tiger-left 0.85 0.15    # O: a [: s' [: o p]]
//   R: listen : * : * : * -1            # R: a : s [: s' [: o v]]
//
// The preamble declarations may come in any order (each at most once); `start` may appear once
// anywhere after `states`; T/O/R entries need states, actions and observations declared first.
// Later entries override earlier ones where they overlap. Anything unspecified is 0; every T and
// O row must sum to 1 within `tolerance`.
//
// Lenient where real files are: `values: rewards` (and `costs`) is accepted, and a file without
// `discount:` is accepted when the caller supplies one (`PomdpReadOptions::discount`, the CLI's
// `--discount`); otherwise it is an error. In RL-style files `reset` as a T row means the episode
// ends there (or, with `reset_ends_episode = false`, that the state is redrawn from the start
// distribution); such rows take the start distribution as their successor distribution.
//
// Every problem with the input is reported as fbrl::ParseError(source, line, message), line being
// the 1-based line of the offending token (0 for a problem of the file as a whole, such as a
// missing declaration). Nothing else is thrown for any input (std::bad_alloc aside: the size
// limits below keep memory bounded).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

#include "fbrl/domains/flat_pomdp.hpp"

namespace fbrl::domains {

/// Options of read_pomdp.
struct PomdpReadOptions {
  /// The discount to use when the file has no `discount:` line. Without it such a file is an
  /// error.
  std::optional<double> discount;
  /// If true (and `discount` is set), `discount` replaces the file's value too.
  bool discount_overrides_file = false;
  /// Refuse `discount: 0` at its line unless the caller's discount replaces it (a planner needs
  /// gamma > 0; 0 is valid Cassandra syntax).
  bool require_positive_discount = false;
  /// Whether `reset` rows end the episode (true) or only redraw the state (false).
  bool reset_ends_episode = true;
  /// Tolerance of the row-sum checks (T rows, O rows, the start distribution).
  double tolerance = 1e-5;
  /// Upper bound on |S|, |A|, |O|, |A| x |S|, |S| x |O| and on the stored entries of the model
  /// (transition and observation non-zeros, reward values). Larger files are rejected with a
  /// ParseError rather than exhausting memory, before the model is allocated when the
  /// declarations already imply more (every T and O row stores at least one entry).
  std::int64_t max_entries = FlatPomdpBuilder::kDefaultMaxEntries;
};

/// Reads a `.pomdp` model from `in`; `source_name` names it in error messages ("file:line: ...").
/// Throws fbrl::ParseError on any malformed or inconsistent input.
[[nodiscard]] FlatPomdp read_pomdp(std::istream& in, const std::string& source_name,
                                   const PomdpReadOptions& options = {});

/// Reads the `.pomdp` file at `path`. Throws fbrl::ParseError(path, 0, ...) when it cannot be
/// opened, and as read_pomdp otherwise.
[[nodiscard]] FlatPomdp read_pomdp_file(const std::string& path,
                                        const PomdpReadOptions& options = {});

/// Reads a model from text already in memory (what the fuzzer and the tests use).
[[nodiscard]] FlatPomdp read_pomdp_string(std::string_view text, const std::string& source_name,
                                          const PomdpReadOptions& options = {});

}  // namespace fbrl::domains
