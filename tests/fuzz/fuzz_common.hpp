#pragma once
// Shared by the fuzz harnesses (tests/fuzz/fuzz_<parser>.cpp). Each harness defines
// LLVMFuzzerTestOneInput: it feeds the bytes to one parser and swallows kinegrad::Error (the
// parser's clear, catchable refusal). Anything else escapes: a std::exception that is not a
// kinegrad::Error (std::bad_alloc, nlohmann::json::exception, std::out_of_range ...) aborts
// the libFuzzer run and fails the replay driver (replay_main.cpp); a crash or sanitizer report
// fails both.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"

namespace kgfuzz {

/// Runs `f` and ignores kinegrad errors; everything else propagates.
template <class F>
void expectCleanRefusal(F&& f) {
  try {
    f();
  } catch (const kinegrad::Error&) {
  }
}

inline std::string asString(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}
inline std::vector<std::uint8_t> asBytes(const std::uint8_t* data, std::size_t size) {
  return std::vector<std::uint8_t>(data, data + size);
}

}  // namespace kgfuzz
