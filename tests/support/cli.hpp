#pragma once
// Runs the built `kinegrad` binary. Its path comes from CMake
// (KINEGRAD_TEST_CLI = $<TARGET_FILE:kinegrad_cli>, tests/CMakeLists.txt), only
// when the CLI target exists; test_cli.cpp reports its tests as skipped
// otherwise. A configured binary that is missing is a failure.
//
//   const kgtest::CliResult r = kgtest::runCli("fk robot.urdf --q 0,1");   // args go through /bin/sh
//   CHECK(r.code == 0);

#if !defined(KINEGRAD_TEST_CLI)
#error "support/cli.hpp needs KINEGRAD_TEST_CLI (the kinegrad binary's path, set by tests/CMakeLists.txt)"
#endif

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "support/files.hpp"

namespace kgtest {

struct CliResult {
  int code = -1;  ///< exit code; -1 if the process did not exit normally
  std::string out, err;
};

inline std::string cliPath() { return KINEGRAD_TEST_CLI; }

/// `kinegrad <args>` with stdout and stderr captured (through scratch files in the build tree).
inline CliResult runCli(const std::string& args) {
  REQUIRE(fileExists(cliPath()));  // configured, so it must be built (tests depend on kinegrad_cli)
  static int counter = 0;
  const std::string base = scratchPath("test_cli_" + std::to_string(::getpid()) + "_" + std::to_string(++counter));
  const std::string cmd = "'" + cliPath() + "' " + args + " >'" + base + ".out' 2>'" + base + ".err'";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = readFile(base + ".out");
  r.err = readFile(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

/// `sep`-separated values with round-trip precision (for --q).
inline std::string joined(const Eigen::VectorXd& q, const std::string& sep = ",") {
  std::string s;
  char buf[64];
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", q[i]);
    s += (i ? sep : "") + std::string(buf);
  }
  return s;
}

}  // namespace kgtest
