// Readers and writers of the bn file formats: BIF networks, CSV datasets and plain-text parent
// lists. Every reader rejects bad input with fbrl::ParseError("<source>:<line>: what") (line 0
// when the file as a whole is wrong) and never crashes; a file that cannot be opened is an
// fbrl::InvalidArgument naming the path.
//
// BIF (the format of the bnlearn network repository):
//   network NAME { property ...; }
//   variable NAME { type discrete [ K ] { s1, s2, ..., sK }; property ...; }
//   probability ( CHILD | P1, P2, ... ) { (p1state, p2state, ...) f1, ..., fK; default ...;
//                                        table f1 f2 ...; property ...; }
//   Between tokens whitespace, // and /* */ comments, ',' and '|' are ignored. A name or state is
//   any run of characters other than whitespace and ,;{}()| (so `0-3_days`, `12+` are fine);
//   "quoted strings" are single tokens. In `table` the child's value varies slowest and the last
//   parent fastest. Rows may come in any order, are keyed by state names, and must each sum to 1
//   within 0.01 (their numbers are kept as written; every reader of a table normalises).
//
// CSV: a header of variable names, then one row per sample; a value is a state name (or, for a
//   variable without state names, its integer index). Blank lines are skipped, fields may be
//   "quoted" ("" escapes a quote), and surrounding spaces are trimmed.
//
// Parent list: one line per node, `child: parent1 parent2 ...` (commas allowed), `#` comments;
//   nodes without a line have no parents.
#pragma once

#include <iosfwd>
#include <string>
#include <string_view>

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/structure.hpp"

namespace fbrl::bn {

/// A static Bayes net with names: variable i of `space` is output node i of `network` (which has
/// no input nodes).
struct BayesNet {
  /// The network's name (from the file; "unknown" when it has none).
  std::string name = "unknown";
  /// The variables: names, cardinalities and state names.
  FactoredSpace space;
  /// The CPTs, as probability tables over `space`'s variables.
  Network network;
};

/// The whole content of a file; InvalidArgument when it cannot be read.
[[nodiscard]] std::string read_text_file(const std::string& path);

/// Parses BIF text. `source` names the input in error messages.
[[nodiscard]] BayesNet parse_bif(std::string_view text, const std::string& source = "<bif>");
/// Reads a BIF file.
[[nodiscard]] BayesNet read_bif(const std::string& path);
/// Writes `net` as BIF (rows keyed by state names, numbers in shortest round-trip form). Names
/// that are not plain words are written "quoted"; InvalidArgument when a name is empty or contains
/// a double quote.
void write_bif(std::ostream& os, const BayesNet& net);
[[nodiscard]] std::string to_bif(const BayesNet& net);

/// Parses CSV text. Without a schema, a column whose values are all non-negative integers gets
/// cardinality max + 1 and no state names; any other column gets the distinct values as states,
/// in order of first appearance. With a schema the header must name exactly its variables (in
/// any order); the dataset's columns follow the schema's order.
[[nodiscard]] Dataset parse_csv(std::string_view text, const std::string& source = "<csv>",
                                const FactoredSpace* schema = nullptr);
[[nodiscard]] Dataset read_csv(const std::string& path, const FactoredSpace* schema = nullptr);
/// Writes a header and one line per row, values as state names.
void write_csv(std::ostream& os, const Dataset& data);

/// Parses a parent list into a static structure over `space`'s variables (no input nodes).
[[nodiscard]] TwoSliceStructure parse_parent_list(std::string_view text, const FactoredSpace& space,
                                                  const std::string& source = "<structure>");
[[nodiscard]] TwoSliceStructure read_parent_list(const std::string& path,
                                                 const FactoredSpace& space);
/// Writes one `child: parents` line per node (parentless nodes included).
[[nodiscard]] std::string to_parent_list(const TwoSliceStructure& s, const FactoredSpace& space);

}  // namespace fbrl::bn
