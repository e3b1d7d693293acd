// CSV dataset reader and writer (see io.hpp).
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <ostream>
#include <sstream>
#include <unordered_map>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/io.hpp"

namespace fbrl::bn {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits one line into fields; handles "quoted" fields with "" escapes.
void split_fields(std::string_view line, const std::string& source, int line_no,
                  std::vector<std::string>& out) {
  out.clear();
  std::size_t i = 0;
  for (;;) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::string field;
    if (i < line.size() && line[i] == '"') {
      ++i;
      bool closed = false;
      while (i < line.size()) {
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            field += '"';
            i += 2;
          } else {
            ++i;
            closed = true;
            break;
          }
        } else {
          field += line[i++];
        }
      }
      if (!closed) throw ParseError(source, line_no, "unterminated quoted field");
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i < line.size() && line[i] != ',') {
        throw ParseError(source, line_no, "text after a quoted field");
      }
    } else {
      const std::size_t start = i;
      while (i < line.size() && line[i] != ',') ++i;
      field = std::string(trim(line.substr(start, i - start)));
    }
    out.push_back(std::move(field));
    if (i >= line.size()) break;
    ++i;  // the comma
  }
}

bool parse_index(std::string_view s, int& v) {
  if (s.empty() || s.front() == '-' || s.front() == '+') return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool needs_quotes(const std::string& s) {
  if (s.empty()) return true;
  if (s.front() == ' ' || s.front() == '\t' || s.back() == ' ' || s.back() == '\t') return true;
  if (s.rfind("\xEF\xBB\xBF", 0) == 0) return true;  // would be read as a byte-order mark
  return s.find_first_of(",\"\n\r") != std::string::npos;
}

void write_field(std::ostream& os, const std::string& s) {
  if (!needs_quotes(s)) {
    os << s;
    return;
  }
  os << '"';
  for (char c : s) {
    if (c == '"') os << '"';
    os << c;
  }
  os << '"';
}

}  // namespace

std::string read_text_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InvalidArgument("cannot read file '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument("cannot open file '" + path + "'");
  try {
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw InvalidArgument("cannot read file '" + path + "'");
    return text;
  } catch (const std::ios_base::failure& e) {
    throw InvalidArgument("cannot read file '" + path + "': " + e.what());
  }
}

Dataset parse_csv(std::string_view text, const std::string& source, const FactoredSpace* schema) {
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // BOM
  std::vector<std::string> fields;
  std::vector<std::string> header;
  int header_line = 0;
  std::vector<std::vector<std::string>> rows;  // raw values (schema-less) or unused
  std::vector<int> row_lines;
  std::size_t pos = 0;
  int line_no = 0;
  // With a schema: column i of the file is schema variable map[i].
  std::vector<int> map;
  std::vector<int> values;
  std::vector<int> row_values;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (trim(line).empty()) continue;
    split_fields(line, source, line_no, fields);
    if (header_line == 0) {
      header_line = line_no;
      header = fields;
      std::unordered_map<std::string, int> seen;
      for (const auto& h : header) {
        if (h.empty()) throw ParseError(source, line_no, "empty variable name in the header");
        if (!seen.emplace(h, 0).second) {
          throw ParseError(source, line_no, "variable '" + h + "' appears twice in the header");
        }
      }
      if (schema != nullptr) {
        map.resize(header.size());
        for (std::size_t i = 0; i < header.size(); ++i) {
          map[i] = schema->find(header[i]);
          if (map[i] < 0) {
            throw ParseError(source, line_no, "unknown variable '" + header[i] + "'");
          }
        }
        if (static_cast<int>(header.size()) != schema->num_variables()) {
          for (const auto& v : schema->variables()) {
            if (!seen.contains(v.name)) {
              throw ParseError(source, line_no, "the header lacks variable '" + v.name + "'");
            }
          }
        }
        row_values.resize(header.size());
      }
      continue;
    }
    if (fields.size() != header.size()) {
      throw ParseError(source, line_no,
                       "row has " + std::to_string(fields.size()) + " values, the header has " +
                           std::to_string(header.size()));
    }
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (fields[i].empty()) {
        throw ParseError(source, line_no, "missing value of '" + header[i] + "'");
      }
    }
    if (schema != nullptr) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const Variable& var = schema->variable(map[i]);
        int v = -1;
        for (int t = 0; t < static_cast<int>(var.states.size()); ++t) {
          if (var.states[t] == fields[i]) {
            v = t;
            break;
          }
        }
        if (v < 0 && !(parse_index(fields[i], v) && v < var.cardinality)) {
          throw ParseError(source, line_no,
                           "'" + fields[i] + "' is not a state of variable '" + var.name + "'");
        }
        row_values[map[i]] = v;
      }
      values.insert(values.end(), row_values.begin(), row_values.end());
    } else {
      rows.push_back(fields);
      row_lines.push_back(line_no);
    }
  }
  if (header_line == 0)
    throw ParseError(source, line_no == 0 ? 1 : line_no, "empty file: no header");
  if (schema != nullptr) {
    Dataset d(*schema);
    d.values = std::move(values);
    return d;
  }
  // Infer the variables.
  const std::size_t w = header.size();
  std::vector<Variable> vars(w);
  std::vector<std::vector<int>> column_values(w);
  constexpr int kMaxIntegerCardinality = 1 << 16;
  for (std::size_t c = 0; c < w; ++c) {
    vars[c].name = header[c];
    bool all_int = true;
    int max_v = 0;
    for (const auto& r : rows) {
      int v = 0;
      if (!parse_index(r[c], v) || v >= kMaxIntegerCardinality) {
        all_int = false;
        break;
      }
      max_v = std::max(max_v, v);
    }
    column_values[c].reserve(rows.size());
    if (all_int) {
      vars[c].cardinality = max_v + 1;
      for (const auto& r : rows) {
        int v = 0;
        parse_index(r[c], v);
        column_values[c].push_back(v);
      }
    } else {
      std::unordered_map<std::string, int> ids;
      for (const auto& r : rows) {
        auto [it, inserted] = ids.emplace(r[c], static_cast<int>(vars[c].states.size()));
        if (inserted) vars[c].states.push_back(r[c]);
        column_values[c].push_back(it->second);
      }
      vars[c].cardinality = static_cast<int>(vars[c].states.size());
    }
  }
  Dataset d;
  try {
    d = Dataset(FactoredSpace(std::move(vars)));
  } catch (const InvalidArgument& e) {
    throw ParseError(source, header_line, e.what());
  }
  d.values.resize(rows.size() * w);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < w; ++c) d.values[r * w + c] = column_values[c][r];
  }
  return d;
}

Dataset read_csv(const std::string& path, const FactoredSpace* schema) {
  return parse_csv(read_text_file(path), path, schema);
}

void write_csv(std::ostream& os, const Dataset& data) {
  const int w = data.num_columns();
  for (int c = 0; c < w; ++c) {
    if (c) os << ',';
    write_field(os, data.space.variable(c).name);
  }
  os << '\n';
  for (std::int64_t r = 0; r < data.num_rows(); ++r) {
    const auto row = data.row(r);
    for (int c = 0; c < w; ++c) {
      if (c) os << ',';
      write_field(os, data.space.variable(c).state_name(row[c]));
    }
    os << '\n';
  }
}

TwoSliceStructure parse_parent_list(std::string_view text, const FactoredSpace& space,
                                    const std::string& source) {
  std::vector<int> cards(space.cardinalities().begin(), space.cardinalities().end());
  TwoSliceStructure s({}, cards);
  std::vector<int> defined_on(space.num_variables(), 0);
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    line = trim(line);
    if (line.empty()) continue;
    const auto colon = line.find(':');
    if (colon == std::string_view::npos) {
      throw ParseError(source, line_no, "expected 'child: parent1 parent2 ...'");
    }
    const std::string child(trim(line.substr(0, colon)));
    if (child.empty()) throw ParseError(source, line_no, "missing child name before ':'");
    const int c = space.find(child);
    if (c < 0) throw ParseError(source, line_no, "unknown variable '" + child + "'");
    if (defined_on[c] != 0) {
      throw ParseError(
          source, line_no,
          "parents of '" + child + "' already given on line " + std::to_string(defined_on[c]));
    }
    defined_on[c] = line_no;
    std::vector<int> parents;
    std::string_view rest = line.substr(colon + 1);
    std::size_t i = 0;
    while (i < rest.size()) {
      while (i < rest.size() && (rest[i] == ' ' || rest[i] == '\t' || rest[i] == ',')) ++i;
      const std::size_t start = i;
      while (i < rest.size() && rest[i] != ' ' && rest[i] != '\t' && rest[i] != ',') ++i;
      if (i == start) break;
      const std::string name(rest.substr(start, i - start));
      const int p = space.find(name);
      if (p < 0) throw ParseError(source, line_no, "unknown variable '" + name + "'");
      if (p == c) throw ParseError(source, line_no, "'" + child + "' cannot be its own parent");
      parents.push_back(p);
    }
    try {
      s.set_parents(c, std::move(parents));
    } catch (const InvalidArgument& e) {
      throw ParseError(source, line_no, std::string("parents of '") + child + "': " + e.what());
    }
  }
  return s;
}

TwoSliceStructure read_parent_list(const std::string& path, const FactoredSpace& space) {
  return parse_parent_list(read_text_file(path), space, path);
}

std::string to_parent_list(const TwoSliceStructure& s, const FactoredSpace& space) {
  std::ostringstream os;
  for (int c = 0; c < s.num_outputs(); ++c) {
    os << space.variable(s.output_node(c)).name << ':';
    for (int p : s.parents(c)) os << ' ' << space.variable(p).name;
    os << '\n';
  }
  return os.str();
}

}  // namespace fbrl::bn
