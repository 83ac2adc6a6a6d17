#pragma once
// Paths into the source and build trees (KINEGRAD_SOURCE_DIR and
// KINEGRAD_BINARY_DIR come from tests/CMakeLists.txt) and whole-file reads.

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace kgtest {

/// `relative` below the source tree, e.g. sourcePath("data/robots/iiwa14.urdf").
inline std::string sourcePath(const std::string& relative) { return std::string(KINEGRAD_SOURCE_DIR) + "/" + relative; }

/// A URDF fixture of tests/support/urdf/ ("planar2.urdf", "real/ur10_like.urdf").
inline std::string urdfFixture(const std::string& name) { return sourcePath("tests/support/urdf/" + name); }

/// A scratch file name in the build tree (tests clean up after themselves).
inline std::string scratchPath(const std::string& name) { return std::string(KINEGRAD_BINARY_DIR) + "/" + name; }

/// The iiwa14 and the small fixtures, as paths.
inline std::vector<std::string> fixtureRobots() {
  return {sourcePath("data/robots/iiwa14.urdf"), urdfFixture("planar2.urdf"), urdfFixture("tree_gripper.urdf"),
          urdfFixture("oblique_prismatic.urdf")};
}

/// The real-world-style URDFs of tests/support/urdf/real/, as file names.
inline const std::vector<std::string>& realRobots() {
  static const std::vector<std::string> names{"ur10_like.urdf", "panda_like.urdf", "tiago_like.urdf",
                                              "kinova_robotiq.urdf", "baxter_like.urdf"};
  return names;
}

inline std::string realRobotPath(const std::string& name) { return urdfFixture("real/" + name); }

/// The whole file (empty if it cannot be read).
inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Writes `bytes` to `path` (replacing it).
inline void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

/// An empty scratch folder test_tmp/<name> in the build tree (removed and re-created).
inline std::filesystem::path freshScratchFolder(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(KINEGRAD_BINARY_DIR) / "test_tmp" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline bool fileExists(const std::string& path) { return std::ifstream(path).good(); }

}  // namespace kgtest
