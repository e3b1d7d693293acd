// Links fbrl::planning (and through it fbrl::inference and fbrl::bn).
#include <cstdio>

#include "fbrl/planning/agent.hpp"

int main() {
  fbrl::planning::AgentStats stats;
  std::printf("consumer_planning: %lld\n", static_cast<long long>(stats.reinvigorations));
  return 0;
}
