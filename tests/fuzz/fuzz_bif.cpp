// libFuzzer target: the BIF reader. Every input is either rejected with an fbrl::Error or read
// into a network that writes back and reads again to the same network.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fbrl/bn/error.hpp"
#include "fbrl/bn/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fbrl::bn::BayesNet net;
  try {
    net = fbrl::bn::parse_bif(text, "fuzz.bif");
  } catch (const fbrl::Error&) {
    return 0;  // a typed rejection
  }
  std::string written;
  try {
    written = fbrl::bn::to_bif(net);
  } catch (const fbrl::InvalidArgument&) {
    return 0;  // a name BIF cannot express (empty, or with a double quote)
  }
  const fbrl::bn::BayesNet back = fbrl::bn::parse_bif(written, "written.bif");
  if (!(back.network == net.network) || !(back.space == net.space) || back.name != net.name) {
    std::abort();  // the writer and the reader disagree
  }
  return 0;
}
