#include "fbrl/bn/random.hpp"

namespace fbrl::bn {}
