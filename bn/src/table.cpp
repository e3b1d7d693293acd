#include "fbrl/bn/table.hpp"

#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/sampling.hpp"

namespace fbrl::bn {
namespace {

void check_count(double c) {
  if (!(c >= 0.0) || !std::isfinite(c)) {
    throw InvalidArgument("count " + std::to_string(c) + " is not a finite non-negative number");
  }
}

}  // namespace

CountTable::CountTable(int num_configs, int cardinality, double fill)
    : num_configs_(num_configs), cardinality_(cardinality) {
  if (num_configs < 1 || cardinality < 1) {
    throw InvalidArgument("count table needs >= 1 configuration and >= 1 value (got " +
                          std::to_string(num_configs) + " x " + std::to_string(cardinality) + ")");
  }
  check_count(fill);
  data_.assign(static_cast<std::size_t>(num_configs) * cardinality, fill);
  totals_.assign(num_configs, fill * cardinality);
}

void CountTable::set_row(int config, std::span<const double> counts) {
  if (config < 0 || config >= num_configs_) {
    throw InvalidArgument("row " + std::to_string(config) + " out of range (table has " +
                          std::to_string(num_configs_) + " rows)");
  }
  if (static_cast<int>(counts.size()) != cardinality_) {
    throw InvalidArgument("row of " + std::to_string(counts.size()) + " counts for a node with " +
                          std::to_string(cardinality_) + " values");
  }
  for (double c : counts) check_count(c);
  std::copy(counts.begin(), counts.end(),
            data_.begin() + static_cast<std::ptrdiff_t>(config) * cardinality_);
  recompute_total(config);
}

void CountTable::set(int config, int value, double c) {
  if (!in_range(config, value)) {
    throw InvalidArgument("cell (" + std::to_string(config) + ", " + std::to_string(value) +
                          ") outside a " + std::to_string(num_configs_) + " x " +
                          std::to_string(cardinality_) + " table");
  }
  check_count(c);
  data_[static_cast<std::size_t>(config) * cardinality_ + value] = c;
  recompute_total(config);
}

void CountTable::fill(double value) {
  check_count(value);
  std::fill(data_.begin(), data_.end(), value);
  std::fill(totals_.begin(), totals_.end(), value * cardinality_);
}

void CountTable::add(const CountTable& other) {
  if (other.num_configs_ != num_configs_ || other.cardinality_ != cardinality_) {
    throw InvalidArgument("adding a " + std::to_string(other.num_configs_) + " x " +
                          std::to_string(other.cardinality_) + " table to a " +
                          std::to_string(num_configs_) + " x " + std::to_string(cardinality_) +
                          " table");
  }
  for (std::size_t i = 0; i < data_.size(); ++i) data_[i] += other.data_[i];
  for (std::size_t i = 0; i < totals_.size(); ++i) totals_[i] += other.totals_[i];
}

void CountTable::recompute_total(int config) {
  double t = 0.0;
  for (double c : row(config)) t += c;
  totals_[config] = t;
}

double CountTable::grand_total() const {
  double t = 0.0;
  for (double c : totals_) t += c;
  return t;
}

void CountTable::sample_dirichlet(Rng& rng, CountTable& out) const {
  if (num_configs_ == 0) {
    out = CountTable();
    return;
  }
  if (out.num_configs_ != num_configs_ || out.cardinality_ != cardinality_) {
    out = CountTable(num_configs_, cardinality_);
  }
  for (int c = 0; c < num_configs_; ++c) sample_dirichlet_row(c, rng, out);
}

void CountTable::sample_dirichlet_row(int config, Rng& rng, CountTable& out) const {
  if (out.num_configs_ != num_configs_ || out.cardinality_ != cardinality_) {
    throw InvalidArgument("CountTable::sample_dirichlet_row: the output has " +
                          std::to_string(out.num_configs_) + " x " +
                          std::to_string(out.cardinality_) + " cells, the counts " +
                          std::to_string(num_configs_) + " x " + std::to_string(cardinality_));
  }
  if (config < 0 || config >= num_configs_) {
    throw InvalidArgument("CountTable::sample_dirichlet_row: row " + std::to_string(config) +
                          " out of range (table has " + std::to_string(num_configs_) + " rows)");
  }
  std::span<double> dst(out.data_.data() + static_cast<std::size_t>(config) * cardinality_,
                        static_cast<std::size_t>(cardinality_));
  dirichlet_variate(row(config), rng, dst);
  out.totals_[config] = 1.0;
}

}  // namespace fbrl::bn
