// Links fbrl::bn alone.
#include <cstdio>

#include "fbrl/bn/random.hpp"

int main() {
  fbrl::bn::Rng rng(7);
  std::printf("consumer_bn: %.6f\n", rng.uniform());
  return 0;
}
