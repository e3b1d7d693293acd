#include "results.hpp"

#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "fbrl/bn/error.hpp"
#include "fbrl_git_revision.hpp"
#include "prior_file.hpp"
#include "registry.hpp"

#ifndef FBRL_VERSION_STRING
#define FBRL_VERSION_STRING "unknown"
#endif

namespace fbrl::apps::experiment {
namespace {

constexpr const char* kFormat = "fbrl-experiment-1";

}  // namespace

std::string Shard::text() const { return std::to_string(index) + "/" + std::to_string(count); }

Shard parse_shard(std::string_view text) {
  const auto slash = text.find('/');
  auto bad = [&]() -> Shard {
    throw InvalidArgument("--shard: expected i/N with 1 <= i <= N, got '" + std::string(text) +
                          "'");
  };
  if (slash == std::string_view::npos) return bad();
  Shard s;
  const auto a = text.substr(0, slash);
  const auto b = text.substr(slash + 1);
  auto r1 = std::from_chars(a.data(), a.data() + a.size(), s.index);
  auto r2 = std::from_chars(b.data(), b.data() + b.size(), s.count);
  if (r1.ec != std::errc() || r1.ptr != a.data() + a.size() || r2.ec != std::errc() ||
      r2.ptr != b.data() + b.size() || a.empty() || b.empty() || s.count < 1 || s.index < 1 ||
      s.index > s.count)
    return bad();
  return s;
}

std::string fbrl_version() { return FBRL_VERSION_STRING; }
std::string git_revision() { return FBRL_GIT_REVISION; }

std::string number_text(double x) {
  if (std::isnan(x)) return "nan";
  std::array<char, 64> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  (void)ec;
  return std::string(buf.data(), end);
}

std::string read_text_file(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error("cannot read '" + path.string() + "': a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read '" + path.string() + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path runs_dir(const fs::path& dir) { return dir / "runs"; }

fs::path run_file(const fs::path& dir, std::int64_t run) {
  char name[48];
  std::snprintf(name, sizeof name, "run-%06lld.jsonl", static_cast<long long>(run));
  return runs_dir(dir) / name;
}

fs::path run_reinvigorations_file(const fs::path& dir, std::int64_t run) {
  char name[64];
  std::snprintf(name, sizeof name, "run-%06lld.reinvigorations.jsonl", static_cast<long long>(run));
  return runs_dir(dir) / name;
}

namespace {

// Appends the file at `from` to `out`, a megabyte at a time.
void append_file(AtomicFile& out, const fs::path& from) {
  std::ifstream in(from, std::ios::binary);
  if (!in) throw Error("cannot read '" + from.string() + "'");
  std::string chunk(std::size_t{1} << 20, '\0');
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    out.write(std::string_view(chunk.data(), static_cast<std::size_t>(in.gcount())));
  }
  if (in.bad()) throw Error("cannot read '" + from.string() + "'");
}

}  // namespace

void write_run_files(const fs::path& dir, const Params& params, const RunResult& run) {
  const fs::path records = run_reinvigorations_file(dir, run.run);
  std::error_code ec;
  if (!run.reinvigorations.empty()) {
    write_file_atomically(records, run.reinvigorations, true);
  } else if (!run.reinvigorations_file.empty()) {
    if (!fs::equivalent(run.reinvigorations_file, records, ec)) {
      AtomicFile out(records, true);
      append_file(out, run.reinvigorations_file);
      out.commit();
    }
  } else {
    fs::remove(records, ec);  // none: no file (a run replays its records exactly anyway)
  }
  write_file_atomically(run_file(dir, run.run), run_to_jsonl(params, run), true);
}

namespace {

// A diagnostic that may be undefined (null) or infinite ("inf").
nlohmann::ordered_json optional_number(const std::optional<double>& x) {
  if (!x) return nullptr;
  if (std::isinf(*x)) return *x > 0 ? "inf" : "-inf";
  return *x;
}

nlohmann::ordered_json rate(const inference::MhStatistics& s) {
  if (s.proposed == 0) return nullptr;
  return s.acceptance_rate();
}

const char* status_name(inference::ReinvigorationStatus s) {
  switch (s) {
    case inference::ReinvigorationStatus::ok:
      return "ok";
    case inference::ReinvigorationStatus::partial:
      return "partial";
    case inference::ReinvigorationStatus::impossible:
      return "impossible";
  }
  return "?";
}

}  // namespace

std::string reinvigoration_line(const Params& params, std::int64_t run, std::int64_t episode,
                                int step, const inference::ReinvigorationResult& r) {
  const inference::ReinvigorationDiagnostics& d = r.diagnostics;
  nlohmann::ordered_json j;
  j["run"] = run;
  j["episode"] = episode;
  j["step"] = step;
  j["agent"] = params.agent;
  j["status"] = status_name(r.status);
  j["history_episodes"] = d.history_episodes;
  j["history_steps"] = d.history_steps;
  j["chains"] = d.chains;
  j["warm_chains"] = r.warm_chains;
  j["resampled_chains"] = r.resampled_chains;
  j["iterations"] = r.iterations;
  j["recorded_iterations"] = d.recorded_iterations;
  j["episodes_drawn"] = r.episodes_drawn;
  j["ffbs_failures"] = r.ffbs_failures;
  j["graph_proposed"] = r.graph_moves.proposed;
  j["graph_accepted"] = r.graph_moves.accepted;
  j["graph_acceptance"] = rate(r.graph_moves);
  j["symmetry_proposed"] = r.symmetry_moves.proposed;
  j["symmetry_accepted"] = r.symmetry_moves.accepted;
  j["symmetry_acceptance"] = rate(r.symmetry_moves);
  j["mean_log_likelihood"] = r.mean_log_likelihood;
  j["rhat_log_likelihood"] = optional_number(d.rhat_log_likelihood);
  j["ess_log_likelihood"] = optional_number(d.ess_log_likelihood);
  nlohmann::ordered_json nodes = nlohmann::ordered_json::array();
  for (const inference::NodeDiagnostics& n : d.nodes) {
    nlohmann::ordered_json node;
    node["action"] = n.action;
    node["node"] = n.name;
    node["candidates"] = n.candidate_names;
    node["edge_probability"] = n.edge_share;
    nlohmann::ordered_json sets = nlohmann::ordered_json::array();
    for (const inference::ParentSetShare& s : n.parent_sets) {
      sets.push_back({{"parents", s.names}, {"share", s.share}});
    }
    node["parent_sets"] = std::move(sets);
    node["rhat_parent_set"] = optional_number(n.rhat_parent_set);
    node["ess_parent_set"] = optional_number(n.ess_parent_set);
    nodes.push_back(std::move(node));
  }
  j["nodes"] = std::move(nodes);
  return j.dump() + "\n";
}

std::string run_to_jsonl(const Params& params, const RunResult& run) {
  std::string out;
  for (std::size_t e = 0; e < run.episodes.size(); ++e) {
    const auto& ep = run.episodes[e];
    nlohmann::ordered_json j;
    j["run"] = run.run;
    j["episode"] = static_cast<std::int64_t>(e);
    j["domain"] = params.domain;
    j["agent"] = params.agent;
    j["return"] = ep.ret;
    j["steps"] = ep.steps;
    j["seconds_per_step"] = ep.seconds_per_step;
    j["reinvigorations"] = ep.reinvigorations;
    j["belief_failures"] = ep.belief_failures;
    out += j.dump();
    out += '\n';
  }
  return out;
}

RunResult run_from_jsonl(std::string_view text, const Params& params, std::int64_t run,
                         const std::string& source) {
  RunResult r;
  r.run = run;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const auto end = text.find('\n', pos);
    if (end == std::string_view::npos) throw ParseError(source, line_no + 1, "missing newline");
    const auto line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw ParseError(source, line_no, "not a JSON object");
    auto need = [&](const char* key) -> const nlohmann::json& {
      auto it = j.find(key);
      if (it == j.end()) throw ParseError(source, line_no, std::string("missing '") + key + "'");
      return *it;
    };
    auto integer = [&](const char* key) {
      const auto& v = need(key);
      if (!v.is_number_integer())
        throw ParseError(source, line_no, std::string("'") + key + "' is not an integer");
      return v.get<std::int64_t>();
    };
    auto number = [&](const char* key) {
      const auto& v = need(key);
      if (!v.is_number())
        throw ParseError(source, line_no, std::string("'") + key + "' is not a number");
      return v.get<double>();
    };
    if (integer("run") != run) throw ParseError(source, line_no, "belongs to another run");
    if (integer("episode") != static_cast<std::int64_t>(r.episodes.size()))
      throw ParseError(source, line_no, "episodes out of order");
    if (need("domain") != params.domain || need("agent") != params.agent)
      throw ParseError(source, line_no, "belongs to another domain or agent");
    EpisodeResult ep;
    ep.ret = number("return");
    ep.steps = integer("steps");
    ep.seconds_per_step = number("seconds_per_step");
    ep.reinvigorations = integer("reinvigorations");
    ep.belief_failures = integer("belief_failures");
    r.episodes.push_back(ep);
  }
  if (static_cast<std::int64_t>(r.episodes.size()) != params.episodes)
    throw ParseError(source, 0,
                     "has " + std::to_string(r.episodes.size()) + " episodes, expected " +
                         std::to_string(params.episodes));
  return r;
}

LoadedRuns load_runs(const fs::path& dir, const Params& params) {
  LoadedRuns out;
  const fs::path rd = runs_dir(dir);
  std::error_code ec;
  if (!fs::is_directory(rd, ec)) return out;
  for (const auto& entry : fs::directory_iterator(rd)) {
    const std::string name = entry.path().filename().string();
    // A run being written, or one a killed process left: a reader skips it and never removes it
    // (it may hold no lock, and the writer may be live; the lock holder removes the stale ones).
    if (is_atomic_temporary(entry.path())) continue;
    long long index = -1;
    char tail[8] = {};
    if (std::sscanf(name.c_str(), "run-%lld.%7s", &index, tail) != 2 ||
        std::string(tail) != "jsonl")
      continue;
    if (index < 0 || index >= params.runs) {
      out.problems.push_back(entry.path().string() + ": run index outside 0.." +
                             std::to_string(params.runs - 1));
      continue;
    }
    try {
      RunResult r =
          run_from_jsonl(read_text_file(entry.path()), params, index, entry.path().string());
      // A folder written before reinvigorations were recorded has none.
      const fs::path diagnostics = run_reinvigorations_file(dir, index);
      if (fs::exists(diagnostics, ec)) r.reinvigorations_file = diagnostics;
      out.runs[index] = std::move(r);
    } catch (const Error& e) {
      out.problems.push_back(e.what());
    }
  }
  return out;
}

std::string episodes_jsonl(const Params& params, const RunMap& runs) {
  std::string out;
  for (const auto& [index, run] : runs) out += run_to_jsonl(params, run);
  return out;
}

std::string summary_csv(const Params& params, const RunMap& runs) {
  std::string out =
      "episode,runs,mean,std_error,ci95_low,ci95_high,mean_steps,mean_reinvigorations\n";
  std::vector<double> returns;
  returns.reserve(runs.size());
  for (std::int64_t e = 0; e < params.episodes; ++e) {
    returns.clear();
    double steps = 0.0;
    double reinv = 0.0;
    for (const auto& [index, run] : runs) {
      const auto& ep = run.episodes[static_cast<std::size_t>(e)];
      returns.push_back(ep.ret);
      steps += static_cast<double>(ep.steps);
      reinv += static_cast<double>(ep.reinvigorations);
    }
    const Interval ci = t_interval(returns);
    const double n = static_cast<double>(returns.size());
    out += std::to_string(e) + "," + std::to_string(ci.n) + "," + number_text(ci.mean) + "," +
           number_text(ci.std_error) + "," + number_text(ci.low) + "," + number_text(ci.high) +
           "," + number_text(returns.empty() ? std::nan("") : steps / n) + "," +
           number_text(returns.empty() ? std::nan("") : reinv / n) + "\n";
  }
  return out;
}

void write_aggregates(const fs::path& dir, const Params& params, const RunMap& runs) {
  write_file_atomically(dir / "episodes.jsonl", episodes_jsonl(params, runs));
  bool any = false;
  for (const auto& [index, run] : runs) any = any || !run.reinvigorations_file.empty();
  if (any) {
    AtomicFile out(dir / "reinvigorations.jsonl");
    for (const auto& [index, run] : runs) {
      if (!run.reinvigorations_file.empty()) append_file(out, run.reinvigorations_file);
    }
    out.commit();
  } else {
    std::error_code ec;
    fs::remove(dir / "reinvigorations.jsonl", ec);  // agents that never reinvigorate: no file
  }
  write_file_atomically(dir / "summary.csv", summary_csv(params, runs));
}

Interval overall_return(const RunMap& runs) {
  std::vector<double> means;
  for (const auto& [index, run] : runs) {
    double sum = 0.0;
    for (const auto& ep : run.episodes) sum += ep.ret;
    means.push_back(run.episodes.empty() ? 0.0 : sum / static_cast<double>(run.episodes.size()));
  }
  return t_interval(means);
}

std::string closing_line(const Params& params, const RunMap& runs, std::int64_t runs_expected) {
  const Interval ci = overall_return(runs);
  char buf[512];
  const std::string runs_text =
      static_cast<std::int64_t>(runs.size()) == runs_expected
          ? std::to_string(runs.size())
          : std::to_string(runs.size()) + " of " + std::to_string(runs_expected);
  if (runs.size() >= 2) {
    std::snprintf(buf, sizeof buf,
                  "%s / %s: mean return %.6g, 95%% CI [%.6g, %.6g] (Student t over %s runs of "
                  "%lld episodes)",
                  params.domain.c_str(), params.agent.c_str(), ci.mean, ci.low, ci.high,
                  runs_text.c_str(), static_cast<long long>(params.episodes));
  } else {
    std::snprintf(buf, sizeof buf,
                  "%s / %s: mean return %.6g, 95%% CI undefined (%s runs of %lld episodes)",
                  params.domain.c_str(), params.agent.c_str(), ci.mean, runs_text.c_str(),
                  static_cast<long long>(params.episodes));
  }
  return buf;
}

std::string content_hash(std::string_view data) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : data) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

nlohmann::ordered_json input_files(const Params& params) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  auto pin = [&](const char* key, const std::string& path) {
    if (path.empty()) return;
    j[key] = {{"path", path}, {"fnv1a64", content_hash(read_text_file(path))}};
  };
  if (is_model_file(params.domain)) {
    pin("domain", params.domain);
    pin("prior_pomdp", params.prior_pomdp);
  }
  if (is_pomdpx_file(params.domain)) {
    pin("domain", params.domain);
    pin("prior", params.prior);
    if (!params.prior.empty()) pin("mean_model", prior_mean_model_file(params.prior));
  }
  return j;
}

std::string changed_input(const nlohmann::ordered_json& before, const nlohmann::ordered_json& now,
                          const std::string& since) {
  if (!before.is_object() || !now.is_object()) return "";
  for (const auto& [key, was] : before.items()) {
    if (!now.contains(key) || !was.is_object() || !now[key].is_object()) continue;
    const auto& is = now[key];
    if (!was.contains("fnv1a64") || !is.contains("fnv1a64")) continue;
    if (was["fnv1a64"] == is["fnv1a64"]) continue;
    const std::string path =
        is.contains("path") && is["path"].is_string() ? is["path"].get<std::string>() : "?";
    return "the file '" + path + "' (" + key + ") has changed " + since + " (content hash " +
           was["fnv1a64"].dump() + " then, " + is["fnv1a64"].dump() + " now)";
  }
  return "";
}

nlohmann::ordered_json make_config(const Params& params, const Shard& shard,
                                   nlohmann::ordered_json execution,
                                   nlohmann::ordered_json inputs) {
  nlohmann::ordered_json j;
  j["format"] = kFormat;
  j["fbrl_version"] = fbrl_version();
  j["git_revision"] = git_revision();
  j["experiment"] = to_json(params);
  j["shard"] = shard.text();
  j["summary_interval"] = kIntervalName;
  if (inputs.is_object() && !inputs.empty()) j["inputs"] = std::move(inputs);
  j["execution"] = std::move(execution);
  return j;
}

StoredConfig read_config(const fs::path& dir) {
  const fs::path path = dir / "config.json";
  const std::string text = read_text_file(path);
  StoredConfig c;
  c.json = nlohmann::ordered_json::parse(text, nullptr, false);
  if (c.json.is_discarded() || !c.json.is_object())
    throw ParseError(path.string(), 0, "not a JSON object");
  if (!c.json.contains("format") || !c.json["format"].is_string() ||
      c.json["format"].get<std::string>() != kFormat)
    throw ParseError(path.string(), 0,
                     std::string("not an fbrl experiment (format ") + kFormat + ")");
  if (!c.json.contains("experiment") || !c.json.contains("shard") || !c.json["shard"].is_string())
    throw ParseError(path.string(), 0, "missing 'experiment' or 'shard'");
  if (c.json.contains("git_revision") && !c.json["git_revision"].is_string())
    throw ParseError(path.string(), 0, "'git_revision' is not a string");
  if (c.json.contains("inputs") && !c.json["inputs"].is_object())
    throw ParseError(path.string(), 0, "'inputs' is not an object");
  try {
    c.params = params_from_json(c.json["experiment"]);
    validate(c.params);
    c.shard = parse_shard(c.json["shard"].get<std::string>());
  } catch (const Error& e) {
    throw ParseError(path.string(), 0, e.what());
  }
  return c;
}

std::string first_difference(const nlohmann::ordered_json& here,
                             const nlohmann::ordered_json& there,
                             const nlohmann::ordered_json& defaults) {
  // A key one side lacks was written by a version of fbrl without that parameter, which behaved
  // as its default does: it matches the default and nothing else.
  auto value_of = [&](const nlohmann::ordered_json& side, const std::string& key) {
    if (side.contains(key)) return side[key];
    if (defaults.is_object() && defaults.contains(key)) return defaults[key];
    return nlohmann::ordered_json();
  };
  auto text = [](const nlohmann::ordered_json& side, const nlohmann::ordered_json& value,
                 const std::string& key) { return side.contains(key) ? value.dump() : "missing"; };
  for (const auto& [key, value] : here.items()) {
    const auto theirs = value_of(there, key);
    if (theirs != value)
      return "'" + key + "' (" + value.dump() + " here, " + text(there, theirs, key) + " there)";
  }
  for (const auto& [key, value] : there.items()) {
    if (here.contains(key)) continue;
    const auto ours = value_of(here, key);
    if (ours != value)
      return "'" + key + "' (" + text(here, ours, key) + " here, " + value.dump() + " there)";
  }
  return "";
}

nlohmann::ordered_json default_experiment(const nlohmann::ordered_json& experiment) {
  try {
    return to_json(resolve_params(experiment.at("domain").get<std::string>(),
                                  experiment.at("agent").get<std::string>(), {},
                                  Applicability::kIgnore));
  } catch (const std::exception&) {
    return nlohmann::ordered_json();  // no defaults: every missing key is a difference
  }
}

}  // namespace fbrl::apps::experiment
