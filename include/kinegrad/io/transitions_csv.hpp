#pragma once
// The CSV file of joint-space transitions (θ_t, u_t, θ_{t+1}) of
// data/transition.hpp: a header "theta_<joint>,…,u_<joint>,…,theta_next_<joint>,…"
// and one line per transition, numbers with 17 significant digits (exact round
// trip). Core only (no third-party library). Written atomically; reading
// errors are FileError naming the line (IoError when the file cannot be read).

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "kinegrad/data/transition.hpp"
#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/detail/read_file.hpp"
#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace io {

/// Writes transitions as CSV: a header "theta_<joint>,…,u_<joint>,…,theta_next_<joint>,…"
/// and one line per transition, numbers with 17 significant digits (exact round trip).
inline void writeTransitionsCsv(const std::string& path, const std::vector<Transition>& transitions,
                                const std::vector<std::string>& joint_names) {
  const size_t nq = joint_names.size();
  std::ostringstream os;
  const char* prefixes[3] = {"theta_", "u_", "theta_next_"};
  bool first = true;
  for (const char* p : prefixes)
    for (const auto& n : joint_names) {
      KINEGRAD_CHECK(n.find(',') == std::string::npos && n.find('\n') == std::string::npos, ValueError,
                     "writeTransitionsCsv: joint name '", n, "' contains a comma or newline");
      os << (first ? "" : ",") << p << n;
      first = false;
    }
  os << "\n";
  char buf[40];
  for (size_t i = 0; i < transitions.size(); ++i) {
    const Transition& t = transitions[i];
    KINEGRAD_CHECK(static_cast<size_t>(t.theta.size()) == nq && static_cast<size_t>(t.u.size()) == nq &&
                       static_cast<size_t>(t.theta_next.size()) == nq,
                   SizeError, "writeTransitionsCsv: transition ", i, ": expected ", nq, " values per vector");
    first = true;
    for (const Eigen::VectorXd* v : {&t.theta, &t.u, &t.theta_next})
      for (size_t j = 0; j < nq; ++j) {
        const double x = (*v)[static_cast<Eigen::Index>(j)];
        KINEGRAD_CHECK(std::isfinite(x), ValueError, "writeTransitionsCsv: transition ", i, " has a non-finite value");
        std::snprintf(buf, sizeof buf, "%.17g", x);
        os << (first ? "" : ",") << buf;
        first = false;
      }
    os << "\n";
  }
  kinegrad::detail::removeStaleTemporaries(path);  // left by a killed earlier save
  kinegrad::detail::writeFileAtomic(path, os.str());
}

/// Reads a transitions CSV; FileError naming the line for a wrong column count or a bad/NaN number.
inline std::vector<Transition> readTransitionsCsv(const std::string& path,
                                                          std::vector<std::string>* joint_names = nullptr) {
  std::istringstream in(kinegrad::detail::readRegularFile(path));
  std::string line;
  KINEGRAD_CHECK(static_cast<bool>(std::getline(in, line)), FileError, path, ":1: empty file, expected a header");
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) header.push_back(cell);
  }
  KINEGRAD_CHECK(!header.empty() && header.size() % 3 == 0, FileError, path, ":1: header has ", header.size(),
                 " columns, expected 3 · (number of joints)");
  const size_t nq = header.size() / 3;
  std::vector<std::string> names;
  for (size_t j = 0; j < nq; ++j) {
    KINEGRAD_CHECK(header[j].rfind("theta_", 0) == 0 && header[nq + j] == "u_" + header[j].substr(6) &&
                       header[2 * nq + j] == "theta_next_" + header[j].substr(6),
                   FileError, path, ":1: header column ", j + 1, ": expected theta_<joint>, u_<joint>, theta_next_<joint>");
    names.push_back(header[j].substr(6));
  }
  std::vector<Transition> out;
  for (size_t lineno = 2; std::getline(in, line); ++lineno) {
    if (line.empty()) continue;
    std::vector<double> vals;
    size_t start = 0;
    for (;;) {
      const size_t comma = line.find(',', start);
      const std::string cell = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      KINEGRAD_CHECK(!cell.empty() && end && *end == '\0', FileError, path, ":", lineno, ": column ", vals.size() + 1,
                     ": '", cell, "' is not a number");
      KINEGRAD_CHECK(std::isfinite(v), FileError, path, ":", lineno, ": column ", vals.size() + 1,
                     ": value is not finite (", cell, ")");
      vals.push_back(v);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    KINEGRAD_CHECK(vals.size() == 3 * nq, FileError, path, ":", lineno, ": expected ", 3 * nq, " values, got ",
                   vals.size());
    Transition t;
    t.theta = Eigen::Map<const Eigen::VectorXd>(vals.data(), static_cast<Eigen::Index>(nq));
    t.u = Eigen::Map<const Eigen::VectorXd>(vals.data() + nq, static_cast<Eigen::Index>(nq));
    t.theta_next = Eigen::Map<const Eigen::VectorXd>(vals.data() + 2 * nq, static_cast<Eigen::Index>(nq));
    out.push_back(std::move(t));
  }
  if (joint_names) *joint_names = names;
  return out;
}

}  // namespace io
}  // namespace kinegrad
