#pragma once
// Saving and loading learned virtual links: a small, versioned text format.
//
//   kinegrad_virtual_links 1
//   parent_link iiwa_link_ee
//   points 3
//   virtual_0 0.1 0 0.05
//   virtual_1 ...
//   covariance 9            (0 when unknown; then 9 rows of 9 numbers)
//   ...
//   end
//
// Numbers are written with 17 significant digits (exact round trip). Writing
// is atomic (kinegrad/detail/atomic_file.hpp), so a crash never leaves a
// half-written file. Any problem when loading (missing
// file, wrong magic or version, bad or missing numbers, sizes that disagree,
// trailing junk) is a FileError naming the file, the line and the problem.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <unordered_set>

#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/detail/read_file.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad {
namespace io {

constexpr int kVirtualLinksFileVersion = 1;

inline std::string virtualLinksToString(const schema::VirtualLinks& links) {
  links.validate("saveVirtualLinks");
  KINEGRAD_CHECK(links.parent_link.find_first_of(" \t\r\n") == std::string::npos, ValueError,
                 "saveVirtualLinks: parent link name '", links.parent_link, "' contains whitespace");
  std::ostringstream os;
  os << std::setprecision(17);
  os << "kinegrad_virtual_links " << kVirtualLinksFileVersion << "\n";
  os << "parent_link " << links.parent_link << "\n";
  os << "points " << links.size() << "\n";
  for (int k = 0; k < links.size(); ++k) {
    const std::string n = links.name(k);
    KINEGRAD_CHECK(!n.empty() && n.find_first_of(" \t\r\n") == std::string::npos, ValueError,
                   "saveVirtualLinks: point name '", n, "' is empty or contains whitespace");
    os << n << " " << links.phi(0, k) << " " << links.phi(1, k) << " " << links.phi(2, k) << "\n";
  }
  os << "covariance " << links.covariance.rows() << "\n";
  for (Eigen::Index r = 0; r < links.covariance.rows(); ++r) {
    for (Eigen::Index c = 0; c < links.covariance.cols(); ++c) os << (c ? " " : "") << links.covariance(r, c);
    os << "\n";
  }
  os << "end\n";
  return os.str();
}

/// Parses the text format; `source` names the text in error messages.
inline schema::VirtualLinks virtualLinksFromString(const std::string& text, const std::string& source = "<string>") {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    // Text quoted from a binary file may hold NUL and control bytes: escape them, so that the
    // message is one printable line and not cut at the first NUL.
    std::string clean;
    for (const char ch : what) {
      const auto u = static_cast<unsigned char>(ch);
      if (u < 0x20 || u == 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\x%02x", u);
        clean += buf;
      } else {
        clean += ch;
      }
    }
    KINEGRAD_THROW(FileError, "virtual links file '", source, "', line ", line_no, ": ", clean);
  };
  auto next = [&](const char* expecting) -> std::istringstream {
    if (!std::getline(in, line)) {
      ++line_no;
      fail(std::string("unexpected end of file, expected ") + expecting);
    }
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return std::istringstream(line);
  };
  auto number = [&](std::istringstream& ls, const char* what) {
    std::string tok;
    if (!(ls >> tok)) fail(std::string("missing number (") + what + ")");
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') fail(std::string("'") + tok + "' is not a number (" + what + ")");
    if (!std::isfinite(v)) fail(std::string("non-finite number '") + tok + "' (" + what + ")");
    return v;
  };
  auto noTrailing = [&](std::istringstream& ls) {
    std::string extra;
    if (ls >> extra) fail("unexpected extra text '" + extra + "'");
  };
  auto count = [&](std::istringstream& ls, const char* what) {
    std::string tok;
    if (!(ls >> tok)) fail(std::string("missing count (") + what + ")");
    char* end = nullptr;
    const long v = std::strtol(tok.c_str(), &end, 10);
    if (end == tok.c_str() || *end != '\0' || v < 0 || v > 100000)
      fail(std::string("'") + tok + "' is not a valid count (" + what + ")");
    return static_cast<int>(v);
  };

  schema::VirtualLinks links;
  {
    auto ls = next("the header");
    std::string magic;
    ls >> magic;
    if (magic != "kinegrad_virtual_links")
      fail("not a kinegrad virtual links file (expected header 'kinegrad_virtual_links <version>', got '" +
           line.substr(0, 60) + "')");
    const int version = count(ls, "version");
    if (version != kVirtualLinksFileVersion)
      fail("unsupported version " + std::to_string(version) + " (this kinegrad reads version " +
           std::to_string(kVirtualLinksFileVersion) + ")");
    noTrailing(ls);
  }
  {
    auto ls = next("'parent_link <name>'");
    std::string key;
    ls >> key >> links.parent_link;
    if (key != "parent_link" || links.parent_link.empty()) fail("expected 'parent_link <name>', got '" + line + "'");
    noTrailing(ls);
  }
  int K = 0;
  {
    auto ls = next("'points <K>'");
    std::string key;
    ls >> key;
    if (key != "points") fail("expected 'points <K>', got '" + line + "'");
    K = count(ls, "points");
    if (K == 0) fail("the file has no points");
    // Sizes are checked against the text before anything is allocated: a point line has at
    // least 8 characters ("n 0 0 0\n").
    if (static_cast<std::uint64_t>(K) * 8 > text.size())
      fail("'points " + std::to_string(K) + "' cannot fit in a file of " + std::to_string(text.size()) + " bytes");
    noTrailing(ls);
  }
  links.phi.resize(3, K);
  std::unordered_set<std::string> names;  // linear-time duplicate check
  for (int k = 0; k < K; ++k) {
    auto ls = next("a point line '<name> x y z'");
    std::string name;
    ls >> name;
    if (name.empty()) fail("expected a point line '<name> x y z'");
    if (!names.insert(name).second) fail("duplicate point name '" + name + "'");
    links.names.push_back(name);
    for (int c = 0; c < 3; ++c) {
      links.phi(c, k) = number(ls, "point coordinate");
      if (std::abs(links.phi(c, k)) > 1e6) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.6g", links.phi(c, k));
        fail("point '" + name + "' has a coordinate of " + buf + " m; at most 1e6 m is accepted");
      }
    }
    noTrailing(ls);
  }
  {
    auto ls = next("'covariance <n>'");
    std::string key;
    ls >> key;
    if (key != "covariance") fail("expected 'covariance <n>', got '" + line + "'");
    const int n = count(ls, "covariance size");
    if (n != 0 && n != 3 * K)
      fail("covariance size " + std::to_string(n) + " does not match the points: expected 0 or " +
           std::to_string(3 * K));
    noTrailing(ls);
    // n rows of n numbers need at least 2 n^2 characters.
    if (static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(n) * 2 > text.size())
      fail("'covariance " + std::to_string(n) + "' cannot fit in a file of " + std::to_string(text.size()) + " bytes");
    links.covariance.resize(n, n);
    for (int r = 0; r < n; ++r) {
      auto row = next("a covariance row");
      for (int c = 0; c < n; ++c) links.covariance(r, c) = number(row, "covariance entry");
      noTrailing(row);
    }
    // A covariance is symmetric with non-negative variances (to rounding of the 17 digits written).
    const double scale = n > 0 ? links.covariance.cwiseAbs().maxCoeff() : 0.0;
    for (int r = 0; r < n; ++r) {
      if (links.covariance(r, r) < 0)
        fail("the covariance has a negative variance at (" + std::to_string(r) + ", " + std::to_string(r) + ")");
      for (int c = r + 1; c < n; ++c)
        if (std::abs(links.covariance(r, c) - links.covariance(c, r)) > 1e-9 * scale)
          fail("the covariance is not symmetric: entries (" + std::to_string(r) + ", " + std::to_string(c) + ") and (" +
               std::to_string(c) + ", " + std::to_string(r) + ") differ");
    }
  }
  {
    auto ls = next("'end'");
    std::string key;
    ls >> key;
    if (key != "end") fail("expected 'end', got '" + line + "'");
    noTrailing(ls);
  }
  std::string rest;
  while (std::getline(in, rest)) {
    ++line_no;
    if (rest.find_first_not_of(" \t\r") != std::string::npos) fail("unexpected text after 'end'");
  }
  return links;
}

/// Writes atomically. Throws IoError if it cannot.
inline void saveVirtualLinks(const std::string& path, const schema::VirtualLinks& links) {
  const std::string text = virtualLinksToString(links);
  kinegrad::detail::removeStaleTemporaries(path);  // left by a killed earlier save
  kinegrad::detail::writeFileAtomic(path, text, "saveVirtualLinks(" + path + ")");
}

inline schema::VirtualLinks loadVirtualLinks(const std::string& path) {
  return virtualLinksFromString(kinegrad::detail::readRegularFile(path, "loadVirtualLinks(" + path + ")"), path);
}

}  // namespace io
}  // namespace kinegrad
