// libFuzzer target: the CSV dataset reader. Every input is either rejected with an fbrl::Error or
// read into a dataset that writes back and reads again (against its own schema) to the same values.
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string_view>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fbrl::bn::Dataset d;
  try {
    d = fbrl::bn::parse_csv(text, "fuzz.csv");
  } catch (const fbrl::Error&) {
    return 0;
  }
  std::ostringstream os;
  fbrl::bn::write_csv(os, d);
  const fbrl::bn::Dataset back = fbrl::bn::parse_csv(os.str(), "written.csv", &d.space);
  if (back.values != d.values) std::abort();
  // Reading against a schema must also reject only with typed errors.
  try {
    (void)fbrl::bn::parse_csv(text, "fuzz.csv", &d.space);
  } catch (const fbrl::Error&) {
  }
  return 0;
}
