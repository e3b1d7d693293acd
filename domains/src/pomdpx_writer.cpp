// The PomdpX writer: the true model of a FactoredDomain as one <CondProb> per node (with the
// action as a parent when the node differs between actions), its reward and terminal functions
// tabulated by enumerating every (s, a, s') and written over the positions they depend on.
#include <algorithm>
#include <charconv>
#include <cstdint>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/pomdpx.hpp"

namespace fbrl::domains {

namespace {

std::string xml_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The shortest text that reads back as exactly `x`.
std::string number(double x) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, x);
  return std::string(buffer, r.ptr);
}

bool is_token(const std::string& s) {
  return !s.empty() && s != "*" && s != "-" && s != "null" &&
         std::none_of(s.begin(), s.end(), [](char c) {
           return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '<' || c == '&';
         });
}

void write_values(std::ostream& out, const bn::Variable& v) {
  bool named = !v.states.empty();
  for (const auto& s : v.states) named = named && is_token(s);
  if (named) {
    out << "<ValueEnum>";
    for (std::size_t k = 0; k < v.states.size(); ++k)
      out << (k ? " " : "") << xml_escape(v.states[k]);
    out << "</ValueEnum>";
  } else {
    out << "<NumValues>" << v.cardinality << "</NumValues>";
  }
}

// A function of (a, s, s') tabulated over every triple, and the positions it depends on.
struct Tabulated {
  std::vector<double> values;  // index (a * S + s) * S + s'
  std::vector<int> scope;      // -1 = the action, 0..n-1 = s_i, n..2n-1 = s'_i
};

template <class Fn>
Tabulated tabulate(const FactoredDomain& d, Fn&& fn) {
  const int n = d.num_state_features();
  const std::int64_t S = d.state_space.size();
  const std::int64_t A = d.num_actions;
  Tabulated t;
  t.values.resize(static_cast<std::size_t>(A * S * S));
  std::vector<int> s(static_cast<std::size_t>(n));
  std::vector<int> s2(static_cast<std::size_t>(n));
  for (std::int64_t a = 0; a < A; ++a) {
    for (std::int64_t x = 0; x < S; ++x) {
      d.state_space.decode(x, s);
      for (std::int64_t y = 0; y < S; ++y) {
        d.state_space.decode(y, s2);
        t.values[static_cast<std::size_t>((a * S + x) * S + y)] =
            fn(std::span<const int>(s), static_cast<int>(a), std::span<const int>(s2));
      }
    }
  }
  // Position p (card K, stride st) matters when changing its digit alone changes the value.
  auto depends = [&](std::int64_t stride, std::int64_t card) {
    const auto N = static_cast<std::int64_t>(t.values.size());
    for (std::int64_t idx = 0; idx < N; ++idx) {
      if ((idx / stride) % card != 0) continue;
      for (std::int64_t v = 1; v < card; ++v) {
        if (t.values[static_cast<std::size_t>(idx + v * stride)] !=
            t.values[static_cast<std::size_t>(idx)])
          return true;
      }
    }
    return false;
  };
  std::vector<std::int64_t> feature_stride(static_cast<std::size_t>(n), 1);
  for (int i = n - 1; i > 0; --i)
    feature_stride[static_cast<std::size_t>(i - 1)] =
        feature_stride[static_cast<std::size_t>(i)] * d.state_space.cardinality(i);
  if (depends(S * S, A)) t.scope.push_back(-1);
  for (int i = 0; i < n; ++i) {
    if (depends(feature_stride[static_cast<std::size_t>(i)] * S, d.state_space.cardinality(i)))
      t.scope.push_back(i);
  }
  for (int i = 0; i < n; ++i) {
    if (depends(feature_stride[static_cast<std::size_t>(i)], d.state_space.cardinality(i)))
      t.scope.push_back(n + i);
  }
  return t;
}

// The parents of a tabulated function as PomdpX names, with the cardinality of each and its
// stride into the tabulation's values.
struct ScopeLayout {
  std::vector<std::string> names;
  std::vector<int> cards;
  std::vector<std::int64_t> strides;
  [[nodiscard]] std::int64_t configs() const {
    std::int64_t c = 1;
    for (int k : cards) c *= k;
    return c;
  }
  // The index into the values of configuration c (the last position fastest).
  [[nodiscard]] std::int64_t index(std::int64_t c) const {
    std::int64_t index = 0;
    for (std::size_t k = cards.size(); k-- > 0;) {
      index += (c % cards[k]) * strides[k];
      c /= cards[k];
    }
    return index;
  }
};

class Writer {
 public:
  Writer(const FactoredDomain& d, std::ostream& out) : d_(d), out_(out) {
    const int n = d.num_state_features();
    for (int i = 0; i < n; ++i) {
      const std::string name = d.state_space.variable(i).name;
      prev_.push_back(name + "_0");
      curr_.push_back(name + "_1");
    }
    action_var_ = "action";
    reward_var_ = "reward";
    auto clash = [&](const std::string& s) {
      for (int i = 0; i < n; ++i) {
        if (prev_[static_cast<std::size_t>(i)] == s || curr_[static_cast<std::size_t>(i)] == s)
          return true;
      }
      return d.observation_space.find(s) >= 0;
    };
    while (clash(action_var_)) action_var_ += "_";
    while (clash(reward_var_) || reward_var_ == action_var_) reward_var_ += "_";
    find_fully_observed();
    named_actions_ = true;
    for (const auto& a : d.action_names) named_actions_ = named_actions_ && is_token(a);
    for (std::size_t a = 0; a < d.action_names.size() && named_actions_; ++a) {
      for (std::size_t b = 0; b < a; ++b)
        named_actions_ = named_actions_ && d.action_names[a] != d.action_names[b];
    }
  }

  void write(const PomdpxWriteOptions& options);

 private:
  [[nodiscard]] std::string node_name(int node) const {
    const int n = d_.num_state_features();
    if (node < n) return prev_[static_cast<std::size_t>(node)];
    if (node < 2 * n) return curr_[static_cast<std::size_t>(node - n)];
    return d_.observation_space.variable(node - 2 * n).name;
  }
  [[nodiscard]] std::string action_token(int a) const {
    if (named_actions_) return xml_escape(d_.action_names[static_cast<std::size_t>(a)]);
    std::string token = std::to_string(a);
    token.insert(token.begin(), 'a');
    return token;
  }
  void write_node(int output, const std::string& var);
  [[nodiscard]] ScopeLayout layout(const Tabulated& t) const;
  void write_function(const char* section, const Tabulated& t, bool absorbing = false);
  void write_end_transition(const Tabulated& terminal);

  // An observation feature named like a state variable's current slice (x_1) that copies it
  // exactly under every action is what the reader makes of fullyObs="true": it is written back as
  // that attribute, not as an <ObsVar> (whose name would clash with the state variable's).
  void find_fully_observed() {
    const int n = d_.num_state_features();
    const int m = d_.num_observation_features();
    fully_observed_.assign(static_cast<std::size_t>(n), false);
    copied_.assign(static_cast<std::size_t>(m), false);
    for (int k = 0; k < m; ++k) {
      const bn::Variable& o = d_.observation_space.variable(k);
      for (int i = 0; i < n; ++i) {
        if (o.name != curr_[static_cast<std::size_t>(i)] ||
            o.cardinality != d_.state_space.cardinality(i) ||
            fully_observed_[static_cast<std::size_t>(i)])
          continue;
        bool copy = true;
        for (const bn::Network& net : d_.true_model) {
          const auto ps = net.structure().parents(n + k);
          if (ps.size() != 1 || ps[0] != n + i) {
            copy = false;
            break;
          }
          const bn::CountTable& t = net.table(n + k);
          for (int c = 0; c < t.num_configs() && copy; ++c)
            for (int v = 0; v < t.cardinality() && copy; ++v)
              copy = t.count(c, v) == (c == v ? 1.0 : 0.0);
        }
        if (!copy) continue;
        fully_observed_[static_cast<std::size_t>(i)] = true;
        copied_[static_cast<std::size_t>(k)] = true;
        break;
      }
    }
  }

  const FactoredDomain& d_;
  std::ostream& out_;
  std::vector<std::string> prev_;
  std::vector<std::string> curr_;
  std::string action_var_;
  std::string reward_var_;
  bool named_actions_ = false;
  std::vector<bool> fully_observed_;  // per state feature: written with fullyObs="true"
  std::vector<bool> copied_;          // per observation feature: the copy of such a feature
  bool end_ = false;                  // the episode end is written as an absorbing state variable
  std::string end_prev_;
  std::string end_curr_;
};

// Writes the rows of `table` (parents `own`, sorted node ids) over the parent set `all` (a sorted
// superset): each configuration of `all` repeats the row of its projection onto `own`.
void write_rows(std::ostream& out, const bn::TwoSliceStructure& st, const bn::CountTable& table,
                std::span<const int> own, std::span<const int> all) {
  std::int64_t configs = 1;
  for (int p : all) configs *= st.cardinality(p);
  std::vector<int> values(all.size());
  bool first = true;
  for (std::int64_t c = 0; c < configs; ++c) {
    std::int64_t rest = c;
    for (std::size_t k = all.size(); k-- > 0;) {
      values[k] = static_cast<int>(rest % st.cardinality(all[k]));
      rest /= st.cardinality(all[k]);
    }
    int own_config = 0;
    for (int p : own) {
      const auto k = static_cast<std::size_t>(std::find(all.begin(), all.end(), p) - all.begin());
      own_config = own_config * st.cardinality(p) + values[k];
    }
    for (int v = 0; v < table.cardinality(); ++v) {
      out << (first ? "" : " ") << number(table.count(own_config, v));
      first = false;
    }
  }
}

void Writer::write_node(int output, const std::string& var) {
  const int A = d_.num_actions;
  const bn::TwoSliceStructure& st0 = d_.true_model[0].structure();
  bool same = true;
  std::vector<int> all;
  for (int a = 0; a < A; ++a) {
    const auto ps = d_.true_model[static_cast<std::size_t>(a)].structure().parents(output);
    all.insert(all.end(), ps.begin(), ps.end());
    if (a > 0) {
      const auto p0 = st0.parents(output);
      same = same && std::equal(ps.begin(), ps.end(), p0.begin(), p0.end()) &&
             d_.true_model[static_cast<std::size_t>(a)].table(output) ==
                 d_.true_model[0].table(output);
    }
  }
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  out_ << "  <CondProb>\n    <Var>" << xml_escape(var) << "</Var>\n    <Parent>";
  std::string dashes;
  if (!same) out_ << xml_escape(action_var_);
  for (std::size_t k = 0; k < all.size(); ++k) {
    out_ << ((k || !same) ? " " : "") << xml_escape(node_name(all[k]));
    dashes += "- ";
  }
  if (same && all.empty()) out_ << "null";
  out_ << "</Parent>\n    <Parameter type=\"TBL\">\n";
  for (int a = 0; a < (same ? 1 : A); ++a) {
    const bn::Network& net = d_.true_model[static_cast<std::size_t>(a)];
    out_ << "      <Entry";
    if (!same) {
      // The action's own parents (fbrl's extension; other readers use the declared ones).
      out_ << " fbrl-parents=\"";
      const auto own = net.structure().parents(output);
      for (std::size_t k = 0; k < own.size(); ++k)
        out_ << (k ? " " : "") << xml_escape(node_name(own[k]));
      out_ << "\"";
    }
    out_ << "><Instance>" << (same ? "" : action_token(a) + " ") << dashes
         << "-</Instance>\n        <ProbTable>";
    write_rows(out_, net.structure(), net.table(output), net.structure().parents(output), all);
    out_ << "</ProbTable></Entry>\n";
  }
  out_ << "    </Parameter>\n  </CondProb>\n";
}

ScopeLayout Writer::layout(const Tabulated& t) const {
  const int n = d_.num_state_features();
  const std::int64_t S = d_.state_space.size();
  std::vector<std::int64_t> feature_stride(static_cast<std::size_t>(n), 1);
  for (int i = n - 1; i > 0; --i)
    feature_stride[static_cast<std::size_t>(i - 1)] =
        feature_stride[static_cast<std::size_t>(i)] * d_.state_space.cardinality(i);
  ScopeLayout l;
  for (const int p : t.scope) {
    l.names.push_back(p < 0 ? xml_escape(action_var_) : xml_escape(node_name(p)));
    if (p < 0) {
      l.cards.push_back(d_.num_actions);
      l.strides.push_back(S * S);
    } else {
      const int i = p % n;
      l.cards.push_back(d_.state_space.cardinality(i));
      l.strides.push_back(feature_stride[static_cast<std::size_t>(i)] * (p < n ? S : 1));
    }
  }
  return l;
}

void Writer::write_function(const char* section, const Tabulated& t, bool absorbing) {
  const ScopeLayout l = layout(t);
  out_ << "<" << section << ">\n  <Func>\n    <Var>" << xml_escape(reward_var_)
       << "</Var>\n    <Parent>";
  std::string dashes;
  std::string stars;
  for (std::size_t k = 0; k < l.names.size(); ++k) {
    out_ << (k ? " " : "") << l.names[k];
    dashes += k ? " -" : "-";
    stars += k ? " *" : "*";
  }
  // In the absorbing end state (see write()) the function is 0.
  if (absorbing) out_ << (l.names.empty() ? "" : " ") << xml_escape(end_prev_);
  if (l.names.empty() && !absorbing) out_ << "null";
  out_ << "</Parent>\n    <Parameter type=\"TBL\">\n      <Entry><Instance>" << dashes
       << (absorbing ? (l.names.empty() ? "*" : " *") : "") << "</Instance>\n        <ValueTable>";
  for (std::int64_t c = 0; c < l.configs(); ++c)
    out_ << (c ? " " : "") << number(t.values[static_cast<std::size_t>(l.index(c))]);
  out_ << "</ValueTable></Entry>\n";
  if (absorbing)
    out_ << "      <Entry><Instance>" << stars << (l.names.empty() ? "" : " ")
         << "ended</Instance>\n        <ValueTable>0</ValueTable></Entry>\n";
  out_ << "    </Parameter>\n  </Func>\n</" << section << ">\n";
}

// The episode end as standard PomdpX: the state variable end_ is "running", then "ended" from the
// step whose terminal function is 1 on, for ever (absorbing); every step from an ended state is
// worth 0 (write_function), so any reader's values are those of the episodic domain. The other
// variables keep their dynamics there, which no longer matter.
void Writer::write_end_transition(const Tabulated& terminal) {
  const ScopeLayout l = layout(terminal);
  out_ << "  <CondProb>\n    <Var>" << xml_escape(end_curr_) << "</Var>\n    <Parent>"
       << xml_escape(end_prev_);
  std::string dashes;
  std::string stars;
  for (const std::string& name : l.names) {
    out_ << " " << name;
    dashes += " -";
    stars += " *";
  }
  out_ << "</Parent>\n    <Parameter type=\"TBL\">\n      <Entry><Instance>running" << dashes
       << " -</Instance>\n        <ProbTable>";
  for (std::int64_t c = 0; c < l.configs(); ++c) {
    const double ends = terminal.values[static_cast<std::size_t>(l.index(c))];
    out_ << (c ? " " : "") << number(1.0 - ends) << " " << number(ends);
  }
  out_ << "</ProbTable></Entry>\n      <Entry><Instance>ended" << stars
       << " -</Instance>\n        <ProbTable>0 1</ProbTable></Entry>\n    </Parameter>\n"
          "  </CondProb>\n";
}

void Writer::write(const PomdpxWriteOptions& options) {
  validate(d_);
  const int n = d_.num_state_features();
  const int m = d_.num_observation_features();
  const std::int64_t S = d_.state_space.size();
  if (S > options.max_enumeration / S / d_.num_actions)
    throw InvalidArgument(
        "pomdpx export of '" + d_.name + "': |A| x |S|^2 = " + std::to_string(d_.num_actions) +
        " x " + std::to_string(S) + "^2 is above the limit " +
        std::to_string(options.max_enumeration) + " of the reward and terminal tabulation");
  const Tabulated terminal =
      tabulate(d_, [this](std::span<const int> s, int a, std::span<const int> s2) {
        return d_.terminal(s, a, s2) ? 1.0 : 0.0;
      });
  end_ = std::any_of(terminal.values.begin(), terminal.values.end(),
                     [](double x) { return x != 0.0; });
  if (end_) {
    std::string base = "fbrl_end";
    auto taken = [&](const std::string& name) {
      for (int i = 0; i < n; ++i)
        if (prev_[static_cast<std::size_t>(i)] == name ||
            curr_[static_cast<std::size_t>(i)] == name)
          return true;
      return name == action_var_ || name == reward_var_ || d_.observation_space.find(name) >= 0;
    };
    while (taken(base + "_0") || taken(base + "_1")) base += "_";
    end_prev_ = base + "_0";
    end_curr_ = base + "_1";
  }
  out_ << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<pomdpx version=\"1.0\" id=\""
       << xml_escape(d_.name) << "\">\n<Description>" << xml_escape(d_.name)
       << ", written by fbrl.</Description>\n<Discount>" << number(d_.discount)
       << "</Discount>\n<Variable>\n";
  for (int i = 0; i < n; ++i) {
    out_ << "  <StateVar vnamePrev=\"" << xml_escape(prev_[static_cast<std::size_t>(i)])
         << "\" vnameCurr=\"" << xml_escape(curr_[static_cast<std::size_t>(i)]) << "\" fullyObs=\""
         << (fully_observed_[static_cast<std::size_t>(i)] ? "true" : "false") << "\">";
    write_values(out_, d_.state_space.variable(i));
    out_ << "</StateVar>\n";
  }
  if (end_)
    out_ << "  <StateVar vnamePrev=\"" << xml_escape(end_prev_) << "\" vnameCurr=\""
         << xml_escape(end_curr_)
         << "\" fullyObs=\"false\" fbrl-episode-end=\"true\"><ValueEnum>running "
            "ended</ValueEnum></StateVar>\n";
  for (int k = 0; k < m; ++k) {
    if (copied_[static_cast<std::size_t>(k)]) continue;
    out_ << "  <ObsVar vname=\"" << xml_escape(d_.observation_space.variable(k).name) << "\">";
    write_values(out_, d_.observation_space.variable(k));
    out_ << "</ObsVar>\n";
  }
  out_ << "  <ActionVar vname=\"" << xml_escape(action_var_) << "\">";
  if (named_actions_) {
    out_ << "<ValueEnum>";
    for (int a = 0; a < d_.num_actions; ++a) out_ << (a ? " " : "") << action_token(a);
    out_ << "</ValueEnum>";
  } else {
    out_ << "<NumValues>" << d_.num_actions << "</NumValues>";
  }
  out_ << "</ActionVar>\n  <RewardVar vname=\"" << xml_escape(reward_var_)
       << "\"/>\n</Variable>\n<InitialStateBelief>\n";
  const bn::TwoSliceStructure& s0 = d_.start.structure();
  for (int i = 0; i < n; ++i) {
    out_ << "  <CondProb>\n    <Var>" << xml_escape(prev_[static_cast<std::size_t>(i)])
         << "</Var>\n    <Parent>";
    std::string dashes;
    const auto ps = s0.parents(i);
    for (std::size_t k = 0; k < ps.size(); ++k) {
      out_ << (k ? " " : "") << xml_escape(prev_[static_cast<std::size_t>(ps[k])]);
      dashes += "- ";
    }
    if (ps.empty()) out_ << "null";
    out_ << "</Parent>\n    <Parameter type=\"TBL\">\n      <Entry><Instance>" << dashes
         << "-</Instance>\n        <ProbTable>";
    write_rows(out_, s0, d_.start.table(i), ps, ps);
    out_ << "</ProbTable></Entry>\n    </Parameter>\n  </CondProb>\n";
  }
  if (end_)
    out_ << "  <CondProb>\n    <Var>" << xml_escape(end_prev_)
         << "</Var>\n    <Parent>null</Parent>\n    <Parameter type=\"TBL\">\n      "
            "<Entry><Instance>-</Instance><ProbTable>1 0</ProbTable></Entry>\n    "
            "</Parameter>\n  </CondProb>\n";
  out_ << "</InitialStateBelief>\n<StateTransitionFunction>\n";
  for (int i = 0; i < n; ++i) write_node(i, curr_[static_cast<std::size_t>(i)]);
  if (end_) write_end_transition(terminal);
  out_ << "</StateTransitionFunction>\n";
  if (std::find(copied_.begin(), copied_.end(), false) != copied_.end()) {
    out_ << "<ObsFunction>\n";
    for (int k = 0; k < m; ++k)
      if (!copied_[static_cast<std::size_t>(k)])
        write_node(n + k, d_.observation_space.variable(k).name);
    out_ << "</ObsFunction>\n";
  }
  write_function("RewardFunction", tabulate(d_, d_.reward), end_);
  if (end_) {
    out_ << "<!-- fbrl extension: the steps whose value is 1 end the episode (other readers see "
            "the same end as the absorbing, zero-reward state "
         << xml_escape(end_curr_) << " = ended). -->\n";
    write_function("TerminalFunction", terminal);
  }
  out_ << "</pomdpx>\n";
}

}  // namespace

void write_pomdpx(const FactoredDomain& domain, std::ostream& out,
                  const PomdpxWriteOptions& options) {
  Writer(domain, out).write(options);
}

std::string pomdpx_string(const FactoredDomain& domain, const PomdpxWriteOptions& options) {
  std::ostringstream out;
  write_pomdpx(domain, out, options);
  return out.str();
}

}  // namespace fbrl::domains
