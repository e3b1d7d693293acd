// The `.pomdp` reader: a lexer with line numbers and a recursive-descent parser that feeds a
// FlatPomdpBuilder (which owns the override/wildcard semantics and the row checks).
#include "fbrl/domains/pomdp_reader.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <istream>
#include <iterator>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"

namespace fbrl::domains {

namespace {

constexpr int kAll = FlatPomdpBuilder::kAll;

// ------------------------------------------------------------------------------------------
// Lexer

enum class Tok : std::uint8_t { kInt, kFloat, kName, kWord, kColon, kStar, kPlus, kMinus, kEnd };

enum class Word : std::uint8_t {
  kNone,
  kDiscount,
  kValues,
  kStates,
  kActions,
  kObservations,
  kT,
  kO,
  kR,
  kUniform,
  kIdentity,
  kReward,
  kCost,
  kStart,
  kInclude,
  kExclude,
  kReset,
};

constexpr std::array<std::pair<std::string_view, Word>, 16> kReserved{{
    {"discount", Word::kDiscount},
    {"values", Word::kValues},
    {"states", Word::kStates},
    {"actions", Word::kActions},
    {"observations", Word::kObservations},
    {"T", Word::kT},
    {"O", Word::kO},
    {"R", Word::kR},
    {"uniform", Word::kUniform},
    {"identity", Word::kIdentity},
    {"reward", Word::kReward},
    {"cost", Word::kCost},
    {"start", Word::kStart},
    {"include", Word::kInclude},
    {"exclude", Word::kExclude},
    {"reset", Word::kReset},
}};

struct Token {
  Tok kind = Tok::kEnd;
  Word word = Word::kNone;
  int line = 1;
  std::string_view text;
  double number = 0.0;       // kInt, kFloat
  std::int64_t integer = 0;  // kInt
  bool integer_overflow = false;
};

bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_letter(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
bool is_name_char(char c) { return is_letter(c) || is_digit(c) || c == '_' || c == '-'; }
bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

/// Quotes a piece of input for an error message (shortened, non-printable bytes escaped).
std::string quote(std::string_view text) {
  std::string out = "'";
  const std::size_t limit = 40;
  for (std::size_t k = 0; k < text.size() && k < limit; ++k) {
    const auto c = static_cast<unsigned char>(text[k]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\x%02x", static_cast<unsigned>(c));
      out += buffer;
    }
  }
  if (text.size() > limit) out += "...";
  return out + "'";
}

std::string describe(const Token& t) {
  switch (t.kind) {
    case Tok::kEnd:
      return "the end of the file";
    case Tok::kWord:
      return "the reserved word " + quote(t.text);
    case Tok::kInt:
    case Tok::kFloat:
      return "the number " + quote(t.text);
    case Tok::kName:
      return "the name " + quote(t.text);
    default:
      return quote(t.text);
  }
}

class Lexer {
 public:
  Lexer(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  const Token& peek() {
    if (!has_peek_) {
      peek_ = scan();
      has_peek_ = true;
    }
    return peek_;
  }
  Token next() {
    peek();
    has_peek_ = false;
    last_line_ = peek_.line;
    return peek_;
  }
  /// The line of the last token consumed (1 before any).
  [[nodiscard]] int last_line() const { return last_line_; }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw ParseError(source_, line_, what); }

  Token scan() {
    // Whitespace and comments.
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (is_space(c)) {
        ++pos_;
      } else if (c == '#') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else {
        break;
      }
    }
    Token t;
    t.line = line_;
    if (pos_ >= text_.size()) {
      t.kind = Tok::kEnd;
      return t;
    }
    const std::size_t begin = pos_;
    const char c = text_[pos_];
    if (is_digit(c)) return scan_number(begin);
    if (is_letter(c)) {
      while (pos_ < text_.size() && is_name_char(text_[pos_])) ++pos_;
      t.text = text_.substr(begin, pos_ - begin);
      t.kind = Tok::kName;
      for (const auto& [word, id] : kReserved) {
        if (word == t.text) {
          t.kind = Tok::kWord;
          t.word = id;
          break;
        }
      }
      return t;
    }
    t.text = text_.substr(begin, 1);
    ++pos_;
    switch (c) {
      case ':':
        t.kind = Tok::kColon;
        return t;
      case '*':
        t.kind = Tok::kStar;
        return t;
      case '+':
        t.kind = Tok::kPlus;
        return t;
      case '-':
        t.kind = Tok::kMinus;
        return t;
      case '.':
        if (pos_ < text_.size() && is_digit(text_[pos_])) {
          fail("a number needs a digit before its decimal point (write 0.5, not .5): found " +
               quote(text_.substr(begin, 8)));
        }
        break;
      default:
        break;
    }
    fail("unexpected character " + quote(t.text));
  }

  Token scan_number(std::size_t begin) {
    Token t;
    t.line = line_;
    t.kind = Tok::kInt;
    while (pos_ < text_.size() && is_digit(text_[pos_])) ++pos_;
    if (pos_ < text_.size() && text_[pos_] == '.') {
      t.kind = Tok::kFloat;
      ++pos_;
      while (pos_ < text_.size() && is_digit(text_[pos_])) ++pos_;
    }
    if (pos_ < text_.size() && (text_[pos_] == 'e' || text_[pos_] == 'E')) {
      std::size_t p = pos_ + 1;
      if (p < text_.size() && (text_[p] == '+' || text_[p] == '-')) ++p;
      if (p < text_.size() && is_digit(text_[p])) {
        t.kind = Tok::kFloat;
        pos_ = p;
        while (pos_ < text_.size() && is_digit(text_[pos_])) ++pos_;
      }
    }
    if (pos_ < text_.size() &&
        (is_letter(text_[pos_]) || text_[pos_] == '_' || text_[pos_] == '.')) {
      std::size_t end = pos_;
      while (end < text_.size() && (is_name_char(text_[end]) || text_[end] == '.')) ++end;
      fail("malformed number " + quote(text_.substr(begin, end - begin)));
    }
    t.text = text_.substr(begin, pos_ - begin);
    const char* first = t.text.data();
    const char* last = first + t.text.size();
    const auto result = std::from_chars(first, last, t.number);
    if (result.ec == std::errc::result_out_of_range) {
      const bool underflow = t.text.find("e-") != std::string_view::npos ||
                             t.text.find("E-") != std::string_view::npos;
      if (!underflow) fail("number " + quote(t.text) + " is out of range");
      t.number = 0.0;
    } else if (result.ec != std::errc() || result.ptr != last) {
      fail("malformed number " + quote(t.text));
    }
    if (t.kind == Tok::kInt) {
      const auto r = std::from_chars(first, last, t.integer);
      t.integer_overflow = r.ec != std::errc();
    }
    return t;
  }

  std::string_view text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int last_line_ = 1;
  Token peek_;
  bool has_peek_ = false;
};

// ------------------------------------------------------------------------------------------
// Parser

struct Space {
  const char* singular;  // "state"
  const char* keyword;   // "states"
  bool declared = false;
  int line = 0;
  int count = 0;
  std::vector<std::string> names;
  std::unordered_map<std::string, int> index;
};

bool is_number(const Token& t) { return t.kind == Tok::kInt || t.kind == Tok::kFloat; }

class Parser {
 public:
  Parser(std::string_view text, const std::string& source, const PomdpReadOptions& options)
      : lexer_(text, source), source_(source), options_(options) {
    states_.singular = "state";
    states_.keyword = "states";
    actions_.singular = "action";
    actions_.keyword = "actions";
    observations_.singular = "observation";
    observations_.keyword = "observations";
  }

  FlatPomdp parse() {
    while (true) {
      const Token t = lexer_.next();
      if (t.kind == Tok::kEnd) break;
      if (t.kind != Tok::kWord) {
        if (t.kind == Tok::kName && lexer_.peek().kind == Tok::kColon) fail_unknown_keyword(t);
        fail(t,
             "expected a declaration or an entry (discount, values, states, actions, "
             "observations, start, T, O or R), found " +
                 describe(t));
      }
      switch (t.word) {
        case Word::kDiscount:
          parse_discount(t);
          break;
        case Word::kValues:
          parse_values(t);
          break;
        case Word::kStates:
          parse_space(t, states_);
          break;
        case Word::kActions:
          parse_space(t, actions_);
          break;
        case Word::kObservations:
          parse_space(t, observations_);
          break;
        case Word::kStart:
          parse_start(t);
          break;
        case Word::kT:
          parse_transition(t);
          break;
        case Word::kO:
          parse_observation(t);
          break;
        case Word::kR:
          parse_reward(t);
          break;
        default:
          fail(t, "the reserved word " + quote(t.text) +
                      " cannot start a declaration or an entry (expected discount, values, "
                      "states, actions, observations, start, T, O or R)");
      }
    }
    return finish();
  }

 private:
  [[noreturn]] void fail(const Token& t, const std::string& what) const {
    throw ParseError(source_, t.line, what);
  }
  [[noreturn]] void fail(int line, const std::string& what) const {
    throw ParseError(source_, line, what);
  }

  [[noreturn]] void fail_unknown_keyword(const Token& t) const {
    fail(t, "unknown keyword " + quote(t.text) +
                " (expected discount, values, states, actions, observations, start, T, O or R)");
  }

  void expect_colon(const std::string& context) {
    const Token t = lexer_.next();
    if (t.kind != Tok::kColon) fail(t, "expected ':' after " + context + ", found " + describe(t));
  }

  // --- preamble ------------------------------------------------------------------------------

  void check_preamble(const Token& t) const {
    if (builder_) {
      fail(t, "'" + std::string(t.text) + ":' must come before the T, O and R entries (line " +
                  std::to_string(first_entry_line_) + ")");
    }
  }

  void parse_discount(const Token& keyword) {
    check_preamble(keyword);
    if (discount_line_ > 0) {
      fail(keyword,
           "duplicate 'discount:' (first given at line " + std::to_string(discount_line_) + ")");
    }
    expect_colon("'discount'");
    const Token& t = lexer_.peek();
    if (!is_number(t) && t.kind != Tok::kPlus && t.kind != Tok::kMinus) {
      fail(t, "expected a number after 'discount:', found " + describe(t));
    }
    const int line = t.line;
    const double value = read_signed_number("'discount:'");
    if (!(value >= 0.0 && value <= 1.0)) {
      fail(line, "the discount must be in [0, 1]; the file says " + format(value));
    }
    if (value == 0.0 && options_.require_positive_discount &&
        !(options_.discount && options_.discount_overrides_file)) {
      fail(line,
           "the discount must be in (0, 1] here; the file says 0 (override it with "
           "--discount)");
    }
    discount_ = value;
    discount_line_ = keyword.line;
  }

  void parse_values(const Token& keyword) {
    check_preamble(keyword);
    if (values_line_ > 0) {
      fail(keyword,
           "duplicate 'values:' (first given at line " + std::to_string(values_line_) + ")");
    }
    expect_colon("'values'");
    const Token t = lexer_.next();
    if (t.kind == Tok::kWord && t.word == Word::kReward) {
      cost_ = false;
    } else if (t.kind == Tok::kWord && t.word == Word::kCost) {
      cost_ = true;
    } else if (t.kind == Tok::kName && (t.text == "rewards" || t.text == "costs")) {
      cost_ = t.text == "costs";
    } else {
      fail(t, "expected 'reward' or 'cost' after 'values:', found " + describe(t));
    }
    values_line_ = keyword.line;
  }

  void parse_space(const Token& keyword, Space& space) {
    check_preamble(keyword);
    if (space.declared) {
      fail(keyword, "duplicate '" + std::string(space.keyword) + ":' (first given at line " +
                        std::to_string(space.line) + ")");
    }
    const std::string context = "'" + std::string(space.keyword) + "'";
    expect_colon(context);
    const Token& t = lexer_.peek();
    if (t.kind == Tok::kInt) {
      const Token count = lexer_.next();
      if (count.integer_overflow || count.integer > options_.max_entries ||
          count.integer > INT_MAX) {
        fail(count, "'" + std::string(space.keyword) + ": " + std::string(count.text) +
                        "' exceeds the size limit of " + std::to_string(options_.max_entries));
      }
      if (count.integer < 1) {
        fail(count, "'" + std::string(space.keyword) + ":' needs at least one " + space.singular);
      }
      space.count = static_cast<int>(count.integer);
    } else if (t.kind == Tok::kName) {
      while (lexer_.peek().kind == Tok::kName) {
        const Token name = lexer_.next();
        // A list ends at a reserved word; a name followed by ':' is a misspelt keyword.
        if (lexer_.peek().kind == Tok::kColon) fail_unknown_keyword(name);
        std::string key(name.text);
        if (space.index.count(key) != 0) {
          fail(name, "duplicate " + std::string(space.singular) + " name " + quote(name.text));
        }
        if (static_cast<std::int64_t>(space.names.size()) >= options_.max_entries) {
          fail(name, "more " + std::string(space.keyword) + " than the size limit of " +
                         std::to_string(options_.max_entries));
        }
        space.index.emplace(key, static_cast<int>(space.names.size()));
        space.names.push_back(std::move(key));
      }
      space.count = static_cast<int>(space.names.size());
    } else {
      fail(t, "expected a count or a list of names after '" + std::string(space.keyword) +
                  ":', found " + describe(t));
    }
    space.declared = true;
    space.line = keyword.line;
  }

  // --- start ---------------------------------------------------------------------------------

  void parse_start(const Token& keyword) {
    if (start_line_ > 0) {
      fail(keyword, "duplicate 'start' (first given at line " + std::to_string(start_line_) + ")");
    }
    if (!states_.declared) fail(keyword, "'start' needs 'states:' declared before it");
    start_line_ = keyword.line;
    const int S = states_.count;
    const Token t = lexer_.next();
    if (t.kind == Tok::kWord && (t.word == Word::kInclude || t.word == Word::kExclude)) {
      const bool include = t.word == Word::kInclude;
      const std::string context = include ? "'start include'" : "'start exclude'";
      expect_colon(context);
      std::vector<std::uint8_t> listed(static_cast<std::size_t>(S), 0);
      int n = 0;
      while (lexer_.peek().kind == Tok::kInt || lexer_.peek().kind == Tok::kName) {
        if (lexer_.peek().kind == Tok::kName) {
          const auto it = states_.index.find(std::string(lexer_.peek().text));
          if (it == states_.index.end()) {
            const Token name = lexer_.next();
            if (lexer_.peek().kind == Tok::kColon) fail_unknown_keyword(name);
            fail(name, "unknown state " + quote(name.text) + " in " + context);
          }
        }
        const int s = read_ref(states_, false, context);
        listed[static_cast<std::size_t>(s)] = 1;
        ++n;
      }
      if (n == 0) {
        fail(lexer_.peek(),
             "expected a list of states after " + context + ":, found " + describe(lexer_.peek()));
      }
      start_.assign(static_cast<std::size_t>(S), 0.0);
      int chosen = 0;
      for (int s = 0; s < S; ++s) {
        if ((listed[static_cast<std::size_t>(s)] != 0) == include) ++chosen;
      }
      if (chosen == 0) fail(keyword, "'start exclude:' excludes every state");
      for (int s = 0; s < S; ++s) {
        if ((listed[static_cast<std::size_t>(s)] != 0) == include) {
          start_[static_cast<std::size_t>(s)] = 1.0 / chosen;
        }
      }
      return;
    }
    if (t.kind != Tok::kColon) fail(t, "expected ':', 'include' or 'exclude' after 'start'");
    const Token& v = lexer_.peek();
    if (v.kind == Tok::kWord && v.word == Word::kUniform) {
      lexer_.next();
      start_.clear();  // uniform
      return;
    }
    if (v.kind == Tok::kName) {
      const int s = read_ref(states_, false, "'start:'");
      start_.assign(static_cast<std::size_t>(S), 0.0);
      start_[static_cast<std::size_t>(s)] = 1.0;
      return;
    }
    if (is_number(v)) {
      values_.clear();
      if (v.kind == Tok::kInt && S > 1) {
        // MDP files name the start state by its index; a lone integer cannot be a distribution
        // over more than one state, so read it that way.
        const Token first = lexer_.next();
        if (!is_number(lexer_.peek()) && lexer_.peek().kind != Tok::kPlus &&
            lexer_.peek().kind != Tok::kMinus) {
          if (first.integer_overflow || first.integer >= S) {
            fail(first, "start state " + std::string(first.text) + " is out of range (there are " +
                            std::to_string(S) + " states, numbered from 0)");
          }
          start_.assign(static_cast<std::size_t>(S), 0.0);
          start_[static_cast<std::size_t>(first.integer)] = 1.0;
          return;
        }
        values_.push_back(first.number);
      }
      read_values(S, false, "'start:' (one probability per state)", true);
      double sum = 0.0;
      for (double p : values_) sum += p;
      if (!(std::abs(sum - 1.0) <= options_.tolerance)) {
        fail(keyword, "the start probabilities sum to " + format(sum) + " instead of 1");
      }
      start_ = values_;
      return;
    }
    fail(v, "expected " + std::to_string(S) +
                " probabilities, 'uniform' or a state name after 'start:', found " + describe(v));
  }

  // --- entries -------------------------------------------------------------------------------

  FlatPomdpBuilder& builder(const Token& keyword) {
    if (!builder_) {
      for (const Space* space : {&states_, &actions_, &observations_}) {
        if (!space->declared) {
          fail(keyword, "'" + std::string(keyword.text) + ":' entry before '" +
                            std::string(space->keyword) + ":' is declared");
        }
      }
      make_builder(keyword.line);
      first_entry_line_ = keyword.line;
    }
    builder_->set_line(keyword.line);
    return *builder_;
  }

  void make_builder(int line) {
    const auto S = static_cast<std::int64_t>(states_.count);
    const auto A = static_cast<std::int64_t>(actions_.count);
    const auto O = static_cast<std::int64_t>(observations_.count);
    // Every T row (a, s) and every O row (a, s') stores at least one entry: refuse before
    // allocating what the declarations imply.
    if (A * S > options_.max_entries / 2 || S * O > options_.max_entries) {
      fail(line, std::to_string(S) + " states, " + std::to_string(A) + " actions and " +
                     std::to_string(O) + " observations need at least " +
                     std::to_string(2 * A * S) + " stored entries and exceed the size limit of " +
                     std::to_string(options_.max_entries) + " entries");
    }
    builder_.emplace(states_.count, actions_.count, observations_.count, options_.max_entries);
    builder_->set_source(source_);
    builder_->set_line(line);
    builder_->set_tolerance(options_.tolerance);
    builder_->set_reset_ends_episode(options_.reset_ends_episode);
    builder_->set_state_names(states_.names);
    builder_->set_action_names(actions_.names);
    builder_->set_observation_names(observations_.names);
  }

  /// A reference to an element of `space`: an index, a name, or `*` (kAll) when allowed.
  int read_ref(const Space& space, bool star_ok, const std::string& context) {
    const Token t = lexer_.next();
    last_ref_text_ = std::string(t.text);
    if (t.kind == Tok::kStar && star_ok) return kAll;
    if (t.kind == Tok::kInt) {
      if (t.integer_overflow || t.integer >= space.count) {
        fail(t, std::string(space.singular) + " " + std::string(t.text) + " in " + context +
                    " is out of range (there are " + std::to_string(space.count) + " " +
                    space.keyword + ", numbered from 0)");
      }
      return static_cast<int>(t.integer);
    }
    if (t.kind == Tok::kName) {
      const auto it = space.index.find(std::string(t.text));
      if (it == space.index.end()) {
        fail(t, "unknown " + std::string(space.singular) + " " + quote(t.text) + " in " + context +
                    (space.names.empty()
                         ? " (the " + std::string(space.keyword) + " are numbered 0.." +
                               std::to_string(space.count - 1) + ")"
                         : std::string()));
      }
      return it->second;
    }
    fail(t, "expected " + std::string(star_ok ? "a name, an index or '*'" : "a name or an index") +
                " for the " + space.singular + " in " + context + ", found " + describe(t));
  }

  double read_signed_number(const std::string& context) {
    double sign = 1.0;
    const Token& first = lexer_.peek();
    if (first.kind == Tok::kPlus || first.kind == Tok::kMinus) {
      sign = first.kind == Tok::kMinus ? -1.0 : 1.0;
      lexer_.next();
    }
    const Token t = lexer_.next();
    if (!is_number(t))
      fail(t, "expected a number after the sign in " + context + ", found " + describe(t));
    return sign * t.number;
  }

  /// Reads exactly `expected` values into values_ (probabilities: unsigned; otherwise signed).
  void read_values(std::int64_t expected, bool is_signed, const std::string& context,
                   bool keep_read = false) {
    if (!keep_read) values_.clear();
    while (true) {
      const Token& t = lexer_.peek();
      const bool sign = t.kind == Tok::kPlus || t.kind == Tok::kMinus;
      if (!is_number(t) && !sign) break;
      if (sign && !is_signed) fail(t, "a probability cannot have a sign (in " + context + ")");
      if (static_cast<std::int64_t>(values_.size()) == expected) {
        fail(t, "too many values for " + context + ": expected " + std::to_string(expected));
      }
      values_.push_back(is_signed ? read_signed_number(context) : lexer_.next().number);
    }
    if (static_cast<std::int64_t>(values_.size()) < expected) {
      // Reported where the values stop (the last token read), not where the next entry starts.
      const Token& t = lexer_.peek();
      const int line = lexer_.last_line();
      if (values_.empty()) {
        fail(line, "expected " + std::string(is_signed ? "a value" : "a probability") + " for " +
                       context + ", found " + describe(t));
      }
      fail(line, "truncated: " + context + " needs " + std::to_string(expected) +
                     " values, found " + std::to_string(values_.size()) + " before " + describe(t));
    }
  }
  void read_probabilities(std::int64_t expected, const std::string& context) {
    read_values(expected, false, context);
  }

  static bool is_word(const Token& t, Word w) { return t.kind == Tok::kWord && t.word == w; }

  void parse_transition(const Token& keyword) {
    FlatPomdpBuilder& b = builder(keyword);
    const std::int64_t S = states_.count;
    expect_colon("'T'");
    std::string context = "T: ";
    const int a = read_ref(actions_, true, "'T:'");
    context += last_ref_text_;
    if (lexer_.peek().kind == Tok::kColon) {
      lexer_.next();
      const int s = read_ref(states_, true, "'" + context + "'");
      context += " : " + last_ref_text_;
      if (lexer_.peek().kind == Tok::kColon) {
        lexer_.next();
        const int next = read_ref(states_, true, "'" + context + "'");
        context += " : " + last_ref_text_;
        read_probabilities(1, "'" + context + "'");
        b.set_transition(s, a, next, values_[0]);
        return;
      }
      const Token& t = lexer_.peek();
      if (is_word(t, Word::kUniform)) {
        lexer_.next();
        b.set_transition_uniform(s, a);
      } else if (is_word(t, Word::kReset)) {
        lexer_.next();
        b.set_transition_reset(s, a);
      } else if (is_word(t, Word::kIdentity)) {
        fail(t, "'identity' is a whole matrix: write 'T: " + std::string(context.substr(3)) +
                    "' without the state, or give the row");
      } else if (is_number(t)) {
        read_probabilities(S,
                           "the row '" + context + "' (" + std::to_string(S) + " probabilities)");
        b.set_transition_row(s, a, values_);
      } else {
        fail(t, "expected " + std::to_string(S) + " probabilities, 'uniform' or 'reset' after '" +
                    context + "', found " + describe(t));
      }
      return;
    }
    const Token& t = lexer_.peek();
    if (is_word(t, Word::kUniform)) {
      lexer_.next();
      b.set_transition_uniform(kAll, a);
    } else if (is_word(t, Word::kIdentity)) {
      lexer_.next();
      b.set_transition_identity(kAll, a);
    } else if (is_word(t, Word::kReset)) {
      fail(t, "'reset' applies to a row: write 'T: " + last_ref_text_ + " : <state> reset'");
    } else if (is_number(t)) {
      read_probabilities(S * S, "the matrix '" + context + "' (" + std::to_string(S) + " x " +
                                    std::to_string(S) + " probabilities)");
      b.set_transition_matrix(a, values_);
    } else {
      fail(t, "expected a " + std::to_string(S) + " x " + std::to_string(S) +
                  " matrix, 'uniform' or 'identity' after '" + context + "', found " + describe(t));
    }
  }

  void parse_observation(const Token& keyword) {
    FlatPomdpBuilder& b = builder(keyword);
    const std::int64_t S = states_.count;
    const std::int64_t NO = observations_.count;
    expect_colon("'O'");
    std::string context = "O: ";
    const int a = read_ref(actions_, true, "'O:'");
    context += last_ref_text_;
    if (lexer_.peek().kind == Tok::kColon) {
      lexer_.next();
      const int next = read_ref(states_, true, "'" + context + "'");
      context += " : " + last_ref_text_;
      if (lexer_.peek().kind == Tok::kColon) {
        lexer_.next();
        const int o = read_ref(observations_, true, "'" + context + "'");
        context += " : " + last_ref_text_;
        read_probabilities(1, "'" + context + "'");
        b.set_observation(a, next, o, values_[0]);
        return;
      }
      const Token& t = lexer_.peek();
      if (is_word(t, Word::kUniform)) {
        lexer_.next();
        b.set_observation_uniform(a, next);
      } else if (is_number(t)) {
        read_probabilities(NO,
                           "the row '" + context + "' (" + std::to_string(NO) + " probabilities)");
        b.set_observation_row(a, next, values_);
      } else if (t.kind == Tok::kWord) {
        fail(t, "the reserved word " + quote(t.text) + " is not allowed in an O row (only " +
                    "'uniform' or " + std::to_string(NO) + " probabilities)");
      } else {
        fail(t, "expected " + std::to_string(NO) + " probabilities or 'uniform' after '" + context +
                    "', found " + describe(t));
      }
      return;
    }
    const Token& t = lexer_.peek();
    if (is_word(t, Word::kUniform)) {
      lexer_.next();
      b.set_observation_uniform(a, kAll);
    } else if (is_number(t)) {
      read_probabilities(S * NO, "the matrix '" + context + "' (" + std::to_string(S) + " x " +
                                     std::to_string(NO) + " probabilities)");
      b.set_observation_matrix(a, values_);
    } else if (t.kind == Tok::kWord) {
      fail(t, "the reserved word " + quote(t.text) + " is not allowed in an O matrix (only " +
                  "'uniform' or an " + std::to_string(S) + " x " + std::to_string(NO) + " matrix)");
    } else {
      fail(t, "expected an " + std::to_string(S) + " x " + std::to_string(NO) +
                  " matrix or 'uniform' after '" + context + "', found " + describe(t));
    }
  }

  void parse_reward(const Token& keyword) {
    FlatPomdpBuilder& b = builder(keyword);
    const std::int64_t S = states_.count;
    const std::int64_t NO = observations_.count;
    expect_colon("'R'");
    std::string context = "R: ";
    const int a = read_ref(actions_, true, "'R:'");
    context += last_ref_text_;
    if (lexer_.peek().kind != Tok::kColon) {
      fail(lexer_.peek(), "expected ':' and a start state after '" + context +
                              "' (an R entry is 'R: action : state ...'), found " +
                              describe(lexer_.peek()));
    }
    lexer_.next();
    const int s = read_ref(states_, true, "'" + context + "'");
    context += " : " + last_ref_text_;
    const double sign = cost_ ? -1.0 : 1.0;
    auto check_word = [&](const Token& t) {
      if (t.kind == Tok::kWord) {
        fail(t, "the reserved word " + quote(t.text) + " is not allowed in R entries (rewards " +
                    "are given as numbers)");
      }
    };
    if (lexer_.peek().kind == Tok::kColon) {
      lexer_.next();
      const int next = read_ref(states_, true, "'" + context + "'");
      context += " : " + last_ref_text_;
      if (lexer_.peek().kind == Tok::kColon) {
        lexer_.next();
        const int o = read_ref(observations_, true, "'" + context + "'");
        context += " : " + last_ref_text_;
        check_word(lexer_.peek());
        read_values(1, true, "'" + context + "'");
        b.set_reward(s, a, next, o, sign * values_[0]);
        return;
      }
      check_word(lexer_.peek());
      read_values(NO, true, "the row '" + context + "' (" + std::to_string(NO) + " values)");
      for (double& v : values_) v *= sign;
      b.set_reward_row(s, a, next, values_);
      return;
    }
    check_word(lexer_.peek());
    read_values(S * NO, true,
                "the matrix '" + context + "' (" + std::to_string(S) + " x " + std::to_string(NO) +
                    " values)");
    for (double& v : values_) v *= sign;
    b.set_reward_matrix(s, a, values_);
  }

  // --- end -----------------------------------------------------------------------------------

  FlatPomdp finish() {
    for (const Space* space : {&states_, &actions_, &observations_}) {
      if (!space->declared) {
        fail(0, "the file has no '" + std::string(space->keyword) + ":' declaration");
      }
    }
    double discount = 0.0;
    if (options_.discount && (discount_line_ == 0 || options_.discount_overrides_file)) {
      discount = *options_.discount;
      if (!(discount >= 0.0 && discount <= 1.0)) {
        fail(0, "the discount given by the caller, " + format(discount) + ", is not in [0, 1]");
      }
    } else if (discount_line_ > 0) {
      discount = discount_;
    } else {
      fail(0,
           "the file has no 'discount:' line; give the discount explicitly (the reader's "
           "`discount` option, the command line's --discount)");
    }
    if (!builder_) make_builder(0);
    FlatPomdpBuilder& b = *builder_;
    b.set_line(start_line_);
    b.set_discount(discount);
    if (start_.empty()) {
      b.set_start_uniform();
    } else {
      b.set_start(start_);
    }
    try {
      return b.build();
    } catch (const ParseError&) {
      throw;
    } catch (const Error& e) {  // cannot happen with a source set; keep the promise anyway
      throw ParseError(source_, 0, e.what());
    }
  }

  static std::string format(double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.10g", x);
    return buffer;
  }

  Lexer lexer_;
  const std::string& source_;
  const PomdpReadOptions& options_;
  Space states_;
  Space actions_;
  Space observations_;
  double discount_ = 0.0;
  int discount_line_ = 0;
  bool cost_ = false;
  int values_line_ = 0;
  int start_line_ = 0;
  std::vector<double> start_;  // empty: uniform
  std::optional<FlatPomdpBuilder> builder_;
  int first_entry_line_ = 0;
  std::vector<double> values_;
  std::string last_ref_text_;
};

}  // namespace

FlatPomdp read_pomdp_string(std::string_view text, const std::string& source_name,
                            const PomdpReadOptions& options) {
  if (options.max_entries < 1) {
    throw InvalidArgument("read_pomdp: max_entries must be at least 1");
  }
  if (!(options.tolerance >= 0.0 && options.tolerance < 1.0)) {
    throw InvalidArgument("read_pomdp: tolerance must be in [0, 1)");
  }
  Parser parser(text, source_name, options);
  return parser.parse();
}

FlatPomdp read_pomdp(std::istream& in, const std::string& source_name,
                     const PomdpReadOptions& options) {
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw ParseError(source_name, 0, "read error");
  return read_pomdp_string(text, source_name, options);
}

FlatPomdp read_pomdp_file(const std::string& path, const PomdpReadOptions& options) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ParseError(path, 0, "a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, "cannot open the file");
  return read_pomdp(in, path, options);
}

}  // namespace fbrl::domains
