// BIF reader and writer (see io.hpp for the accepted syntax).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <sstream>
#include <unordered_map>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/io.hpp"

namespace fbrl::bn {
namespace {

// A parse error whose message shows the input's bytes safely: non-printable bytes as \xNN (a
// binary file must not write raw bytes to the terminal), and at most 300 characters.
ParseError bif_error(const std::string& source, int line, const std::string& what) {
  std::string shown;
  for (const char ch : what) {
    const auto c = static_cast<unsigned char>(ch);
    if (shown.size() >= 300) {
      shown += "...";
      break;
    }
    if (c >= 0x20 && c < 0x7f) {
      shown += ch;
    } else {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\x%02x", static_cast<unsigned>(c));
      shown += buffer;
    }
  }
  return ParseError(source, line, shown);
}

struct Token {
  enum Kind { kWord, kQuoted, kPunct, kEnd } kind = kEnd;
  std::string text;
  int line = 0;
};

bool is_delimiter(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v' || c == ',' ||
         c == ';' || c == '{' || c == '}' || c == '(' || c == ')' || c == '|';
}

class Lexer {
 public:
  Lexer(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  Token next() {
    skip();
    Token t;
    t.line = line_;
    if (pos_ >= text_.size()) return t;
    const char c = text_[pos_];
    if (c == ';' || c == '{' || c == '}' || c == '(' || c == ')') {
      t.kind = Token::kPunct;
      t.text = std::string(1, c);
      ++pos_;
      return t;
    }
    if (c == '"') {
      t.kind = Token::kQuoted;
      ++pos_;
      const std::size_t start = pos_;
      while (pos_ < text_.size() && text_[pos_] != '"') {
        if (text_[pos_] == '\n') ++line_;
        ++pos_;
      }
      if (pos_ >= text_.size()) throw bif_error(source_, t.line, "unterminated quoted string");
      t.text = std::string(text_.substr(start, pos_ - start));
      ++pos_;
      return t;
    }
    t.kind = Token::kWord;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_delimiter(text_[pos_])) {
      if (text_[pos_] == '/' && pos_ + 1 < text_.size() &&
          (text_[pos_ + 1] == '/' || text_[pos_ + 1] == '*') && pos_ > start) {
        break;  // a comment right after a word
      }
      ++pos_;
    }
    t.text = std::string(text_.substr(start, pos_ - start));
    return t;
  }

  const std::string& source() const { return source_; }

 private:
  void skip() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v' || c == ',' ||
                 c == '|') {
        ++pos_;
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '/') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '*') {
        const int start_line = line_;
        pos_ += 2;
        while (pos_ + 1 < text_.size() && !(text_[pos_] == '*' && text_[pos_ + 1] == '/')) {
          if (text_[pos_] == '\n') ++line_;
          ++pos_;
        }
        if (pos_ + 1 >= text_.size()) throw bif_error(source_, start_line, "unterminated comment");
        pos_ += 2;
      } else {
        return;
      }
    }
  }

  std::string_view text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

struct RawRow {
  std::vector<std::string> key;  // empty for `table` / `default`
  std::vector<double> numbers;
  int line = 0;
};

struct RawProbability {
  std::string child;
  std::vector<std::string> parents;
  std::vector<RawRow> rows;
  std::vector<double> table;
  bool has_table = false;
  std::vector<double> default_row;
  bool has_default = false;
  int line = 0;
};

struct RawVariable {
  Variable var;
  int line = 0;
};

class Parser {
 public:
  Parser(std::string_view text, const std::string& source) : lex_(text, source), source_(source) {
    advance();
  }

  BayesNet parse() {
    BayesNet net;
    bool seen_network = false;
    while (cur_.kind != Token::kEnd) {
      if (is_word("network")) {
        if (seen_network) fail("second 'network' block");
        seen_network = true;
        advance();
        if (cur_.kind == Token::kWord || cur_.kind == Token::kQuoted) {
          net.name = cur_.text;
          advance();
        }
        expect("{");
        while (!is_punct("}")) {
          if (is_word("property")) {
            skip_property();
          } else {
            fail("unexpected '" + cur_.text + "' in the network block");
          }
        }
        advance();
      } else if (is_word("variable")) {
        parse_variable();
      } else if (is_word("probability")) {
        parse_probability();
      } else {
        fail(cur_.kind == Token::kEnd
                 ? "unexpected end of file"
                 : "expected 'network', 'variable' or 'probability', got '" + cur_.text + "'");
      }
    }
    return build(std::move(net));
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw bif_error(source_, cur_.line, what);
  }
  void advance() { cur_ = lex_.next(); }
  bool is_word(const char* w) const { return cur_.kind == Token::kWord && cur_.text == w; }
  bool is_punct(const char* p) const { return cur_.kind == Token::kPunct && cur_.text == p; }
  void expect(const char* p) {
    if (!is_punct(p)) {
      fail(std::string("expected '") + p + "', got " +
           (cur_.kind == Token::kEnd ? std::string("end of file") : "'" + cur_.text + "'"));
    }
    advance();
  }
  std::string name(const char* what) {
    if (cur_.kind != Token::kWord && cur_.kind != Token::kQuoted) {
      fail(std::string("expected ") + what + ", got " +
           (cur_.kind == Token::kEnd ? std::string("end of file") : "'" + cur_.text + "'"));
    }
    std::string s = cur_.text;
    if (s.empty()) fail(std::string("empty ") + what);
    advance();
    return s;
  }
  void skip_property() {
    advance();  // 'property'
    while (!is_punct(";")) {
      if (cur_.kind == Token::kEnd) fail("unterminated property (missing ';')");
      if (is_punct("}")) fail("property not terminated by ';'");
      advance();
    }
    advance();
  }
  double number() {
    if (cur_.kind != Token::kWord) fail("expected a probability, got '" + cur_.text + "'");
    double v = 0.0;
    const char* b = cur_.text.data();
    const char* e = b + cur_.text.size();
    auto [ptr, ec] = std::from_chars(b, e, v);
    if (ec != std::errc() || ptr != e) fail("'" + cur_.text + "' is not a number");
    if (!std::isfinite(v) || v < 0.0)
      fail("probability '" + cur_.text + "' is not finite and >= 0");
    advance();
    return v;
  }
  std::vector<double> numbers_until_semicolon() {
    std::vector<double> out;
    while (!is_punct(";")) {
      if (cur_.kind == Token::kEnd) fail("missing ';' after the probabilities");
      out.push_back(number());
    }
    advance();
    return out;
  }

  void parse_variable() {
    const int line = cur_.line;
    advance();
    RawVariable rv;
    rv.line = line;
    rv.var.name = name("a variable name");
    expect("{");
    bool typed = false;
    while (!is_punct("}")) {
      if (is_word("property")) {
        skip_property();
      } else if (is_word("type")) {
        if (typed) fail("variable '" + rv.var.name + "' has two types");
        typed = true;
        advance();
        if (cur_.kind != Token::kWord || cur_.text.rfind("discrete", 0) != 0) {
          fail("only 'discrete' variables are supported");
        }
        std::string size = cur_.text.substr(8);
        advance();
        while (cur_.kind == Token::kWord) {
          size += cur_.text;
          advance();
        }
        if (size.size() < 3 || size.front() != '[' || size.back() != ']') {
          fail("expected '[ K ]' after 'discrete'");
        }
        int k = 0;
        const char* b = size.data() + 1;
        const char* e = size.data() + size.size() - 1;
        while (b < e && *b == ' ') ++b;
        auto [ptr, ec] = std::from_chars(b, e, k);
        if (ec != std::errc() || ptr != e || k < 1) fail("bad cardinality '" + size + "'");
        expect("{");
        while (!is_punct("}")) {
          if (cur_.kind == Token::kEnd || cur_.kind == Token::kPunct) {
            fail("expected a state name of '" + rv.var.name + "'");
          }
          rv.var.states.push_back(cur_.text);
          advance();
        }
        advance();
        if (static_cast<int>(rv.var.states.size()) != k) {
          fail("variable '" + rv.var.name + "' declares " + std::to_string(k) +
               " states but lists " + std::to_string(rv.var.states.size()));
        }
        rv.var.cardinality = k;
        expect(";");
      } else {
        fail(cur_.kind == Token::kEnd
                 ? "unexpected end of file in variable '" + rv.var.name + "'"
                 : "unexpected '" + cur_.text + "' in variable '" + rv.var.name + "'");
      }
    }
    advance();
    if (!typed) throw bif_error(source_, line, "variable '" + rv.var.name + "' has no type");
    variables_.push_back(std::move(rv));
  }

  void parse_probability() {
    RawProbability p;
    p.line = cur_.line;
    advance();
    expect("(");
    p.child = name("the child variable");
    while (!is_punct(")")) p.parents.push_back(name("a parent variable"));
    advance();
    expect("{");
    while (!is_punct("}")) {
      if (is_word("property")) {
        skip_property();
      } else if (is_word("table")) {
        if (p.has_table) fail("second 'table' for '" + p.child + "'");
        p.has_table = true;
        advance();
        p.table = numbers_until_semicolon();
      } else if (is_word("default")) {
        if (p.has_default) fail("second 'default' for '" + p.child + "'");
        p.has_default = true;
        advance();
        p.default_row = numbers_until_semicolon();
      } else if (is_punct("(")) {
        RawRow row;
        row.line = cur_.line;
        advance();
        while (!is_punct(")")) row.key.push_back(name("a parent state"));
        advance();
        row.numbers = numbers_until_semicolon();
        p.rows.push_back(std::move(row));
      } else {
        fail(cur_.kind == Token::kEnd
                 ? "unexpected end of file in the probability of '" + p.child + "'"
                 : "unexpected '" + cur_.text + "' in the probability of '" + p.child + "'");
      }
    }
    advance();
    probabilities_.push_back(std::move(p));
  }

  void check_row_sum(const std::vector<double>& row, int line, const std::string& child) const {
    double sum = 0.0;
    for (double v : row) sum += v;
    if (!(std::abs(sum - 1.0) <= 0.01)) {
      throw bif_error(source_, line,
                      "probabilities of '" + child + "' sum to " + std::to_string(sum) + ", not 1");
    }
  }

  BayesNet build(BayesNet net) {
    std::vector<Variable> vars;
    std::unordered_map<std::string, int> index;
    for (auto& rv : variables_) {
      if (!index.emplace(rv.var.name, static_cast<int>(vars.size())).second) {
        throw bif_error(source_, rv.line, "variable '" + rv.var.name + "' declared twice");
      }
      try {
        (void)FactoredSpace({rv.var});
      } catch (const InvalidArgument& e) {
        throw bif_error(source_, rv.line, e.what());
      }
      vars.push_back(rv.var);
    }
    if (vars.empty()) throw bif_error(source_, 0, "the file declares no variables");
    net.space = FactoredSpace(vars);
    const int n = static_cast<int>(vars.size());
    std::vector<int> cards(n);
    for (int i = 0; i < n; ++i) cards[i] = vars[i].cardinality;
    TwoSliceStructure s({}, cards);
    std::vector<const RawProbability*> block(n, nullptr);
    std::vector<std::vector<int>> parent_ids(n);
    for (const auto& p : probabilities_) {
      auto it = index.find(p.child);
      if (it == index.end()) {
        throw bif_error(source_, p.line, "probability of undeclared variable '" + p.child + "'");
      }
      const int c = it->second;
      if (block[c] != nullptr) {
        throw bif_error(source_, p.line, "second probability block for '" + p.child + "'");
      }
      block[c] = &p;
      for (const auto& pn : p.parents) {
        auto jt = index.find(pn);
        if (jt == index.end()) {
          throw bif_error(source_, p.line, "unknown parent '" + pn + "' of '" + p.child + "'");
        }
        if (jt->second == c) {
          throw bif_error(source_, p.line, "'" + p.child + "' is its own parent");
        }
        for (int q : parent_ids[c]) {
          if (q == jt->second) {
            throw bif_error(source_, p.line, "parent '" + pn + "' of '" + p.child + "' repeated");
          }
        }
        parent_ids[c].push_back(jt->second);
      }
      try {
        s.set_parents(c, parent_ids[c]);
      } catch (const InvalidArgument& e) {
        throw bif_error(source_, p.line, "parents of '" + p.child + "': " + e.what());
      }
      if (static_cast<std::int64_t>(s.num_parent_configs(c)) * vars[c].cardinality > (1 << 24)) {
        throw bif_error(source_, p.line, "the table of '" + p.child + "' is too large");
      }
    }
    for (int c = 0; c < n; ++c) {
      if (block[c] == nullptr) {
        throw bif_error(source_, variables_[c].line,
                        "variable '" + vars[c].name + "' has no probability block");
      }
    }
    net.network = Network(s);
    for (int c = 0; c < n; ++c) fill_table(*block[c], c, parent_ids[c], vars, net.network);
    return net;
  }

  // File order of the parents (as written) vs the structure's sorted order.
  void fill_table(const RawProbability& p, int c, const std::vector<int>& file_parents,
                  const std::vector<Variable>& vars, Network& network) const {
    const TwoSliceStructure& s = network.structure();
    CountTable& table = network.table(c);
    const int k = vars[c].cardinality;
    const int q = s.num_parent_configs(c);
    const auto sorted = s.parents(c);
    const auto strides = s.parent_strides(c);
    // Stride of each file-order parent in the sorted configuration numbering.
    std::vector<int> file_stride(file_parents.size());
    for (std::size_t i = 0; i < file_parents.size(); ++i) {
      for (std::size_t j = 0; j < sorted.size(); ++j) {
        if (sorted[j] == file_parents[i]) file_stride[i] = strides[j];
      }
    }
    std::vector<char> done(q, 0);
    std::vector<double> row(k);
    if (p.has_table) {
      if (static_cast<std::int64_t>(p.table.size()) != static_cast<std::int64_t>(q) * k) {
        throw bif_error(source_, p.line,
                        "table of '" + p.child + "' has " + std::to_string(p.table.size()) +
                            " numbers, expected " +
                            std::to_string(static_cast<std::int64_t>(q) * k));
      }
      // Child slowest; file parents in order, last fastest.
      std::vector<int> digit(file_parents.size(), 0);
      for (int fc = 0; fc < q; ++fc) {
        int config = 0;
        for (std::size_t i = 0; i < digit.size(); ++i) config += digit[i] * file_stride[i];
        for (int v = 0; v < k; ++v) row[v] = p.table[static_cast<std::size_t>(v) * q + fc];
        check_row_sum(row, p.line, p.child);
        table.set_row(config, row);
        done[config] = 1;
        for (int i = static_cast<int>(digit.size()) - 1; i >= 0; --i) {
          if (++digit[i] < vars[file_parents[i]].cardinality) break;
          digit[i] = 0;
        }
      }
    }
    for (const auto& r : p.rows) {
      if (r.key.size() != file_parents.size()) {
        throw bif_error(source_, r.line,
                        "row of '" + p.child + "' names " + std::to_string(r.key.size()) +
                            " parent states, expected " + std::to_string(file_parents.size()));
      }
      int config = 0;
      for (std::size_t i = 0; i < r.key.size(); ++i) {
        const Variable& pv = vars[file_parents[i]];
        int v = -1;
        for (int t = 0; t < pv.cardinality; ++t) {
          if (pv.states[t] == r.key[i]) v = t;
        }
        if (v < 0) {
          throw bif_error(source_, r.line,
                          "'" + r.key[i] + "' is not a state of parent '" + pv.name + "'");
        }
        config += v * file_stride[i];
      }
      if (static_cast<int>(r.numbers.size()) != k) {
        throw bif_error(source_, r.line,
                        "row of '" + p.child + "' has " + std::to_string(r.numbers.size()) +
                            " probabilities, expected " + std::to_string(k));
      }
      if (done[config] == 2) {
        throw bif_error(source_, r.line, "row of '" + p.child + "' given twice");
      }
      check_row_sum(r.numbers, r.line, p.child);
      table.set_row(config, r.numbers);
      done[config] = 2;
    }
    if (p.has_default) {
      if (static_cast<int>(p.default_row.size()) != k) {
        throw bif_error(source_, p.line,
                        "default row of '" + p.child + "' has " +
                            std::to_string(p.default_row.size()) + " probabilities, expected " +
                            std::to_string(k));
      }
      check_row_sum(p.default_row, p.line, p.child);
    }
    for (int config = 0; config < q; ++config) {
      if (done[config]) continue;
      if (!p.has_default) {
        throw bif_error(source_, p.line,
                        "probability of '" + p.child + "' misses parent configuration " +
                            std::to_string(config) + " and has no default");
      }
      table.set_row(config, p.default_row);
    }
  }

  Lexer lex_;
  const std::string& source_;
  Token cur_;
  std::vector<RawVariable> variables_;
  std::vector<RawProbability> probabilities_;
};

// A name as BIF text: bare when it is a plain word, "quoted" otherwise. InvalidArgument when it
// cannot be written at all (empty, or containing a double quote).
std::string bif_name(const std::string& s, const char* what) {
  if (s.empty() || s.find('"') != std::string::npos) {
    throw InvalidArgument(std::string("cannot write ") + what + " '" + s + "' as BIF");
  }
  bool plain = s.find("//") == std::string::npos && s.find("/*") == std::string::npos;
  for (char c : s) {
    if (is_delimiter(c)) plain = false;
  }
  return plain ? s : "\"" + s + "\"";
}

std::string format_number(double v) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, ptr);
}

}  // namespace

BayesNet parse_bif(std::string_view text, const std::string& source) {
  return Parser(text, source).parse();
}

BayesNet read_bif(const std::string& path) { return parse_bif(read_text_file(path), path); }

void write_bif(std::ostream& os, const BayesNet& net) {
  const auto& space = net.space;
  const auto& s = net.network.structure();
  if (s.num_inputs() != 0 || s.num_outputs() != space.num_variables()) {
    throw InvalidArgument(
        "BIF writer: the network must have one output per variable and no inputs");
  }
  // Every name as it will be written (throws before anything is written).
  const std::string name = bif_name(net.name.empty() ? "unknown" : net.name, "network name");
  std::vector<std::string> var_names;
  std::vector<std::vector<std::string>> state_names;
  for (const auto& v : space.variables()) {
    var_names.push_back(bif_name(v.name, "variable name"));
    state_names.emplace_back();
    for (int t = 0; t < v.cardinality; ++t) {
      state_names.back().push_back(bif_name(v.state_name(t), "state name"));
    }
  }
  os << "network " << name << " {\n}\n";
  for (int i = 0; i < space.num_variables(); ++i) {
    os << "variable " << var_names[i] << " {\n  type discrete [ " << space.cardinality(i)
       << " ] { ";
    for (int t = 0; t < space.cardinality(i); ++t) os << (t ? ", " : "") << state_names[i][t];
    os << " };\n}\n";
  }
  for (int c = 0; c < s.num_outputs(); ++c) {
    const auto ps = s.parents(c);
    const CountTable& t = net.network.table(c);
    os << "probability ( " << var_names[c];
    for (std::size_t i = 0; i < ps.size(); ++i) os << (i == 0 ? " | " : ", ") << var_names[ps[i]];
    os << " ) {\n";
    std::vector<int> digit(ps.size(), 0);
    for (int config = 0; config < t.num_configs(); ++config) {
      if (ps.empty()) {
        os << "  table ";
      } else {
        os << "  (";
        for (std::size_t i = 0; i < ps.size(); ++i) {
          os << (i ? ", " : "") << state_names[ps[i]][digit[i]];
        }
        os << ") ";
      }
      for (int v = 0; v < t.cardinality(); ++v) {
        os << (v ? ", " : "") << format_number(t.count(config, v));
      }
      os << ";\n";
      for (int i = static_cast<int>(digit.size()) - 1; i >= 0; --i) {
        if (++digit[i] < space.cardinality(ps[i])) break;
        digit[i] = 0;
      }
    }
    os << "}\n";
  }
}

std::string to_bif(const BayesNet& net) {
  std::ostringstream os;
  write_bif(os, net);
  return os.str();
}

}  // namespace fbrl::bn
