// libFuzzer harness: the image readers (8-bit PNG at 1..4 channels, 16-bit PNG, float PFM).
// The first byte picks the reader; the rest is the file.
#include "fuzz_common.hpp"

#include "kinegrad/io/image.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::vector<std::uint8_t> bytes = kgfuzz::asBytes(data + 1, size - 1);
  kgfuzz::expectCleanRefusal([&] {
    switch (data[0] % 6) {
      case 0: kinegrad::io::decodePng16(bytes, "fuzz.png"); break;
      case 1: kinegrad::io::decodeDepthPfm(bytes, "fuzz.pfm"); break;
      default: kinegrad::io::decodePng(bytes, "fuzz.png", data[0] % 6 - 1); break;  // 1..4 channels
    }
  });
  return 0;
}
