#include "prior_file.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/domains/pomdpx.hpp"

namespace fbrl::apps::experiment {

std::string prior_node_name(const domains::FactoredDomain& d, int node) {
  const int n = d.num_state_features();
  if (node < n) return d.state_space.variable(node).name;
  if (node < 2 * n) return d.state_space.variable(node - n).name + "'";
  return d.observation_space.variable(node - 2 * n).name;
}

namespace {

using json = nlohmann::ordered_json;

std::string node_name(const domains::FactoredDomain& d, int node) {
  return prior_node_name(d, node);
}

int node_id(const domains::FactoredDomain& d, const std::string& name) {
  const int n = d.num_state_features();
  if (name.size() > 1 && name.back() == '\'') {
    const int i = d.state_space.find(name.substr(0, name.size() - 1));
    if (i >= 0) return n + i;
  }
  const int i = d.state_space.find(name);
  if (i >= 0) return i;
  const int k = d.observation_space.find(name);
  if (k >= 0) return 2 * n + k;
  return -1;
}

// " (did you mean 'x''?)" for a node name that is not the domain's: the PomdpX names of a state
// variable (x_0 / x_1 for x and x', or its vnamePrev / vnameCurr), else the closest name.
std::string did_you_mean(const domains::FactoredDomain& d, const std::string& name) {
  std::vector<std::string> names;
  for (int node = 0; node < d.num_nodes(); ++node) names.push_back(node_name(d, node));
  auto suggest = [](const std::string& s) { return " (did you mean '" + s + "'?)"; };
  for (const char* suffix : {"_0", "_1", "0", "1"}) {
    const std::string sfx(suffix);
    if (name.size() <= sfx.size() || name.compare(name.size() - sfx.size(), sfx.size(), sfx) != 0)
      continue;
    const std::string base = name.substr(0, name.size() - sfx.size());
    if (d.state_space.find(base) >= 0) return suggest(sfx.back() == '0' ? base : base + "'");
  }
  std::size_t best = std::string::npos;
  std::size_t best_distance = std::max<std::size_t>(2, name.size() / 3) + 1;
  for (std::size_t k = 0; k < names.size(); ++k) {
    const std::string& t = names[k];
    std::vector<std::size_t> row(t.size() + 1);
    for (std::size_t j = 0; j <= t.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= name.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= t.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (name[i - 1] != t[j - 1])});
        diagonal = up;
      }
    }
    if (row[t.size()] < best_distance) {
      best_distance = row[t.size()];
      best = k;
    }
  }
  return best == std::string::npos ? "" : suggest(names[best]);
}

// The prior file's JSON object, with its top-level keys checked.
json read_prior_json(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InvalidArgument("cannot read the prior file '" + path + "': it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument("cannot read the prior file '" + path + "'");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    throw InvalidArgument("prior file '" + path + "': not valid JSON: " + e.what());
  }
  if (!doc.is_object()) throw InvalidArgument("prior file '" + path + "': expected an object");
  for (const auto& [key, value] : doc.items()) {
    if (key != "mean_model" && key != "nodes")
      throw InvalidArgument("prior file '" + path + "': unknown key '" + key + "'");
  }
  if (doc.contains("mean_model") && !doc["mean_model"].is_string())
    throw InvalidArgument("prior file '" + path + "', mean_model: expected a file name");
  return doc;
}

std::string mean_model_of(const json& doc, const std::string& path) {
  if (!doc.contains("mean_model")) return "";
  std::filesystem::path file = doc["mean_model"].get<std::string>();
  if (file.is_relative()) file = std::filesystem::path(path).parent_path() / file;
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw InvalidArgument("prior file '" + path + "', mean_model: '" + file.string() +
                          "' is a directory, not a PomdpX file");
  return file.string();
}

}  // namespace

std::string prior_mean_model_file(const std::string& path) {
  return mean_model_of(read_prior_json(path), path);
}

domains::PriorSpec read_prior_file(const std::string& path, const domains::FactoredDomain& d) {
  const json doc = read_prior_json(path);
  auto fail = [&](const std::string& where, const std::string& what) -> void {
    throw InvalidArgument("prior file '" + path + "'" + (where.empty() ? "" : ", " + where) + ": " +
                          what);
  };
  std::optional<domains::FactoredDomain> mean_model;
  if (const std::string file = mean_model_of(doc, path); !file.empty()) {
    mean_model = domains::read_pomdpx_file(file);
    if (!(mean_model->state_space == d.state_space) ||
        !(mean_model->observation_space == d.observation_space) ||
        mean_model->num_actions != d.num_actions)
      fail("mean_model", "its variables or actions differ from the domain's");
  }
  if (!doc.contains("nodes") || !doc["nodes"].is_array()) fail("", "expected an array 'nodes'");
  domains::PriorSpec spec;
  const int n = d.num_state_features();
  int index = 0;
  for (const json& e : doc["nodes"]) {
    const std::string where = "nodes[" + std::to_string(index++) + "]";
    if (!e.is_object()) fail(where, "expected an object");
    for (const auto& [key, value] : e.items()) {
      static const char* const known[] = {
          "action",           "node",        "required", "candidates",
          "edge_probability", "max_parents", "total",    "mean"};
      if (std::find(std::begin(known), std::end(known), key) == std::end(known))
        fail(where, "unknown key '" + key + "'");
    }
    auto text = [&](const char* key) {
      if (!e.contains(key) || !e[key].is_string())
        fail(where, std::string("expected a string '") + key + "'");
      return e[key].get<std::string>();
    };
    auto ids = [&](const json& list, const char* key) {
      std::vector<int> out;
      if (!list.is_array()) fail(where, std::string("'") + key + "' must be a list of node names");
      for (const json& x : list) {
        const int id = x.is_string() ? node_id(d, x.get<std::string>()) : -1;
        if (id < 0)
          fail(where, std::string("'") + key + "': unknown node " + x.dump() +
                          (x.is_string() ? did_you_mean(d, x.get<std::string>()) : ""));
        if (std::find(out.begin(), out.end(), id) != out.end())
          fail(where, std::string("'") + key + "' lists " + x.dump() + " twice");
        out.push_back(id);
      }
      return out;
    };
    const std::string action = text("action");
    std::vector<int> actions;
    for (int a = 0; a < d.num_actions; ++a) {
      if (action == "*" || d.action_names[static_cast<std::size_t>(a)] == action)
        actions.push_back(a);
    }
    if (actions.empty()) fail(where, "unknown action '" + action + "'");
    const std::string node = text("node");
    const int self = node_id(d, node);
    if (self < 0) fail(where, "unknown node \"" + node + "\"" + did_you_mean(d, node));
    if (self < n) fail(where, "'" + node + "' is not a next-state (x') or observation node");
    domains::LearnedNodeSpec s;
    s.output = self - n;
    if (e.contains("required")) s.required = ids(e["required"], "required");
    double p = 0.5;
    if (e.contains("edge_probability")) {
      if (!e["edge_probability"].is_number()) fail(where, "'edge_probability' must be a number");
      p = e["edge_probability"].get<double>();
    }
    if (e.contains("candidates")) {
      const json& c = e["candidates"];
      if (c.is_object()) {
        for (const auto& [name, prob] : c.items()) {
          const int id = node_id(d, name);
          if (id < 0)
            fail(where, "'candidates': unknown node \"" + name + "\"" + did_you_mean(d, name));
          if (!prob.is_number()) fail(where, "'candidates': probabilities must be numbers");
          s.candidates.push_back(id);
          s.edge_probability.push_back(prob.get<double>());
        }
      } else {
        s.candidates = ids(c, "candidates");
        s.edge_probability.assign(s.candidates.size(), p);
      }
    }
    if (e.contains("max_parents")) {
      const json& m = e["max_parents"];
      const std::int64_t most = d.num_nodes() - 1;
      if (!m.is_number_integer() ||
          (m.is_number_unsigned() && m.get<std::uint64_t>() > static_cast<std::uint64_t>(most)) ||
          (!m.is_number_unsigned() && (m.get<std::int64_t>() < 0 || m.get<std::int64_t>() > most)))
        fail(where, "'max_parents' must be a whole number from 0 to " + std::to_string(most) +
                        " (the domain's other nodes), not " + m.dump());
      s.max_parents = static_cast<int>(m.get<std::int64_t>());
    }
    if (!e.contains("total") || !e["total"].is_number()) fail(where, "expected a number 'total'");
    s.total = e["total"].get<double>();
    std::vector<int> listed;  // the mean's parents as listed
    std::vector<double> listed_rows;
    const bool inline_mean = e.contains("mean");
    if (inline_mean) {
      const json& m = e["mean"];
      if (!m.is_object() || !m.contains("rows") || !m["rows"].is_array())
        fail(where, "'mean' must be an object with 'parents' and 'rows'");
      if (m.contains("parents")) listed = ids(m["parents"], "mean.parents");
      for (const json& row : m["rows"]) {
        if (!row.is_array()) fail(where, "'mean.rows' must be a list of lists of numbers");
        for (const json& x : row) {
          if (!x.is_number()) fail(where, "'mean.rows' must be a list of lists of numbers");
          listed_rows.push_back(x.get<double>());
        }
      }
    } else if (!mean_model) {
      fail(where, "no 'mean' and no 'mean_model' file to take it from");
    }
    for (int a : actions) {
      domains::LearnedNodeSpec one = s;
      one.action = a;
      if (inline_mean) {
        // Rows are in the order of the parents as listed; bn wants them sorted by node id.
        std::vector<int> sorted = listed;
        std::sort(sorted.begin(), sorted.end());
        if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
          fail(where, "'mean.parents' lists a node twice");
        const int card = d.true_model[0].structure().cardinality(self);
        std::int64_t configs = 1;
        for (int q : listed) configs *= d.true_model[0].structure().cardinality(q);
        if (static_cast<std::int64_t>(listed_rows.size()) != configs * card)
          fail(where, "'mean.rows' has " + std::to_string(listed_rows.size()) +
                          " numbers, expected " + std::to_string(configs) + " rows of " +
                          std::to_string(card));
        one.mean_parents = sorted;
        one.mean_rows.assign(listed_rows.size(), 0.0);
        std::vector<int> values(listed.size());
        for (std::int64_t c = 0; c < configs; ++c) {
          std::int64_t rest = c;
          for (std::size_t k = listed.size(); k-- > 0;) {
            const int cq = d.true_model[0].structure().cardinality(listed[k]);
            values[k] = static_cast<int>(rest % cq);
            rest /= cq;
          }
          std::int64_t target = 0;
          for (int q : sorted) {
            const auto k = static_cast<std::size_t>(std::find(listed.begin(), listed.end(), q) -
                                                    listed.begin());
            target = target * d.true_model[0].structure().cardinality(q) + values[k];
          }
          for (int v = 0; v < card; ++v)
            one.mean_rows[static_cast<std::size_t>(target * card + v)] =
                listed_rows[static_cast<std::size_t>(c * card + v)];
        }
      } else {
        const bn::Network& net = mean_model->true_model[static_cast<std::size_t>(a)];
        const auto ps = net.structure().parents(one.output);
        one.mean_parents.assign(ps.begin(), ps.end());
        const bn::CountTable& t = net.table(one.output);
        for (int c = 0; c < t.num_configs(); ++c) {
          for (int v = 0; v < t.cardinality(); ++v) one.mean_rows.push_back(t.expected(c, v));
        }
      }
      spec.nodes.push_back(std::move(one));
    }
  }
  return spec;
}

json prior_file_json(const domains::FactoredDomain& d) {
  const domains::PriorSpec spec = domains::prior_spec_of(d);
  const int n = d.num_state_features();
  json nodes = json::array();
  for (const domains::LearnedNodeSpec& s : spec.nodes) {
    json e;
    e["action"] = d.action_names[static_cast<std::size_t>(s.action)];
    e["node"] = node_name(d, n + s.output);
    json required = json::array();
    for (int q : s.required) required.push_back(node_name(d, q));
    e["required"] = required;
    const bool same = std::adjacent_find(s.edge_probability.begin(), s.edge_probability.end(),
                                         std::not_equal_to<>()) == s.edge_probability.end();
    if (same) {
      json c = json::array();
      for (int q : s.candidates) c.push_back(node_name(d, q));
      e["candidates"] = c;
      if (!s.edge_probability.empty()) e["edge_probability"] = s.edge_probability.front();
    } else {
      json c = json::object();
      for (std::size_t k = 0; k < s.candidates.size(); ++k)
        c[node_name(d, s.candidates[k])] = s.edge_probability[k];
      e["candidates"] = c;
    }
    if (s.max_parents >= 0) e["max_parents"] = s.max_parents;
    e["total"] = s.total;
    json parents = json::array();
    for (int q : s.mean_parents) parents.push_back(node_name(d, q));
    const int card = d.true_model[0].structure().cardinality(n + s.output);
    json rows = json::array();
    for (std::size_t c = 0; c * static_cast<std::size_t>(card) < s.mean_rows.size(); ++c) {
      json row = json::array();
      for (int v = 0; v < card; ++v)
        row.push_back(
            s.mean_rows[c * static_cast<std::size_t>(card) + static_cast<std::size_t>(v)]);
      rows.push_back(row);
    }
    e["mean"] = {{"parents", parents}, {"rows", rows}};
    nodes.push_back(e);
  }
  return json{{"nodes", nodes}};
}

}  // namespace fbrl::apps::experiment
