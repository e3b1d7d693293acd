#include "fbrl/domains/conformance.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <sstream>
#include <string>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/tabular.hpp"

namespace fbrl::domains {

namespace {

constexpr std::size_t kMaxMessagesPerCheck = 20;

/// Collects the failures of one named check.
class Check {
 public:
  Check(ConformanceReport& report, std::string name) : report_(report), name_(std::move(name)) {}
  Check(const Check&) = delete;
  Check& operator=(const Check&) = delete;
  ~Check() {
    if (count_ == 0) {
      report_.passed.push_back(name_);
    } else if (count_ > kMaxMessagesPerCheck) {
      report_.failures.push_back(name_ + ": ... and " +
                                 std::to_string(count_ - kMaxMessagesPerCheck) + " more");
    }
  }
  void fail(const std::string& message) {
    if (++count_ <= kMaxMessagesPerCheck) report_.failures.push_back(name_ + ": " + message);
  }
  void fail_all(const std::vector<std::string>& messages) {
    for (const auto& msg : messages) fail(msg);
  }
  [[nodiscard]] bool failed() const { return count_ > 0; }

 private:
  ConformanceReport& report_;
  std::string name_;
  std::size_t count_ = 0;
};

std::string action_label(const FactoredDomain& d, int a) {
  const auto i = static_cast<std::size_t>(a);
  return "action " + std::to_string(a) +
         (i < d.action_names.size() ? " (" + d.action_names[i] + ")" : std::string());
}

void check_rows(const bn::Network& net, double tol, const std::string& what, Check& check) {
  for (int j = 0; j < net.num_outputs(); ++j) {
    const bn::CountTable& t = net.table(j);
    for (int c = 0; c < t.num_configs(); ++c) {
      double sum = 0.0;
      bool bad = false;
      for (double q : t.row(c)) {
        if (!(q >= 0.0) || !std::isfinite(q)) bad = true;
        sum += q;
      }
      if (bad || !(std::abs(sum - 1.0) <= tol)) {
        check.fail(what + ", output " + std::to_string(j) + ", configuration " + std::to_string(c) +
                   ": row sums to " + std::to_string(sum));
      }
    }
  }
}

struct Trajectory {
  std::vector<int> values;  // every step's full assignment, concatenated
  std::vector<int> actions;
  std::vector<double> rewards;
  std::vector<char> terminals;
  friend bool operator==(const Trajectory&, const Trajectory&) = default;
};

/// Random-action episodes; reports zero-probability steps and reward problems into `support`
/// and `rewards` when given.
Trajectory run_episodes(const FactoredDomain& d, const ConformanceOptions& o, Check* support,
                        Check* rewards) {
  bn::Rng rng(bn::derive_seed(o.seed, 1));
  const int steps = o.max_steps > 0 ? o.max_steps : d.horizon;
  const auto n = static_cast<std::size_t>(d.num_state_features());
  std::vector<int> values(static_cast<std::size_t>(d.num_nodes()), 0);
  std::vector<int> start(n, 0);
  Trajectory tr;
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (int e = 0; e < o.episodes; ++e) {
    sample_start(d, start, rng);
    if (support && !(d.start.probability(start) > 0.0)) {
      support->fail("sampled a start state of probability 0");
    }
    std::copy(start.begin(), start.end(), values.begin());
    for (int t = 0; t < steps; ++t) {
      const int a = static_cast<int>(rng.below(static_cast<std::uint64_t>(d.num_actions)));
      const StepOutcome out = step(d, a, values, rng);
      if (support && !(d.true_model[a].probability(values) > 0.0)) {
        support->fail("episode " + std::to_string(e) + " step " + std::to_string(t) + ", " +
                      action_label(d, a) + ": the sampled step has probability 0");
      }
      if (rewards) {
        if (!std::isfinite(out.reward)) {
          rewards->fail("non-finite reward at episode " + std::to_string(e));
        } else {
          lo = std::min(lo, out.reward);
          hi = std::max(hi, out.reward);
        }
      }
      tr.values.insert(tr.values.end(), values.begin(), values.end());
      tr.actions.push_back(a);
      tr.rewards.push_back(out.reward);
      tr.terminals.push_back(out.terminal ? 1 : 0);
      if (out.terminal) break;
      std::copy(values.begin() + static_cast<std::ptrdiff_t>(n),
                values.begin() + static_cast<std::ptrdiff_t>(2 * n), values.begin());
    }
  }
  if (rewards && hi >= lo && hi - lo > d.reward_range * (1.0 + 1e-12) + 1e-12) {
    rewards->fail("observed rewards span " + std::to_string(hi - lo) + " > reward_range " +
                  std::to_string(d.reward_range));
  }
  return tr;
}

void check_prior_for(const FactoredDomain& d, int a, const bn::TwoSliceStructure& g,
                     const std::string& which, Check& check) {
  for (int j = 0; j < g.num_outputs(); ++j) {
    const std::string what =
        action_label(d, a) + ", output " + std::to_string(j) + ", " + which + " parents";
    try {
      const bn::CountTable t = prior_table(d, a, j, g.parents(j));
      check.fail_all(
          check_prior_table(t, g.num_parent_configs(j), g.cardinality(g.output_node(j)), what));
    } catch (const std::exception& e) {
      check.fail(what + ": prior_counts threw: " + e.what());
    }
  }
}

void check_sparse(const SparseCounts& t, std::int64_t rows, std::int64_t cols,
                  const std::string& what, Check& check) {
  if (t.num_rows() != rows || t.num_columns != cols) {
    check.fail(what + ": " + std::to_string(t.num_rows()) + " x " + std::to_string(t.num_columns) +
               ", expected " + std::to_string(rows) + " x " + std::to_string(cols));
    return;
  }
  for (std::int64_t r = 0; r < rows; ++r) {
    const double total = t.row_total[static_cast<std::size_t>(r)];
    if (!(total > 0.0) || !std::isfinite(total)) {
      check.fail(what + ": row " + std::to_string(r) + " has total " + std::to_string(total));
    }
  }
}

}  // namespace

std::vector<std::string> check_sampling_support(const bn::Network& net, int samples, int max_rows,
                                                bn::Rng& rng) {
  std::vector<std::string> failures;
  for (int j = 0; j < net.num_outputs(); ++j) {
    const bn::CountTable& t = net.table(j);
    const int rows = std::min(t.num_configs(), std::max(max_rows, 0));
    for (int c = 0; c < rows; ++c) {
      for (int k = 0; k < samples; ++k) {
        const int v = t.sample(c, rng);
        if (v < 0 || v >= t.cardinality() || !(t.expected(c, v) > 0.0)) {
          failures.push_back("output " + std::to_string(j) + ", configuration " +
                             std::to_string(c) + ": sampled value " + std::to_string(v) +
                             " of probability 0");
          break;
        }
      }
    }
  }
  return failures;
}

std::vector<std::string> check_prior_table(const bn::CountTable& t, int num_configs,
                                           int cardinality, const std::string& what) {
  std::vector<std::string> failures;
  if (t.num_configs() != num_configs || t.cardinality() != cardinality) {
    failures.push_back(what + ": table is " + std::to_string(t.num_configs()) + " x " +
                       std::to_string(t.cardinality()) + ", expected " +
                       std::to_string(num_configs) + " x " + std::to_string(cardinality));
    return failures;
  }
  for (int c = 0; c < num_configs; ++c) {
    double total = 0.0;
    for (double x : t.row(c)) {
      if (!(x >= 0.0) || !std::isfinite(x)) {
        failures.push_back(what + ": configuration " + std::to_string(c) +
                           " has a negative or non-finite count");
        break;
      }
      total += x;
    }
    if (!(total > 0.0)) {
      failures.push_back(what + ": configuration " + std::to_string(c) + " has total 0");
    }
  }
  return failures;
}

std::string ConformanceReport::to_string() const {
  std::ostringstream out;
  out << "conformance of '" << domain << "': " << (ok() ? "ok" : "FAILED") << "\n";
  for (const auto& p : passed) out << "  pass  " << p << "\n";
  for (const auto& f : failures) out << "  FAIL  " << f << "\n";
  return out.str();
}

ConformanceReport check_conformance(const FactoredDomain& d, const ConformanceOptions& o) {
  ConformanceReport report;
  report.domain = d.name;
  bool shape_ok = true;
  {
    Check check(report, "shape");
    try {
      validate(d);
    } catch (const std::exception& e) {
      check.fail(e.what());
      shape_ok = false;
    }
  }
  if (!shape_ok) return report;  // the other checks index by these shapes
  {
    Check check(report, "cpt-rows");
    for (int a = 0; a < d.num_actions; ++a) {
      check_rows(d.true_model[a], o.tolerance, "true model of " + action_label(d, a), check);
      check_rows(d.prior_model[a], o.tolerance, "prior model of " + action_label(d, a), check);
    }
    check_rows(d.start, o.tolerance, "start distribution", check);
  }
  {
    Check support(report, "support");
    Check rewards(report, "rewards");
    bn::Rng rng(bn::derive_seed(o.seed, 0));
    for (int a = 0; a < d.num_actions; ++a) {
      for (const auto& f :
           check_sampling_support(d.true_model[a], o.samples_per_row, o.max_rows_per_node, rng)) {
        support.fail("true model of " + action_label(d, a) + ", " + f);
      }
    }
    for (const auto& f :
         check_sampling_support(d.start, o.samples_per_row, o.max_rows_per_node, rng)) {
      support.fail("start, " + f);
    }
    (void)run_episodes(d, o, &support, &rewards);
  }
  {
    Check check(report, "determinism");
    const Trajectory first = run_episodes(d, o, nullptr, nullptr);
    const Trajectory second = run_episodes(d, o, nullptr, nullptr);
    if (!(first == second)) check.fail("two runs with the same seed differ");
    if (first.actions.empty()) check.fail("the runs took no steps");
  }
  {
    Check check(report, "prior");
    bn::Rng rng(bn::derive_seed(o.seed, 2));
    for (int a = 0; a < d.num_actions; ++a) {
      check_prior_for(d, a, d.true_structure[a], "true", check);
      check_prior_for(d, a, d.prior_structure[a], "prior-structure", check);
      for (int r = 0; r < o.random_structures; ++r) {
        try {
          const bn::TwoSliceStructure g =
              sample_structure(d.structure_prior[a], d.true_structure[a], rng);
          check_prior_for(d, a, g, "sampled", check);
        } catch (const std::exception& e) {
          check.fail(action_label(d, a) + ": drawing from the structure prior threw: " + e.what());
        }
      }
    }
  }
  {
    Check check(report, "prior-support");
    for (int a = 0; a < d.num_actions; ++a) {
      const bn::Network& net = d.true_model[a];
      for (int j = 0; j < net.num_outputs(); ++j) {
        bn::CountTable prior;
        try {
          prior = prior_table(d, a, j, net.structure().parents(j));
        } catch (const std::exception&) {
          continue;  // reported by the prior check
        }
        const bn::CountTable& t = net.table(j);
        if (prior.num_configs() != t.num_configs() || prior.cardinality() != t.cardinality()) {
          continue;
        }
        for (int c = 0; c < t.num_configs(); ++c) {
          for (int v = 0; v < t.cardinality(); ++v) {
            if (t.expected(c, v) > 0.0 && !(prior.count(c, v) > 0.0)) {
              check.fail(action_label(d, a) + ", output " + std::to_string(j) + ", configuration " +
                         std::to_string(c) + ", value " + std::to_string(v) +
                         ": possible under the truth, prior count 0");
            }
          }
        }
      }
    }
  }
  if (o.check_tabular) {
    const std::int64_t s = d.state_space.size();
    const double bound = static_cast<double>(s) * static_cast<double>(s) * d.num_actions;
    if (bound <= static_cast<double>(o.max_tabular_entries)) {
      Check check(report, "tabular");
      try {
        const TabularPrior prior = make_tabular_prior(d);
        const TabularPrior truth = make_tabular_truth(d);
        const std::int64_t o_size = d.observation_space.size();
        check_sparse(prior.transitions, s * d.num_actions, s, "transition counts", check);
        check_sparse(prior.observations, d.num_actions * s, o_size, "observation counts", check);
        double start_sum = 0.0;
        for (double q : prior.start) start_sum += q;
        if (!(std::abs(start_sum - 1.0) <= 1e-9)) check.fail("start does not sum to 1");
        auto covers = [&](const SparseCounts& p, const SparseCounts& t, const std::string& what) {
          for (std::int64_t r = 0; r < t.num_rows() && r < p.num_rows(); ++r) {
            for (std::int64_t col : t.columns(r)) {
              if (!(p.at(r, col) > 0.0)) {
                check.fail(what + ": row " + std::to_string(r) + ", column " + std::to_string(col) +
                           " possible under the truth, prior count 0");
              }
            }
          }
        };
        covers(prior.transitions, truth.transitions, "transition counts");
        covers(prior.observations, truth.observations, "observation counts");
      } catch (const std::exception& e) {
        check.fail(std::string("building the tabular prior threw: ") + e.what());
      }
    } else {
      report.passed.push_back("tabular (skipped: flat model too large)");
    }
  }
  return report;
}

void require_conformance(const FactoredDomain& domain, const ConformanceOptions& options) {
  const ConformanceReport report = check_conformance(domain, options);
  if (!report.ok()) throw Error(report.to_string());
}

}  // namespace fbrl::domains
