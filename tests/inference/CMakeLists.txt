fbrl_add_test(fbrl_inference_tests
  SOURCES
    alloc_counter.cpp
    log_math_test.cpp
    resampling_test.cpp
    particle_filter_test.cpp
    rejection_sampling_test.cpp
    forward_backward_test.cpp
    metropolis_hastings_test.cpp
    bayes_adaptive_test.cpp
    reinvigoration_test.cpp
    gibbs_chain_test.cpp
    symmetry_test.cpp
    mcmc_diagnostics_test.cpp
    exact_parent_posterior_test.cpp
    state_sampler_test.cpp
  DEPENDS fbrl::inference)
