// POMCP: Partially Observable Monte-Carlo Planning (Silver and Veness, 2010), over any model that
// satisfies `GenerativeModel` (model.hpp).
//
// # What it does
//
// The planner grows a tree of histories h = (a1, o1, a2, o2, ...) rooted at the current belief.
// Each SIMULATION
//   1. draws a root state s from the belief (`belief.sample(s, rng)`: "root sampling"),
//   2. descends the tree: at a history node it picks an action by UCB1,
//        unvisited actions first (ties at random), then  argmax_a Q(h,a) + c sqrt(ln N(h) /
//        N(h,a)),
//      steps the model, and follows the child of (a, o) for the observation o it produced,
//   3. when that child does not exist yet, adds it (one node per simulation) and estimates its
//      value by a ROLLOUT: the rollout policy (uniform random by default; rollout.hpp) plays
//      until the depth limit or a terminal step (or, when the policy has a leaf value for the
//      state, `policy.leaf_value(model, state)` returning a value, that value),
//   4. backs the discounted return up the visited path: N(h) += 1, N(h,a) += 1 and
//      Q(h,a) += (G - Q(h,a)) / N(h,a) (the running mean of the returns that followed (h, a)),
//   5. calls `model.end_simulation(s)` when the model has that hook (Bayes-adaptive models undo
//      their in-place count increments there).
// After the budget is spent, `search` returns the root action with the highest Q (ties at random)
// and the root statistics (visits and values of every action).
//
// # Options (PomcpOptions)
//
//   exploration   the UCB1 constant c. It should be of the order of the range of the returns:
//                 too small and the search commits early to an action that looked good once; too
//                 large and it spreads simulations evenly. (Continuing Tiger: c = 110.)
//   max_depth     the number of simulated steps from the root (the remaining horizon). A
//                 simulation stops there and counts the future as 0. `search(belief, rng, depth)`
//                 overrides it for one call (for example with the steps left in an episode).
//   simulations   the budget in simulations; <= 0 means "no count limit" (then a time limit is
//                 required).
//   time_limit_seconds  a budget in wall-clock time (> 0 enables it).
//   cpu_time_limit_seconds  a budget in the CPU time of the searching thread (> 0 enables it;
//                 CLOCK_THREAD_CPUTIME_ID, so time the thread waits for a core does not count:
//                 the fair budget when several searches share the cores).
//                 Both time budgets are checked after the first simulation and then after every
//                 32nd, so a search runs at least one simulation and overshoots a time budget by
//                 at most 31 simulations. With several budgets, the first reached stops it.
//   reuse_tree    `advance(action, observation)` keeps the subtree below the real (a, o), so the
//                 next search starts from its statistics; without it `advance` clears the tree.
//   max_nodes     a cap on the tree size (0 = none). When reached the search goes on without
//                 adding nodes (new leaves are evaluated by rollouts only).
//   observation_widening, observation_widening_exponent
//                 progressive widening of the observation children (k and alpha; k = 0, the
//                 default, is off: every new observation gets its own child, as in POMCP). With
//                 k > 0 an action node (h, a) with C observation children and N(h, a) visits
//                 before this one accepts a NEW observation only while C <= k N(h, a)^alpha. Past
//                 that bound the simulation goes on into one of the existing children, drawn with
//                 probability proportional to N(hao) + 1 (its visits plus one, so a child that was
//                 only rolled out can be drawn), carrying its simulated state along (POMCP-DPW,
//                 Sunberg and Kochenderfer 2018). An observation that already has a child is
//                 always followed. Where almost every simulated observation is new (a joint
//                 observation of many noisy signals) this lets simulations share subtrees, so the
//                 tree grows below the root; the price is that a subtree's states no longer all
//                 match its observation, which biases the values towards the action node's
//                 average (the bias POMCPOW's weighting removes).
//
// # Memory
//
// Nodes live in a flat arena: one `Node` per history and `num_actions()` consecutive `Entry`s (the
// action statistics) per node, all in two std::vectors indexed by 32-bit ids. Observation children
// of an action form a singly linked list through the arena; an action with more than
// `kListLimit` children is also indexed in one open-addressing hash table shared by the whole
// tree. Nothing is allocated per node or per simulation: the vectors grow geometrically and keep
// their capacity when the tree is cleared, so after the first decisions a search allocates
// nothing. Tree reuse copies the kept subtree into a second arena (its size, not the tree's).
//
// # Failure modes
//
// Every search runs at least one simulation (a time budget already spent stops it after the
// first). Options outside their domain throw fbrl::InvalidArgument. The model and the
// belief are borrowed: the model must outlive the planner. One planner is not thread-safe; run
// one planner per thread (each with its own Rng).
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/random.hpp"
#include "fbrl/planning/model.hpp"
#include "fbrl/planning/rollout.hpp"

namespace fbrl::planning {

/// The CPU time the calling thread has used, in seconds (CLOCK_THREAD_CPUTIME_ID): the clock of
/// PomcpOptions::cpu_time_limit_seconds.
[[nodiscard]] inline double thread_cpu_seconds() noexcept {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// The knobs of a POMCP search; see pomcp.hpp's header comment for what each one changes.
struct PomcpOptions {
  double exploration = 1.0;             ///< UCB1 constant c (>= 0)
  int max_depth = 100;                  ///< simulated steps from the root (>= 1)
  std::int64_t simulations = 1000;      ///< simulation budget; <= 0: none (needs a time limit)
  double time_limit_seconds = 0.0;      ///< wall-clock budget; <= 0: none
  double cpu_time_limit_seconds = 0.0;  ///< budget in the thread's CPU time; <= 0: none
  bool reuse_tree = false;              ///< keep the subtree after the real (action, observation)
  std::size_t max_nodes = 0;            ///< cap on history nodes; 0: none
  /// Observation widening k (>= 0; 0: off): a new observation child only while C <= k N^alpha.
  double observation_widening = 0.0;
  double observation_widening_exponent = 0.5;  ///< the alpha of observation widening, in [0, 1]
};

/// What a search found: the action and the root statistics.
struct SearchResult {
  int action = 0;                    ///< index of the chosen action (highest Q, ties at random)
  double value = 0.0;                ///< Q(root, action): the estimated value of the root belief
  std::int64_t simulations = 0;      ///< simulations run by this call
  std::int64_t root_visits = 0;      ///< N(root), including visits kept by tree reuse
  std::size_t nodes = 0;             ///< history nodes in the tree after the search
  std::vector<std::int64_t> visits;  ///< N(root, a) per action index
  std::vector<double> values;        ///< Q(root, a) per action index (0 where N(root, a) = 0)
};

/// POMCP over `Model`, with rollouts by `Rollout` (uniform over legal actions by default).
template <GenerativeModel Model, RolloutPolicy<Model> Rollout = UniformRollout>
class Pomcp {
 public:
  /// The model's state type.
  using State = typename Model::State;
  /// The model's action type.
  using Action = typename Model::Action;
  /// The model's observation type.
  using Observation = typename Model::Observation;

  /// Children lists longer than this are also indexed in the hash table.
  static constexpr std::uint32_t kListLimit = 8;

  /// Borrows `model` (it must outlive the planner). Throws InvalidArgument on bad options.
  explicit Pomcp(const Model& model, PomcpOptions options = {}, Rollout rollout = {})
      : model_(&model), rollout_(std::move(rollout)), num_actions_(model.num_actions()) {
    if (num_actions_ < 1) {
      throw InvalidArgument("Pomcp: the model has " + std::to_string(num_actions_) +
                            " actions; it needs at least one");
    }
    set_options(options);
  }

  /// Replaces the options (the tree is kept).
  void set_options(const PomcpOptions& options) {
    if (!(options.exploration >= 0.0) || !std::isfinite(options.exploration)) {
      throw InvalidArgument("PomcpOptions.exploration must be finite and >= 0, got " +
                            std::to_string(options.exploration));
    }
    if (options.max_depth < 1) {
      throw InvalidArgument("PomcpOptions.max_depth must be >= 1, got " +
                            std::to_string(options.max_depth));
    }
    if (options.simulations <= 0 && !(options.time_limit_seconds > 0.0) &&
        !(options.cpu_time_limit_seconds > 0.0)) {
      throw InvalidArgument(
          "PomcpOptions: no budget (simulations <= 0, time_limit_seconds <= 0 and "
          "cpu_time_limit_seconds <= 0)");
    }
    if (std::isnan(options.time_limit_seconds) || std::isnan(options.cpu_time_limit_seconds)) {
      throw InvalidArgument("PomcpOptions: a time limit is NaN");
    }
    if (!(options.observation_widening >= 0.0) || !std::isfinite(options.observation_widening)) {
      throw InvalidArgument("PomcpOptions.observation_widening must be finite and >= 0, got " +
                            std::to_string(options.observation_widening));
    }
    if (!(options.observation_widening_exponent >= 0.0 &&
          options.observation_widening_exponent <= 1.0)) {
      throw InvalidArgument("PomcpOptions.observation_widening_exponent must be in [0, 1], got " +
                            std::to_string(options.observation_widening_exponent));
    }
    options_ = options;
  }
  /// The options.
  [[nodiscard]] const PomcpOptions& options() const noexcept { return options_; }
  /// The model searched.
  [[nodiscard]] const Model& model() const noexcept { return *model_; }
  /// Points the planner at another model object (for owners that move: an agent holding both
  /// its model and its planner re-points the planner after a move). Must have the same number
  /// of actions; the tree is kept.
  void set_model(const Model& model) {
    if (model.num_actions() != num_actions_) {
      throw InvalidArgument("Pomcp::set_model: the model has " +
                            std::to_string(model.num_actions()) + " actions, the planner " +
                            std::to_string(num_actions_));
    }
    model_ = &model;
  }

  /// Searches from `belief` with the options' depth limit.
  template <class Belief>
  requires StateSampler<Belief, State> SearchResult search(Belief& belief, bn::Rng& rng) {
    return search(belief, rng, options_.max_depth);
  }

  /// Searches from `belief` with depth limit `max_depth` (>= 1; the remaining horizon).
  template <class Belief>
  requires StateSampler<Belief, State> SearchResult search(Belief& belief, bn::Rng& rng,
                                                           int max_depth) {
    if (max_depth < 1) {
      throw InvalidArgument("Pomcp::search: max_depth must be >= 1, got " +
                            std::to_string(max_depth));
    }
    if (tree_.nodes.empty()) tree_.add_root(num_actions_);
    if (path_.size() < static_cast<std::size_t>(max_depth)) {
      path_.resize(static_cast<std::size_t>(max_depth));
    }
    discount_ = model_->discount();
    exploration_ = options_.exploration;
    node_cap_ = options_.max_nodes == 0 ? kMaxNodes : std::min(options_.max_nodes, kMaxNodes);

    const std::int64_t budget = options_.simulations;
    const bool timed = options_.time_limit_seconds > 0.0;
    const bool cpu_timed = options_.cpu_time_limit_seconds > 0.0;
    const auto deadline = timed
                              ? std::chrono::steady_clock::now() +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(options_.time_limit_seconds))
                              : std::chrono::steady_clock::time_point{};
    const double cpu_deadline =
        cpu_timed ? thread_cpu_seconds() + options_.cpu_time_limit_seconds : 0.0;
    std::int64_t done = 0;
    while (budget <= 0 || done < budget) {
      belief.sample(state_, rng);
      simulate(max_depth, rng);
      if constexpr (HasEndSimulation<Model>) model_->end_simulation(state_);
      ++done;
      // The time budgets: checked after the first simulation, then after every 32nd.
      if ((done & 31) == 1) {
        if (timed && std::chrono::steady_clock::now() >= deadline) break;
        if (cpu_timed && thread_cpu_seconds() >= cpu_deadline) break;
      }
    }
    return result(done, rng);
  }

  /// Moves the root to the child of the real (action, observation). With reuse_tree the subtree
  /// is kept (returns true when it existed); otherwise, or when it does not exist, the tree is
  /// cleared (returns false).
  bool advance(int action, const Observation& observation) {
    if (!options_.reuse_tree || tree_.nodes.empty() || action < 0 || action >= num_actions_) {
      clear();
      return false;
    }
    const std::uint32_t child = tree_.find_child(
        static_cast<std::size_t>(action), observation_key(*model_, observation), observation);
    if (child == kNone) {
      clear();
      return false;
    }
    copy_subtree(child);
    return true;
  }

  /// Drops the tree (keeps the memory for the next search).
  void clear() { tree_.clear(); }

  /// History nodes in the tree.
  [[nodiscard]] std::size_t num_nodes() const noexcept { return tree_.nodes.size(); }

  /// Bytes reserved by the arenas (capacity, not size): the planner's memory footprint.
  [[nodiscard]] std::size_t arena_bytes() const noexcept {
    return tree_.capacity_bytes() + spare_.capacity_bytes() + path_.capacity() * sizeof(PathStep);
  }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  static constexpr std::size_t kMaxNodes = std::numeric_limits<std::uint32_t>::max() - 1;
  static constexpr bool kExactKeys = kExactObservationKeys<Model>;
  // States the rollout copies into a local (see rollout()).
  static constexpr bool kLocalState =
      std::is_trivially_copyable_v<State> && sizeof(State) <= 4 * sizeof(std::uint64_t);

  struct Node {
    std::uint64_t key;           // observation key of the edge into this node
    std::uint32_t next_sibling;  // next child of the same parent action, or kNone
    std::uint32_t visits;        // N(h)
  };
  struct Entry {
    double value;               // Q(h, a)
    std::uint32_t visits;       // N(h, a)
    std::uint32_t first_child;  // children list (kNone when empty)
    std::uint32_t last_child;
    std::uint32_t num_children;
  };
  struct PathStep {
    std::uint32_t node;
    std::uint32_t action;
    double reward;
  };
  struct Slot {
    std::uint64_t key;
    std::uint64_t entry;  // id of the action entry the child hangs under
    std::uint32_t node;   // the child; kNone marks an empty slot
  };
  struct Empty {};
  using ObservationStore = std::conditional_t<kExactKeys, Empty, std::vector<Observation>>;

  // The arena: nodes, their action entries, stored observations (inexact keys only), and the
  // hash index of long children lists.
  struct Tree {
    std::vector<Node> nodes;
    std::vector<Entry> entries;
    [[no_unique_address]] ObservationStore observations;
    std::vector<Slot> slots;
    std::size_t slots_used = 0;
    int num_actions = 1;

    void clear() {
      nodes.clear();
      entries.clear();
      if constexpr (!kExactKeys) observations.clear();
      if (slots_used > 0) {
        for (auto& s : slots) s.node = kNone;
        slots_used = 0;
      }
    }

    [[nodiscard]] std::size_t capacity_bytes() const noexcept {
      std::size_t bytes = nodes.capacity() * sizeof(Node) + entries.capacity() * sizeof(Entry) +
                          slots.capacity() * sizeof(Slot);
      if constexpr (!kExactKeys) bytes += observations.capacity() * sizeof(Observation);
      return bytes;
    }

    void add_root(int a) {
      num_actions = a;
      push_node(0, nullptr);
    }

    // Appends a node with zeroed statistics; returns its id.
    std::uint32_t push_node(std::uint64_t key, const Observation* observation) {
      const auto id = static_cast<std::uint32_t>(nodes.size());
      nodes.push_back(Node{key, kNone, 0});
      entries.resize(entries.size() + static_cast<std::size_t>(num_actions),
                     Entry{0.0, 0, kNone, kNone, 0});
      if constexpr (!kExactKeys) {
        if (observation != nullptr) {
          observations.push_back(*observation);
        } else {
          observations.emplace_back();
        }
      } else {
        (void)observation;
      }
      return id;
    }

    [[nodiscard]] bool same(std::uint32_t node, std::uint64_t key, const Observation& o) const {
      if (nodes[node].key != key) return false;
      if constexpr (kExactKeys) {
        (void)o;
        return true;
      } else {
        return observations[node] == o;
      }
    }

    static std::size_t hash(std::size_t entry, std::uint64_t key) noexcept {
      return static_cast<std::size_t>(
          bn::splitmix64(key ^ (static_cast<std::uint64_t>(entry) * 0x9e3779b97f4a7c15ULL)));
    }

    [[nodiscard]] std::uint32_t find_child(std::size_t entry, std::uint64_t key,
                                           const Observation& o) const {
      const Entry& e = entries[entry];
      if (e.num_children <= kListLimit) {
        for (std::uint32_t c = e.first_child; c != kNone; c = nodes[c].next_sibling) {
          if (same(c, key, o)) return c;
        }
        return kNone;
      }
      const std::size_t mask = slots.size() - 1;
      for (std::size_t i = hash(entry, key) & mask;; i = (i + 1) & mask) {
        const Slot& s = slots[i];
        if (s.node == kNone) return kNone;
        if (s.entry == entry && same(s.node, key, o)) return s.node;
      }
    }

    void index_insert(std::size_t entry, std::uint64_t key, std::uint32_t node) {
      if ((slots_used + 1) * 2 > slots.size()) grow_index();
      const std::size_t mask = slots.size() - 1;
      std::size_t i = hash(entry, key) & mask;
      while (slots[i].node != kNone) i = (i + 1) & mask;
      slots[i] = Slot{key, static_cast<std::uint64_t>(entry), node};
      ++slots_used;
    }

    void grow_index() {
      std::vector<Slot> old;
      old.swap(slots);
      slots.assign(old.empty() ? 1024 : old.size() * 2, Slot{0, 0, kNone});
      slots_used = 0;
      for (const Slot& s : old) {
        if (s.node != kNone) index_insert(static_cast<std::size_t>(s.entry), s.key, s.node);
      }
    }

    // Adds a child (observation key, and the observation itself for inexact keys) under entry.
    std::uint32_t add_child(std::size_t entry, std::uint64_t key, const Observation* o) {
      const std::uint32_t id = push_node(key, o);
      Entry& e = entries[entry];  // after push_node: entries may have moved
      if (e.first_child == kNone) {
        e.first_child = id;
      } else {
        nodes[e.last_child].next_sibling = id;
      }
      e.last_child = id;
      ++e.num_children;
      if (e.num_children == kListLimit + 1) {
        for (std::uint32_t c = e.first_child; c != kNone; c = nodes[c].next_sibling) {
          index_insert(entry, nodes[c].key, c);
        }
      } else if (e.num_children > kListLimit + 1) {
        index_insert(entry, key, id);
      }
      return id;
    }
  };

  // sqrt(n) and sqrt(ln n) from tables for small n: the same std::sqrt and std::log, computed
  // once, so the same bits; larger n are computed each time.
  struct RootTables {
    static constexpr std::uint32_t kSize = 1024;
    std::array<double, kSize> sqrt{};
    std::array<double, kSize> sqrt_log{};
  };
  static const RootTables& root_tables() noexcept {
    static const RootTables tables = [] {
      RootTables t;
      for (std::uint32_t i = 1; i < RootTables::kSize; ++i) {
        t.sqrt[i] = std::sqrt(static_cast<double>(i));
        t.sqrt_log[i] = std::sqrt(std::log(static_cast<double>(i)));
      }
      return t;
    }();
    return tables;
  }
  static double sqrt_of(std::uint32_t n, const RootTables& t) noexcept {
    return n < RootTables::kSize ? t.sqrt[n] : std::sqrt(static_cast<double>(n));
  }
  static double sqrt_log(std::uint32_t n, const RootTables& t) noexcept {
    return n < RootTables::kSize ? t.sqrt_log[n] : std::sqrt(std::log(static_cast<double>(n)));
  }

  // UCB1 at `node` for the current simulated state (unvisited legal actions first).
  int select_action(std::uint32_t node, bn::Rng& rng) const {
    const Entry* e = &tree_.entries[static_cast<std::size_t>(node) * num_actions_];
    const std::uint32_t n = tree_.nodes[node].visits;
    const RootTables& roots = root_tables();
    const double c_log = n > 1 ? exploration_ * sqrt_log(n, roots) : 0.0;
    std::uint64_t unvisited = 0;
    int unvisited_pick = -1;
    double best = -std::numeric_limits<double>::infinity();
    int best_pick = -1;
    std::uint64_t ties = 0;
    for (int a = 0; a < num_actions_; ++a) {
      if constexpr (HasLegalActions<Model>) {
        if (!model_->is_legal(state_, a)) continue;
      }
      const std::uint32_t v = e[a].visits;
      if (v == 0) {
        if (++unvisited == 1 || rng.below(unvisited) == 0) unvisited_pick = a;
        continue;
      }
      if (unvisited > 0) continue;
      const double score = e[a].value + c_log / sqrt_of(v, roots);
      if (score > best) {
        best = score;
        best_pick = a;
        ties = 1;
      } else if (score == best && rng.below(++ties) == 0) {
        best_pick = a;
      }
    }
    if (unvisited > 0) return unvisited_pick;
    return best_pick < 0 ? 0 : best_pick;
  }

  // The rollout runs on local copies of the engine (and of a small, trivially copyable state),
  // written back at the end: the compiler can then keep them in registers instead of storing
  // them after every step. The same draws in the same order, so the same result bit for bit.
  double rollout(int depth, int max_depth, bn::Rng& rng) {
    if constexpr (requires { rollout_.leaf_value(*model_, state_); }) {
      if (const std::optional<double> v = rollout_.leaf_value(*model_, state_)) return *v;
    }
    bn::Rng local = rng;
    double total = 0.0;
    if constexpr (kLocalState) {
      State s = state_;
      total = rollout_return(*model_, rollout_, s, max_depth - depth, discount_, local);
      state_ = s;
    } else {
      total = rollout_return(*model_, rollout_, state_, max_depth - depth, discount_, local);
    }
    rng = local;
    return total;
  }

  // Observation widening: may (h, a) take a new observation child? C <= k N(h, a)^alpha.
  [[nodiscard]] bool may_widen(std::size_t entry) const {
    const Entry& e = tree_.entries[entry];
    return static_cast<double>(e.num_children) <=
           options_.observation_widening *
               std::pow(static_cast<double>(e.visits), options_.observation_widening_exponent);
  }

  // One existing child of (h, a), drawn with probability proportional to N(hao) + 1. Called
  // only past the widening bound, so C >= 1 (C = 0 is always within it).
  std::uint32_t draw_child(std::size_t entry, bn::Rng& rng) const {
    const Entry& e = tree_.entries[entry];
    std::uint64_t total = 0;
    for (std::uint32_t c = e.first_child; c != kNone; c = tree_.nodes[c].next_sibling) {
      total += tree_.nodes[c].visits + 1ULL;
    }
    if (total == 0) return kNone;
    std::uint64_t u = rng.below(total);
    for (std::uint32_t c = e.first_child;; c = tree_.nodes[c].next_sibling) {
      const std::uint64_t w = tree_.nodes[c].visits + 1ULL;
      if (u < w) return c;
      u -= w;
    }
  }

  void simulate(int max_depth, bn::Rng& rng) {
    std::uint32_t node = 0;
    int depth = 0;
    std::size_t n = 0;
    double leaf = 0.0;
    const auto actions = static_cast<std::size_t>(num_actions_);
    while (true) {
      const int a = select_action(node, rng);
      const auto step = model_->step(state_, action_at(*model_, a), rng);
      path_[n++] = PathStep{node, static_cast<std::uint32_t>(a), static_cast<double>(step.reward)};
      ++depth;
      if (static_cast<bool>(step.terminal) || depth >= max_depth) break;
      const std::size_t entry = static_cast<std::size_t>(node) * actions + a;
      const Observation& observation = step.observation;  // converts if the field's type differs
      const std::uint64_t key = observation_key(*model_, observation);
      std::uint32_t child = tree_.find_child(entry, key, observation);
      if (child == kNone && options_.observation_widening > 0.0 && !may_widen(entry)) {
        child = draw_child(entry, rng);
      }
      if (child == kNone) {
        if (tree_.nodes.size() < node_cap_) tree_.add_child(entry, key, &observation);
        leaf = rollout(depth, max_depth, rng);
        break;
      }
      node = child;
    }
    double ret = leaf;
    while (n > 0) {
      const PathStep& p = path_[--n];
      ret = p.reward + discount_ * ret;
      Entry& e = tree_.entries[static_cast<std::size_t>(p.node) * actions + p.action];
      ++e.visits;
      e.value += (ret - e.value) / static_cast<double>(e.visits);
      ++tree_.nodes[p.node].visits;
    }
  }

  SearchResult result(std::int64_t done, bn::Rng& rng) const {
    SearchResult r;
    r.simulations = done;
    r.root_visits = tree_.nodes[0].visits;
    r.nodes = tree_.nodes.size();
    r.visits.resize(static_cast<std::size_t>(num_actions_));
    r.values.resize(static_cast<std::size_t>(num_actions_));
    double best = -std::numeric_limits<double>::infinity();
    int pick = -1;
    std::uint64_t ties = 0;
    for (int a = 0; a < num_actions_; ++a) {
      const Entry& e = tree_.entries[static_cast<std::size_t>(a)];
      r.visits[static_cast<std::size_t>(a)] = e.visits;
      r.values[static_cast<std::size_t>(a)] = e.visits > 0 ? e.value : 0.0;
      if (e.visits == 0) continue;
      if (e.value > best) {
        best = e.value;
        pick = a;
        ties = 1;
      } else if (e.value == best && rng.below(++ties) == 0) {
        pick = a;
      }
    }
    if (pick < 0) {
      r.action = static_cast<int>(rng.below(static_cast<std::uint64_t>(num_actions_)));
      r.value = 0.0;
    } else {
      r.action = pick;
      r.value = best;
    }
    return r;
  }

  // Copies the subtree under `root` into the spare arena (breadth first) and swaps the arenas.
  void copy_subtree(std::uint32_t root) {
    spare_.clear();
    spare_.num_actions = num_actions_;
    old_ids_.clear();
    const auto actions = static_cast<std::size_t>(num_actions_);
    auto copy_node = [&](std::uint32_t old) {
      const Observation* o = nullptr;
      if constexpr (!kExactKeys) o = &tree_.observations[old];
      const std::uint32_t id = spare_.push_node(tree_.nodes[old].key, o);
      spare_.nodes[id].visits = tree_.nodes[old].visits;
      for (std::size_t a = 0; a < actions; ++a) {
        const Entry& from = tree_.entries[old * actions + a];
        Entry& to = spare_.entries[id * actions + a];
        to.value = from.value;
        to.visits = from.visits;
      }
      old_ids_.push_back(old);
      return id;
    };
    copy_node(root);
    for (std::size_t i = 0; i < spare_.nodes.size(); ++i) {
      const std::uint32_t old = old_ids_[i];
      for (std::size_t a = 0; a < actions; ++a) {
        for (std::uint32_t c = tree_.entries[old * actions + a].first_child; c != kNone;
             c = tree_.nodes[c].next_sibling) {
          const std::uint32_t id = copy_node(c);
          // Link id under (i, a): same bookkeeping as add_child, without pushing a new node.
          Entry& e = spare_.entries[i * actions + a];
          if (e.first_child == kNone) {
            e.first_child = id;
          } else {
            spare_.nodes[e.last_child].next_sibling = id;
          }
          e.last_child = id;
          ++e.num_children;
          if (e.num_children == kListLimit + 1) {
            for (std::uint32_t k = e.first_child; k != kNone; k = spare_.nodes[k].next_sibling) {
              spare_.index_insert(i * actions + a, spare_.nodes[k].key, k);
            }
          } else if (e.num_children > kListLimit + 1) {
            spare_.index_insert(i * actions + a, spare_.nodes[id].key, id);
          }
        }
      }
    }
    std::swap(tree_, spare_);
    spare_.clear();
  }

  const Model* model_;
  Rollout rollout_;
  int num_actions_;
  PomcpOptions options_;
  double discount_ = 1.0;
  double exploration_ = 1.0;
  std::size_t node_cap_ = kMaxNodes;
  Tree tree_{};
  Tree spare_{};
  State state_{};
  std::vector<PathStep> path_;
  std::vector<std::uint32_t> old_ids_;
};

}  // namespace fbrl::planning
