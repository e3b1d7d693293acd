#!/usr/bin/env bash
# End-to-end tests of `fbrl reproduce --slurm` and `fbrl merge` on a real Slurm cluster. Run
# inside tests/slurm/cluster.sh (which sets SLURM_CONF):
#
#   tests/slurm/cluster.sh tests/slurm/slurm_test.sh CASE path/to/fbrl
#
# Each CASE is one ctest test (tests/slurm/CMakeLists.txt). The experiments are tiny so that the
# whole suite takes about a minute on 2 cores.
set -euo pipefail

case_name=${1:?usage: slurm_test.sh CASE FBRL}
FBRL=$(realpath "${2:?usage: slurm_test.sh CASE FBRL}")
work=$(mktemp -d /tmp/fbrl-slurm-test.XXXXXX)
trap 'rm -rf "$work"' EXIT

fail() {
  echo "FAIL ($case_name): $*" >&2
  exit 1
}
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

# The figure-1 experiments the array tests use: two real agents on Gridworld, 8 runs of 4
# episodes with a small planner (seconds in all).
GRID=(--figure 1 --preset quick --domains gridworld --agents fba-pomcp,ba-pomcp --runs 8
  --episodes 4 --simulations 50 --particles 50)
# The runner's own test models (coin domain, agents random and bayes-coin, 4 runs): for the
# merge checks, where only the files matter.
SELF=(--figure selftest --preset quick)

# `fbrl reproduce --slurm ...`; prints its output and leaves it in $submitted, the job ids in
# $array_job and $merge_job (array_job empty when nothing was left to run).
submit() {
  submitted=$("$FBRL" reproduce --slurm "$@") || fail "fbrl reproduce --slurm $* failed"
  echo "$submitted"
  array_job=$(sed -n 's/^fbrl: submitted array job \([0-9]*\):.*/\1/p' <<<"$submitted")
  merge_job=$(sed -n 's/.*submitted merge job \([0-9]*\):.*/\1/p' <<<"$submitted")
  [[ -n "$merge_job" ]] || fail "no merge job id in: $submitted"
}

# The states of a job (every task of an array), one per line. A query the controller does not
# answer (still starting, or busy) is asked again, for up to 10 s, before it counts as a failure.
job_states() {
  local shown=""
  for _ in $(seq 20); do
    shown=$(scontrol -o show job "$1" 2>/dev/null) && break
    shown=""
    sleep 0.5
  done
  [[ -n "$shown" ]] || return 1
  grep -o 'JobState=[A-Z_]*' <<<"$shown" | cut -d= -f2
}

# Waits (at most 240 s) until every task of every given job has ended (a final state). The
# controller is asked for each job's own states: a query that fails (a controller still starting,
# or busy) is not an empty queue, and is asked again.
wait_jobs() {
  local id states
  for _ in $(seq 480); do
    local ended=1
    for id in "$@"; do
      [[ -n "$id" ]] || continue
      if ! states=$(job_states "$id") || [[ -z "$states" ]]; then
        ended=0
        break
      fi
      if grep -qvE '^(COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|PREEMPTED|BOOT_FAIL|DEADLINE)$' \
        <<<"$states"; then
        ended=0
        break
      fi
    done
    ((ended)) && return 0
    sleep 0.5
  done
  squeue || true
  fail "jobs $* have not ended after 240 s"
}

expect_all_completed() {
  local states
  states=$(job_states "$1") || fail "the controller does not answer for job $1"
  states=$(sort -u <<<"$states" | tr '\n' ' ')
  [[ "$states" == "COMPLETED " ]] || fail "job $1 ended in state(s) $states, expected COMPLETED"
}

# An experiment folder's results without the timing field.
without_timing() { sed -E 's/"seconds_per_step":[^,}]*,?//' "$1"; }

# Every experiment folder under $1 holds the same results as the same folder under $2.
expect_same_results() {
  local n=0 config rel
  while IFS= read -r config; do
    rel=${config#"$1"/}
    rel=${rel%/config.json}
    [[ "$rel" == */shard-* ]] && continue
    n=$((n + 1))
    [[ -f "$2/$rel/config.json" ]] || fail "$2/$rel is missing"
    cmp -s <(without_timing "$1/$rel/episodes.jsonl") <(without_timing "$2/$rel/episodes.jsonl") ||
      fail "$rel/episodes.jsonl differs between $1 and $2"
    cmp -s "$1/$rel/summary.csv" "$2/$rel/summary.csv" ||
      fail "$rel/summary.csv differs between $1 and $2"
  done < <(find "$1" -name config.json | sort)
  ((n > 0)) || fail "no experiment under $1"
  echo "same results in $n experiments"
}

# `fbrl merge ...` must fail with exit code 2 and a message containing $1, writing nothing.
expect_merge_refused() {
  local expected=$1 out=$2 err
  shift 2
  if err=$("$FBRL" merge "$@" --out "$out" 2>&1); then
    fail "fbrl merge $* succeeded"
  else
    local status=$?
    ((status == 2)) || fail "fbrl merge $* exited with $status, expected 2"
  fi
  [[ "$err" == *"$expected"* ]] || fail "fbrl merge: expected '$expected' in: $err"
  [[ ! -e "$out" ]] || fail "fbrl merge wrote $out although it refused"
  echo "refused as expected: $err"
}

# The selftest experiments as an array of 2, merged; leaves them in $work/self.
self_array() {
  submit "${SELF[@]}" --out "$work/self" --array-size 2 "$@"
  wait_jobs "$array_job" "$merge_job"
  expect_all_completed "$array_job"
  expect_all_completed "$merge_job"
}

case "$case_name" in
  array_matches_local)
    # 4 shards on the cluster, merged by the dependent job, against one local run.
    t0=$(now)
    "$FBRL" reproduce "${GRID[@]}" --out "$work/local" --threads "$(nproc)" --quiet >/dev/null
    local_seconds=$(elapsed "$t0")
    t0=$(now)
    submit "${GRID[@]}" --out "$work/cluster" --array-size 4 --cpus-per-task 1 --time 10:00 \
      --mem 500M
    wait_jobs "$array_job" "$merge_job"
    array_seconds=$(elapsed "$t0")
    expect_all_completed "$array_job"
    expect_all_completed "$merge_job"
    [[ $(job_states "$array_job" | wc -l) -eq 4 ]] || fail "the array did not have 4 tasks"
    for i in 1 2 3 4; do
      [[ -f "$work/cluster/gridworld/fba-pomcp/shard-$i-of-4/config.json" ]] ||
        fail "shard $i/4 folder missing"
    done
    expect_same_results "$work/local" "$work/cluster"
    [[ -s "$work/cluster/figure1.png" ]] || fail "the merge job drew no figure"
    cmp -s "$work/local/figure1.txt" "$work/cluster/figure1.txt" ||
      fail "figure1.txt differs from the local run's"
    grep -q '^#SBATCH --time=10:00$' "$work/cluster/slurm/array.sh" ||
      fail "array.sh lacks the --time given"
    grep -q '^#SBATCH --mem=500M$' "$work/cluster/slurm/merge.sh" ||
      fail "merge.sh lacks the --mem given"
    echo "wall time: local run ${local_seconds} s ($(nproc) threads), 4-task array incl. merge" \
      "and plot ${array_seconds} s"
    ;;

  scancel_resume)
    # Kill one task of a 2-task array after its first finished run, resubmit, compare.
    # Runs of about a second each, 5 per task, so that the task is cut before its last one.
    exp=(--figure 1 --preset quick --domains gridworld --agents fba-pomcp --runs 10 --episodes 10
      --simulations 150 --particles 100)
    "$FBRL" reproduce "${exp[@]}" --out "$work/local" --threads "$(nproc)" --quiet >/dev/null
    submit "${exp[@]}" --out "$work/cluster" --array-size 2
    first_array=$array_job
    first_merge=$merge_job
    runs="$work/cluster/gridworld/fba-pomcp/shard-2-of-2/runs"
    for _ in $(seq 600); do
      compgen -G "$runs/run-*.jsonl" >/dev/null && break
      sleep 0.1
    done
    compgen -G "$runs/run-*.jsonl" >/dev/null || fail "shard 2/2 finished no run within 60 s"
    scancel "${first_array}_2"
    wait_jobs "$first_array" "$first_merge"
    # A finished run is runs/run-<i>.jsonl; its diagnostics, run-<i>.reinvigorations.jsonl, are
    # not counted.
    done_runs=$(find "$runs" -name 'run-*.jsonl' ! -name '*.reinvigorations.jsonl' | wc -l)
    echo "shard 2/2 was cancelled with $done_runs of its 5 runs finished"
    ((done_runs < 5)) || fail "task 2 finished before it was cancelled; nothing was tested"
    [[ "$(scontrol -o show job "${first_array}_2" | grep -o 'JobState=[A-Z_]*')" == \
      JobState=CANCELLED ]] || fail "task ${first_array}_2 is not CANCELLED"
    [[ ! -f "$work/cluster/gridworld/fba-pomcp/config.json" ]] ||
      fail "the merge job ran although a task was cancelled"
    # The merge job refuses the incomplete shard as well.
    expect_merge_refused "shard 2/2" "$work/premature" \
      "$work/cluster/gridworld/fba-pomcp/shard-1-of-2" "$work/cluster/gridworld/fba-pomcp/shard-2-of-2"
    # The same command again submits what is left: task 2 only, and the merge.
    submit "${exp[@]}" --out "$work/cluster" --array-size 2
    [[ "$submitted" == *"1 of 2 shards (tasks 2)"* ]] ||
      fail "resubmission did not pick shard 2 only"
    wait_jobs "$array_job" "$merge_job"
    expect_all_completed "$array_job"
    expect_all_completed "$merge_job"
    expect_same_results "$work/local" "$work/cluster"
    ;;

  merge_missing_or_incomplete)
    self_array
    shards=("$work/self/coin/random/shard-1-of-2" "$work/self/coin/random/shard-2-of-2")
    expect_merge_refused "shard 2/2 is missing" "$work/m1" "${shards[0]}"
    expect_merge_refused "shard 1/2 is missing" "$work/m2" "${shards[1]}"
    cp -r "${shards[1]}" "$work/cut"
    rm "$work/cut/runs/run-000003.jsonl"
    expect_merge_refused "shard 2/2 ('$work/cut') is incomplete" "$work/m3" "${shards[0]}" \
      "$work/cut"
    expect_merge_refused "are both shard 1/2" "$work/m4" "${shards[0]}" "${shards[0]}"
    ;;

  merge_other_experiment_or_revision)
    self_array
    submit "${SELF[@]}" --out "$work/seed7" --array-size 2 --seed 7
    wait_jobs "$array_job" "$merge_job"
    expect_all_completed "$array_job"
    random="$work/self/coin/random"
    expect_merge_refused "parameter 'agent'" "$work/m1" "$random/shard-1-of-2" \
      "$work/self/coin/bayes-coin/shard-2-of-2"
    expect_merge_refused "parameter 'seed'" "$work/m2" "$random/shard-1-of-2" \
      "$work/seed7/coin/random/shard-2-of-2"
    # Another build: the same shard, its git revision changed.
    cp -r "$random/shard-2-of-2" "$work/other-build"
    sed -i -E 's/"git_revision": "[^"]*"/"git_revision": "0000000-other"/' \
      "$work/other-build/config.json"
    grep -q 0000000-other "$work/other-build/config.json" || fail "could not edit the revision"
    expect_merge_refused "different revisions" "$work/m3" "$random/shard-1-of-2" \
      "$work/other-build"
    ;;

  remerge_idempotent)
    self_array
    fingerprint() {
      (cd "$work/self" && find . -path ./slurm -prune -o -type f ! -name '*.png' ! -name '.fbrl-lock' -print0 |
        sort -z | xargs -0 sha256sum)
    }
    before=$(fingerprint)
    [[ "$before" == *"coin/random/summary.csv"* ]] || fail "nothing merged"
    # Resubmitting a finished set submits only the merge job, which changes nothing.
    submit "${SELF[@]}" --out "$work/self" --array-size 2
    [[ "$submitted" == *"every one of the 2 shards is complete"* ]] ||
      fail "a complete set was submitted again"
    [[ -z "$array_job" ]] || fail "an array job was submitted for a complete set"
    wait_jobs "$merge_job"
    expect_all_completed "$merge_job"
    [[ "$(fingerprint)" == "$before" ]] || fail "the second merge job changed the files"
    # And fbrl merge by hand, once more.
    "$FBRL" merge "$work/self/coin/random/shard-1-of-2" "$work/self/coin/random/shard-2-of-2" \
      --out "$work/self/coin/random" >/dev/null
    [[ "$(fingerprint)" == "$before" ]] || fail "merging again changed the files"
    ;;

  *)
    fail "unknown case"
    ;;
esac
echo "PASS ($case_name)"
