// Replay driver for the fuzz harnesses, built with the normal compiler (no libFuzzer): runs
// every file of the given corpus folders (or files) through the harness it is linked with.
// Exit 0 when all were handled (accepted, or refused with a kinegrad::Error); 1 when a harness
// let another exception escape; a crash or sanitizer report fails the process itself. CTest
// runs it on tests/fuzz/corpus/<parser>/, so every CI build re-checks every input that ever
// failed.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i) {
    const fs::path p(argv[i]);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) files.push_back(e.path());
    } else {
      files.push_back(p);
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "replay: no corpus files given\n");
    return 1;
  }
  int failures = 0;
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::vector<char> raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::vector<std::uint8_t> bytes(raw.begin(), raw.end());
    try {
      static const std::uint8_t empty = 0;
      LLVMFuzzerTestOneInput(bytes.empty() ? &empty : bytes.data(), bytes.size());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "replay: %s: non-kinegrad exception: %s\n", f.string().c_str(), e.what());
      ++failures;
    } catch (...) {
      std::fprintf(stderr, "replay: %s: unknown exception\n", f.string().c_str());
      ++failures;
    }
  }
  std::printf("replay: %zu input(s), %d failure(s)\n", files.size(), failures);
  return failures == 0 ? 0 : 1;
}
