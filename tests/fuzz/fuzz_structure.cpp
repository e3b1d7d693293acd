// libFuzzer target: the parent-list reader. The first line of the input names the variables
// (comma-separated, each binary); the rest is the parent list. Every input is either rejected with
// an fbrl::Error or read into a structure that writes back and reads again to the same structure.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/io.hpp"

namespace {

bool plain(const std::string& name) {
  for (char c : name) {
    if (c == ' ' || c == '\t' || c == ',' || c == ':' || c == '#' || c == '\r' || c == '\n') {
      return false;
    }
  }
  return !name.empty();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto newline = text.find('\n');
  const std::string_view header = text.substr(0, newline);
  const std::string_view body =
      newline == std::string_view::npos ? std::string_view() : text.substr(newline + 1);
  std::vector<fbrl::bn::Variable> vars;
  std::size_t start = 0;
  while (start <= header.size() && vars.size() < 64) {
    const auto comma = header.find(',', start);
    const auto end = comma == std::string_view::npos ? header.size() : comma;
    vars.push_back({std::string(header.substr(start, end - start)), 2, {}});
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  fbrl::bn::FactoredSpace space;
  try {
    space = fbrl::bn::FactoredSpace(vars);
  } catch (const fbrl::InvalidArgument&) {
    return 0;
  }
  fbrl::bn::TwoSliceStructure s;
  try {
    s = fbrl::bn::parse_parent_list(body, space, "fuzz.txt");
  } catch (const fbrl::Error&) {
    return 0;
  }
  for (const auto& v : space.variables()) {
    if (!plain(v.name)) return 0;  // the list format cannot spell this name
  }
  if (!(fbrl::bn::parse_parent_list(fbrl::bn::to_parent_list(s, space), space) == s)) {
    std::abort();
  }
  return 0;
}
