#include "fbrl/bn/dataset.hpp"

#include <string>

#include "fbrl/bn/error.hpp"

namespace fbrl::bn {

void Dataset::add_row(std::span<const int> r) {
  if (static_cast<int>(r.size()) != space.num_variables()) {
    throw InvalidArgument("row of width " + std::to_string(r.size()) + " for a dataset of " +
                          std::to_string(space.num_variables()) + " columns");
  }
  for (int i = 0; i < space.num_variables(); ++i) {
    if (r[i] < 0 || r[i] >= space.cardinality(i)) {
      throw InvalidArgument("value " + std::to_string(r[i]) + " out of range for column '" +
                            space.variable(i).name + "' (cardinality " +
                            std::to_string(space.cardinality(i)) + ")");
    }
  }
  values.insert(values.end(), r.begin(), r.end());
}

}  // namespace fbrl::bn
