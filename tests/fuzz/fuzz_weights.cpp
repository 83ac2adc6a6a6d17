// libFuzzer harness: the weight-file decoder (io/weights_file.hpp) against a fixed two-tensor
// model; after a FileError the parameters must be unchanged.
#include "fuzz_common.hpp"

#include <cstdlib>

#include "kinegrad/io/weights_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  kinegrad::nn::Parameter<float> kernel("net/kernel", {3, 2}, true), bias("net/bias", {2}, false);
  kernel.value.setConstant(7.0f);
  bias.value.setConstant(-7.0f);
  const kinegrad::nn::ParameterList<float> params{&kernel, &bias};
  try {
    kinegrad::io::decodeWeights("fuzz.kgw", kgfuzz::asBytes(data, size), params);
  } catch (const kinegrad::Error&) {
    if (!(kernel.value.array() == 7.0f).all() || !(bias.value.array() == -7.0f).all()) std::abort();
  }
  return 0;
}
