// Helpers shared by the `fbrl bn` sub-commands.
#include "bn_cli_util.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace fbrl::apps {

bool looks_like_bif(const std::string& path, const std::string& text) {
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.size() >= 4 && lower.compare(lower.size() - 4, 4, ".bif") == 0) return true;
  std::size_t i = 0;
  while (i < text.size()) {
    if (std::isspace(static_cast<unsigned char>(text[i]))) {
      ++i;
    } else if (text.compare(i, 2, "//") == 0) {
      while (i < text.size() && text[i] != '\n') ++i;
    } else if (text.compare(i, 2, "/*") == 0) {
      const auto end = text.find("*/", i + 2);
      i = end == std::string::npos ? text.size() : end + 2;
    } else {
      break;
    }
  }
  for (const char* word : {"network", "variable", "probability"}) {
    const std::string w(word);
    if (text.compare(i, w.size(), w) == 0) return true;
  }
  return false;
}

bn::PriorCounts make_prior(const std::string& kind, double ess, const bn::BayesNet* prior_net) {
  if (kind == "bdeu") return bn::PriorCounts::bdeu(ess);
  if (kind == "k2") return bn::PriorCounts::k2();
  if (prior_net == nullptr) {
    throw InvalidArgument("--score bde needs a prior network (--prior N.bif, or a BIF structure)");
  }
  return bn::PriorCounts::bde(prior_net->network, ess);
}

CLI::Validator whole_number(long long lo, long long hi) {
  const std::string range =
      "a whole number from " + std::to_string(lo) + " to " + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        long long v = 0;
        const char* end = text.data() + text.size();
        auto [ptr, ec] = std::from_chars(text.data(), end, v);
        if (ec == std::errc() && ptr == end && v >= lo && v <= hi) return "";
        return "'" + text + "' is not " + range;
      },
      "INT in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0;
        std::size_t used = 0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == text.size() && used > 0 && v > 0 && std::isfinite(v)) return "";
        return "'" + text + "' is not a number > 0";
      },
      "NUM > 0");
}

std::string format(double v) {
  if (v == -HUGE_VAL) return "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f", v);
  return buf;
}

nlohmann::ordered_json json_number(double v) {
  if (std::isfinite(v)) return v;
  return nullptr;  // JSON has no infinity: an impossible structure scores null
}

}  // namespace fbrl::apps
