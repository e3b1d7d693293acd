# End-to-end tests on a real Slurm cluster that each test starts and stops on this machine
# (cluster.sh: munged, slurmctld and slurmd as root, in a temporary folder). Without Slurm or
# root they are reported as skipped (exit code 77), unless FBRL_REQUIRE_SLURM=1.
find_program(FBRL_BASH bash REQUIRED)
foreach(case
    array_matches_local
    scancel_resume
    merge_missing_or_incomplete
    merge_other_experiment_or_revision
    remerge_idempotent)
  add_test(NAME slurm.${case}
    COMMAND ${FBRL_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cluster.sh
      ${FBRL_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh ${case} $<TARGET_FILE:fbrl>)
  # One cluster at a time: they share the ports.
  set_tests_properties(slurm.${case} PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 300
    RESOURCE_LOCK fbrl_slurm_cluster)
endforeach()
