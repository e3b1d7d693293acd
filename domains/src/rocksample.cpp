#include "fbrl/domains/rocksample.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "build_util.hpp"
#include "fbrl/bn/random.hpp"

namespace fbrl::domains {

using detail::require;

namespace {

constexpr int kNorth = 0;
constexpr int kSouth = 1;
constexpr int kEast = 2;
constexpr int kWest = 3;
constexpr int kSample = 4;
constexpr int kFirstCheck = 5;

constexpr int kNone = 0;  // sensor values
constexpr int kGood = 1;
constexpr int kBad = 2;

double max_distance(int size) { return std::sqrt(2.0) * (size - 1); }

// The largest table of fully observed values the domain builds for its leaf value: n^2 2^k
// doubles, 32 MB.
constexpr std::int64_t kMaxKnownValues = std::int64_t{1} << 22;

// V(x, y, G): the optimal discounted return of the fully observed problem (the rocks' values
// known) with the set G of good rocks left, at [G * n^2 + y * n + x]. Moves are deterministic, so
// for each G (in increasing order: sampling removes a rock) V is the fixed point of
//   V(p) = max(10 if x = n - 1 (exit east), 10 + discount V(p, G \ {i}) if p holds good rock i,
//              discount max over the moves of V(p')),
// which sweeps reach exactly once the values have crossed the grid (at most n^2 sweeps). Checks,
// bad samples and moves into a wall never beat these (every value is positive).
std::vector<double> known_values(int n, const std::vector<std::pair<int, int>>& rocks,
                                 double discount) {
  const int k = static_cast<int>(rocks.size());
  const std::size_t cells = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  std::vector<int> rock_of(cells, -1);
  for (int i = 0; i < k; ++i) {
    rock_of[static_cast<std::size_t>(rocks[static_cast<std::size_t>(i)].second * n +
                                     rocks[static_cast<std::size_t>(i)].first)] = i;
  }
  std::vector<double> v(cells << k, 0.0);
  for (std::size_t g = 0; g < (std::size_t{1} << k); ++g) {
    double* here = v.data() + g * cells;
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const std::size_t c = static_cast<std::size_t>(y * n + x);
        double best = x == n - 1 ? 10.0 : 0.0;
        const int i = rock_of[c];
        if (i >= 0 && ((g >> i) & 1U) != 0) {
          best = std::max(best, 10.0 + discount * v[(g & ~(std::size_t{1} << i)) * cells + c]);
        }
        here[c] = best;
      }
    }
    for (bool changed = true; changed;) {
      changed = false;
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          const std::size_t c = static_cast<std::size_t>(y * n + x);
          double moved = 0.0;
          if (y + 1 < n) moved = std::max(moved, here[c + static_cast<std::size_t>(n)]);
          if (y > 0) moved = std::max(moved, here[c - static_cast<std::size_t>(n)]);
          if (x + 1 < n) moved = std::max(moved, here[c + 1]);
          if (x > 0) moved = std::max(moved, here[c - 1]);
          if (discount * moved > here[c]) {
            here[c] = discount * moved;
            changed = true;
          }
        }
      }
    }
  }
  return v;
}

}  // namespace

std::vector<std::pair<int, int>> rocksample_layout(int size, int rocks, std::uint64_t seed) {
  require(size >= 1 && rocks >= 0 && rocks <= size * size, "rocksample_layout: bad sizes");
  if (size == 7 && rocks == 8)
    return {{2, 0}, {0, 1}, {3, 1}, {6, 3}, {2, 4}, {3, 4}, {5, 5}, {1, 6}};
  std::vector<std::pair<int, int>> cells;
  bn::Rng rng(seed);
  while (static_cast<int>(cells.size()) < rocks) {
    const auto c = static_cast<int>(rng.below(static_cast<std::uint64_t>(size * size)));
    const std::pair<int, int> cell{c % size, c / size};
    if (std::find(cells.begin(), cells.end(), cell) == cells.end()) cells.push_back(cell);
  }
  return cells;
}

int rocksample_distance_bucket(double d, int size, int buckets) {
  const double dmax = max_distance(size);
  if (!(dmax > 0.0)) return 0;
  return std::clamp(static_cast<int>(std::floor(d * buckets / dmax)), 0, buckets - 1);
}

double rocksample_accuracy(int bucket, int size, int buckets, double half_distance) {
  const double mid = (bucket + 0.5) * max_distance(size) / buckets;
  const double efficiency = std::exp2(-mid / half_distance);
  return 0.5 * (1.0 + efficiency);
}

FactoredDomain make_rocksample(const RockSampleParams& p) {
  const int n = p.size;
  const int k = p.rocks;
  const int D = p.distance_buckets;
  require(n >= 2 && n <= 30, "rocksample: size " + std::to_string(n) + " is outside [2, 30]");
  require(k >= 1 && k <= std::min(n * n, 16), "rocksample: " + std::to_string(k) +
                                                  " rocks is outside [1, " +
                                                  std::to_string(std::min(n * n, 16)) + "]");
  require(D >= 1 && D <= 16, "rocksample: distance_buckets must be in [1, 16]");
  require(p.half_efficiency_distance > 0.0 && std::isfinite(p.half_efficiency_distance),
          "rocksample: half_efficiency_distance must be > 0");
  require(p.prior_accuracy >= 0.0 && p.prior_accuracy <= 1.0,
          "rocksample: prior_accuracy outside [0, 1]");
  require(p.prior_total > 0.0 && std::isfinite(p.prior_total),
          "rocksample: prior_total must be > 0");
  require(p.known_count > 0.0 && std::isfinite(p.known_count),
          "rocksample: known_count must be > 0");
  require(p.horizon >= 1, "rocksample: horizon must be >= 1");

  const auto rocks = rocksample_layout(n, k, p.layout_seed);
  // Feature ids: x 0, y 1, rock i 2 + i, distance 2 + k. Outputs: the same, then sensor.
  const int fx = 0;
  const int fy = 1;
  const int fd = 2 + k;
  const int nf = 3 + k;

  FactoredDomain d;
  d.name = "rocksample-" + std::to_string(n) + "-" + std::to_string(k);
  std::vector<bn::Variable> vars{{"x", n, {}}, {"y", n, {}}};
  for (int i = 0; i < k; ++i) vars.push_back({"rock" + std::to_string(i), 2, {"bad", "good"}});
  vars.push_back({"distance", D, {}});
  d.state_space = bn::FactoredSpace(std::move(vars));
  d.observation_space = bn::FactoredSpace({{"sensor", 3, {"none", "good", "bad"}}});
  d.num_actions = kFirstCheck + k;
  d.action_names = {"north", "south", "east", "west", "sample"};
  for (int i = 0; i < k; ++i) d.action_names.push_back("check-" + std::to_string(i));
  d.discount = p.discount;
  d.reward_range = 20.0;  // -10 (a bad rock) to +10
  d.horizon = p.horizon;

  std::vector<int> in{n, n};
  for (int i = 0; i < k; ++i) in.push_back(2);
  in.push_back(D);
  std::vector<int> out = in;
  out.push_back(3);
  const int sensor = nf;  // output index of the observation

  // The rock under cell (x, y), or -1.
  auto rock_at = [rocks](int x, int y) {
    for (std::size_t i = 0; i < rocks.size(); ++i) {
      if (rocks[i].first == x && rocks[i].second == y) return static_cast<int>(i);
    }
    return -1;
  };

  for (int a = 0; a < d.num_actions; ++a) {
    const int checked = a >= kFirstCheck ? a - kFirstCheck : -1;
    bn::TwoSliceStructure st(in, out);
    for (int f = 0; f < fd; ++f) {
      if (a == kSample && f >= 2) {
        st.set_parents(f, {fx, fy, f});
      } else {
        st.set_parents(f, {f});
      }
    }
    if (checked >= 0) {
      st.set_parents(fd, {fx, fy});
      st.set_parents(sensor, {nf + 2 + checked, nf + fd});  // rock_i', distance'
    }
    bn::Network net(st);
    detail::fill_table(net, fx, [&](std::span<const int> pv, std::span<double> row) {
      const int x = pv[0];
      detail::point_mass(row, a == kEast   ? std::min(x + 1, n - 1)
                              : a == kWest ? std::max(x - 1, 0)
                                           : x);
    });
    detail::fill_table(net, fy, [&](std::span<const int> pv, std::span<double> row) {
      const int y = pv[0];
      detail::point_mass(row, a == kNorth   ? std::min(y + 1, n - 1)
                              : a == kSouth ? std::max(y - 1, 0)
                                            : y);
    });
    for (int i = 0; i < k; ++i) {
      detail::fill_table(net, 2 + i, [&](std::span<const int> pv, std::span<double> row) {
        if (a == kSample) {
          detail::point_mass(row, rock_at(pv[0], pv[1]) == i ? 0 : pv[2]);
        } else {
          detail::point_mass(row, pv[0]);
        }
      });
    }
    detail::fill_table(net, fd, [&](std::span<const int> pv, std::span<double> row) {
      if (checked < 0) {
        detail::point_mass(row, 0);
        return;
      }
      const double dx = pv[0] - rocks[static_cast<std::size_t>(checked)].first;
      const double dy = pv[1] - rocks[static_cast<std::size_t>(checked)].second;
      detail::point_mass(row, rocksample_distance_bucket(std::hypot(dx, dy), n, D));
    });
    bn::Network prior = net;
    auto sensor_rows = [&](bool truth) {
      return [&, truth](std::span<const int> pv, std::span<double> row) {
        if (checked < 0) {
          detail::point_mass(row, kNone);
          return;
        }
        // Parents sorted by node id: rock_i' before distance'.
        const int good = pv[0];
        const double correct =
            truth ? rocksample_accuracy(pv[1], n, D, p.half_efficiency_distance) : p.prior_accuracy;
        row[kNone] = 0.0;
        row[good ? kGood : kBad] = correct;
        row[good ? kBad : kGood] = 1.0 - correct;
      };
    };
    detail::fill_table(net, sensor, sensor_rows(true));
    detail::fill_table(prior, sensor, sensor_rows(false));

    bn::StructurePrior sp(nf, nf + 1, 0.0);
    std::vector<bool> learned(static_cast<std::size_t>(nf + 1), false);
    std::vector<double> totals(static_cast<std::size_t>(nf + 1), p.known_count);
    for (int j = 0; j <= nf; ++j) {
      if (j == sensor && checked >= 0) continue;
      for (int q : st.parents(j)) sp.require_edge(q, j);
    }
    if (checked >= 0) {
      // The sensor: rock_i' required, distance' a candidate.
      sp.require_edge(nf + 2 + checked, sensor);
      sp.set_edge_probability(nf + fd, sensor, 0.5);
      learned[static_cast<std::size_t>(sensor)] = true;
      totals[static_cast<std::size_t>(sensor)] = p.prior_total;
    }
    detail::add_action(d, std::move(net), std::move(sp), std::move(prior), std::move(learned),
                       std::move(totals));
  }

  d.start = bn::Network(bn::TwoSliceStructure({}, in));
  for (int f = 0; f < nf; ++f) {
    detail::fill_table(d.start, f, [&](std::span<const int>, std::span<double> row) {
      if (f == fx || f == fd) {
        detail::point_mass(row, 0);
      } else if (f == fy) {
        detail::point_mass(row, n / 2);
      } else {
        detail::uniform(row);
      }
    });
  }
  d.reward = [rock_at, n, fx, fy](std::span<const int> s, int a, std::span<const int>) {
    if (a == kEast && s[fx] == n - 1) return 10.0;
    if (a == kSample) {
      const int i = rock_at(s[fx], s[fy]);
      if (i >= 0) return s[2 + i] == 1 ? 10.0 : -10.0;
    }
    return 0.0;
  };
  d.terminal = [n, fx](std::span<const int> s, int a, std::span<const int>) {
    return a == kEast && s[fx] == n - 1;
  };
  // Rollout knowledge on the simulated (hence known) state, after Silver and Veness: sample a
  // good rock the robot stands on; else move towards the good rocks left; else exit east.
  d.preferred_actions = [rock_at, rocks](std::span<const int> s, std::span<int> actions) {
    const int x = s[0];
    const int y = s[1];
    const int here = rock_at(x, y);
    if (here >= 0 && s[static_cast<std::size_t>(2 + here)] == 1) {
      actions[0] = kSample;
      return 1;
    }
    bool north = false;
    bool south = false;
    bool east = false;
    bool west = false;
    for (std::size_t i = 0; i < rocks.size(); ++i) {
      if (s[2 + i] != 1) continue;
      north = north || rocks[i].second > y;
      south = south || rocks[i].second < y;
      east = east || rocks[i].first > x;
      west = west || rocks[i].first < x;
    }
    int count = 0;
    if (north) actions[static_cast<std::size_t>(count++)] = kNorth;
    if (south) actions[static_cast<std::size_t>(count++)] = kSouth;
    if (east) actions[static_cast<std::size_t>(count++)] = kEast;
    if (west) actions[static_cast<std::size_t>(count++)] = kWest;
    if (count == 0) actions[static_cast<std::size_t>(count++)] = kEast;  // no good rock left: exit
    return count;
  };
  // The leaf value of the `value` rollout: the fully observed value of the simulated state.
  if ((static_cast<std::int64_t>(n) * n << k) <= kMaxKnownValues) {
    auto values = std::make_shared<const std::vector<double>>(known_values(n, rocks, p.discount));
    d.leaf_value = [values, n, k](std::span<const int> s) {
      std::size_t g = 0;
      for (int i = 0; i < k; ++i)
        g |= static_cast<std::size_t>(s[static_cast<std::size_t>(2 + i)] == 1) << i;
      return (*values)[(g * static_cast<std::size_t>(n) + static_cast<std::size_t>(s[1])) *
                           static_cast<std::size_t>(n) +
                       static_cast<std::size_t>(s[0])];
    };
  }
  d.prior_counts = prior_counts_from_model(d.prior_model, d.prior_totals);
  validate(d);
  return d;
}

}  // namespace fbrl::domains
