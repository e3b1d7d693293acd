// Everything of fbrl::bn, the discrete (dynamic) Bayes-net toolkit, in one include.
#pragma once

#include "fbrl/bn/dataset.hpp"
#include "fbrl/bn/edit.hpp"
#include "fbrl/bn/error.hpp"
#include "fbrl/bn/io.hpp"
#include "fbrl/bn/marginal.hpp"
#include "fbrl/bn/network.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/bn/sampling.hpp"
#include "fbrl/bn/score.hpp"
#include "fbrl/bn/space.hpp"
#include "fbrl/bn/statistics.hpp"
#include "fbrl/bn/structure.hpp"
#include "fbrl/bn/structure_mcmc.hpp"
#include "fbrl/bn/structure_prior.hpp"
#include "fbrl/bn/table.hpp"
