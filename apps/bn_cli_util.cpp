// Helpers shared by the `fbrl bn` sub-commands.
#include "bn_cli_util.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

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
