// The presets of `fbrl reproduce`, as data: which domains and agents a figure runs and with
// which parameters. Edit presets.cpp to change them; every value not given here is the
// parameter's default (params.hpp) or the domain's preset (registry.cpp).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "params.hpp"

namespace fbrl::apps::experiment {

/// One panel of a figure: a domain, the agents run on it, its own overrides.
struct PresetExperiment {
  std::string domain;
  std::vector<std::string> agents;
  Overrides overrides;  ///< on top of FigurePreset::common
};

struct FigurePreset {
  std::string figure;  ///< "1": the paper's Figure 1; "selftest": the built-in test models
  std::string preset;  ///< "quick" or "paper"
  std::string description;
  Overrides common;  ///< applied to every experiment where the parameter applies
  std::vector<PresetExperiment> experiments;
  std::int64_t moving_average = 1;  ///< of the plotted curves, unless --moving-average is given
};

[[nodiscard]] std::span<const FigurePreset> figure_presets();

/// Throws fbrl::InvalidArgument listing the known figures/presets.
[[nodiscard]] const FigurePreset& find_figure_preset(std::string_view figure,
                                                     std::string_view preset);

}  // namespace fbrl::apps::experiment
