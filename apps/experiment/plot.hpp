// Learning curves of finished experiments as a PNG (gnuplot, pngcairo terminal) and a table of
// the mean return over the first and the last 10% of the episodes.
//
// One panel per domain (Collision Avoidance, Gridworld, Factored Tiger first, in the paper's
// order), one curve per agent: the mean discounted return per episode over runs with its 95%
// Student t band, coloured as in the paper (FBA-POMCP green, knows structure blue, no
// reinvigoration red, BA-POMCP orange); POMCP on the true model is a dashed black reference line.
// With a moving average of W episodes, each run's returns are averaged over a trailing window of W
// episodes first and the band is computed over runs from those, so it stays a valid interval.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "stats.hpp"

namespace fbrl::apps::experiment {

namespace fs = std::filesystem;

struct PlotOptions {
  std::vector<fs::path> inputs;  ///< experiment folders, or folders above them (searched)
  fs::path out;                  ///< the PNG; the table goes to <stem>.txt, the script to <stem>.gp
  std::int64_t moving_average = 1;  ///< trailing window in episodes (1: none)
  std::string title;                ///< figure title ("" for none)
  std::string gnuplot;              ///< "" : $FBRL_GNUPLOT, else /usr/bin/gnuplot
};

/// One line of the table: the mean over runs of each run's mean return over the episodes of the
/// first and of the last 10% (at least one episode each), with 95% t intervals.
struct TableRow {
  std::string domain;
  std::string agent;
  std::int64_t runs = 0;
  std::int64_t episodes = 0;
  std::int64_t window = 0;  ///< episodes in each 10%
  Interval first;
  Interval last;
};

struct PlotOutcome {
  std::vector<TableRow> rows;
  std::string table;  ///< the table as Markdown text
  fs::path png;
  fs::path table_file;
  fs::path script;
};

/// The gnuplot executable to use; throws fbrl::InvalidArgument with what to install if it is
/// missing.
[[nodiscard]] fs::path find_gnuplot(const std::string& configured = "");

/// The experiment folders (holding config.json) given or found under `inputs`, sorted; throws
/// fbrl::InvalidArgument if there are none.
[[nodiscard]] std::vector<fs::path> find_experiment_folders(const std::vector<fs::path>& inputs);

/// The table of `rows` as Markdown text.
[[nodiscard]] std::string format_table(const std::vector<TableRow>& rows);

/// Reads the experiments, writes the gnuplot script, runs gnuplot, writes the table file.
/// Everything is checked (gnuplot present, inputs readable, one folder per domain and agent,
/// output folder writable) before anything is written.
PlotOutcome plot_learning_curves(const PlotOptions& options);

/// One line of the diagnostics table: a candidate edge of a learned node, its share of the
/// particles after each run's last reinvigoration, over the runs that reinvigorated.
struct EdgeRow {
  std::string domain;
  std::string agent;
  int action = 0;
  std::string node;
  std::string parent;
  Interval last;  ///< mean and 95% t interval over runs of the last recorded share
  std::int64_t runs_above_half = 0;  ///< runs whose last share is > 1/2
};

struct DiagnosticsOutcome {
  std::vector<EdgeRow> rows;
  std::string table;
  fs::path png;
  fs::path table_file;
  fs::path script;
};

/// `fbrl plot --diagnostics`: from each experiment's reinvigorations.jsonl records, the posterior
/// edge probability (the share of particles holding the edge) of every candidate edge of every
/// learned node against the episode, averaged over runs with 95% t bands: one panel per
/// (experiment, action, node), one curve per candidate parent. A run's value at episode e is the
/// share at its last reinvigoration up to e (none before its first). Table: the last share per
/// run, over runs. moving_average is not used. Checked like plot_learning_curves; throws
/// fbrl::InvalidArgument when no experiment recorded a reinvigoration with learned nodes.
DiagnosticsOutcome plot_diagnostics(const PlotOptions& options);

}  // namespace fbrl::apps::experiment
