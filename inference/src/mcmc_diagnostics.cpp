#include "fbrl/inference/mcmc_diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::inference {

namespace {

// The half-chains of the file comment: half j (0 <= j < 2M) of draws, h draws each.
struct Halves {
  std::span<const double> draws;
  std::size_t n = 0;  // draws per chain
  std::size_t h = 0;  // draws per half-chain
  std::size_t m = 0;  // half-chains
  [[nodiscard]] double at(std::size_t j, std::size_t i) const {
    const std::size_t chain = j / 2;
    const std::size_t offset = (j % 2 == 0) ? 0 : n - h;
    return draws[chain * n + offset + i];
  }
};

// nullopt when a chain has fewer than 4 draws; throws on bad input.
std::optional<Halves> halves(std::span<const double> draws, int chains, const char* what) {
  if (chains < 1) {
    throw InvalidArgument(std::string(what) + ": need at least one chain, got " +
                          std::to_string(chains));
  }
  const auto c = static_cast<std::size_t>(chains);
  if (draws.size() % c != 0) {
    throw InvalidArgument(std::string(what) + ": " + std::to_string(draws.size()) +
                          " draws do not split into " + std::to_string(chains) +
                          " chains of equal length");
  }
  for (std::size_t i = 0; i < draws.size(); ++i) {
    if (!std::isfinite(draws[i])) {
      throw InvalidArgument(std::string(what) + ": draw " + std::to_string(i) + " is not finite");
    }
  }
  Halves s;
  s.draws = draws;
  s.n = draws.size() / c;
  if (s.n < 4) return std::nullopt;
  s.h = s.n / 2;
  s.m = 2 * c;
  return s;
}

struct Variances {
  double between = 0.0;  // B
  double within = 0.0;   // W
  double plus = 0.0;     // var+
};

Variances variances(const Halves& s) {
  const auto h = static_cast<double>(s.h);
  const auto m = static_cast<double>(s.m);
  double grand = 0.0;
  for (std::size_t j = 0; j < s.m; ++j) {
    double mean = 0.0;
    for (std::size_t i = 0; i < s.h; ++i) mean += s.at(j, i);
    grand += mean / h;
  }
  grand /= m;
  Variances v;
  for (std::size_t j = 0; j < s.m; ++j) {
    double mean = 0.0;
    for (std::size_t i = 0; i < s.h; ++i) mean += s.at(j, i);
    mean /= h;
    double ss = 0.0;
    for (std::size_t i = 0; i < s.h; ++i) ss += (s.at(j, i) - mean) * (s.at(j, i) - mean);
    v.between += (mean - grand) * (mean - grand);
    v.within += ss / (h - 1.0);
  }
  v.between *= h / (m - 1.0);
  v.within /= m;
  v.plus = (h - 1.0) / h * v.within + v.between / h;
  return v;
}

}  // namespace

std::optional<double> split_rhat(std::span<const double> draws, int chains) {
  const std::optional<Halves> s = halves(draws, chains, "split_rhat");
  if (!s) return std::nullopt;
  const Variances v = variances(*s);
  if (!(v.within > 0.0)) {
    return v.between > 0.0 ? std::numeric_limits<double>::infinity() : 1.0;
  }
  return std::sqrt(v.plus / v.within);
}

std::optional<double> effective_sample_size(std::span<const double> draws, int chains) {
  const std::optional<Halves> s = halves(draws, chains, "effective_sample_size");
  if (!s) return std::nullopt;
  const Variances v = variances(*s);
  const double total = static_cast<double>(s->m * s->h);
  if (!(v.plus > 0.0)) return total;
  const auto rho = [&](std::size_t t) {
    if (t == 0) return 1.0;
    double sum = 0.0;
    for (std::size_t j = 0; j < s->m; ++j) {
      for (std::size_t i = t; i < s->h; ++i) {
        const double d = s->at(j, i) - s->at(j, i - t);
        sum += d * d;
      }
    }
    const double variogram = sum / static_cast<double>(s->m * (s->h - t));
    return 1.0 - variogram / (2.0 * v.plus);
  };
  // Geyer's initial monotone sequence over pairs (rho_2k + rho_2k+1), lags up to h - 1.
  double tau_half = 0.0;  // sum of the P_k kept
  double previous = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; 2 * k + 1 < s->h; ++k) {
    double p = rho(2 * k) + rho(2 * k + 1);
    if (!(p > 0.0)) break;
    p = std::min(p, previous);
    tau_half += p;
    previous = p;
  }
  const double tau = std::max(-1.0 + 2.0 * tau_half, 1.0 / std::log10(std::max(total, 10.0)));
  return total / tau;
}

}  // namespace fbrl::inference
