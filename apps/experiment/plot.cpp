#include "plot.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include "fbrl/bn/error.hpp"
#include "registry.hpp"
#include "results.hpp"
#include "runner.hpp"

extern char** environ;

namespace fbrl::apps::experiment {
namespace {

constexpr const char* kDomainOrder[] = {"collision-avoidance", "gridworld", "factored-tiger",
                                        "tiger"};
constexpr const char* kAgentOrder[] = {"fba-pomcp",         "knows-structure", "knows-structure-is",
                                       "no-reinvigoration", "ba-pomcp",        "pomcp"};
// Colours of the edges of a diagnostics panel, in turn.
constexpr const char* kEdgeColours[] = {"#2ca02c", "#1f77b4", "#d62728", "#ff7f0e", "#9467bd",
                                        "#8c564b", "#e377c2", "#7f7f7f", "#17becf", "#bcbd22"};
// Colours of agents without a paper colour, in turn.
constexpr const char* kOtherColours[] = {"#9467bd", "#8c564b", "#e377c2",
                                         "#7f7f7f", "#17becf", "#bcbd22"};

template <std::size_t N>
std::size_t rank_of(const char* const (&order)[N], const std::string& name) {
  for (std::size_t i = 0; i < N; ++i)
    if (name == order[i]) return i;
  return N;
}

template <std::size_t N>
bool ordered_before(const char* const (&order)[N], const std::string& a, const std::string& b) {
  const auto ra = rank_of(order, a);
  const auto rb = rank_of(order, b);
  return ra != rb ? ra < rb : a < b;
}

std::string paper_colour(const std::string& agent) {
  if (agent == "fba-pomcp") return "#2ca02c";          // green
  if (agent == "knows-structure") return "#1f77b4";    // blue
  if (agent == "no-reinvigoration") return "#d62728";  // red
  if (agent == "ba-pomcp") return "#ff7f0e";           // orange
  if (agent == "pomcp") return "#000000";              // black, dashed
  return "";
}

// A single-quoted gnuplot string.
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "''";
    else
      out += c;
  }
  return out + "'";
}

std::string data_text(double x) { return std::isnan(x) ? "?" : number_text(x); }

// One row "episode mean low high" of a gnuplot band data block.
std::string band_row(std::int64_t episode, const Interval& ci) {
  return std::to_string(episode) + " " + data_text(ci.mean) + " " + data_text(ci.low) + " " +
         data_text(ci.high) + "\n";
}

// The extent of the values a panel plots, and the `set yrange` that shows them with a margin.
struct YRange {
  double low = INFINITY;
  double high = -INFINITY;
  void add(double y) {
    if (std::isfinite(y)) {
      low = std::min(low, y);
      high = std::max(high, y);
    }
  }
  [[nodiscard]] std::string gnuplot() const {
    if (!(low <= high)) return "set autoscale y\n";  // nothing finite to plot
    const double margin = high > low ? 0.05 * (high - low) : std::max(1e-3, 0.05 * std::abs(low));
    char buf[96];
    std::snprintf(buf, sizeof buf, "set yrange [%.6g:%.6g]\n", low - margin, high + margin);
    return buf;
  }
};

struct Curve {
  std::string domain;
  std::string agent;
  fs::path dir;
  Params params;
  RunMap runs;
};

// Mean of run r's returns over episodes [lo, hi).
double run_mean(const RunResult& run, std::int64_t lo, std::int64_t hi) {
  double sum = 0.0;
  for (std::int64_t e = lo; e < hi; ++e) sum += run.episodes[static_cast<std::size_t>(e)].ret;
  return sum / static_cast<double>(hi - lo);
}

Interval window_interval(const RunMap& runs, std::int64_t lo, std::int64_t hi) {
  std::vector<double> means;
  for (const auto& [index, run] : runs) means.push_back(run_mean(run, lo, hi));
  return t_interval(means);
}

std::string interval_text(const Interval& ci) {
  char buf[96];
  if (std::isnan(ci.low))
    std::snprintf(buf, sizeof buf, "%.4g", ci.mean);
  else
    std::snprintf(buf, sizeof buf, "%.4g ± %.2g", ci.mean, (ci.high - ci.low) / 2.0);
  return buf;
}

void run_gnuplot(const fs::path& gnuplot, const fs::path& script) {
  const std::string exe = gnuplot.string();
  const std::string arg = script.string();
  char* argv[] = {const_cast<char*>(exe.c_str()), const_cast<char*>(arg.c_str()), nullptr};
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv, environ);
  if (rc != 0) throw Error("cannot start gnuplot '" + exe + "'");
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error("lost the gnuplot process");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw Error("gnuplot failed on '" + arg + "' (exit status " +
                std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
}

// Writes `script`, then runs gnuplot on a copy that draws into a temporary file beside `png`,
// renamed into place once gnuplot has succeeded: never half a PNG at the target name.
void draw(const fs::path& gnuplot, const std::string& gp, const std::string& output_line,
          const fs::path& script, const fs::path& png) {
  write_file_atomically(script, gp);
  const std::string tag = ".tmp-" + std::to_string(::getpid()) + "-plot";
  const fs::path tmp_png = png.string() + tag;
  const fs::path tmp_script = script.string() + tag;
  std::string drawing = gp;
  drawing.replace(drawing.find(output_line), output_line.size(),
                  "set output " + quoted(fs::absolute(tmp_png).string()) + "\n");
  write_file_atomically(tmp_script, drawing);
  std::error_code ec;
  try {
    run_gnuplot(gnuplot, tmp_script);
  } catch (...) {
    fs::remove(tmp_script, ec);
    fs::remove(tmp_png, ec);
    throw;
  }
  fs::remove(tmp_script, ec);
  fs::rename(tmp_png, png, ec);
  if (ec) {
    fs::remove(tmp_png, ec);
    throw Error("cannot rename the plot to '" + png.string() + "'");
  }
}

void check_png_path(const fs::path& out) {
  if (out.extension() != ".png")
    throw InvalidArgument("--out: expected a .png file, got '" + out.string() + "'");
}

}  // namespace

fs::path find_gnuplot(const std::string& configured) {
  std::string path = configured;
  if (path.empty()) {
    const char* env = std::getenv("FBRL_GNUPLOT");
    path = (env != nullptr && *env != '\0') ? env : "/usr/bin/gnuplot";
  }
  if (::access(path.c_str(), X_OK) != 0)
    throw InvalidArgument("plotting needs gnuplot, but '" + path +
                          "' is not an executable (install the Debian package gnuplot-nox, or "
                          "set FBRL_GNUPLOT)");
  return path;
}

std::vector<fs::path> find_experiment_folders(const std::vector<fs::path>& inputs) {
  std::set<fs::path> found;
  for (const auto& input : inputs) {
    std::error_code ec;
    if (!fs::is_directory(input, ec))
      throw InvalidArgument("'" + input.string() + "' is not a folder");
    if (fs::exists(input / "config.json")) {
      found.insert(input);
      continue;
    }
    std::size_t before = found.size();
    for (auto it = fs::recursive_directory_iterator(input, ec);
         it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (ec) break;
      if (it->is_directory(ec) && fs::exists(it->path() / "config.json")) {
        found.insert(it->path());
        it.disable_recursion_pending();
      }
    }
    if (found.size() == before)
      throw InvalidArgument("no experiment folder (with a config.json) in '" + input.string() +
                            "'");
  }
  return {found.begin(), found.end()};
}

std::string format_table(const std::vector<TableRow>& rows) {
  std::string out =
      "Mean discounted return over the first and the last 10% of the episodes\n"
      "(mean over runs of each run's mean; ± half-width of the 95% Student t interval)\n\n"
      "| domain | agent | runs | episodes | first 10% | last 10% |\n"
      "|---|---|---:|---:|---:|---:|\n";
  for (const auto& r : rows) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "| %s | %s | %lld | %lld | %s | %s |\n", r.domain.c_str(),
                  r.agent.c_str(), static_cast<long long>(r.runs),
                  static_cast<long long>(r.episodes), interval_text(r.first).c_str(),
                  interval_text(r.last).c_str());
    out += buf;
  }
  return out;
}

PlotOutcome plot_learning_curves(const PlotOptions& options) {
  if (options.moving_average < 1) throw InvalidArgument("--moving-average must be >= 1");
  check_png_path(options.out);
  const fs::path gnuplot = find_gnuplot(options.gnuplot);
  // Read everything first.
  std::vector<Curve> curves;
  std::map<std::pair<std::string, std::string>, fs::path> seen;
  for (const auto& dir : find_experiment_folders(options.inputs)) {
    Curve c;
    const StoredConfig config = read_config(dir);
    c.params = config.params;
    c.domain = c.params.domain;
    c.agent = c.params.agent;
    c.dir = dir;
    LoadedRuns loaded = load_runs(dir, c.params);
    if (!loaded.problems.empty()) throw InvalidArgument(loaded.problems.front());
    c.runs = std::move(loaded.runs);
    if (c.runs.empty()) {
      std::fprintf(stderr, "fbrl: warning: '%s' has no finished runs; left out\n",
                   dir.string().c_str());
      continue;
    }
    auto [it, fresh] = seen.emplace(std::make_pair(c.domain, c.agent), dir);
    if (!fresh)
      throw InvalidArgument("two results for " + c.domain + " / " + c.agent + ": '" +
                            it->second.string() + "' and '" + dir.string() +
                            "' (merge shards with `fbrl merge` first)");
    curves.push_back(std::move(c));
  }
  if (curves.empty()) throw InvalidArgument("nothing to plot: no finished runs");
  std::sort(curves.begin(), curves.end(), [](const Curve& a, const Curve& b) {
    if (a.domain != b.domain) return ordered_before(kDomainOrder, a.domain, b.domain);
    return ordered_before(kAgentOrder, a.agent, b.agent);
  });
  const fs::path folder =
      options.out.parent_path().empty() ? fs::path(".") : options.out.parent_path();
  check_writable_folder(folder);

  PlotOutcome outcome;
  outcome.png = options.out;
  outcome.table_file = fs::path(options.out).replace_extension(".txt");
  outcome.script = fs::path(options.out).replace_extension(".gp");

  // The table (unsmoothed).
  for (const auto& c : curves) {
    TableRow row;
    row.domain = c.domain;
    row.agent = c.agent;
    row.runs = static_cast<std::int64_t>(c.runs.size());
    row.episodes = c.params.episodes;
    row.window = std::max<std::int64_t>(1, (c.params.episodes + 9) / 10);
    row.first = window_interval(c.runs, 0, row.window);
    row.last = window_interval(c.runs, c.params.episodes - row.window, c.params.episodes);
    outcome.rows.push_back(row);
  }
  outcome.table = format_table(outcome.rows);

  // The script: data blocks, then one panel per domain.
  std::vector<std::string> domains;
  for (const auto& c : curves)
    if (domains.empty() || domains.back() != c.domain) domains.push_back(c.domain);
  const auto panels = static_cast<std::int64_t>(domains.size());
  const std::int64_t cols = std::min<std::int64_t>(panels, 3);
  const std::int64_t rows = (panels + cols - 1) / cols;
  std::string gp = "# Learning curves written by `fbrl plot`; redraw with: gnuplot " +
                   outcome.script.filename().string() + "\n";
  gp += "set terminal pngcairo size " + std::to_string(520 * cols) + "," +
        std::to_string(440 * rows + (options.title.empty() ? 0 : 30)) +
        " enhanced font 'Sans,10'\n";
  const std::string output_line = "set output " + quoted(fs::absolute(options.out).string()) + "\n";
  gp += output_line;
  gp += "set datafile missing '?'\n";
  const std::int64_t w = options.moving_average;
  // Each panel's y-axis spans what it plots from the first full window on: every moving average
  // and its band. The first w - 1 episodes average fewer episodes, so their curves and bands
  // are much noisier (at episode 0, one episode's mean and its spread over runs); left to
  // gnuplot's autoscale they set the axis and squeeze the curves into a fraction of the panel.
  // They are drawn, clipped.
  std::map<std::string, YRange> y_range;
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const auto& c = curves[k];
    YRange& range = y_range[c.domain];
    gp += "$curve" + std::to_string(k) + " << EOD\n";
    std::vector<double> values;
    for (std::int64_t e = 0; e < c.params.episodes; ++e) {
      values.clear();
      const std::int64_t lo = std::max<std::int64_t>(0, e - w + 1);
      for (const auto& [index, run] : c.runs) values.push_back(run_mean(run, lo, e + 1));
      const Interval ci = t_interval(values);
      if (e >= w - 1 || c.params.episodes < w) {
        range.add(ci.mean);
        range.add(ci.low);
        range.add(ci.high);
      }
      gp += band_row(e, ci);
    }
    gp += "EOD\n";
  }
  gp += "set multiplot layout " + std::to_string(rows) + "," + std::to_string(cols);
  if (!options.title.empty()) gp += " title " + quoted(options.title);
  gp += "\nset grid\nset key bottom right opaque\nset xlabel 'episode'\n";
  gp += "set ylabel " +
        quoted(w > 1 ? "average discounted return (moving average of " + std::to_string(w) + ")"
                     : std::string("average discounted return")) +
        "\n";
  std::size_t other = 0;
  std::map<std::string, std::string> other_colour;
  for (const auto& domain : domains) {
    gp += "set title " + quoted(domain_label(domain)) + "\n";
    gp += y_range[domain].gnuplot();
    std::string bands;
    std::string lines;
    for (std::size_t k = 0; k < curves.size(); ++k) {
      const auto& c = curves[k];
      if (c.domain != domain) continue;
      std::string colour = paper_colour(c.agent);
      if (colour.empty()) {
        auto [it, fresh] = other_colour.emplace(c.agent, "");
        if (fresh) it->second = kOtherColours[other++ % std::size(kOtherColours)];
        colour = it->second;
      }
      const std::string data = "$curve" + std::to_string(k);
      const std::string label = agent_label(c.agent);
      if (c.agent == "pomcp") {
        lines += (lines.empty() ? "" : ", ") + data + " using 1:2 with lines lc rgb '" + colour +
                 "' lw 1.5 dt 2 title " + quoted(label);
        continue;
      }
      bands += (bands.empty() ? "" : ", ") + data + " using 1:3:4 with filledcurves lc rgb '" +
               colour + "' fs transparent solid 0.2 noborder notitle";
      lines += (lines.empty() ? "" : ", ") + data + " using 1:2 with lines lc rgb '" + colour +
               "' lw 2 title " + quoted(label);
    }
    gp += "plot " + bands + (bands.empty() || lines.empty() ? "" : ", ") + lines + "\n";
  }
  gp += "unset multiplot\n";

  draw(gnuplot, gp, output_line, outcome.script, options.out);
  write_file_atomically(outcome.table_file, outcome.table);
  return outcome;
}

// ---- fbrl plot --diagnostics -------------------------------------------------------------

namespace {

// One panel: a learned node of an experiment, its candidate parents, and per run and episode the
// share of each candidate edge at the run's last reinvigoration up to that episode.
struct NodePanel {
  std::string domain;
  std::string agent;
  int action = 0;
  std::string node;
  std::vector<std::string> parents;
  std::int64_t episodes = 0;
  // per run: per episode (NaN before the first record): per parent
  std::map<std::int64_t, std::vector<std::vector<double>>> runs;
};

}  // namespace

DiagnosticsOutcome plot_diagnostics(const PlotOptions& options) {
  check_png_path(options.out);
  const fs::path gnuplot = find_gnuplot(options.gnuplot);
  std::vector<NodePanel> panels;
  std::set<std::pair<std::string, std::string>> seen;
  for (const auto& dir : find_experiment_folders(options.inputs)) {
    const StoredConfig config = read_config(dir);
    const Params& p = config.params;
    LoadedRuns loaded = load_runs(dir, p);
    if (!loaded.problems.empty()) throw InvalidArgument(loaded.problems.front());
    if (!seen.emplace(p.domain, p.agent).second)
      throw InvalidArgument("two results for " + p.domain + " / " + p.agent +
                            " (merge shards with `fbrl merge` first)");
    std::map<std::pair<int, std::string>, std::size_t> index;  // (action, node) -> panel
    for (const auto& [run, result] : loaded.runs) {
      if (result.reinvigorations_file.empty()) continue;
      const std::string text = read_text_file(result.reinvigorations_file);
      std::size_t pos = 0;
      int line_no = 0;
      while (pos < text.size()) {
        const auto end = text.find('\n', pos);
        const std::string line = text.substr(pos, end == std::string::npos ? end : end - pos);
        pos = end == std::string::npos ? text.size() : end + 1;
        ++line_no;
        const auto j = nlohmann::json::parse(line, nullptr, false);
        const std::string where = run_reinvigorations_file(dir, run).string();
        if (j.is_discarded() || !j.is_object() || !j.contains("episode") ||
            !j["episode"].is_number_integer() || !j.contains("nodes") || !j["nodes"].is_array())
          throw ParseError(where, line_no, "not a reinvigoration record");
        const auto episode = j["episode"].get<std::int64_t>();
        if (episode < 0 || episode >= p.episodes)
          throw ParseError(where, line_no, "episode outside the experiment");
        for (const auto& node : j["nodes"]) {
          if (!node.is_object() || !node.contains("action") || !node.contains("node") ||
              !node.contains("candidates") || !node.contains("edge_probability") ||
              !node["candidates"].is_array() || !node["edge_probability"].is_array() ||
              node["candidates"].size() != node["edge_probability"].size())
            throw ParseError(where, line_no, "a node without its candidates and edges");
          const auto key =
              std::make_pair(node["action"].get<int>(), node["node"].get<std::string>());
          auto [it, fresh] = index.emplace(key, panels.size());
          if (fresh) {
            NodePanel panel;
            panel.domain = p.domain;
            panel.agent = p.agent;
            panel.action = key.first;
            panel.node = key.second;
            panel.parents = node["candidates"].get<std::vector<std::string>>();
            panel.episodes = p.episodes;
            panels.push_back(std::move(panel));
          }
          NodePanel& panel = panels[it->second];
          if (node["candidates"].get<std::vector<std::string>>() != panel.parents)
            throw ParseError(where, line_no, "the candidates of " + panel.node + " changed");
          auto& series = panel.runs[run];
          if (series.empty())
            series.assign(static_cast<std::size_t>(p.episodes),
                          std::vector<double>(panel.parents.size(), std::nan("")));
          const auto shares = node["edge_probability"].get<std::vector<double>>();
          for (std::int64_t e = episode; e < p.episodes; ++e)  // carried forward
            series[static_cast<std::size_t>(e)] = shares;
        }
      }
    }
  }
  if (panels.empty())
    throw InvalidArgument(
        "nothing to plot: no reinvigoration with learned nodes recorded (reinvigorations.jsonl)");
  std::sort(panels.begin(), panels.end(), [](const NodePanel& a, const NodePanel& b) {
    if (a.domain != b.domain) return ordered_before(kDomainOrder, a.domain, b.domain);
    if (a.agent != b.agent) return ordered_before(kAgentOrder, a.agent, b.agent);
    if (a.action != b.action) return a.action < b.action;
    return a.node < b.node;
  });
  const fs::path folder =
      options.out.parent_path().empty() ? fs::path(".") : options.out.parent_path();
  check_writable_folder(folder);

  DiagnosticsOutcome outcome;
  outcome.png = options.out;
  outcome.table_file = fs::path(options.out).replace_extension(".txt");
  outcome.script = fs::path(options.out).replace_extension(".gp");
  outcome.table =
      "Share of particles holding each candidate edge after each run's last reinvigoration\n"
      "(mean over runs; ± half-width of the 95% Student t interval; runs > 1/2: runs where "
      "most particles hold it)\n\n"
      "| domain | agent | action | node | parent | runs | share | runs > 1/2 |\n"
      "|---|---|---:|---|---|---:|---:|---:|\n";
  for (const auto& panel : panels) {
    for (std::size_t k = 0; k < panel.parents.size(); ++k) {
      EdgeRow row;
      row.domain = panel.domain;
      row.agent = panel.agent;
      row.action = panel.action;
      row.node = panel.node;
      row.parent = panel.parents[k];
      std::vector<double> last;
      for (const auto& [run, series] : panel.runs) {
        const double x = series.back()[k];
        last.push_back(x);
        row.runs_above_half += x > 0.5 ? 1 : 0;
      }
      row.last = t_interval(last);
      char buf[512];
      std::snprintf(buf, sizeof buf, "| %s | %s | %d | %s | %s | %lld | %s | %lld |\n",
                    row.domain.c_str(), row.agent.c_str(), row.action, row.node.c_str(),
                    row.parent.c_str(), static_cast<long long>(row.last.n),
                    interval_text(row.last).c_str(), static_cast<long long>(row.runs_above_half));
      outcome.table += buf;
      outcome.rows.push_back(std::move(row));
    }
  }

  const auto n_panels = static_cast<std::int64_t>(panels.size());
  const std::int64_t cols = std::min<std::int64_t>(n_panels, 3);
  const std::int64_t rows = (n_panels + cols - 1) / cols;
  std::string gp =
      "# Posterior edge probabilities written by `fbrl plot --diagnostics`; redraw "
      "with: gnuplot " +
      outcome.script.filename().string() + "\n";
  gp += "set terminal pngcairo size " + std::to_string(520 * cols) + "," +
        std::to_string(440 * rows + (options.title.empty() ? 0 : 30)) +
        " enhanced font 'Sans,10'\n";
  const std::string output_line = "set output " + quoted(fs::absolute(options.out).string()) + "\n";
  gp += output_line;
  gp += "set datafile missing '?'\n";
  std::vector<double> values;
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const auto& panel = panels[k];
    for (std::size_t q = 0; q < panel.parents.size(); ++q) {
      gp += "$edge" + std::to_string(k) + "_" + std::to_string(q) + " << EOD\n";
      for (std::int64_t e = 0; e < panel.episodes; ++e) {
        values.clear();
        for (const auto& [run, series] : panel.runs) {
          const double x = series[static_cast<std::size_t>(e)][q];
          if (!std::isnan(x)) values.push_back(x);
        }
        const Interval ci = t_interval(values);
        gp += band_row(e, ci);
      }
      gp += "EOD\n";
    }
  }
  gp += "set multiplot layout " + std::to_string(rows) + "," + std::to_string(cols);
  if (!options.title.empty()) gp += " title " + quoted(options.title);
  gp += "\nset grid\nset key top right opaque\nset xlabel 'episode'\n";
  gp += "set ylabel 'share of particles with the edge'\nset yrange [0:1]\n";
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const auto& panel = panels[k];
    gp += "set title " +
          quoted(domain_label(panel.domain) + ", " + agent_label(panel.agent) + ": " + panel.node +
                 " (action " + std::to_string(panel.action) + ")") +
          "\n";
    std::string bands;
    std::string lines;
    for (std::size_t q = 0; q < panel.parents.size(); ++q) {
      const std::string colour = kEdgeColours[q % std::size(kEdgeColours)];
      const std::string data = "$edge" + std::to_string(k) + "_" + std::to_string(q);
      bands += (bands.empty() ? "" : ", ") + data + " using 1:3:4 with filledcurves lc rgb '" +
               colour + "' fs transparent solid 0.15 noborder notitle";
      lines += (lines.empty() ? "" : ", ") + data + " using 1:2 with lines lc rgb '" + colour +
               "' lw 2 title " + quoted(panel.parents[q] + " -> " + panel.node);
    }
    gp += "plot " + bands + ", " + lines + "\n";
  }
  gp += "unset multiplot\n";
  draw(gnuplot, gp, output_line, outcome.script, options.out);
  write_file_atomically(outcome.table_file, outcome.table);
  return outcome;
}

}  // namespace fbrl::apps::experiment
