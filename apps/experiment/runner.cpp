#include "runner.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <new>
#include <set>
#include <thread>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "registry.hpp"

#if FBRL_HAVE_TBB
#include <tbb/info.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>
#endif

namespace fbrl::apps::experiment {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string duration_text(double s) {
  if (!(s >= 0) || s > 1e8) return "?";
  const auto total = static_cast<long long>(s + 0.5);
  char buf[64];
  if (total >= 3600)
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", total / 3600, (total / 60) % 60);
  else if (total >= 60)
    std::snprintf(buf, sizeof buf, "%lldm%02llds", total / 60, total % 60);
  else
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  return buf;
}

// --- signals: the first SIGINT/SIGTERM asks for a clean stop, the second one kills ------------
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_stop_signal(int sig) {
  if (g_signal.load() != 0) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_signal.store(sig);
}

class SignalGuard {
 public:
  SignalGuard() {
    g_signal.store(0);
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// --- progress on stderr ------------------------------------------------------------------------
class Progress {
 public:
  Progress(bool enabled, double interval, std::int64_t runs, std::int64_t episodes,
           std::int64_t resumed)
      : enabled_(enabled),
        tty_(::isatty(STDERR_FILENO) == 1),
        total_runs_(runs),
        total_episodes_(episodes),
        resumed_(resumed) {
    interval_ = interval > 0 ? interval : (tty_ ? 0.5 : 10.0);
    if (enabled_ && total_runs_ > 0) thread_ = std::thread([this] { loop(); });
  }
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void episode_done() { episodes_.fetch_add(1, std::memory_order_relaxed); }
  void run_done() { runs_.fetch_add(1, std::memory_order_relaxed); }

  void finish() {
    {
      std::lock_guard lock(mutex_);
      if (finished_) return;
      finished_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (!enabled_) return;
    const double s = seconds_since(start_);
    char buf[256];
    if (total_runs_ == 0) {
      std::snprintf(buf, sizeof buf, "fbrl: nothing to run (%lld runs already finished)",
                    static_cast<long long>(resumed_));
    } else {
      std::snprintf(buf, sizeof buf, "fbrl: %lld/%lld runs finished in %s (%.3g episodes/s)",
                    static_cast<long long>(runs_.load()), static_cast<long long>(total_runs_),
                    duration_text(s).c_str(),
                    s > 0 ? static_cast<double>(episodes_.load()) / s : 0.0);
    }
    std::fprintf(stderr, tty_ ? "\r%s\033[K\n" : "%s\n", buf);
    std::fflush(stderr);
  }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    while (
        !cv_.wait_for(lock, std::chrono::duration<double>(interval_), [&] { return finished_; })) {
      const double s = seconds_since(start_);
      const auto eps = static_cast<double>(episodes_.load(std::memory_order_relaxed));
      const double rate = s > 0 ? eps / s : 0.0;
      const double left = static_cast<double>(total_episodes_) - eps;
      char buf[256];
      std::snprintf(buf, sizeof buf, "fbrl: %lld/%lld runs done, %.3g episodes/s, ETA %s",
                    static_cast<long long>(runs_.load(std::memory_order_relaxed)),
                    static_cast<long long>(total_runs_), rate,
                    rate > 0 ? duration_text(left / rate).c_str() : "?");
      std::fprintf(stderr, tty_ ? "\r%s\033[K" : "%s\n", buf);
      std::fflush(stderr);
    }
  }

  bool enabled_;
  bool tty_;
  double interval_ = 10.0;
  std::int64_t total_runs_;
  std::int64_t total_episodes_;
  std::int64_t resumed_;
  std::atomic<std::int64_t> runs_{0};
  std::atomic<std::int64_t> episodes_{0};
  Clock::time_point start_ = Clock::now();
  std::mutex mutex_;
  std::condition_variable cv_;
  bool finished_ = false;
  std::thread thread_;
};

void warn(const std::string& what) {
  std::fprintf(stderr, "fbrl: warning: %s\n", what.c_str());
  std::fflush(stderr);
}

// Does `dir` hold a finished run (a run file under runs/)? A folder whose start failed before any
// run finished (a config.json, empty aggregates) holds no results, and a new start may take it.
bool holds_finished_run(const fs::path& dir) {
  std::error_code ec;
  const fs::path rd = runs_dir(dir);
  if (!fs::is_directory(rd, ec)) return false;
  for (const auto& entry : fs::directory_iterator(rd, ec)) {
    const std::string name = entry.path().filename().string();
    if (!is_atomic_temporary(entry.path()) && name.rfind("run-", 0) == 0 && name.size() > 6 &&
        name.compare(name.size() - 6, 6, ".jsonl") == 0 &&
        name.find(".reinvigorations.") == std::string::npos)
      return true;
  }
  return false;
}

// Removes the temporary files a killed process left in `dir` and `dir/runs`. The caller holds the
// folder's exclusive lock, so no other run writes there; a temporary of a live process (an
// `fbrl plot` drawing into the folder) is kept all the same.
void remove_stale_temporaries(const fs::path& dir) {
  std::error_code ec;
  for (const fs::path& folder : {dir, runs_dir(dir)}) {
    if (!fs::is_directory(folder, ec)) continue;
    std::vector<fs::path> stale;
    for (const auto& entry : fs::directory_iterator(folder, ec))
      if (is_stale_atomic_temporary(entry.path())) stale.push_back(entry.path());
    for (const auto& path : stale) fs::remove(path, ec);
  }
}

// --- one writer per folder ----------------------------------------------------------------------
// An advisory lock (flock) on dir/.fbrl-lock, held while the object lives. The kernel drops it
// when the process ends in any way (kill -9 included), so a stale lock file never blocks a
// resume. The file holds the holder's pid, for the message of the process that is refused.
}  // namespace

class FolderLock {
 public:
  FolderLock(const fs::path& dir, bool shared) {
    const fs::path path = dir / ".fbrl-lock";
    fd_ = ::open(path.c_str(), (shared ? O_RDONLY : O_RDWR) | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0 && shared && errno == EACCES) return;  // a read-only folder has no writer
    if (fd_ < 0)
      throw InvalidArgument("cannot write to the output folder '" + dir.string() +
                            "': cannot open '" + path.string() + "': " + std::strerror(errno));
    while (::flock(fd_, (shared ? LOCK_SH : LOCK_EX) | LOCK_NB) != 0) {
      if (errno == EINTR) continue;
      const int why = errno;
      // The holder writes its pid right after taking the lock: a process refused in between
      // finds the file empty (or, on a first run, not yet written) and waits for it, up to
      // 5 s (a loaded machine can deschedule the holder between its flock and its write for
      // longer than a few milliseconds; the wait ends as soon as the pid is there).
      std::string holder;
      for (int attempt = 0; attempt < 5000 && holder.empty(); ++attempt) {
        if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        char buf[32] = {};
        const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
        holder = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
        while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' '))
          holder.pop_back();
      }
      ::close(fd_);
      fd_ = -1;
      if (why != EWOULDBLOCK)
        throw InvalidArgument("cannot lock '" + path.string() + "': " + std::strerror(why));
      throw InvalidArgument("the folder '" + dir.string() +
                            "' is in use by another fbrl process (pid " +
                            (holder.empty() ? std::string("unknown") : holder) +
                            "): wait for it to finish, or stop it first");
    }
    if (!shared) {
      // One fixed-width write replaces the previous holder's pid whole: a reader never sees
      // an empty file or a mix of two pids once a first holder has written.
      std::string pid = std::to_string(::getpid());
      pid.resize(20, ' ');
      pid += '\n';
      if (::pwrite(fd_, pid.data(), pid.size(), 0) < 0 ||
          ::ftruncate(fd_, static_cast<off_t>(pid.size())) != 0) {
        // The lock holds without the pid; only the message of a refused process is poorer.
      }
    }
  }
  ~FolderLock() {
    if (fd_ >= 0) ::close(fd_);  // releases the lock
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

namespace {

int default_threads() {
#if FBRL_HAVE_TBB
  return std::max(1, tbb::info::default_concurrency());
#else
  return std::max(1u, std::thread::hardware_concurrency());
#endif
}

}  // namespace

// --- one experiment inside a batch ---------------------------------------------------------------
struct Job {
  ExperimentSpec spec;
  std::unique_ptr<FolderLock> folder_lock;  // held until the batch is destroyed
  nlohmann::ordered_json inputs;            // input_files() when the experiment was prepared
  std::vector<std::int64_t> todo;
  RunMap runs;
  std::int64_t runs_in_shard = 0;
  std::int64_t resumed = 0;
  std::mutex mutex;
  Clock::time_point last_write = Clock::now();
  double last_write_seconds = 0.0;

  // Writes the run's file (durably), then keeps the values read back from that text, so that a
  // resumed experiment computes its summary from exactly the same numbers.
  void finish(const RunResult& result) {
    const Params& p = spec.params;
    write_run_files(spec.out, p, result);
    const fs::path path = run_file(spec.out, result.run);
    RunResult stored = run_from_jsonl(run_to_jsonl(p, result), p, result.run, path.string());
    if (!result.reinvigorations.empty()) {
      stored.reinvigorations_file = run_reinvigorations_file(spec.out, result.run);
    }
    std::lock_guard lock(mutex);
    runs[result.run] = std::move(stored);
    // Regenerate the aggregates after each run, unless that costs more than ~5% of the time; always
    // after the experiment's last run, so a finished experiment is complete on disk at once.
    const bool complete = static_cast<std::int64_t>(runs.size()) >= runs_in_shard;
    if (complete || seconds_since(last_write) >= 20.0 * last_write_seconds) {
      write_aggregates_locked();
    }
  }

  void write_aggregates_locked() {
    const auto t0 = Clock::now();
    write_aggregates(spec.out, spec.params, runs);
    last_write = Clock::now();
    last_write_seconds = seconds_since(t0);
  }
};

class Batch {
 public:
  std::vector<std::unique_ptr<Job>> jobs;
  ExecutionOptions options;
};

std::optional<Shard> shard_from_slurm(const std::function<const char*(const char*)>& getenv) {
  const char* id = getenv("SLURM_ARRAY_TASK_ID");
  const char* count = getenv("SLURM_ARRAY_TASK_COUNT");
  if (id == nullptr || count == nullptr || *id == '\0' || *count == '\0') return std::nullopt;
  const char* min = getenv("SLURM_ARRAY_TASK_MIN");
  auto number = [](const char* name, const char* text) {
    long long v = 0;
    const std::string_view s(text);
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size())
      throw InvalidArgument(std::string(name) + "='" + text + "' is not an integer");
    return static_cast<std::int64_t>(v);
  };
  Shard s;
  const std::int64_t lo =
      (min != nullptr && *min != '\0') ? number("SLURM_ARRAY_TASK_MIN", min) : 0;
  s.index = number("SLURM_ARRAY_TASK_ID", id) - lo + 1;
  s.count = number("SLURM_ARRAY_TASK_COUNT", count);
  if (s.count < 1 || s.index < 1 || s.index > s.count)
    throw InvalidArgument("the Slurm array variables give shard " + s.text() +
                          " (need 1 <= i <= N; use an array without a step, or pass --shard)");
  return s;
}

void check_writable_folder(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw InvalidArgument("cannot write to the output folder '" + dir.string() +
                          "': " + (ec ? ec.message() : std::string("not a directory")));
  // A file of this process's own, created in place: a temporary of an AtomicFile would be removed
  // as stale by another fbrl process that holds the folder's lock (the probe runs before the lock
  // is taken), and this process would then report the folder as unwritable.
  const fs::path probe = dir / (".fbrl-write-test-" + std::to_string(::getpid()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0 && errno != EEXIST)
    throw InvalidArgument("cannot write to the output folder '" + dir.string() +
                          "': " + std::strerror(errno));
  if (fd >= 0) ::close(fd);
  fs::remove(probe, ec);
}

RunSeeds run_seeds(std::uint64_t seed, std::int64_t run) {
  const std::uint64_t run_seed = bn::derive_seed(seed, static_cast<std::uint64_t>(run));
  return {bn::derive_seed(run_seed, 0), bn::derive_seed(run_seed, 1)};
}

void check_size(const Params& params, double limit) {
  const double total = static_cast<double>(params.runs) * static_cast<double>(params.episodes);
  if (total <= limit) return;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "--runs %lld x --episodes %lld = %.4g episodes, over the limit of %.4g (each one "
                "is kept in memory and in episodes.jsonl, about 200 bytes); raise the limit "
                "with --max-total-episodes",
                static_cast<long long>(params.runs), static_cast<long long>(params.episodes), total,
                limit);
  throw InvalidArgument(buf);
}

std::optional<RunResult> play_run(const Params& params, std::int64_t run,
                                  const std::function<bool()>& stop,
                                  const std::function<void()>& on_episode) {
  const RunSeeds seeds = run_seeds(params.seed, run);
  bn::Rng env_rng(seeds.environment);
  bn::Rng agent_rng(seeds.agent);
  auto env = make_environment(params.domain, params);
  auto agent = make_agent(params.agent, params.domain, params);
  const double gamma = env->discount();
  const int num_actions = env->num_actions();
  RunResult result;
  result.run = run;
  result.episodes.reserve(static_cast<std::size_t>(params.episodes));
  planning::AgentStats before = agent->stats();
  std::vector<planning::ReinvigorationRecord> records;
  for (std::int64_t e = 0; e < params.episodes; ++e) {
    const auto t0 = Clock::now();
    env->reset(env_rng);
    EpisodeResult ep;
    double weight = 1.0;
    while (ep.steps < params.horizon) {
      if (stop && stop()) return std::nullopt;
      const int action = agent->act(agent_rng);
      if (action < 0 || action >= num_actions)
        throw Error("agent '" + params.agent + "' chose action " + std::to_string(action) +
                    " outside 0.." + std::to_string(num_actions - 1));
      const planning::EnvironmentStep step = env->step(action, env_rng);
      ep.ret += weight * step.reward;
      weight *= gamma;
      ++ep.steps;
      agent->observe(action, step.observation, step.reward, step.terminal, agent_rng);
      if (step.terminal) break;
    }
    agent->end_episode(agent_rng);
    records.clear();
    agent->take_reinvigorations(records);
    for (const auto& r : records)
      result.reinvigorations += reinvigoration_line(params, run, e, r.step, r.result);
    const planning::AgentStats after = agent->stats();
    ep.reinvigorations = after.reinvigorations - before.reinvigorations;
    ep.belief_failures = after.belief_failures - before.belief_failures;
    before = after;
    ep.seconds_per_step = ep.steps > 0 ? seconds_since(t0) / static_cast<double>(ep.steps) : 0.0;
    result.episodes.push_back(ep);
    if (on_episode) on_episode();
  }
  return result;
}

double parse_memory_size(const std::string& text) {
  std::string s = text;
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  if (!s.empty() && (s.back() == 'b' || s.back() == 'B')) s.pop_back();
  double scale = 1.0;
  if (!s.empty()) {
    switch (std::toupper(static_cast<unsigned char>(s.back()))) {
      case 'K':
        scale = 1024.0;
        break;
      case 'M':
        scale = 1024.0 * 1024.0;
        break;
      case 'G':
        scale = 1024.0 * 1024.0 * 1024.0;
        break;
      case 'T':
        scale = 1024.0 * 1024.0 * 1024.0 * 1024.0;
        break;
      default:
        scale = 0.0;
        break;
    }
    if (scale > 0.0)
      s.pop_back();
    else
      scale = 1.0;
  }
  double value = 0.0;
  std::size_t used = 0;
  try {
    value = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size() || !(value > 0.0) || !std::isfinite(value * scale))
    throw InvalidArgument("--max-memory '" + text +
                          "': expected a size > 0 in bytes, or with K, M, G or T (e.g. 512M, 4G)");
  return value * scale;
}

std::string memory_text(double bytes) {
  const char* units[] = {"bytes", "KB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (bytes >= 1024.0 && u < 6) {
    bytes /= 1024.0;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.3g %s", bytes, units[u]);
  return buf;
}

// Refuses `params` when the runs that go at once (one per thread) need more than the limit.
void check_memory(const Params& params, const ExecutionOptions& options, int threads) {
  const double machine = physical_memory();
  const double limit =
      options.max_memory > 0 ? options.max_memory : kDefaultMemoryFraction * machine;
  if (!(limit > 0)) return;  // the machine's memory is unknown and no limit was given
  const double at_once = static_cast<double>(std::min<std::int64_t>(threads, params.runs));
  const MemoryEstimate need = estimate_memory(params, limit / at_once);
  if (need.bytes * at_once <= limit) return;
  std::string text = "the experiment needs about " + memory_text(need.bytes * at_once);
  if (at_once > 1)
    text += " (" + memory_text(need.bytes) + " per run, " +
            std::to_string(static_cast<long long>(at_once)) + " runs at once: --threads)";
  text += ", most of it for " + need.largest + ", over the limit of " + memory_text(limit);
  text += options.max_memory > 0 ? " (--max-memory)"
                                 : " (half of this machine's " + memory_text(machine) + ")";
  text += "; change that parameter, or raise the limit with --max-memory";
  throw InvalidArgument(text);
}

namespace {

// The nearest folder of `dir` that exists: where creating `dir` would start.
fs::path nearest_existing(fs::path dir) {
  std::error_code ec;
  dir = fs::absolute(dir, ec);
  while (!fs::exists(dir, ec) && dir.has_relative_path()) dir = dir.parent_path();
  return dir;
}

// check_writable_folder() without creating anything: `dir` or the folder it would be created in
// is a directory this process may write to.
void check_folder_could_be_written(const fs::path& dir) {
  const fs::path base = nearest_existing(dir);
  std::error_code ec;
  if (!fs::is_directory(base, ec))
    throw InvalidArgument("cannot write to the output folder '" + dir.string() + "': '" +
                          base.string() + "' is not a directory");
  if (::access(base.c_str(), W_OK | X_OK) != 0)
    throw InvalidArgument("cannot write to the output folder '" + dir.string() +
                          "': " + std::strerror(errno));
}

// `spec.out` holds no finished run, or `resume` is set and it holds this experiment.
void check_folder_holds(const ExperimentSpec& spec, bool resume) {
  if (!holds_finished_run(spec.out)) return;
  if (!resume)
    throw InvalidArgument("the output folder '" + spec.out.string() +
                          "' already holds an experiment: pass --resume to continue it, or "
                          "choose another --out");
  check_resumable(spec);
}

}  // namespace

void check_resumable(const ExperimentSpec& spec) {
  const fs::path& out = spec.out;
  if (!fs::exists(out / "config.json")) return;
  const StoredConfig stored = read_config(out);
  const std::string changed =
      changed_input(stored.json.value("inputs", nlohmann::ordered_json()), input_files(spec.params),
                    "since the experiment started");
  if (!changed.empty()) throw InvalidArgument("cannot resume '" + out.string() + "': " + changed);
  // Runs are independent (run i is seeded by derive_seed(seed, i)), so a resume may add runs:
  // the folder then holds what an experiment started with the larger count would.
  auto here = to_json(spec.params);
  const std::int64_t stored_runs = stored.params.runs;
  if (spec.params.runs < stored_runs)
    throw InvalidArgument("cannot resume '" + out.string() + "': it holds an experiment of " +
                          std::to_string(stored_runs) + " runs, not " +
                          std::to_string(spec.params.runs) +
                          " (a resume may add runs, never drop them)");
  here["runs"] = stored_runs;
  const std::string diff =
      first_difference(here, stored.json["experiment"], default_experiment(here));
  if (!diff.empty())
    throw InvalidArgument("cannot resume '" + out.string() +
                          "': it holds a different experiment, parameter " + diff);
  if (!(stored.shard == spec.shard))
    throw InvalidArgument("cannot resume '" + out.string() + "': it holds shard " +
                          stored.shard.text() + ", not " + spec.shard.text());
}

void check_experiments(const std::vector<ExperimentSpec>& specs, const ExecutionOptions& options) {
  if (options.threads < 0) throw InvalidArgument("--threads must be >= 0 (0: every core)");
  if (options.run_limit < 0) throw InvalidArgument("--run-limit must be >= 0 (0: no limit)");
  // 1. Everything that needs no file system: parameters and the registry.
  std::set<std::string> outs;
  for (const auto& spec : specs) {
    validate(spec.params);
    check_size(spec.params, options.max_total_episodes);
    if (spec.shard.count < 1 || spec.shard.index < 1 || spec.shard.index > spec.shard.count)
      throw InvalidArgument("bad shard " + spec.shard.text());
    const std::string key = fs::weakly_canonical(spec.out).string();
    if (!outs.insert(key).second)
      throw InvalidArgument("two experiments share the output folder '" + spec.out.string() + "'");
    const Params& p = spec.params;
    const bool learns = p.agent != "pomcp" && p.agent != "random" && p.agent != "bayes-coin";
    if (!p.prior.empty() && !learns)
      throw InvalidArgument("--prior '" + p.prior + "' has no effect with agent '" + p.agent +
                            "' (it plans on the true model); drop it, or choose a learning agent");
    if (is_pomdpx_file(p.domain) && p.prior.empty() && learns)
      warn("agent '" + p.agent + "' on '" + p.domain +
           "' without --prior learns nothing: every node of a PomdpX file is known unless a "
           "prior file names learned nodes (fbrl export --prior-out writes one for a built-in "
           "domain; docs/domains.md has the format)");
    check_memory(
        spec.params, options,
        std::min(options.threads > 0 ? options.threads : default_threads(), default_threads()));
    auto env = make_environment(spec.params.domain, spec.params);
    auto agent = make_agent(spec.params.agent, spec.params.domain, spec.params);
  }
  // 2. The output folders, read only: writable, and free or (with --resume) holding the same
  // experiment.
  for (const auto& spec : specs) {
    check_folder_could_be_written(spec.out);
    check_folder_holds(spec, options.resume);
  }
}

std::unique_ptr<Batch> prepare(std::vector<ExperimentSpec> specs, const ExecutionOptions& options) {
  check_experiments(specs, options);
  auto batch = std::make_unique<Batch>();
  batch->options = options;
  // The folders, each under its lock: created, consistent with --resume; what they hold.
  for (auto& spec : specs) {
    auto job = std::make_unique<Job>();
    const fs::path& out = spec.out;
    const auto here = to_json(spec.params);
    job->inputs = input_files(spec.params);
    // One writer per folder: the lock is taken before the folder is looked at.
    check_writable_folder(out);
    job->folder_lock = std::make_unique<FolderLock>(out, /*shared=*/false);
    remove_stale_temporaries(out);
    // Checked again under the lock: another process may have written the folder since.
    check_folder_holds(spec, options.resume);
    if (options.resume && holds_finished_run(out) && fs::exists(out / "config.json")) {
      const StoredConfig stored = read_config(out);
      if (stored.json.value("git_revision", "") != git_revision())
        warn("'" + out.string() + "' was started by fbrl " +
             stored.json.value("git_revision", "?") + "; this is " + git_revision());
    }
    std::error_code ec;
    fs::create_directories(runs_dir(out), ec);
    if (ec)
      throw InvalidArgument("cannot create '" + runs_dir(out).string() + "': " + ec.message());
    LoadedRuns loaded = load_runs(out, spec.params);
    for (const auto& problem : loaded.problems)
      warn("ignoring " + problem + " (it will be run again)");
    for (auto& [index, run] : loaded.runs)
      if (spec.shard.contains(index)) job->runs.emplace(index, std::move(run));
    for (const auto& dir : spec.import_from) {
      if (!fs::exists(dir / "config.json")) continue;
      const StoredConfig other = read_config(dir);
      const std::string diff =
          first_difference(here, other.json["experiment"], default_experiment(here));
      if (!diff.empty())
        throw InvalidArgument("cannot gather the runs of '" + dir.string() +
                              "': it holds a different experiment, parameter " + diff);
      const std::string changed = changed_input(
          other.json.value("inputs", nlohmann::ordered_json()), job->inputs, "since it was run");
      if (!changed.empty())
        throw InvalidArgument("cannot gather the runs of '" + dir.string() + "': " + changed);
      LoadedRuns theirs = load_runs(dir, spec.params);
      for (const auto& problem : theirs.problems) warn("ignoring " + problem);
      for (auto& [index, run] : theirs.runs) {
        if (!spec.shard.contains(index) || job->runs.count(index) != 0) continue;
        write_run_files(out, spec.params, run);
        job->runs.emplace(index, std::move(run));
      }
    }
    job->resumed = static_cast<std::int64_t>(job->runs.size());
    for (std::int64_t r = 0; r < spec.params.runs; ++r) {
      if (!spec.shard.contains(r)) continue;
      ++job->runs_in_shard;
      if (job->runs.count(r) == 0) job->todo.push_back(r);
    }
    job->spec = std::move(spec);
    batch->jobs.push_back(std::move(job));
  }
  return batch;
}

BatchOutcome execute(Batch& batch) {
  const ExecutionOptions& options = batch.options;
  const auto t0 = Clock::now();
  int threads = options.threads > 0 ? options.threads : default_threads();
  if (threads > default_threads()) {
    // More workers than can run at once change nothing (results do not depend on threads).
    warn("--threads " + std::to_string(threads) + " is more than the " +
         std::to_string(default_threads()) + " threads this machine runs at once; using " +
         std::to_string(default_threads()));
    threads = default_threads();
  }
  for (auto& job : batch.jobs) {
    nlohmann::ordered_json execution;
    execution["command"] = options.command;
    execution["threads"] = threads;
    execution["max_total_episodes"] = options.max_total_episodes;
    write_file_atomically(
        job->spec.out / "config.json",
        make_config(job->spec.params, job->spec.shard, execution, job->inputs).dump(2) + "\n",
        true);
  }
  // The runs left, experiment by experiment, in run order.
  std::vector<std::pair<Job*, std::int64_t>> tasks;
  std::int64_t resumed = 0;
  for (auto& job : batch.jobs) {
    resumed += job->resumed;
    for (auto r : job->todo) tasks.emplace_back(job.get(), r);
  }
  BatchOutcome outcome;
  if (options.run_limit > 0 && static_cast<std::int64_t>(tasks.size()) > options.run_limit) {
    tasks.resize(static_cast<std::size_t>(options.run_limit));
    outcome.limited = true;
  }
  std::int64_t total_episodes = 0;
  for (const auto& [job, r] : tasks) total_episodes += job->spec.params.episodes;

  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  {
    SignalGuard signals;
    Progress progress(options.progress, options.progress_interval,
                      static_cast<std::int64_t>(tasks.size()), total_episodes, resumed);
    const std::function<bool()> stop = [&] {
      return failed.load(std::memory_order_relaxed) ||
             g_signal.load(std::memory_order_relaxed) != 0;
    };
    const std::function<void()> on_episode = [&] { progress.episode_done(); };
    auto worker = [&] {
      for (;;) {
        if (stop()) return;
        const std::size_t k = next.fetch_add(1);
        if (k >= tasks.size()) return;
        auto [job, run] = tasks[k];
        try {
          std::optional<RunResult> result;
          try {
            result = play_run(job->spec.params, run, stop, on_episode);
          } catch (const std::bad_alloc&) {
            const Params& p = job->spec.params;
            throw Error("out of memory building run " + std::to_string(run) + " of " + p.domain +
                        " / " + p.agent + " (" + std::to_string(p.particles) + " particles, " +
                        std::to_string(p.simulations) + " simulations per step, " +
                        std::to_string(p.episodes) + " episodes)");
          }
          if (!result) return;
          job->finish(*result);
          progress.run_done();
        } catch (...) {
          std::lock_guard lock(error_mutex);
          if (!error) error = std::current_exception();
          failed.store(true);
          return;
        }
      }
    };
    const int workers = static_cast<int>(std::min<std::size_t>(
        static_cast<std::size_t>(threads), std::max<std::size_t>(tasks.size(), 1)));
#if FBRL_HAVE_TBB
    tbb::task_arena arena(threads);
    arena.execute([&] {
      tbb::task_group group;
      for (int w = 0; w < workers; ++w) group.run(worker);
      group.wait();
    });
#else
    std::vector<std::thread> pool;
    for (int w = 1; w < workers; ++w) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
#endif
    progress.finish();
  }
  outcome.interrupted = g_signal.load() != 0;
  // The aggregates of every experiment, complete or not.
  for (auto& job : batch.jobs) {
    std::lock_guard lock(job->mutex);
    job->write_aggregates_locked();
    ExperimentOutcome e;
    e.params = job->spec.params;
    e.out = job->spec.out;
    e.shard = job->spec.shard;
    e.runs_in_shard = job->runs_in_shard;
    e.runs_finished = static_cast<std::int64_t>(job->runs.size());
    e.runs_resumed = job->resumed;
    e.overall = overall_return(job->runs);
    e.closing_line = closing_line(e.params, job->runs, e.runs_in_shard);
    if (e.shard.count > 1) e.closing_line += " [shard " + e.shard.text() + "]";
    outcome.experiments.push_back(std::move(e));
  }
  if (error) std::rethrow_exception(error);
  outcome.seconds = seconds_since(t0);
  return outcome;
}

void inherit_stored_experiment(const StoredConfig& stored, std::string& domain, std::string& agent,
                               Overrides& overrides, std::optional<Shard>& shard) {
  if (domain.empty()) domain = stored.params.domain;
  if (agent.empty()) agent = stored.params.agent;
  Overrides merged = overrides_from_json(stored.json["experiment"]);
  for (const auto& [k, v] : overrides) merged[k] = v;
  overrides = std::move(merged);
  if (!shard) shard = stored.shard;
}

double inherited_episode_limit(double limit, const StoredConfig& stored) {
  const auto execution = stored.json.value("execution", nlohmann::ordered_json());
  if (!execution.is_object()) return limit;
  const auto it = execution.find("max_total_episodes");
  if (it != execution.end() && it->is_number()) return std::max(limit, it->get<double>());
  return limit;
}

BatchOutcome run_experiments(std::vector<ExperimentSpec> specs, const ExecutionOptions& options) {
  auto batch = prepare(std::move(specs), options);
  return execute(*batch);
}

ExperimentOutcome merge_experiments(const std::vector<fs::path>& inputs, const fs::path& out) {
  if (inputs.empty()) throw InvalidArgument("merge: no input folders");
  std::vector<StoredConfig> configs;
  std::vector<std::unique_ptr<FolderLock>> locks;  // no process may write an input meanwhile
  for (const auto& dir : inputs) {
    if (!fs::exists(dir / "config.json"))
      throw InvalidArgument("merge: '" + dir.string() +
                            "' is not an experiment folder (no config.json)");
    locks.push_back(std::make_unique<FolderLock>(dir, /*shared=*/true));
    configs.push_back(read_config(dir));
  }
  const auto& first = configs.front();
  std::error_code ec;
  for (std::size_t k = 1; k < configs.size(); ++k) {
    const std::string diff =
        first_difference(first.json["experiment"], configs[k].json["experiment"],
                         default_experiment(first.json["experiment"]));
    if (!diff.empty())
      throw InvalidArgument("merge: '" + inputs[0].string() + "' and '" + inputs[k].string() +
                            "' hold different experiments, parameter " + diff);
    const std::string changed =
        changed_input(first.json.value("inputs", nlohmann::ordered_json()),
                      configs[k].json.value("inputs", nlohmann::ordered_json()),
                      "between '" + inputs[0].string() + "' and '" + inputs[k].string() + "'");
    if (!changed.empty()) throw InvalidArgument("merge: " + changed);
    // Runs of two builds may differ in more than their parameters say.
    if (configs[k].json.value("git_revision", "") != first.json.value("git_revision", ""))
      throw InvalidArgument("merge: '" + inputs[k].string() + "' was made by fbrl " +
                            configs[k].json.value("git_revision", "?") + ", '" +
                            inputs[0].string() + "' by " + first.json.value("git_revision", "?") +
                            ": shards of different revisions are not merged");
  }
  // The inputs must be every shard i/N, i = 1..N, of one split, each once.
  const std::int64_t count = first.shard.count;
  std::vector<std::size_t> shard_input(static_cast<std::size_t>(count) + 1, inputs.size());
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    const Shard& s = configs[k].shard;
    if (s.count != count)
      throw InvalidArgument("merge: '" + inputs[0].string() + "' is shard " + first.shard.text() +
                            " but '" + inputs[k].string() + "' is shard " + s.text() +
                            ": the inputs must be the shards of one split");
    auto& owner_of_index = shard_input[static_cast<std::size_t>(s.index)];
    if (owner_of_index != inputs.size())
      throw InvalidArgument("merge: '" + inputs[owner_of_index].string() + "' and '" +
                            inputs[k].string() + "' are both shard " + s.text());
    owner_of_index = k;
  }
  std::string missing_shards;
  int missing_count = 0;
  for (std::int64_t i = 1; i <= count; ++i)
    if (shard_input[static_cast<std::size_t>(i)] == inputs.size()) {
      missing_shards += (missing_shards.empty() ? "" : ", ") + Shard{i, count}.text();
      ++missing_count;
    }
  if (missing_count > 0)
    throw InvalidArgument("merge: " +
                          (missing_count == 1 ? "shard " + missing_shards + " is"
                                              : "shards " + missing_shards + " are") +
                          " missing from the inputs");
  const auto out_key = fs::weakly_canonical(out);
  for (const auto& dir : inputs)
    if (fs::weakly_canonical(dir) == out_key)
      throw InvalidArgument("merge: --out '" + out.string() + "' is one of the inputs");
  const Params& params = first.params;
  RunMap runs;
  std::map<std::int64_t, std::size_t> owner;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    LoadedRuns loaded = load_runs(inputs[k], params);
    if (!loaded.problems.empty()) throw InvalidArgument("merge: " + loaded.problems.front());
    const Shard& s = configs[k].shard;
    std::string missing_runs;
    std::int64_t missing = 0;
    for (std::int64_t r = 0; r < params.runs; ++r)
      if (s.contains(r) && loaded.runs.count(r) == 0) {
        if (++missing <= 10) missing_runs += (missing_runs.empty() ? "" : ", ") + std::to_string(r);
      }
    if (missing > 0)
      throw InvalidArgument("merge: shard " + s.text() + " ('" + inputs[k].string() +
                            "') is incomplete: " + std::to_string(missing) +
                            " of its runs missing (run " + missing_runs +
                            (missing > 10 ? ", ..." : "") + "); resume it first");
    for (auto& [index, run] : loaded.runs) {
      auto [it, fresh] = owner.emplace(index, k);
      if (!fresh)
        throw InvalidArgument("merge: run " + std::to_string(index) + " is in both '" +
                              inputs[it->second].string() + "' and '" + inputs[k].string() + "'");
      runs.emplace(index, std::move(run));
    }
  }
  check_writable_folder(out);
  const FolderLock out_lock(out, /*shared=*/false);
  remove_stale_temporaries(out);
  // What may be there: nothing, this very experiment whole (an earlier merge: the result is the
  // same files), or the run files of this experiment without config.json (an interrupted merge).
  static const std::set<std::string> kMergeFiles = {".fbrl-lock",  "runs",
                                                    "config.json", "episodes.jsonl",
                                                    "summary.csv", "reinvigorations.jsonl"};
  // The inputs may live inside --out (`fbrl reproduce` keeps its shards there).
  auto holds_an_input = [&](const fs::path& entry) {
    const fs::path key = fs::weakly_canonical(entry);
    for (const auto& dir : inputs) {
      const fs::path input = fs::weakly_canonical(dir);
      auto [end, rest] = std::mismatch(key.begin(), key.end(), input.begin(), input.end());
      if (end == key.end()) return true;  // `entry` is the input or a folder above it
    }
    return false;
  };
  for (const auto& entry : fs::directory_iterator(out))
    if (kMergeFiles.count(entry.path().filename().string()) == 0 && !holds_an_input(entry.path()))
      throw InvalidArgument("merge: the output folder '" + out.string() + "' holds '" +
                            entry.path().filename().string() +
                            "', which no merge writes; merge into an empty folder");
  if (fs::exists(out / "config.json")) {
    const StoredConfig there = read_config(out);
    const bool same = there.shard == Shard{} &&
                      first_difference(first.json["experiment"], there.json["experiment"],
                                       default_experiment(first.json["experiment"]))
                          .empty();
    if (!same)
      throw InvalidArgument("merge: the output folder '" + out.string() +
                            "' already holds another experiment");
  } else if (holds_finished_run(out)) {
    const LoadedRuns left = load_runs(out, params);
    if (!left.problems.empty())
      throw InvalidArgument("merge: the output folder '" + out.string() +
                            "' already holds other runs (" + left.problems.front() + ")");
  }
  fs::create_directories(runs_dir(out), ec);
  nlohmann::ordered_json execution;
  execution["command"] = "merge";
  nlohmann::ordered_json from = nlohmann::ordered_json::array();
  for (std::int64_t i = 1; i <= count; ++i)  // in shard order: the same files for any input order
    from.push_back(inputs[shard_input[static_cast<std::size_t>(i)]].string());
  execution["merged_from"] = from;
  ExperimentOutcome e;
  e.params = params;
  e.out = out;
  e.runs_in_shard = params.runs;
  {
    const SignalGuard signals;
    for (const auto& [index, run] : runs) {
      if (g_signal.load() != 0) {
        e.interrupted = true;
        return e;
      }
      write_run_files(out, params, run);
    }
    write_aggregates(out, params, runs);
    if (g_signal.load() != 0) {
      e.interrupted = true;
      return e;
    }
    write_file_atomically(out / "config.json",
                          make_config(params, Shard{}, execution,
                                      first.json.value("inputs", nlohmann::ordered_json()))
                                  .dump(2) +
                              "\n",
                          true);
  }
  e.runs_finished = static_cast<std::int64_t>(runs.size());
  e.overall = overall_return(runs);
  e.closing_line = closing_line(params, runs, params.runs);
  return e;
}

}  // namespace fbrl::apps::experiment
