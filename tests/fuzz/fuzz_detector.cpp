// libFuzzer harness: the detector file (io/detector_file.hpp): configuration tensor, size
// checks against the file length, then the weights.
#include "fuzz_common.hpp"

#include "kinegrad/io/detector_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  kgfuzz::expectCleanRefusal([&] { kinegrad::io::detectorFromBytes("fuzz.kgd", kgfuzz::asBytes(data, size)); });
  return 0;
}
