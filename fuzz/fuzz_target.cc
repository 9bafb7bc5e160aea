// A libFuzzer entry point for one harness, chosen at compile time (fuzz/CMakeLists.txt builds one
// binary per harness: keepout_fuzz_<target>).

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz/harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  KEEPOUT_FUZZ_HARNESS(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
