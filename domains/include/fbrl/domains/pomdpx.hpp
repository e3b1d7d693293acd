// PomdpX, the XML format of the APPL toolkit (SARSOP), read into and written from a
// FactoredDomain.
//
// Reading. The accepted subset (docs/domains.md has the full description):
//
//   <pomdpx>
//     <Discount>0.95</Discount>
//     <Variable>
//       <StateVar vnamePrev="tiger_0" vnameCurr="tiger_1" fullyObs="false">
//         <ValueEnum>left right</ValueEnum>            (or <NumValues>2</NumValues>)
//       </StateVar>
//       <ObsVar vname="hear"><ValueEnum>hear-left hear-right</ValueEnum></ObsVar>
//       <ActionVar vname="act"><ValueEnum>open-left open-right listen</ValueEnum></ActionVar>
//       <RewardVar vname="r"/>
//     </Variable>
//     <InitialStateBelief>  <CondProb> per state variable (Var = vnamePrev or vnameCurr)
//     <StateTransitionFunction>  <CondProb> per state variable (Var = vnameCurr)
//     <ObsFunction>  <CondProb> per observation variable
//     <RewardFunction>  <Func> per reward variable (the rewards add up)
//     <TerminalFunction>  optional fbrl extension: <Func> whose value 1 ends the episode
//                         (without it, a state value that absorbs and earns nothing does)
//   </pomdpx>
//
// A <CondProb> has <Var>, <Parent> (names separated by blanks, or `null`) and
// <Parameter type="TBL"> with <Entry> elements: <Instance> lists one value per parent then one
// for the variable (a <Func>: one per parent only), each a value name, a value index, `*` (every
// value, the same numbers) or `-` (every value, the numbers of <ProbTable>/<ValueTable> run over
// the `-` positions, the last fastest). <ProbTable> may also be `identity` (1 where every `-`
// position has the same value) or `uniform` (the variable, which must be `-`, uniform). Later
// entries override earlier ones; what no entry sets is 0. Values of a <NumValues> variable are
// called s0, s1, ... (a0, ... for the action, o0, ... for observations) or by their index.
// type="DD" (decision diagrams) is refused.
//
// The action variable may be a parent of any function. Transition parents are previous-slice
// variables, the action and current-slice variables (no cycles); observation parents are the
// action and current-slice variables. A state variable with fullyObs="true" is observed exactly:
// the reader adds an observation feature with its name and an identity CPT. A node's parents are
// the declared ones (minus the action) under every action, except that an <Entry> fixing the
// action may carry the attribute fbrl-parents="names": that action's own parents, a subset of
// the declared ones its rows must not depend on beyond (fbrl's extension, which other readers
// ignore; the writer uses it for nodes whose parents differ between actions, so writing a domain
// and reading it back gives the same graphs).
//
// The result is a FactoredDomain whose every node is known: the prior model is the file's model,
// every prior total `known_count`, the structure prior fixed to the file's graphs (a prior file,
// apply_prior_spec in prior_spec.hpp, makes some nodes learned). Names: a state variable called
// `x_0` / `x_1` (the APPL convention) becomes the feature `x`; otherwise its vnameCurr.
//
// Every problem is a ParseError(source, line, "<Element>: message"): XML syntax (with the line of
// pugixml's offset), an unknown variable or value, an undeclared parent, a table row that does
// not sum to one, a cycle, a missing function, a DD parameter, a model above `max_entries`.
//
// Writing: every built-in factored domain (its true model, start distribution, reward and
// terminal functions, which are tabulated by enumeration over (s, a, s') and stored over the
// features they depend on). An observation feature that copies a state variable exactly (what
// the reader makes of fullyObs="true") is written back as fullyObs="true", so a file read and
// written again reads back. An episodic domain's end is written twice: as fbrl's
// <TerminalFunction>, and as standard PomdpX for other readers: a last state variable fbrl_end
// (running, ended; marked fbrl-episode-end="true") that turns ended when the terminal function is
// 1 and stays so, every step from it worth 0. The reader drops that variable again (taking every
// table where it is running), so writing and reading gives the same domain.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fbrl/domains/factored_domain.hpp"

namespace fbrl::domains {

/// Settings of the PomdpX reader.
struct PomdpxReadOptions {
  /// The discount when the file has none (without it such a file is an error); with
  /// discount_overrides_file it replaces the file's value too.
  std::optional<double> discount;
  /// Use `discount` even when the file gives one.
  bool discount_overrides_file = false;
  /// The domain's horizon (PomdpX has none).
  int horizon = 30;
  /// The prior total of every (known) node.
  double known_count = 1e4;
  /// Tolerance of the row-sum checks: a row whose sum is off 1 by more is an error. Rows off by
  /// more than kStrictTolerance (but within `tolerance`) are renormalised to sum to 1, and
  /// counted in `renormalised` when it is set.
  double tolerance = kStrictTolerance;
  /// The row-sum tolerance below which a row is taken as it is, never renormalised.
  static constexpr double kStrictTolerance = 1e-5;
  /// When set, receives the number of rows that were renormalised.
  std::int64_t* renormalised = nullptr;
  /// Upper bound on the cells of any one table and on their sum over the file.
  std::int64_t max_entries = 20'000'000;
};

/// Reads a PomdpX model from text in memory; `source_name` names it in error messages.
[[nodiscard]] FactoredDomain read_pomdpx_string(std::string_view text,
                                                const std::string& source_name,
                                                const PomdpxReadOptions& options = {});

/// Reads the PomdpX file at `path` (ParseError(path, 0, ...) when it cannot be opened or is a
/// folder). The domain's name is the file's stem. A file is parsed once per process: the last
/// few domains read are kept, by path, content hash and options, and a second read of the same
/// file and content returns a copy (`renormalised` is reported from the first parse).
[[nodiscard]] FactoredDomain read_pomdpx_file(const std::string& path,
                                              const PomdpxReadOptions& options = {});

/// The PomdpX name of every node of the domain read_pomdpx_string makes of `text`, by node id: a
/// state variable's vnamePrev (its value now), then its vnameCurr (its next value), then each
/// <ObsVar>'s vname, then the observation of each fullyObs variable (its vnameCurr). Reads only
/// the <Variable> section.
[[nodiscard]] std::vector<std::string> pomdpx_node_names(std::string_view text,
                                                         const std::string& source_name);

/// How many times read_pomdpx_file has parsed a file in this process (reads answered from its
/// cache are not counted).
[[nodiscard]] std::int64_t pomdpx_files_parsed();

/// Settings of the PomdpX writer.
struct PomdpxWriteOptions {
  /// Refuse domains with more than this many (s, a, s') triples: the reward and terminal
  /// functions are tabulated by enumerating them.
  std::int64_t max_enumeration = 50'000'000;
};

/// Writes the true model of `domain` as PomdpX (InvalidArgument when it is too large to
/// tabulate). The prior (learned nodes, structure prior, prior counts) is not part of the file.
void write_pomdpx(const FactoredDomain& domain, std::ostream& out,
                  const PomdpxWriteOptions& options = {});

/// write_pomdpx into a string.
[[nodiscard]] std::string pomdpx_string(const FactoredDomain& domain,
                                        const PomdpxWriteOptions& options = {});

}  // namespace fbrl::domains
