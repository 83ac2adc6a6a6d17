// libFuzzer harness: the data-set index reader (index.json of io/dataset_file.hpp). Image names
// resolve below a folder that does not exist, so every image reference ends in a FileError.
#include "fuzz_common.hpp"

#include "kinegrad/io/dataset_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  kgfuzz::expectCleanRefusal([&] {
    kinegrad::io::detail::readDatasetIndex("/nonexistent-kinegrad-fuzz", "fuzz/index.json",
                                           kgfuzz::asBytes(data, size), kinegrad::io::DatasetReadOptions{});
  });
  return 0;
}
