// The PomdpX reader: pugixml parses the XML (Debian's libpugixml-dev; chosen because it is small,
// has a DOM with the byte offset of every node, which gives the line numbers of the error
// messages, and reads a file in one pass without a schema); everything after that is here: the
// variables, the dense tables of every <CondProb> and <Func>, and the FactoredDomain built from
// them.
#include <pugixml.hpp>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "build_util.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/domains/pomdpx.hpp"

namespace fbrl::domains {

namespace {

// A variable of the file, as a position of a table.
enum class Kind : std::uint8_t { kAction, kPrev, kCurr, kObs, kReward };

struct Ref {
  Kind kind = Kind::kAction;
  int index = 0;  // state, observation or reward variable number
};

struct StateVarInfo {
  std::string prev;
  std::string curr;
  bn::Variable variable;
  bool fully_observed = false;
};

// The whole text of an element: every character-data child, joined by a blank (a comment
// inside <ProbTable>1 0 <!-- c --> 0 1</ProbTable> splits it into two pieces, not one number
// list cut short).
std::string text_of(pugi::xml_node node) {
  std::string out;
  for (pugi::xml_node c : node.children()) {
    if (c.type() != pugi::node_pcdata && c.type() != pugi::node_cdata) continue;
    if (!out.empty()) out += ' ';
    out += c.value();
  }
  return out;
}

std::vector<std::string_view> split_words(std::string_view text) {
  std::vector<std::string_view> out;
  std::size_t k = 0;
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (k < text.size()) {
    while (k < text.size() && blank(text[k])) ++k;
    const std::size_t start = k;
    while (k < text.size() && !blank(text[k])) ++k;
    if (k > start) out.push_back(text.substr(start, k - start));
  }
  return out;
}

std::string quote(std::string_view text) {
  std::string out = "'";
  for (std::size_t k = 0; k < text.size() && k < 40; ++k) {
    const auto c = static_cast<unsigned char>(text[k]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (text.size() > 40) out += "...";
  return out + "'";
}

bool parse_int(std::string_view text, std::int64_t& out) {
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, out);
  return r.ec == std::errc() && r.ptr == end;
}

bool parse_double(std::string_view text, double& out) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, out);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(out);
}

// How one Instance position is given.
struct Slot {
  enum Mode : std::uint8_t { kFixed, kStar, kDash } mode = kFixed;
  int value = 0;
};

// A dense table over positions (the last fastest), built from <Entry> elements.
struct DenseTable {
  std::vector<Ref> declared;  // the <Parent> list (and the variable): what an <Instance> gives
  std::vector<int> kept;      // per declared position: its index in `positions`, or -1 (left out)
  std::vector<Ref> positions;
  std::vector<int> cards;
  std::vector<std::int64_t> strides;
  std::vector<double> cells;
  pugi::xml_node element;  // the <CondProb> or <Func>
  // Per action: the parents an fbrl-parents attribute gave that action's entries (if any).
  std::vector<std::optional<std::vector<Ref>>> action_parents;
};

class Reader {
 public:
  Reader(std::string_view text, std::string source, const PomdpxReadOptions& options)
      : text_(text), source_(std::move(source)), options_(options) {
    for (std::size_t k = 0; k < text.size(); ++k) {
      if (text[k] == '\n') newlines_.push_back(static_cast<std::ptrdiff_t>(k));
    }
  }

  FactoredDomain read();
  /// The PomdpX name of every node of the domain read() makes (pomdpx_node_names).
  std::vector<std::string> node_names();
  /// After read(): did the file give its own <Discount>?
  [[nodiscard]] bool had_discount() const { return had_discount_; }

 private:
  bool had_discount_ = false;
  // The state variable fbrl's writer adds for the episode end (fbrl-episode-end="true", the last
  // <StateVar>), or -1. It duplicates the <TerminalFunction>: its tables are read and then
  // dropped, every other table taken where it is "running".
  int end_state_ = -1;
  [[nodiscard]] int line_of(std::ptrdiff_t offset) const {
    if (offset < 0) return 0;
    return 1 + static_cast<int>(std::lower_bound(newlines_.begin(), newlines_.end(), offset) -
                                newlines_.begin());
  }
  [[nodiscard]] int line_of(pugi::xml_node node) const { return line_of(node.offset_debug()); }

  [[noreturn]] void fail(pugi::xml_node node, const std::string& what) const {
    throw ParseError(source_, node ? line_of(node) : 0,
                     node ? "<" + std::string(node.name()) + ">: " + what : what);
  }

  pugi::xml_node child(pugi::xml_node parent, const char* name, bool required) const {
    pugi::xml_node found;
    for (pugi::xml_node c : parent.children(name)) {
      if (found) fail(c, "appears twice in <" + std::string(parent.name()) + ">");
      found = c;
    }
    if (!found && required) fail(parent, "has no <" + std::string(name) + ">");
    return found;
  }

  pugi::xml_node parse_variables(pugi::xml_document& doc);
  void read_variables(pugi::xml_node root);
  bn::Variable read_values(pugi::xml_node var, const std::string& name) const;
  [[nodiscard]] Ref lookup(pugi::xml_node where, std::string_view name) const;
  [[nodiscard]] int card_of(Ref r) const;
  [[nodiscard]] const bn::Variable& variable_of(Ref r) const;
  [[nodiscard]] std::string name_of(Ref r) const;
  [[nodiscard]] int value_of(pugi::xml_node where, Ref r, std::string_view token) const;
  DenseTable read_table(pugi::xml_node function, bool conditional);
  // Returns the action value the entry's <Instance> fixes, or -1.
  int fill_entry(DenseTable& t, pugi::xml_node entry, bool conditional) const;
  void check_rows(DenseTable& t) const;

  std::string_view text_;
  std::string source_;
  PomdpxReadOptions options_;
  std::vector<std::ptrdiff_t> newlines_;
  std::int64_t total_cells_ = 0;

  std::vector<StateVarInfo> states_;
  std::vector<bn::Variable> observations_;
  bn::Variable action_;
  std::string action_name_;
  std::vector<std::string> rewards_;
  std::unordered_map<std::string, Ref> names_;
};

bn::Variable Reader::read_values(pugi::xml_node var, const std::string& name) const {
  const pugi::xml_node num = var.child("NumValues");
  const pugi::xml_node en = var.child("ValueEnum");
  if (static_cast<bool>(num) == static_cast<bool>(en))
    fail(var, "needs exactly one of <NumValues> and <ValueEnum>");
  bn::Variable v;
  v.name = name;
  if (num) {
    const std::string num_text = text_of(num);
    const auto words = split_words(num_text);
    std::int64_t k = 0;
    if (words.size() != 1 || !parse_int(words[0], k) || k < 1 || k > 1'000'000)
      fail(num, "expected a count in 1..1000000, got " + quote(num_text));
    v.cardinality = static_cast<int>(k);
    return v;
  }
  const std::string names = text_of(en);
  for (std::string_view w : split_words(names)) v.states.emplace_back(w);
  if (v.states.empty()) fail(en, "lists no values");
  for (std::size_t i = 0; i < v.states.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (v.states[i] == v.states[j]) fail(en, "lists the value " + quote(v.states[i]) + " twice");
    }
  }
  v.cardinality = static_cast<int>(v.states.size());
  return v;
}

void Reader::read_variables(pugi::xml_node root) {
  const pugi::xml_node vars = child(root, "Variable", true);
  auto declare = [&](pugi::xml_node where, const std::string& name, Ref r) {
    if (name.empty()) fail(where, "a variable without a name");
    if (name == "null" || name == "*" || name == "-") fail(where, "reserved name " + quote(name));
    if (!names_.emplace(name, r).second) fail(where, "the name " + quote(name) + " is used twice");
  };
  for (pugi::xml_node v : vars.children()) {
    if (v.type() != pugi::node_element) continue;
    const std::string tag = v.name();
    if (tag == "StateVar") {
      StateVarInfo info;
      info.prev = v.attribute("vnamePrev").value();
      info.curr = v.attribute("vnameCurr").value();
      const std::string fo = v.attribute("fullyObs").value();
      if (!fo.empty() && fo != "true" && fo != "false")
        fail(v, "fullyObs must be true or false, not " + quote(fo));
      info.fully_observed = fo == "true";
      // x_0 / x_1 (the usual convention) is the feature x.
      std::string name = info.curr;
      if (info.prev.size() > 2 && info.curr.size() == info.prev.size() &&
          info.prev.ends_with("_0") && info.curr.ends_with("_1") &&
          info.prev.substr(0, info.prev.size() - 2) == info.curr.substr(0, info.curr.size() - 2))
        name = info.prev.substr(0, info.prev.size() - 2);
      info.variable = read_values(v, name);
      const int index = static_cast<int>(states_.size());
      if (end_state_ >= 0) fail(v, "a <StateVar> after the fbrl-episode-end variable");
      if (std::string_view(v.attribute("fbrl-episode-end").value()) == "true") {
        if (info.variable.cardinality != 2)
          fail(v, "the fbrl-episode-end variable must have two values (running, ended)");
        end_state_ = index;
      }
      declare(v, info.prev, {Kind::kPrev, index});
      declare(v, info.curr, {Kind::kCurr, index});
      states_.push_back(std::move(info));
    } else if (tag == "ObsVar") {
      const std::string name = v.attribute("vname").value();
      declare(v, name, {Kind::kObs, static_cast<int>(observations_.size())});
      observations_.push_back(read_values(v, name));
    } else if (tag == "ActionVar") {
      if (!action_name_.empty()) fail(v, "a second <ActionVar> (fbrl reads one action variable)");
      action_name_ = v.attribute("vname").value();
      declare(v, action_name_, {Kind::kAction, 0});
      action_ = read_values(v, action_name_);
    } else if (tag == "RewardVar") {
      const std::string name = v.attribute("vname").value();
      declare(v, name, {Kind::kReward, static_cast<int>(rewards_.size())});
      rewards_.push_back(name);
    } else {
      fail(v, "unknown element in <Variable>");
    }
  }
  if (states_.empty()) fail(vars, "declares no <StateVar>");
  if (action_name_.empty()) fail(vars, "declares no <ActionVar>");
  if (rewards_.empty()) fail(vars, "declares no <RewardVar>");
}

Ref Reader::lookup(pugi::xml_node where, std::string_view name) const {
  const auto it = names_.find(std::string(name));
  if (it == names_.end()) fail(where, "unknown variable " + quote(name));
  return it->second;
}

const bn::Variable& Reader::variable_of(Ref r) const {
  switch (r.kind) {
    case Kind::kAction:
      return action_;
    case Kind::kObs:
      return observations_[static_cast<std::size_t>(r.index)];
    default:
      return states_[static_cast<std::size_t>(r.index)].variable;
  }
}

int Reader::card_of(Ref r) const { return variable_of(r).cardinality; }

std::string Reader::name_of(Ref r) const {
  switch (r.kind) {
    case Kind::kAction:
      return action_name_;
    case Kind::kPrev:
      return states_[static_cast<std::size_t>(r.index)].prev;
    case Kind::kCurr:
      return states_[static_cast<std::size_t>(r.index)].curr;
    case Kind::kObs:
      return observations_[static_cast<std::size_t>(r.index)].name;
    case Kind::kReward:
      return rewards_[static_cast<std::size_t>(r.index)];
  }
  return {};
}

int Reader::value_of(pugi::xml_node where, Ref r, std::string_view token) const {
  const bn::Variable& v = variable_of(r);
  for (std::size_t k = 0; k < v.states.size(); ++k) {
    if (v.states[k] == token) return static_cast<int>(k);
  }
  std::string_view digits = token;
  const char prefix = r.kind == Kind::kAction ? 'a' : r.kind == Kind::kObs ? 'o' : 's';
  if (v.states.empty() && digits.size() > 1 && digits.front() == prefix) digits.remove_prefix(1);
  std::int64_t k = 0;
  if (parse_int(digits, k) && k >= 0 && k < v.cardinality) return static_cast<int>(k);
  fail(where, quote(token) + " is not a value of " + quote(name_of(r)));
}

int Reader::fill_entry(DenseTable& t, pugi::xml_node entry, bool conditional) const {
  const pugi::xml_node inst = child(entry, "Instance", true);
  const pugi::xml_node table = child(entry, conditional ? "ProbTable" : "ValueTable", true);
  const std::string inst_text = text_of(inst);
  const auto all_tokens = split_words(inst_text);
  if (all_tokens.size() != t.declared.size())
    fail(inst, "has " + std::to_string(all_tokens.size()) + " values, expected " +
                   std::to_string(t.declared.size()) + " (one per " +
                   (conditional ? "parent and one for the variable)" : "parent)"));
  // The positions left out are '*' in every entry (read_table): their tokens are skipped.
  std::vector<std::string_view> tokens;
  for (std::size_t j = 0; j < all_tokens.size(); ++j)
    if (t.kept[j] >= 0) tokens.push_back(all_tokens[j]);
  const std::size_t np = t.positions.size();
  std::vector<Slot> slots(np);
  std::int64_t dash_count = 1;
  for (std::size_t k = 0; k < np; ++k) {
    if (tokens[k] == "*") {
      slots[k].mode = Slot::kStar;
    } else if (tokens[k] == "-") {
      slots[k].mode = Slot::kDash;
      dash_count *= t.cards[k];
    } else {
      slots[k].value = value_of(inst, t.positions[k], tokens[k]);
    }
  }
  const std::string table_text = text_of(table);
  const auto words = split_words(table_text);
  enum class Fill : std::uint8_t { kNumbers, kIdentity, kUniform } fill = Fill::kNumbers;
  std::vector<double> numbers;
  if (conditional && words.size() == 1 && words[0] == "identity") {
    fill = Fill::kIdentity;
    int card = -1;
    for (std::size_t k = 0; k < np; ++k) {
      if (slots[k].mode != Slot::kDash) continue;
      if (card >= 0 && t.cards[k] != card)
        fail(table, "identity needs '-' positions with equal numbers of values");
      card = t.cards[k];
    }
    if (slots[np - 1].mode != Slot::kDash) fail(table, "identity needs '-' for the variable");
  } else if (conditional && words.size() == 1 && words[0] == "uniform") {
    fill = Fill::kUniform;
    if (slots[np - 1].mode != Slot::kDash) fail(table, "uniform needs '-' for the variable");
  } else {
    for (std::string_view w : words) {
      double x = 0.0;
      if (!parse_double(w, x)) fail(table, quote(w) + " is not a finite number");
      if (conditional && x < 0.0) fail(table, "a negative probability " + quote(w));
      numbers.push_back(x);
    }
    if (static_cast<std::int64_t>(numbers.size()) != dash_count)
      fail(table, "has " + std::to_string(numbers.size()) + " numbers, expected " +
                      std::to_string(dash_count) + " (the product of the '-' positions' sizes)");
  }
  // Odometer over the free (star and dash) positions, the last fastest.
  int action = -1;
  for (std::size_t k = 0; k < np; ++k) {
    if (t.positions[k].kind == Kind::kAction && slots[k].mode == Slot::kFixed)
      action = slots[k].value;
  }
  std::vector<std::size_t> free;
  std::vector<int> v(np, 0);
  for (std::size_t k = 0; k < np; ++k) {
    if (slots[k].mode == Slot::kFixed) {
      v[k] = slots[k].value;
    } else {
      free.push_back(k);
    }
  }
  while (true) {
    std::int64_t cell = 0;
    std::int64_t dash = 0;
    bool same = true;
    int first_dash = -1;
    for (std::size_t k = 0; k < np; ++k) {
      cell += v[k] * t.strides[k];
      if (slots[k].mode == Slot::kDash) {
        dash = dash * t.cards[k] + v[k];
        if (first_dash < 0) first_dash = v[k];
        same = same && v[k] == first_dash;
      }
    }
    double& target = t.cells[static_cast<std::size_t>(cell)];
    switch (fill) {
      case Fill::kNumbers:
        target = numbers[static_cast<std::size_t>(dash)];
        break;
      case Fill::kIdentity:
        target = same ? 1.0 : 0.0;
        break;
      case Fill::kUniform:
        target = 1.0 / t.cards[np - 1];
        break;
    }
    std::size_t q = free.size();
    while (q > 0) {
      const std::size_t k = free[q - 1];
      if (++v[k] < t.cards[k]) break;
      v[k] = 0;
      --q;
    }
    if (q == 0) return action;
  }
}

// Keeps the cells of `t` where position k has value `value`, and drops the position.
void keep_slice(DenseTable& t, std::size_t k, int value) {
  for (int& j : t.kept) {
    if (j == static_cast<int>(k)) {
      j = -1;
    } else if (j > static_cast<int>(k)) {
      --j;
    }
  }
  const std::int64_t stride = t.strides[k];
  const std::int64_t card = t.cards[k];
  std::vector<double> kept;
  kept.reserve(t.cells.size() / static_cast<std::size_t>(card));
  for (std::size_t i = 0; i < t.cells.size(); ++i)
    if ((static_cast<std::int64_t>(i) / stride) % card == value) kept.push_back(t.cells[i]);
  t.cells = std::move(kept);
  t.positions.erase(t.positions.begin() + static_cast<std::ptrdiff_t>(k));
  t.cards.erase(t.cards.begin() + static_cast<std::ptrdiff_t>(k));
  t.strides.assign(t.positions.size(), 1);
  for (std::size_t j = t.positions.size(); j-- > 1;) t.strides[j - 1] = t.strides[j] * t.cards[j];
}

// Does a cell of `t` change with the value of position k (the others fixed)?
bool depends_on(const DenseTable& t, std::size_t k) {
  const std::int64_t stride = t.strides[k];
  const std::int64_t card = t.cards[k];
  const std::int64_t block = stride * card;
  const auto n = static_cast<std::int64_t>(t.cells.size());
  for (std::int64_t b = 0; b < n; b += block)
    for (std::int64_t x = 1; x < card; ++x)
      for (std::int64_t i = 0; i < stride; ++i)
        if (t.cells[static_cast<std::size_t>(b + x * stride + i)] !=
            t.cells[static_cast<std::size_t>(b + i)])
          return true;
  return false;
}

DenseTable Reader::read_table(pugi::xml_node function, bool conditional) {
  DenseTable t;
  t.element = function;
  const pugi::xml_node var = child(function, "Var", true);
  const std::string var_text = text_of(var);
  const auto var_words = split_words(var_text);
  if (var_words.size() != 1) fail(var, "expected one variable name, got " + quote(var_text));
  const Ref self = lookup(var, var_words[0]);
  const pugi::xml_node parent = child(function, "Parent", true);
  const std::string parent_text = text_of(parent);
  const auto parent_words = split_words(parent_text);
  if (!(parent_words.size() == 1 && parent_words[0] == "null")) {
    for (std::string_view w : parent_words) {
      const Ref r = lookup(parent, w);
      if (r.kind == Kind::kReward || r.kind == Kind::kObs)
        fail(parent, quote(w) + " cannot be a parent (it is a " +
                         (r.kind == Kind::kObs ? "n observation" : " reward") + " variable)");
      for (const Ref& q : t.positions) {
        if (q.kind == r.kind && q.index == r.index) fail(parent, "lists " + quote(w) + " twice");
      }
      if (r.kind == self.kind && r.index == self.index)
        fail(parent, quote(w) + " is a parent of itself");
      t.positions.push_back(r);
    }
  }
  if (conditional) t.positions.push_back(self);
  t.declared = t.positions;
  // A parent that is '*' in every <Entry> (and that no fbrl-parents names) cannot change a cell:
  // it is left out before the table is allocated (SARSOP's files list parents so).
  const pugi::xml_node param = child(function, "Parameter", true);
  {
    std::vector<bool> wild(t.declared.size(), true);
    if (conditional) wild.back() = false;
    bool any = false;
    for (pugi::xml_node c : param.children("Entry")) {
      any = true;
      const std::string inst_text = text_of(c.child("Instance"));
      const auto tokens = split_words(inst_text);
      if (tokens.size() != wild.size()) {
        wild.assign(wild.size(), false);  // fill_entry names the error
        break;
      }
      for (std::size_t j = 0; j < tokens.size(); ++j)
        if (tokens[j] != "*") wild[j] = false;
      for (std::string_view w : split_words(c.attribute("fbrl-parents").value())) {
        const auto it = names_.find(std::string(w));
        for (std::size_t j = 0; it != names_.end() && j < wild.size(); ++j)
          if (t.declared[j].kind == it->second.kind && t.declared[j].index == it->second.index)
            wild[j] = false;
      }
    }
    t.positions.clear();
    for (std::size_t j = 0; j < wild.size(); ++j) {
      const bool leave_out = any && wild[j];
      t.kept.push_back(leave_out ? -1 : static_cast<int>(t.positions.size()));
      if (!leave_out) t.positions.push_back(t.declared[j]);
    }
  }
  std::int64_t size = 1;
  for (const Ref& r : t.positions) {
    t.cards.push_back(card_of(r));
    size *= t.cards.back();
    if (size > options_.max_entries)
      fail(function, "its table has more than " + std::to_string(options_.max_entries) + " cells");
  }
  total_cells_ += size;
  if (total_cells_ > options_.max_entries)
    fail(function, "the tables of the file have more than " + std::to_string(options_.max_entries) +
                       " cells");
  t.strides.assign(t.positions.size(), 1);
  for (std::size_t k = t.positions.size(); k-- > 1;) t.strides[k - 1] = t.strides[k] * t.cards[k];
  t.cells.assign(static_cast<std::size_t>(size), 0.0);
  const std::string type = param.attribute("type").value();
  if (type == "DD") fail(param, "type=\"DD\" (decision diagrams) is not supported; use TBL");
  if (!type.empty() && type != "TBL") fail(param, "unknown type " + quote(type));
  for (pugi::xml_node c : param.children()) {
    if (c.type() != pugi::node_element) continue;
    if (std::string_view(c.name()) != "Entry") fail(c, "unknown element in <Parameter>");
    const int action = fill_entry(t, c, conditional);
    const pugi::xml_attribute own = c.attribute("fbrl-parents");
    if (!own) continue;
    if (!conditional || action < 0)
      fail(c, "fbrl-parents needs an <Instance> that gives the action variable a value");
    std::vector<Ref> refs;
    for (std::string_view w : split_words(own.value())) {
      const Ref r = lookup(c, w);
      const bool declared = r.kind != Kind::kAction &&
                            std::any_of(t.declared.begin(), t.declared.end() - 1, [&](Ref q) {
                              return q.kind == r.kind && q.index == r.index;
                            });
      if (!declared) fail(c, quote(w) + " in fbrl-parents is not a declared parent");
      refs.push_back(r);
    }
    t.action_parents.resize(static_cast<std::size_t>(action_.cardinality));
    t.action_parents[static_cast<std::size_t>(action)] = std::move(refs);
  }
  if (conditional) check_rows(t);
  // A parent on which no cell depends (every value gives the same cells, given the others) is
  // dropped, unless an fbrl-parents names it: the table kept is the smaller one.
  for (std::size_t k = t.positions.size() - (conditional ? 1 : 0); k-- > 0;) {
    const Ref r = t.positions[k];
    const bool named = std::any_of(t.action_parents.begin(), t.action_parents.end(), [&](auto& p) {
      return p && std::any_of(p->begin(), p->end(),
                              [&](Ref q) { return q.kind == r.kind && q.index == r.index; });
    });
    if (!named && !depends_on(t, k)) keep_slice(t, k, 0);
  }
  return t;
}

void Reader::check_rows(DenseTable& t) const {
  const auto card = static_cast<std::size_t>(t.cards.back());
  const std::size_t rows = t.cells.size() / card;
  for (std::size_t r = 0; r < rows; ++r) {
    double sum = 0.0;
    for (std::size_t v = 0; v < card; ++v) sum += t.cells[r * card + v];
    if (std::abs(sum - 1.0) <= PomdpxReadOptions::kStrictTolerance) continue;
    if (std::abs(sum - 1.0) <= options_.tolerance && sum > 0.0) {
      for (std::size_t v = 0; v < card; ++v) t.cells[r * card + v] /= sum;
      if (options_.renormalised != nullptr) ++*options_.renormalised;
      continue;
    }
    std::string where;
    std::size_t rest = r;
    for (std::size_t k = t.positions.size() - 1; k-- > 0;) {
      const int value = static_cast<int>(rest % static_cast<std::size_t>(t.cards[k]));
      rest /= static_cast<std::size_t>(t.cards[k]);
      where = name_of(t.positions[k]) + "=" + variable_of(t.positions[k]).state_name(value) +
              (where.empty() ? "" : " ") + where;
    }
    std::ostringstream msg;
    msg << "the row of " << quote(name_of(t.positions.back()))
        << (where.empty() ? "" : " given " + where) << " sums to " << sum << ", not 1";
    fail(t.element, msg.str());
  }
}

// One (action, node) table of the model: the dense table restricted to the action, over the
// node ids of its parents.
struct NodeTable {
  std::vector<int> parents;  // node ids, sorted
  std::vector<int> cards;
  std::vector<double> cells;  // configs (first parent most significant) x card
  int card = 0;
};

// The table of `t` (conditional: last position the variable) under `action`, its positions
// mapped to node ids by `node_of` (the action position dropped), without the parents its rows
// ignore under that action. When `keep` is given, exactly the parents it lists are kept;
// `dropped_but_used` is then set to the first parent dropped although the rows depend on it (-1
// when there is none).
template <class NodeOf>
NodeTable node_table(const DenseTable& t, int action, NodeOf&& node_of,
                     const std::vector<int>* keep, int& dropped_but_used) {
  dropped_but_used = -1;
  const std::size_t np = t.positions.size() - 1;
  std::vector<std::size_t> order;  // positions of the parents, sorted by node id
  for (std::size_t k = 0; k < np; ++k) {
    if (t.positions[k].kind != Kind::kAction) order.push_back(k);
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return node_of(t.positions[a]) < node_of(t.positions[b]);
  });
  std::int64_t action_offset = 0;
  for (std::size_t k = 0; k < np; ++k) {
    if (t.positions[k].kind == Kind::kAction) action_offset = action * t.strides[k];
  }
  NodeTable out;
  out.card = t.cards.back();
  for (std::size_t k : order) {
    out.parents.push_back(node_of(t.positions[k]));
    out.cards.push_back(t.cards[k]);
  }
  std::int64_t configs = 1;
  for (int c : out.cards) configs *= c;
  out.cells.resize(static_cast<std::size_t>(configs * out.card));
  std::vector<int> v(order.size(), 0);
  for (std::int64_t c = 0; c < configs; ++c) {
    std::int64_t rest = c;
    std::int64_t base = action_offset;
    for (std::size_t q = order.size(); q-- > 0;) {
      v[q] = static_cast<int>(rest % out.cards[q]);
      rest /= out.cards[q];
      base += v[q] * t.strides[order[q]];
    }
    for (int x = 0; x < out.card; ++x)
      out.cells[static_cast<std::size_t>(c * out.card + x)] =
          t.cells[static_cast<std::size_t>(base + x)];
  }
  // Drop, one at a time, each parent the rows ignore under this action; with `keep`, each parent
  // it does not list (the rows must not depend on it) and no other.
  for (std::size_t q = out.parents.size(); q-- > 0;) {
    if (keep && std::find(keep->begin(), keep->end(), out.parents[q]) != keep->end()) continue;
    std::int64_t inner = out.card;  // cells per value of parent q
    for (std::size_t r = q + 1; r < out.cards.size(); ++r) inner *= out.cards[r];
    const std::int64_t block = inner * out.cards[q];
    const auto n = static_cast<std::int64_t>(out.cells.size());
    bool depends = false;
    for (std::int64_t b = 0; b < n && !depends; b += block) {
      for (std::int64_t i = 0; i < inner && !depends; ++i) {
        for (int x = 1; x < out.cards[q]; ++x) {
          if (out.cells[static_cast<std::size_t>(b + x * inner + i)] !=
              out.cells[static_cast<std::size_t>(b + i)]) {
            depends = true;
            break;
          }
        }
      }
    }
    if (depends && keep == nullptr) continue;
    if (depends) {
      dropped_but_used = out.parents[q];
      return out;
    }
    std::vector<double> reduced;
    reduced.reserve(static_cast<std::size_t>(n / out.cards[q]));
    for (std::int64_t b = 0; b < n; b += block) {
      reduced.insert(reduced.end(), out.cells.begin() + b, out.cells.begin() + b + inner);
    }
    out.cells = std::move(reduced);
    out.parents.erase(out.parents.begin() + static_cast<std::ptrdiff_t>(q));
    out.cards.erase(out.cards.begin() + static_cast<std::ptrdiff_t>(q));
  }
  return out;
}

void set_table(bn::Network& net, int output, const NodeTable& nt) {
  bn::CountTable& table = net.table(output);
  const int configs = table.num_configs();
  for (int c = 0; c < configs; ++c) {
    table.set_row(c, std::span<const double>(nt.cells).subspan(
                         static_cast<std::size_t>(c) * static_cast<std::size_t>(nt.card),
                         static_cast<std::size_t>(nt.card)));
  }
}

// A reward or terminal table over (action, s, s') positions.
struct ScopedFunction {
  std::vector<int> nodes;  // node id in 0..2n-1, or -1 for the action
  std::vector<std::int64_t> strides;
  std::vector<double> values;

  [[nodiscard]] double operator()(std::span<const int> s, int a, std::span<const int> s2) const {
    std::int64_t index = 0;
    const auto n = static_cast<int>(s.size());
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      const int node = nodes[k];
      const int value = node < 0   ? a
                        : node < n ? s[static_cast<std::size_t>(node)]
                                   : s2[static_cast<std::size_t>(node - n)];
      index += value * strides[k];
    }
    return values[static_cast<std::size_t>(index)];
  }
};

// Parses the text into `doc`, reads its variables and returns the <pomdpx> root.
pugi::xml_node Reader::parse_variables(pugi::xml_document& doc) {
  const pugi::xml_parse_result parsed =
      doc.load_buffer(text_.data(), text_.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!parsed) throw ParseError(source_, line_of(parsed.offset), parsed.description());
  const pugi::xml_node root = doc.child("pomdpx");
  if (!root) throw ParseError(source_, 0, "no <pomdpx> root element");
  read_variables(root);
  return root;
}

FactoredDomain Reader::read() {
  pugi::xml_document doc;
  const pugi::xml_node root = parse_variables(doc);
  const int n = static_cast<int>(states_.size()) - (end_state_ >= 0 ? 1 : 0);

  FactoredDomain d;
  d.name = root.attribute("id").value();
  if (d.name.empty()) d.name = "pomdpx";

  // Discount.
  const pugi::xml_node disc = child(root, "Discount", false);
  had_discount_ = static_cast<bool>(disc);
  if (disc) {
    const std::string disc_text = text_of(disc);
    const auto w = split_words(disc_text);
    if (w.size() != 1 || !parse_double(w[0], d.discount) || !(d.discount > 0.0) || d.discount > 1.0)
      fail(disc, "expected a number in (0, 1], got " + quote(disc_text));
  } else if (!options_.discount) {
    fail(root, "has no <Discount>");
  }
  if (options_.discount && (!disc || options_.discount_overrides_file))
    d.discount = *options_.discount;

  // Variables -> spaces.
  std::vector<bn::Variable> svars;
  for (int i = 0; i < n; ++i) svars.push_back(states_[static_cast<std::size_t>(i)].variable);
  std::vector<bn::Variable> ovars = observations_;
  std::vector<int> observed_state;  // per extra observation feature: its state variable
  for (int i = 0; i < n; ++i) {
    if (!states_[static_cast<std::size_t>(i)].fully_observed) continue;
    bn::Variable v = states_[static_cast<std::size_t>(i)].variable;
    v.name = states_[static_cast<std::size_t>(i)].curr;
    for (const auto& o : ovars) {
      if (o.name == v.name)
        throw ParseError(source_, 0,
                         "the observation of fully observed " + quote(v.name) +
                             " clashes with an <ObsVar> of that name");
    }
    ovars.push_back(std::move(v));
    observed_state.push_back(i);
  }
  const int m = static_cast<int>(ovars.size());
  const int m_declared = static_cast<int>(observations_.size());
  try {
    d.state_space = bn::FactoredSpace(std::move(svars));
    d.observation_space = bn::FactoredSpace(std::move(ovars));
  } catch (const InvalidArgument& e) {
    throw ParseError(source_, 0, e.what());
  }
  d.num_actions = action_.cardinality;
  for (int a = 0; a < d.num_actions; ++a) {
    std::string name = std::to_string(a);
    if (action_.states.empty()) {
      name.insert(name.begin(), 'a');
    } else {
      name = action_.states[static_cast<std::size_t>(a)];
    }
    d.action_names.push_back(std::move(name));
  }
  d.horizon = options_.horizon;

  // Functions.
  auto section = [&](const char* name, bool required) { return child(root, name, required); };
  const pugi::xml_node init = section("InitialStateBelief", true);
  const pugi::xml_node trans = section("StateTransitionFunction", true);
  const pugi::xml_node obs = section("ObsFunction", m_declared > 0);
  const pugi::xml_node rew = section("RewardFunction", true);
  const pugi::xml_node term = section("TerminalFunction", false);

  auto collect = [&](pugi::xml_node sec, const char* tag, bool conditional) {
    std::vector<DenseTable> tables;
    if (!sec) return tables;
    for (pugi::xml_node c : sec.children()) {
      if (c.type() != pugi::node_element) continue;
      if (std::string_view(c.name()) != tag)
        fail(c, "unexpected in <" + std::string(sec.name()) + "> (expected <" + tag + ">)");
      tables.push_back(read_table(c, conditional));
    }
    return tables;
  };
  std::vector<DenseTable> init_tables = collect(init, "CondProb", true);
  std::vector<DenseTable> trans_tables = collect(trans, "CondProb", true);
  std::vector<DenseTable> obs_tables = collect(obs, "CondProb", true);
  std::vector<DenseTable> reward_tables = collect(rew, "Func", false);
  std::vector<DenseTable> terminal_tables = collect(term, "Func", false);
  if (end_state_ >= 0) {
    if (terminal_tables.empty())
      fail(root, "has an fbrl-episode-end variable but no <TerminalFunction>");
    const auto is_end = [&](Ref r) {
      return (r.kind == Kind::kPrev || r.kind == Kind::kCurr) && r.index == end_state_;
    };
    // The end variable's own tables (a <CondProb>'s variable is its last position) go.
    for (auto* tables : {&init_tables, &trans_tables})
      std::erase_if(*tables, [&](const DenseTable& t) { return is_end(t.positions.back()); });
    for (auto* tables :
         {&init_tables, &trans_tables, &obs_tables, &reward_tables, &terminal_tables})
      for (DenseTable& t : *tables)
        for (std::size_t k = t.positions.size(); k-- > 0;)
          if (is_end(t.positions[k])) keep_slice(t, k, 0);
  }

  // Which table defines which variable; checks of the allowed parents.
  auto state_name = [&](int i) { return states_[static_cast<std::size_t>(i)].curr; };
  auto obs_name = [&](int k) { return observations_[static_cast<std::size_t>(k)].name; };
  auto assign = [&](const std::vector<DenseTable>& tables, pugi::xml_node sec, int count,
                    auto&& accepts_var, auto&& accepts_parent, const std::string& what,
                    auto&& name_at) {
    std::vector<const DenseTable*> of(static_cast<std::size_t>(count), nullptr);
    for (const DenseTable& t : tables) {
      const Ref self = t.positions.back();
      const int index = accepts_var(self);
      if (index < 0) fail(t.element, quote(name_of(self)) + " is not " + what + " variable");
      if (of[static_cast<std::size_t>(index)] != nullptr)
        fail(t.element, quote(name_of(self)) + " is defined twice");
      for (std::size_t k = 0; k + 1 < t.declared.size(); ++k) {
        const std::string why = accepts_parent(t.declared[k]);
        if (!why.empty())
          fail(t.element, quote(name_of(t.declared[k])) + " cannot be a parent of " +
                              quote(name_of(self)) + ": " + why);
      }
      of[static_cast<std::size_t>(index)] = &t;
    }
    for (int i = 0; i < count; ++i) {
      if (of[static_cast<std::size_t>(i)] == nullptr)
        fail(sec, "missing the <CondProb> of " + what + " variable " + quote(name_at(i)));
    }
    return of;
  };
  const auto init_of = assign(
      init_tables, init, n,
      [](Ref r) { return r.kind == Kind::kPrev || r.kind == Kind::kCurr ? r.index : -1; },
      [](Ref r) -> std::string {
        return r.kind == Kind::kAction ? "the start distribution does not depend on the action"
                                       : "";
      },
      "a state", state_name);
  const auto trans_of = assign(
      trans_tables, trans, n, [](Ref r) { return r.kind == Kind::kCurr ? r.index : -1; },
      [](Ref) -> std::string { return ""; }, "a current-slice state", state_name);
  std::vector<const DenseTable*> obs_of;
  if (m_declared > 0) {
    obs_of = assign(
        obs_tables, obs, m_declared, [](Ref r) { return r.kind == Kind::kObs ? r.index : -1; },
        [](Ref r) -> std::string {
          return r.kind == Kind::kPrev ? "observations depend on the current slice only" : "";
        },
        "an observation", obs_name);
  }

  // Networks, one per action.
  auto node_of = [n](Ref r) {
    switch (r.kind) {
      case Kind::kPrev:
        return r.index;
      case Kind::kCurr:
        return n + r.index;
      default:
        return -1;
    }
  };
  std::vector<int> in_cards(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) in_cards[static_cast<std::size_t>(i)] = d.state_space.cardinality(i);
  std::vector<int> out_cards = in_cards;
  for (int k = 0; k < m; ++k) out_cards.push_back(d.observation_space.cardinality(k));
  // The table of `t` under action `a`, restricted to the parents fbrl-parents gives it.
  auto action_table = [&](const DenseTable& t, int a) {
    std::vector<int> keep;
    const bool restricted = static_cast<std::size_t>(a) < t.action_parents.size() &&
                            t.action_parents[static_cast<std::size_t>(a)].has_value();
    if (restricted) {
      for (Ref r : *t.action_parents[static_cast<std::size_t>(a)]) keep.push_back(node_of(r));
    }
    int used = -1;
    NodeTable nt = node_table(t, a, node_of, restricted ? &keep : nullptr, used);
    if (used >= 0) {
      const Ref r = used < n ? Ref{Kind::kPrev, used} : Ref{Kind::kCurr, used - n};
      fail(t.element, "under action " + quote(d.action_names[static_cast<std::size_t>(a)]) +
                          " the table depends on " + quote(name_of(r)) +
                          ", which fbrl-parents leaves out");
    }
    return nt;
  };
  for (int a = 0; a < d.num_actions; ++a) {
    std::vector<NodeTable> tables;
    std::vector<const DenseTable*> sources;
    for (int i = 0; i < n; ++i) {
      const DenseTable& t = *trans_of[static_cast<std::size_t>(i)];
      tables.push_back(action_table(t, a));
      sources.push_back(&t);
    }
    for (int k = 0; k < m_declared; ++k) {
      const DenseTable& t = *obs_of[static_cast<std::size_t>(k)];
      tables.push_back(action_table(t, a));
      sources.push_back(&t);
    }
    for (int i : observed_state) {
      NodeTable nt;
      nt.card = d.state_space.cardinality(i);
      nt.parents = {n + i};
      nt.cards = {nt.card};
      nt.cells.assign(static_cast<std::size_t>(nt.card * nt.card), 0.0);
      for (int x = 0; x < nt.card; ++x) nt.cells[static_cast<std::size_t>(x * nt.card + x)] = 1.0;
      tables.push_back(std::move(nt));
      sources.push_back(nullptr);
    }
    bn::TwoSliceStructure st(in_cards, out_cards);
    for (int j = 0; j < n + m; ++j) {
      if (tables[static_cast<std::size_t>(j)].parents.empty()) continue;
      try {
        st.set_parents(j, tables[static_cast<std::size_t>(j)].parents);
      } catch (const InvalidArgument& e) {
        const pugi::xml_node where = sources[static_cast<std::size_t>(j)]
                                         ? sources[static_cast<std::size_t>(j)]->element
                                         : root;
        fail(where, "a cycle among current-slice variables under action " +
                        quote(d.action_names[static_cast<std::size_t>(a)]) + " (" + e.what() + ")");
      }
    }
    bn::Network net(st);
    for (int j = 0; j < n + m; ++j) set_table(net, j, tables[static_cast<std::size_t>(j)]);
    bn::StructurePrior sp(n, n + m, 0.0);
    for (int j = 0; j < n + m; ++j) {
      for (int q : st.parents(j)) sp.require_edge(q, j);
    }
    bn::Network prior = net;
    detail::add_action(d, std::move(net), std::move(sp), std::move(prior),
                       std::vector<bool>(static_cast<std::size_t>(n + m), false),
                       std::vector<double>(static_cast<std::size_t>(n + m), options_.known_count));
  }

  // Start distribution: a static network over the state features.
  {
    auto start_node = [](Ref r) { return r.index; };
    bn::TwoSliceStructure st({}, in_cards);
    std::vector<NodeTable> tables;
    for (int i = 0; i < n; ++i) {
      int unused = -1;
      tables.push_back(
          node_table(*init_of[static_cast<std::size_t>(i)], 0, start_node, nullptr, unused));
      if (tables.back().parents.empty()) continue;
      try {
        st.set_parents(i, tables.back().parents);
      } catch (const InvalidArgument& e) {
        fail(init_of[static_cast<std::size_t>(i)]->element,
             std::string("a cycle in the initial belief (") + e.what() + ")");
      }
    }
    d.start = bn::Network(st);
    for (int i = 0; i < n; ++i) set_table(d.start, i, tables[static_cast<std::size_t>(i)]);
  }

  // Rewards (summed) and the terminal condition.
  auto scoped = [&](const DenseTable& t) {
    ScopedFunction f;
    for (std::size_t k = 0; k < t.positions.size(); ++k) {
      f.nodes.push_back(t.positions[k].kind == Kind::kAction ? -1 : node_of(t.positions[k]));
      f.strides.push_back(t.strides[k]);
    }
    f.values = t.cells;
    return f;
  };
  auto rewards = std::make_shared<std::vector<ScopedFunction>>();
  std::vector<bool> reward_defined(rewards_.size(), false);
  double max_sum = 0.0;
  double min_sum = 0.0;
  for (const DenseTable& t : reward_tables) {
    const std::string var_name = text_of(t.element.child("Var"));
    const Ref self = lookup(t.element, split_words(var_name)[0]);
    if (self.kind != Kind::kReward) fail(t.element, quote(name_of(self)) + " is not a RewardVar");
    if (reward_defined[static_cast<std::size_t>(self.index)])
      fail(t.element, quote(name_of(self)) + " is defined twice");
    reward_defined[static_cast<std::size_t>(self.index)] = true;
    for (const Ref& r : t.positions) {
      if (r.kind == Kind::kObs) fail(t.element, "rewards cannot depend on observations");
    }
    rewards->push_back(scoped(t));
    max_sum += *std::max_element(t.cells.begin(), t.cells.end());
    min_sum += *std::min_element(t.cells.begin(), t.cells.end());
  }
  for (std::size_t r = 0; r < rewards_.size(); ++r) {
    if (!reward_defined[r])
      fail(rew, "missing the <Func> of reward variable " + quote(rewards_[r]));
  }
  d.reward_range = std::max(0.0, max_sum - min_sum);
  d.reward = [rewards](std::span<const int> s, int a, std::span<const int> s2) {
    double sum = 0.0;
    for (const ScopedFunction& f : *rewards) sum += f(s, a, s2);
    return sum;
  };
  if (terminal_tables.size() > 1) fail(term, "has more than one <Func>");
  if (terminal_tables.empty()) {
    // No <TerminalFunction>: a value v of a state variable x that absorbs (x' = v wherever x = v,
    // under every action) and earns nothing (every reward table is 0 wherever x or x' is v) is the
    // episode's end, as in SARSOP's own files: the episode ends on the step into it. (Ending
    // there changes no value: every later step would be worth 0.)
    std::vector<std::pair<int, int>> ends;
    for (int i = 0; i < n; ++i) {
      const DenseTable& t = *trans_of[static_cast<std::size_t>(i)];
      const auto prev = std::find_if(t.positions.begin(), t.positions.end(),
                                     [&](Ref r) { return r.kind == Kind::kPrev && r.index == i; });
      if (prev == t.positions.end()) continue;
      const auto k = static_cast<std::size_t>(prev - t.positions.begin());
      const int card = t.cards.back();
      auto digit = [](const DenseTable& u, std::size_t cell, std::size_t position) {
        return static_cast<int>((static_cast<std::int64_t>(cell) / u.strides[position]) %
                                u.cards[position]);
      };
      for (int v = 0; v < card; ++v) {
        bool absorbing = true;
        for (std::size_t c = 0; c < t.cells.size() && absorbing; ++c)
          if (digit(t, c, k) == v && digit(t, c, t.positions.size() - 1) == v)
            absorbing = t.cells[c] == 1.0;
        for (const DenseTable& r : reward_tables) {
          if (!absorbing) break;
          // Where the step starts in v: x = v, or (x not in the scope) x' = v, or everywhere.
          std::optional<std::size_t> at;
          for (const Kind kind : {Kind::kPrev, Kind::kCurr})
            for (std::size_t q = 0; q < r.positions.size() && !at; ++q)
              if (r.positions[q].kind == kind && r.positions[q].index == i) at = q;
          for (std::size_t c = 0; c < r.cells.size() && absorbing; ++c)
            if (!at || digit(r, c, *at) == v) absorbing = r.cells[c] == 0.0;
        }
        if (absorbing) ends.emplace_back(i, v);
      }
    }
    if (ends.empty()) {
      d.terminal = [](std::span<const int>, int, std::span<const int>) { return false; };
    } else {
      d.terminal = [ends](std::span<const int>, int, std::span<const int> s2) {
        return std::any_of(ends.begin(), ends.end(), [&](const std::pair<int, int>& e) {
          return s2[static_cast<std::size_t>(e.first)] == e.second;
        });
      };
    }
  } else {
    const DenseTable& t = terminal_tables.front();
    for (double x : t.cells) {
      if (x != 0.0 && x != 1.0) fail(t.element, "terminal values must be 0 or 1");
    }
    auto f = std::make_shared<ScopedFunction>(scoped(t));
    d.terminal = [f](std::span<const int> s, int a, std::span<const int> s2) {
      return (*f)(s, a, s2) != 0.0;
    };
  }
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  try {
    validate(d);
  } catch (const InvalidArgument& e) {
    throw ParseError(source_, 0, e.what());
  }
  return d;
}

std::vector<std::string> Reader::node_names() {
  pugi::xml_document doc;
  parse_variables(doc);
  // The node order of read(): s (vnamePrev), s' (vnameCurr), the <ObsVar>s, then the
  // observations of the fullyObs variables (named by their vnameCurr); fbrl_end is not a node.
  const std::size_t n = states_.size() - (end_state_ >= 0 ? 1 : 0);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < n; ++i) names.push_back(states_[i].prev);
  for (std::size_t i = 0; i < n; ++i) names.push_back(states_[i].curr);
  for (const bn::Variable& o : observations_) names.push_back(o.name);
  for (std::size_t i = 0; i < n; ++i)
    if (states_[i].fully_observed) names.push_back(states_[i].curr);
  return names;
}

}  // namespace

std::vector<std::string> pomdpx_node_names(std::string_view text, const std::string& source_name) {
  return Reader(text, source_name, {}).node_names();
}

FactoredDomain read_pomdpx_string(std::string_view text, const std::string& source_name,
                                  const PomdpxReadOptions& options) {
  return Reader(text, source_name, options).read();
}

namespace {
std::atomic<std::int64_t> g_files_parsed{0};
}  // namespace

std::int64_t pomdpx_files_parsed() { return g_files_parsed.load(); }

FactoredDomain read_pomdpx_file(const std::string& path, const PomdpxReadOptions& options) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ParseError(path, 0, "a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, "cannot open the file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw ParseError(path, 0, "read error");
  // The cache: a key of everything the parse depends on (the content by its FNV-1a hash). The
  // discount options are applied to a copy afterwards, so that reading the file's discount and
  // then the domain with that discount parses once.
  std::uint64_t hash = 14695981039346656037ULL;
  for (const char c : text) hash = (hash ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
  std::ostringstream key_text;
  key_text.precision(17);
  key_text << path << '\n'
           << text.size() << ' ' << hash << ' ' << options.horizon << ' ' << options.known_count
           << ' ' << options.tolerance << ' ' << options.max_entries;
  const std::string key = key_text.str();
  struct Cached {
    std::string key;
    std::shared_ptr<const FactoredDomain> domain;
    bool had_discount = false;
    std::int64_t renormalised = 0;
  };
  static std::mutex mutex;
  static std::deque<Cached> cache;  // the most recent last
  constexpr std::size_t kCached = 4;
  std::optional<Cached> found;
  {
    const std::lock_guard lock(mutex);
    for (const Cached& c : cache)
      if (c.key == key) found = c;
  }
  if (!found) {
    Cached fresh;
    fresh.key = key;
    PomdpxReadOptions parse = options;
    parse.discount = 1.0;  // a placeholder where the file has none (checked below)
    parse.discount_overrides_file = false;
    parse.renormalised = &fresh.renormalised;
    Reader reader(text, path, parse);
    auto d = std::make_shared<FactoredDomain>(reader.read());
    d->name = std::filesystem::path(path).stem().string();
    fresh.domain = std::move(d);
    fresh.had_discount = reader.had_discount();
    g_files_parsed.fetch_add(1);
    const std::lock_guard lock(mutex);
    cache.push_back(fresh);
    if (cache.size() > kCached) cache.pop_front();
    found = std::move(fresh);
  }
  // A file without <Discount> and no discount given: the reader's own error.
  if (!found->had_discount && !options.discount) return read_pomdpx_string(text, path, options);
  if (options.renormalised != nullptr) *options.renormalised += found->renormalised;
  FactoredDomain d = *found->domain;
  if (options.discount && (!found->had_discount || options.discount_overrides_file))
    d.discount = *options.discount;
  return d;
}

}  // namespace fbrl::domains
