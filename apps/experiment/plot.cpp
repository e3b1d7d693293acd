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
constexpr const char* kAgentOrder[] = {"fba-pomcp", "knows-structure", "no-reinvigoration",
                                       "ba-pomcp", "pomcp"};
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
  if (options.out.extension() != ".png")
    throw InvalidArgument("--out: expected a .png file, got '" + options.out.string() + "'");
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
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const auto& c = curves[k];
    gp += "$curve" + std::to_string(k) + " << EOD\n";
    std::vector<double> values;
    for (std::int64_t e = 0; e < c.params.episodes; ++e) {
      values.clear();
      const std::int64_t lo = std::max<std::int64_t>(0, e - w + 1);
      for (const auto& [index, run] : c.runs) values.push_back(run_mean(run, lo, e + 1));
      const Interval ci = t_interval(values);
      gp += std::to_string(e) + " " + data_text(ci.mean) + " " + data_text(ci.low) + " " +
            data_text(ci.high) + "\n";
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

  write_file_atomically(outcome.script, gp);
  // gnuplot draws into a temporary file beside the PNG (through a copy of the script that says
  // so), renamed into place once gnuplot has succeeded: never half a PNG at the target name.
  const std::string tag = ".tmp-" + std::to_string(::getpid()) + "-plot";
  const fs::path tmp_png = options.out.string() + tag;
  const fs::path tmp_script = outcome.script.string() + tag;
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
  fs::rename(tmp_png, options.out, ec);
  if (ec) {
    fs::remove(tmp_png, ec);
    throw Error("cannot rename the plot to '" + options.out.string() + "'");
  }
  write_file_atomically(outcome.table_file, outcome.table);
  return outcome;
}

}  // namespace fbrl::apps::experiment
