set(_fbrl_inference_deps fbrl::bn)
if(FBRL_WITH_TBB)
  list(APPEND _fbrl_inference_deps TBB::tbb)
endif()
# Generic inference: log-space arithmetic, resampling, the importance-sampling particle filter and
# the rejection-sampling belief (header templates), forward-backward / FFBS on sparse HMMs, and a
# Metropolis-Hastings kernel. The Bayes-adaptive reinvigoration builds on these.
fbrl_add_module(inference
  SOURCES
    src/log_math.cpp
    src/resampling.cpp
    src/forward_backward.cpp
    src/network_hmm.cpp
    src/dbn_hmm.cpp
    src/bayes_adaptive.cpp
    src/state_sampler.cpp
    src/gibbs_chain.cpp
    src/symmetry.cpp
    src/original_sampler.cpp
    src/reinvigoration.cpp
    src/mcmc_diagnostics.cpp
    src/exact_posterior.cpp
  DEPENDS ${_fbrl_inference_deps})
if(FBRL_WITH_TBB)
  target_compile_definitions(fbrl_inference PUBLIC FBRL_WITH_TBB=1)
endif()
