#pragma once
// Argument helpers shared by the kinegrad CLI's commands (tools/cmd_*.cpp).

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "kinegrad/errors.hpp"

namespace kinegrad_cli {

/// Bad usage (exit code 2).
struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline std::vector<double> numbers(const std::string& text, const std::string& option, long expected = -1) {
  std::vector<double> out;
  size_t start = 0;
  while (!text.empty()) {
    const size_t comma = text.find(',', start);
    const std::string tok = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (tok.empty() || !end || *end != '\0' || !std::isfinite(v))
      throw Usage(option + ": '" + tok + "' is not a finite number");
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (expected >= 0 && static_cast<long>(out.size()) != expected)
    throw Usage(option + ": expected " + std::to_string(expected) + " values, got " + std::to_string(out.size()));
  return out;
}

inline int positiveInt(const std::string& text, const std::string& option, int lo, int hi) {
  const std::vector<double> v = numbers(text, option, 1);
  if (v[0] != std::floor(v[0]) || v[0] < lo || v[0] > hi)
    throw Usage(option + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                text + "'");
  return static_cast<int>(v[0]);
}

inline bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// argv[1..] with "--opt=value" split into "--opt", "value".
inline std::vector<std::string> splitArgs(int argc, char** argv) {
  std::vector<std::string> a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    const size_t eq = s.find('=');
    if (s.rfind("--", 0) == 0 && eq != std::string::npos) {
      a.push_back(s.substr(0, eq));
      a.push_back(s.substr(eq + 1));
    } else {
      a.push_back(s);
    }
  }
  return a;
}

/// Runs a subcommand: usage errors and unknown names exit 2, every other error 1, each as one
/// line "kinegrad NAME: error: ..." on stderr.
template <class Run>
int runSubcommand(const char* name, Run&& run, int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const Usage& e) {
    std::cerr << "kinegrad " << name << ": error: " << e.what() << "\n";
    return 2;
  } catch (const kinegrad::LookupError& e) {
    std::cerr << "kinegrad " << name << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::string msg = e.what();
    for (char& c : msg)
      if (c == '\n') c = ' ';
    std::cerr << "kinegrad " << name << ": error: " << msg << "\n";
    return 1;
  }
}

}  // namespace kinegrad_cli
