// libFuzzer harness: the virtual-link text format (io/virtual_links_file.hpp).
#include "fuzz_common.hpp"

#include "kinegrad/io/virtual_links_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  kgfuzz::expectCleanRefusal([&] { kinegrad::io::virtualLinksFromString(kgfuzz::asString(data, size), "fuzz.kgvl"); });
  return 0;
}
