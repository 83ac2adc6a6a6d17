// Hostile inputs and interrupted writes (issue 15): one regression test per bug class that
// fuzzing, SIGKILL and concurrent writers found, plus a kill-during-write and a two-writers
// test for every writer. Expected values are hand-computed (sums of chain offsets, the exact
// versions written), never the code under test.

#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <random>
#include <thread>
#include <vector>

#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/io/weights_file.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "support/random.hpp"
#if defined(KINEGRAD_TEST_CLI)
#include "support/cli.hpp"
#endif

#if defined(KINEGRAD_TEST_HAVE_URDF)
#include "kinegrad/io/urdf.hpp"
#endif
#if defined(KINEGRAD_TEST_HAVE_IO)
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/transitions_csv.hpp"
#endif

#if defined(__unix__)
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#define KG_HOSTILE_HAVE_FORK 1
#endif

#include "support/files.hpp"

using namespace kinegrad;
namespace fs = std::filesystem;

namespace {

fs::path scratchFolder(const std::string& name) { return kgtest::freshScratchFolder("hostile_" + name); }
std::string slurp(const fs::path& p) { return kgtest::readFile(p.string()); }
void spit(const fs::path& p, const std::string& s) { kgtest::writeFile(p.string(), s); }

template <class E = FileError, class F>
void requireError(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
  } catch (const E& e) {
    const std::string what = e.what();
    for (const auto& frag : fragments) {
      INFO("message: " << what);
      CHECK(what.find(frag) != std::string::npos);
    }
    return;
  }
  FAIL("expected an exception mentioning " << fragments.front());
}

/// Every file below `dir` whose name holds ".tmp." (a temporary of writeFileAtomic).
std::vector<std::string> temporariesIn(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path().string());
  return out;
}

/// A chain of `n` links joined by revolute joints about z, each 1 mm above its parent.
std::string chainUrdf(int n) {
  std::string s = "<robot name=\"chain\">\n";
  for (int i = 0; i < n; ++i) s += "<link name=\"l" + std::to_string(i) + "\"/>\n";
  for (int i = 1; i < n; ++i)
    s += "<joint name=\"j" + std::to_string(i) + "\" type=\"revolute\"><parent link=\"l" + std::to_string(i - 1) +
         "\"/><child link=\"l" + std::to_string(i) +
         "\"/><origin xyz=\"0 0 0.001\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" "
         "velocity=\"1\"/></joint>\n";
  return s + "</robot>\n";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Model building (core: no URDF needed)
// ---------------------------------------------------------------------------------------------

TEST_CASE("ModelBuilder normalises a huge axis without overflow", "[hostile][kinematics]") {
  ModelBuilder<double> b("big_axis");
  b.addLink("a").addLink("b");
  b.addJoint("j", JointType::Revolute, "a", "b", RigidTransform<double>(), Eigen::Vector3d(1e200, 0, 0), -3, 3);
  const Model<double> m = b.build();
  CHECK(m.joint(0).axis == Eigen::Vector3d(1, 0, 0));
  // Rotation by π/2 about x maps y to z (hand-computed).
  Data<double> d(m);
  forwardKinematics(m, d, Eigen::VectorXd::Constant(1, kPi / 2));
  const Eigen::Vector3d y_rotated = d.world_T_link[1].R * Eigen::Vector3d::UnitY();
  CHECK(y_rotated.isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
}

TEST_CASE("ModelBuilder reports two parents without reading index -1", "[hostile][kinematics]") {
  ModelBuilder<double> b("two_parents");
  b.addLink("a").addLink("b").addLink("c");
  b.addJoint("ac", JointType::Fixed, "a", "c", RigidTransform<double>());
  b.addJoint("bc", JointType::Fixed, "b", "c", RigidTransform<double>());
  requireError([&] { b.build(); }, {"link 'c' has two parents", "'ac'", "'bc'"});
}

TEST_CASE("a 10 000-joint mimic chain resolves in linear time", "[hostile][kinematics]") {
  // j1 is independent; j(k) mimics j(k-1) with multiplier 1 and offset 0.001, so
  // j(k) = q + 0.001 (k - 1) (hand-computed).
  const int n = 10000;
  ModelBuilder<double> b("mimic_chain");
  for (int i = 0; i <= n; ++i) b.addLink("l" + std::to_string(i));
  for (int k = n; k >= 1; --k) {  // reverse order: the deepest mimic is declared first
    JointSpec<double> s;
    s.name = "j" + std::to_string(k);
    s.type = JointType::Continuous;
    s.parent = "l" + std::to_string(k - 1);
    s.child = "l" + std::to_string(k);
    if (k > 1) {
      s.mimic_of = "j" + std::to_string(k - 1);
      s.offset = 0.001;
    }
    b.addJoint(s);
  }
  const Model<double> m = b.build();
  CHECK(m.nq() == 1);
  const auto& last = m.joint(m.jointIndex("j" + std::to_string(n)));
  CHECK(last.mimic_of == "j1");
  CHECK(last.multiplier == 1.0);
  CHECK(last.offset == Approx(0.001 * (n - 1)).epsilon(1e-12));
}

// ---------------------------------------------------------------------------------------------
// URDF
// ---------------------------------------------------------------------------------------------
#if defined(KINEGRAD_TEST_HAVE_URDF)

namespace {
std::string oneJoint(const std::string& joint_inner, const std::string& link_inner = "") {
  return "<robot name=\"r\"><link name=\"a\">" + link_inner +
         "</link><link name=\"b\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>" +
         joint_inner + "</joint></robot>";
}
const std::string kLimit = "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>";
}  // namespace

TEST_CASE("URDF numbers are bounded in magnitude: no overflow to a silently wrong model", "[hostile][urdf]") {
  // 1e200: its squared norm overflows; it used to be stored as the axis (0, 0, 0).
  requireError([] { loadUrdfString(oneJoint("<axis xyz=\"1e200 0 0\"/>" + kLimit), "big_axis"); },
               {"big_axis", "<axis>", "1e200", "too large"});
  requireError([] { loadUrdfString(oneJoint("<origin xyz=\"0 0 1.797e308\"/>" + kLimit), "big_origin"); },
               {"big_origin", "<origin>", "too large"});
  requireError([] { loadUrdfString(oneJoint("<limit lower=\"-1e13\" upper=\"1\" effort=\"1\" velocity=\"1\"/>"), "l"); },
               {"<limit>", "lower", "too large"});
  requireError(
      [] {
        loadUrdfString(oneJoint(kLimit, "<inertial><mass value=\"1\"/><inertia ixx=\"1e300\" ixy=\"0\" ixz=\"0\" "
                                        "iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>"),
                       "inertia");
      },
      {"<inertia>", "ixx", "too large"});
  // At the bound a number is still accepted, and an unnormalised axis is normalised.
  const Model<double> m = loadUrdfString(oneJoint("<axis xyz=\"0 3e11 4e11\"/>" + kLimit), "ok");
  CHECK(m.joint(0).axis.isApprox(Eigen::Vector3d(0, 0.6, 0.8), 1e-15));
  // The effort and velocity limits never enter the kinematics: robot files that write 1e15 or 1e30
  // for "unlimited" load, with the value kept; an overflow is still an error.
  const Model<double> big = loadUrdfString(
      oneJoint("<limit lower=\"-1\" upper=\"1\" effort=\"1e15\" velocity=\"1e30\"/>"), "unlimited");
  CHECK(big.joint(0).effort_limit == 1e15);
  CHECK(big.joint(0).velocity_limit == 1e30);
  requireError(
      [] { loadUrdfString(oneJoint("<limit lower=\"-1\" upper=\"1\" effort=\"1e999\" velocity=\"1\"/>"), "e"); },
      {"<limit>", "effort", "out of the range of double"});
  // An underflow is a number that rounds to zero (or a subnormal), not an error.
  const Model<double> tiny = loadUrdfString(oneJoint("<origin xyz=\"1e-400 0 0\"/>" + kLimit), "tiny");
  CHECK(tiny.joint(0).parent_T_joint.t.x() == 0.0);
}

TEST_CASE("deeply nested URDF elements are refused before TinyXML recurses", "[hostile][urdf]") {
  for (int depth : {20000, 200000}) {
    std::string open, close;
    for (int i = 0; i < depth; ++i) {
      open += "<x>";
      close += "</x>";
    }
    const std::string xml = "<robot name=\"r\"><link name=\"a\">" + open + close + "</link></robot>";
    requireError([&] { loadUrdfString(xml, "deep"); }, {"deep", "nested more than 100 deep"});
  }
  // Self-closing elements and comments do not count as nesting.
  std::string flat = "<robot name=\"r\"><link name=\"a\"/>";
  for (int i = 0; i < 500; ++i) flat += "<!-- <x> --><gazebo/>";
  CHECK(loadUrdfString(flat + "</robot>", "flat").numLinks() == 1);
}

TEST_CASE("a URDF ending inside a truncated UTF-8 sequence is a FileError", "[hostile][urdf]") {
  // 53 bytes as in the report: the attribute value ends with the first byte of a 4-byte sequence.
  const std::string xml = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\xF0";
  requireError([&] { loadUrdfString(xml, "utf8"); }, {"utf8"});
  requireError([&] { loadUrdfString(std::string("<robot name=\"r\0\"/>", 19), "nul"); }, {"nul", "NUL"});
}

TEST_CASE("a cycle of links cut off from the root is refused before urdfdom", "[hostile][urdf]") {
  const std::string xml =
      "<robot name=\"r\"><link name=\"root\"/><link name=\"p\"/><link name=\"q\"/>"
      "<joint name=\"pq\" type=\"fixed\"><parent link=\"p\"/><child link=\"q\"/></joint>"
      "<joint name=\"qp\" type=\"fixed\"><parent link=\"q\"/><child link=\"p\"/></joint></robot>";
  requireError([&] { loadUrdfString(xml, "cycle"); }, {"cycle", "2 link(s) are not connected", "'root'", "'p'"});
}

TEST_CASE("a 5 000-link URDF chain loads with the hand-computed FK", "[hostile][urdf]") {
  // (100 000 links: scripts/urdf_chain.py and docs/fuzzing.md; TinyXML's parse dominates.)
  const int n = 5000;
  const Model<double> m = loadUrdfString(chainUrdf(n), "chain");
  REQUIRE(m.numLinks() == n);
  REQUIRE(m.nq() == n - 1);
  Data<double> d(m);
  forwardKinematics(m, d, Eigen::VectorXd::Zero(m.nq()));
  // Every joint lifts the next link by 1 mm: the tip is at 0.001 (n - 1).
  const int tip = m.linkIndex("l" + std::to_string(n - 1));
  CHECK(d.world_T_link[tip].t.z() == Approx(0.001 * (n - 1)).epsilon(1e-12));
}

#if defined(KINEGRAD_TEST_CLI)
TEST_CASE("kinegrad info draws siblings with ├─ └─ │ and survives a 15 000-link chain", "[hostile][cli]") {
  const fs::path dir = scratchFolder("info");
  const std::string tree =
      "<robot name=\"t\"><link name=\"base\"/><link name=\"a\"/><link name=\"a1\"/><link name=\"a2\"/>"
      "<link name=\"b\"/>"
      "<joint name=\"ja\" type=\"fixed\"><parent link=\"base\"/><child link=\"a\"/></joint>"
      "<joint name=\"ja1\" type=\"fixed\"><parent link=\"a\"/><child link=\"a1\"/></joint>"
      "<joint name=\"ja2\" type=\"fixed\"><parent link=\"a\"/><child link=\"a2\"/></joint>"
      "<joint name=\"jb\" type=\"fixed\"><parent link=\"base\"/><child link=\"b\"/></joint></robot>";
  spit(dir / "tree.urdf", tree);
  const kgtest::CliResult r = kgtest::runCli("info '" + (dir / "tree.urdf").string() + "'");
  REQUIRE(r.code == 0);
  const std::string expected =
      "tree:\nbase\n"
      "├─ a  (ja, fixed)\n"
      "│  ├─ a1  (ja1, fixed)\n"
      "│  └─ a2  (ja2, fixed)\n"
      "└─ b  (jb, fixed)\n";
  CHECK(r.out.find(expected) != std::string::npos);

  spit(dir / "chain.urdf", chainUrdf(15000));
  const kgtest::CliResult big = kgtest::runCli("info '" + (dir / "chain.urdf").string() + "'");
  REQUIRE(big.code == 0);
  CHECK(big.out.find("[depth 14999] l14999  (j14999, revolute)") != std::string::npos);
  CHECK(big.out.size() < 15000u * 300u);  // linear: the indentation stops growing (it was ~340 MB)
}
#endif

#endif  // KINEGRAD_TEST_HAVE_URDF

// ---------------------------------------------------------------------------------------------
// Virtual links and weights (core)
// ---------------------------------------------------------------------------------------------

TEST_CASE("virtual-link sizes are checked against the text before allocating", "[hostile][schema]") {
  // 33 333 points (~400 KB) make "covariance 99999" consistent with the point count: it used to
  // ask for 99999^2 doubles (80 GB).
  std::string head = "kinegrad_virtual_links 1\nparent_link ee\npoints 33333\n";
  for (int k = 0; k < 33333; ++k) head += "p" + std::to_string(k) + " 0 0 0\n";
  requireError([&] { io::virtualLinksFromString(head + "covariance 99999\n", "cov"); },
               {"cov", "line 33337", "covariance 99999", "cannot fit"});
  requireError([&] { io::virtualLinksFromString("kinegrad_virtual_links 1\nparent_link ee\npoints 100000\n", "pts"); },
               {"pts", "points 100000", "cannot fit"});
  // 50 000 distinct points load (the duplicate check is a hash set), a repeated name is found.
  std::string text = "kinegrad_virtual_links 1\nparent_link ee\npoints 50000\n";
  for (int k = 0; k < 50000; ++k) text += "p" + std::to_string(k) + " " + std::to_string(k) + " 0 0\n";
  const schema::VirtualLinks vl = io::virtualLinksFromString(text + "covariance 0\nend\n", "many");
  REQUIRE(vl.size() == 50000);
  CHECK(vl.phi(0, 49999) == 49999.0);
  const std::string dup = text.substr(0, text.rfind("p49999")) + "p7 1 2 3\ncovariance 0\nend\n";
  requireError([&] { io::virtualLinksFromString(dup, "dup"); }, {"dup", "line 50003", "duplicate point name 'p7'"});
}

TEST_CASE("virtual links: coordinates in range, a covariance that is one, binary text escaped", "[hostile][schema]") {
  const std::string head = "kinegrad_virtual_links 1\nparent_link ee\npoints 1\n";
  // 1e308 m reads as a number but overflows every projection (planning then had a NaN cost).
  requireError([&] { io::virtualLinksFromString(head + "p 1e308 0 0\ncovariance 0\nend\n", "huge"); },
               {"huge", "line 4", "at most 1e6 m"});
  const std::string pt = head + "p 0.1 0 0\ncovariance 3\n";
  requireError([&] { io::virtualLinksFromString(pt + "1 0 0\n0 -1 0\n0 0 1\nend\n", "neg"); },
               {"neg", "negative variance at (1, 1)"});
  requireError([&] { io::virtualLinksFromString(pt + "1 0.5 0\n0 1 0\n0 0 1\nend\n", "asym"); },
               {"asym", "not symmetric", "(0, 1) and (1, 0)"});
  CHECK(io::virtualLinksFromString(pt + "1 0.5 0\n0.5 1 0\n0 0 1\nend\n", "ok").covariance(0, 1) == 0.5);
  // A binary file: its bytes are escaped, and the message is not cut at the NUL.
  try {
    io::virtualLinksFromString(std::string("KGWEIGHT\x01\0\0\0rest", 16), "binary");
    FAIL("a binary file loaded");
  } catch (const FileError& e) {
    const std::string what = e.what();
    CHECK(what.find("KGWEIGHT\\x01\\x00") != std::string::npos);
    CHECK(what.find("rest") != std::string::npos);
  }
  schema::VirtualLinks far;
  far.parent_link = "ee";
  far.phi = Eigen::Matrix3Xd::Constant(3, 1, 2e6);
  CHECK_THROWS_WITH(far.validate("t"), Catch::Contains("at most 1e6 m"));
}

// ---------------------------------------------------------------------------------------------
// Data sets and images
// ---------------------------------------------------------------------------------------------
#if defined(KINEGRAD_TEST_HAVE_IO)

namespace {

/// A 2-sample data set whose every number and pixel encodes `version` (1 or 2).
Dataset versionedDataset(int version) {
  Dataset ds;
  ds.robot_name = "r";
  ds.ee_link = "ee";
  ds.joint_names = {"a", "b"};
  ds.intrinsics = Intrinsics::fromFieldOfView(1.0, 8, 6);
  for (int i = 0; i < 2; ++i) {
    Sample s;
    s.sequence = 0;
    s.frame = i;
    s.time = 0.1 * i;
    s.q = Eigen::Vector2d(version, 10 * version + i);
    s.rgb = RgbImage(8, 6, 3);
    std::fill(s.rgb.pixels.begin(), s.rgb.pixels.end(), static_cast<std::uint8_t>(40 * version + i));
    s.depth = DepthImage(8, 6, 1);
    std::fill(s.depth.pixels.begin(), s.depth.pixels.end(), 0.5f * version);
    ds.samples.push_back(s);
  }
  return ds;
}

/// The version (1 or 2) every part of `ds` agrees on, or 0 for a mix.
int versionOf(const Dataset& ds) {
  if (ds.samples.size() != 2) return 0;
  const int v = static_cast<int>(ds.samples[0].q[0]);
  for (size_t i = 0; i < 2; ++i) {
    const Sample& s = ds.samples[i];
    if (s.q[0] != v || s.q[1] != 10 * v + static_cast<int>(i)) return 0;
    for (std::uint8_t p : s.rgb.pixels)
      if (p != 40 * v + static_cast<int>(i)) return 0;
    for (float d : s.depth.pixels)
      if (d != 0.5f * v) return 0;
  }
  return v;
}

std::string indexWith(const fs::path& dir, const std::string& from, const std::string& to) {
  std::string s = slurp(dir / "index.json");
  const size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

/// A minimal 16-bit greyscale PNG of w x h (zeros), from the library's own encoder.
std::vector<std::uint8_t> png16(int w, int h) {
  std::vector<std::uint16_t> px(static_cast<size_t>(w) * h, 0);
  return io::detail::encodePng16(px.data(), w, h);
}
void putBe32(std::vector<std::uint8_t>& b, size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
/// Recomputes the CRC of the chunk starting at `at` (its length field), as a forger would.
void fixCrc(std::vector<std::uint8_t>& b, size_t at) {
  const std::uint32_t len = io::detail::getBe32(&b[at]);
  putBe32(b, at + 8 + len, io::detail::crc32Table(&b[at + 4], len + 4));
}
/// A PNG: signature, IHDR (w x h, `depth`-bit, colour type `colour`, Adam7 when `interlaced`), a
/// PLTE of `palette` (RGB triples) when it is not empty, one IDAT of `idat`, IEND.
std::vector<std::uint8_t> pngWith(int w, int h, int depth, int colour, const std::vector<std::uint8_t>& idat,
                                  const std::vector<std::uint8_t>& palette = {}, bool interlaced = false) {
  std::vector<std::uint8_t> b = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    const size_t at = b.size();
    b.resize(at + 12 + data.size());
    putBe32(b, at, static_cast<std::uint32_t>(data.size()));
    std::memcpy(&b[at + 4], type, 4);
    if (!data.empty()) std::memcpy(&b[at + 8], data.data(), data.size());
    fixCrc(b, at);
  };
  std::vector<std::uint8_t> ihdr(13, 0);
  for (int i = 0; i < 4; ++i) {
    ihdr[i] = static_cast<std::uint8_t>(std::uint32_t(w) >> (24 - 8 * i));
    ihdr[4 + i] = static_cast<std::uint8_t>(std::uint32_t(h) >> (24 - 8 * i));
  }
  ihdr[8] = static_cast<std::uint8_t>(depth);
  ihdr[9] = static_cast<std::uint8_t>(colour);
  ihdr[12] = interlaced ? 1 : 0;
  chunk("IHDR", ihdr);
  if (!palette.empty()) chunk("PLTE", palette);
  chunk("IDAT", idat);
  chunk("IEND", {});
  return b;
}
/// zlib of `raw` by stb's compressor.
std::vector<std::uint8_t> zlibOf(const std::vector<std::uint8_t>& raw) {
  int n = 0;
  unsigned char* z = stbi_zlib_compress(const_cast<unsigned char*>(raw.data()), static_cast<int>(raw.size()), &n, 6);
  REQUIRE(z != nullptr);
  std::vector<std::uint8_t> out(z, z + n);
  STBIW_FREE(z);
  return out;
}

/// The image data of a palette image of `index` (w x h indices, row-major) at `depth` bits, Adam7
/// passes when `interlaced`, each row filtered with a type drawn from `rng` (the encoder's side of
/// PNG's five filters, written here from the specification).
std::vector<std::uint8_t> paletteRaw(const std::vector<int>& index, int w, int h, int depth, bool interlaced,
                                     std::mt19937& rng) {
  static const int x0[7] = {0, 4, 0, 2, 0, 1, 0}, y0[7] = {0, 0, 4, 0, 2, 0, 1};
  static const int dx[7] = {8, 8, 4, 4, 2, 2, 1}, dy[7] = {8, 8, 8, 4, 4, 2, 2};
  std::vector<std::uint8_t> out;
  for (int p = 0; p < (interlaced ? 7 : 1); ++p) {
    const int sx = interlaced ? x0[p] : 0, sy = interlaced ? y0[p] : 0;
    const int ix = interlaced ? dx[p] : 1, iy = interlaced ? dy[p] : 1;
    const int pw = w > sx ? (w - sx + ix - 1) / ix : 0, ph = h > sy ? (h - sy + iy - 1) / iy : 0;
    if (pw == 0 || ph == 0) continue;
    const int row = (pw * depth + 7) / 8;
    std::vector<int> prev(static_cast<size_t>(row), 0);
    for (int y = 0; y < ph; ++y) {
      std::vector<int> cur(static_cast<size_t>(row), 0);
      for (int x = 0; x < pw; ++x)
        cur[static_cast<size_t>(x * depth / 8)] |= index[static_cast<size_t>((sy + iy * y) * w + sx + ix * x)]
                                                   << (8 - depth - (x * depth) % 8);
      const int filter = std::uniform_int_distribution<int>(0, 4)(rng);
      out.push_back(static_cast<std::uint8_t>(filter));
      for (int i = 0; i < row; ++i) {
        const int a = i > 0 ? cur[i - 1] : 0, b = prev[i], c = i > 0 ? prev[i - 1] : 0;
        const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
        const int pred = filter == 1 ? a : filter == 2 ? b : filter == 3 ? (a + b) / 2
                         : filter == 4 ? (pa <= pb && pa <= pc ? a : pb <= pc ? b : c) : 0;
        out.push_back(static_cast<std::uint8_t>((cur[i] - pred) & 0xff));
      }
      prev = cur;
    }
  }
  return out;
}

}  // namespace

TEST_CASE("palette PNGs: an index past the PLTE entries is corrupt, not stack memory", "[hostile][image]") {
  // stb reads an index >= the PLTE's entry count from an uninitialised part of its palette array,
  // so such a file decoded to whatever was on the stack, exit 0. Random palette images at every
  // palette bit depth, plain and interlaced, with random filters: each valid one decodes to its
  // palette's colours; the same image with one pixel's index raised to the entry count is a
  // FileError naming that pixel.
  KGTEST_SEEDED_RNG_FROM(rng, 41);
  for (int depth : {1, 2, 4, 8}) {
    for (bool interlaced : {false, true}) {
      for (int trial = 0; trial < 3; ++trial) {
        const int w = std::uniform_int_distribution<int>(1, 19)(rng), h = std::uniform_int_distribution<int>(1, 13)(rng);
        const int max_entries = std::min(1 << depth, 256);
        const int entries = std::uniform_int_distribution<int>(1, max_entries - (max_entries > 1 ? 1 : 0))(rng);
        std::vector<std::uint8_t> palette(static_cast<size_t>(3 * entries));
        for (auto& c : palette) c = static_cast<std::uint8_t>(rng() & 0xff);
        std::vector<int> index(static_cast<size_t>(w * h));
        for (int& i : index) i = std::uniform_int_distribution<int>(0, entries - 1)(rng);
        INFO("depth " << depth << (interlaced ? " interlaced " : " ") << w << "x" << h << ", " << entries << " entries");
        const RgbImage img =
            io::decodePng(pngWith(w, h, depth, 3, zlibOf(paletteRaw(index, w, h, depth, interlaced, rng)), palette,
                                  interlaced), "ok.png");
        bool same = img.width == w && img.height == h;
        for (int k = 0; k < w * h && same; ++k)
          for (int c = 0; c < 3; ++c)
            same = same && img.pixels[static_cast<size_t>(3 * k + c)] == palette[static_cast<size_t>(3 * index[k] + c)];
        CHECK(same);
        if (entries == (1 << depth)) continue;  // no index past the palette fits in `depth` bits
        const int bad = std::uniform_int_distribution<int>(0, w * h - 1)(rng);
        index[static_cast<size_t>(bad)] = entries;
        const std::string where = "pixel (" + std::to_string(bad % w) + ", " + std::to_string(bad / w) + ")";
        requireError([&] {
          io::decodePng(pngWith(w, h, depth, 3, zlibOf(paletteRaw(index, w, h, depth, interlaced, rng)), palette,
                                interlaced), "bad.png");
        }, {"bad.png", where, "palette entry " + std::to_string(entries), "has " + std::to_string(entries)});
      }
    }
  }
  // No PLTE at all, and a PLTE that is not whole RGB triples.
  std::vector<std::uint8_t> raw = {0, 0};
  requireError([&] { io::decodePng(pngWith(1, 1, 8, 3, zlibOf(raw)), "noplte.png"); }, {"noplte.png", "without a PLTE"});
  requireError([&] { io::decodePng(pngWith(1, 1, 8, 3, zlibOf(raw), {1, 2, 3, 4}), "plte4.png"); },
               {"plte4.png", "PLTE chunk of 4 bytes"});
}

TEST_CASE("data-set integers are range-checked and JSON errors are FileErrors", "[hostile][dataset]") {
  const fs::path dir = scratchFolder("json");
  io::writeDataset(dir.string(), versionedDataset(1));
  const std::string good = slurp(dir / "index.json");
  auto read = [&] { io::readDataset(dir.string()); };

  spit(dir / "index.json", indexWith(dir, "\"version\": 1", "\"version\": 4294967297"));
  requireError(read, {"index.json", "index.version", "4294967297", "out of range"});
  spit(dir / "index.json", good);
  spit(dir / "index.json", indexWith(dir, "\"width\": 8", "\"width\": 4294967304"));
  requireError(read, {"index.json", "camera.width", "out of range"});
  spit(dir / "index.json", good);
  spit(dir / "index.json", indexWith(dir, "\"rate_hz\": ", "\"rate_hz\": 1e400, \"x\": "));
  requireError(read, {"index.json", "corrupt JSON"});
  spit(dir / "index.json", good);
  CHECK(versionOf(io::readDataset(dir.string())) == 1);
}

TEST_CASE("image names that are folders or hold a NUL are refused before any allocation", "[hostile][dataset]") {
  const fs::path dir = scratchFolder("names");
  io::writeDataset(dir.string(), versionedDataset(1));
  const std::string idx = slurp(dir / "index.json");
  const size_t at = idx.find("\"rgb\": \"") + 8;
  const std::string rel = idx.substr(at, idx.find('"', at) - at);
  auto withRgb = [&](const std::string& name) {
    std::string s = idx;
    spit(dir / "index.json", s.replace(at, rel.size(), name));
  };
  withRgb("rgb\\u0000.png");
  requireError([&] { io::readDataset(dir.string()); }, {"frames[0].rgb", "bad relative file name"});
  fs::create_directories(dir / "rgb" / "dir.png");
  withRgb("rgb/dir.png");
  requireError([&] { io::readDataset(dir.string()); }, {"frames[0].rgb", "not a regular file"});
  requireError<IoError>([&] { io::readFileBytes((dir / "rgb").string()); }, {"rgb", "not a regular file", "directory"});
  requireError<IoError>([&] { io::readFileBytes((dir / "index.json").string(), 10); }, {"index.json", "more than the 10"});
}

TEST_CASE("PNG headers and chunk lengths are checked before stb allocates", "[hostile][image]") {
  const fs::path dir = scratchFolder("png");
  const std::vector<std::uint8_t> good = png16(4, 3);
  CHECK(io::decodePng16(good, "good").width == 4);
  // IHDR at 8: length, "IHDR", width (16), height (20). IDAT length at 33.
  {
    std::vector<std::uint8_t> b = good;
    putBe32(b, 16, 65535);
    putBe32(b, 20, 65535);
    fixCrc(b, 8);
    requireError([&] { io::decodePng16(b, "huge.png"); }, {"huge.png", "65535x65535", "more than"});
  }
  {
    std::vector<std::uint8_t> b = good;
    putBe32(b, 16, 4000);
    putBe32(b, 20, 4000);  // 16 M pixels from a ~20-byte IDAT: impossible for deflate
    fixCrc(b, 8);
    requireError([&] { io::decodePng16(b, "ratio.png"); }, {"ratio.png", "cannot hold"});
  }
  {
    std::vector<std::uint8_t> b = good;
    putBe32(b, 33, 0x7fffffff);
    requireError([&] { io::decodePng16(b, "chunk.png"); }, {"chunk.png", "'IDAT' declares 2147483647 bytes"});
  }
  {
    // A zero-length IDAT before the real one.
    std::vector<std::uint8_t> b(good.begin(), good.begin() + 33);
    const std::uint8_t empty_idat[12] = {0, 0, 0, 0, 'I', 'D', 'A', 'T', 0x35, 0xaf, 0x06, 0x1e};
    b.insert(b.end(), empty_idat, empty_idat + 12);
    b.insert(b.end(), good.begin() + 33, good.end());
    requireError([&] { io::decodePng16(b, "empty.png"); }, {"empty.png", "empty IDAT"});
  }
  {
    // Valid structure, garbage compressed data: stb's reason (or "unknown reason") is in the message.
    std::vector<std::uint8_t> b = good;
    for (size_t i = 41; i < 45; ++i) b[i] = 0xff;
    fixCrc(b, 33);
    try {
      io::decodePng16(b, "garbage.png");
      FAIL("garbage IDAT decoded");
    } catch (const FileError& e) {
      const std::string what = e.what();
      INFO(what);
      CHECK(what.find("garbage.png") != std::string::npos);
      CHECK(what.find("()") == std::string::npos);
      CHECK(what.back() == ')');
    }
  }
  {
    // A byte of a chunk changed and its CRC left stale: corrupt (stb never checks CRCs).
    std::vector<std::uint8_t> b = good;
    b[41] ^= 0x01;
    requireError([&] { io::decodePng16(b, "stale.png"); }, {"stale.png", "CRC of chunk 'IDAT'"});
  }
  {
    // The pixels changed and the chunk's CRC recomputed, the zlib stream's Adler-32 left stale.
    const int w = 4, h = 3;
    std::vector<std::uint8_t> raw(static_cast<size_t>(h) * (1 + 3 * w), 7);
    for (int y = 0; y < h; ++y) raw[static_cast<size_t>(y) * (1 + 3 * w)] = 0;  // filter bytes: none
    std::vector<std::uint8_t> z = zlibOf(raw);
    CHECK(io::decodePng(pngWith(w, h, 8, 2, z), "ok.png").pixels[0] == 7);
    raw[1] = 9;
    std::vector<std::uint8_t> z2 = zlibOf(raw);
    std::copy(z.end() - 4, z.end(), z2.end() - 4);  // the old checksum
    requireError([&] { io::decodePng(pngWith(w, h, 8, 2, z2), "adler.png"); }, {"adler.png", "Adler-32"});
    // Image data beyond what the header declares, and too little of it.
    raw.resize(raw.size() + 1 + 3 * w, 0);
    requireError([&] { io::decodePng(pngWith(w, h, 8, 2, zlibOf(raw)), "extra.png"); },
                 {"extra.png", "does not inflate to the 39 bytes"});
    raw.resize(20);
    requireError([&] { io::decodePng(pngWith(w, h, 8, 2, zlibOf(raw)), "short.png"); },
                 {"short.png", "inflates to 20 bytes, the header declares 39"});
    // Bit depth 4 is not a depth RGB may have.
    requireError([&] { io::decodePng(pngWith(w, h, 4, 2, z), "bd4.png"); }, {"bd4.png", "bit depth 4", "colour type 2"});
    // No IEND: truncated.
    std::vector<std::uint8_t> b = pngWith(w, h, 8, 2, z);
    b.resize(b.size() - 12);
    requireError([&] { io::decodePng(b, "noiend.png"); }, {"noiend.png", "no IEND"});
  }
  {
    // A decompression bomb: 64 MB of zeros (about 64 KB compressed) declared as a 64 x 64 RGB
    // image. It is refused at the declared size; stb alone grew its buffer to the whole 64 MB.
    std::vector<std::uint8_t> zeros(std::size_t(64) << 20, 0);
    const std::vector<std::uint8_t> z = zlibOf(zeros);
    zeros = {};
    requireError([&] { io::decodePng(pngWith(64, 64, 8, 2, z), "bomb.png"); },
                 {"bomb.png", "does not inflate to the 12352 bytes the header declares"});
  }
  requireError([&] { io::decodeDepthPfm({'P', 'f', '\n', '9', '9', '9', '9', '9', ' ', '9', '9', '9', '9', '9', '\n',
                                         '-', '1', '\n'}, "big.pfm"); },
               {"big.pfm", "bad PFM size"});
}

#endif  // KINEGRAD_TEST_HAVE_IO

// ---------------------------------------------------------------------------------------------
// Interrupted and concurrent writes
// ---------------------------------------------------------------------------------------------
#if defined(KG_HOSTILE_HAVE_FORK)

namespace {

/// The number of kills: `fallback`, or KINEGRAD_TEST_KILLS from the environment (for long runs).
int killCount(int fallback) {
  const char* e = std::getenv("KINEGRAD_TEST_KILLS");
  return e && std::atoi(e) > 0 ? std::atoi(e) : fallback;
}

/// Forks a child that calls `write(i)` for i = 0, 1, 2, ... until killed; once the child has
/// finished write(0) (it says so through a pipe), SIGKILLs it after a seeded random delay of up
/// to `max_us` microseconds; `check()` then inspects what is on disk. Repeats `kills` times.
void killDuringWrites(int kills, int max_us, std::uint64_t seed, const std::function<void(int)>& write,
                      const std::function<void()>& check) {
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  std::uniform_int_distribution<int> delay(0, max_us);
  for (int k = 0; k < kills; ++k) {
    int ready[2];
    REQUIRE(::pipe(ready) == 0);
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      ::close(ready[0]);
      try {
        for (int i = 0;; ++i) {
          write(i);
          if (i == 0) {
            const char one = 1;
            if (::write(ready[1], &one, 1) != 1) ::_exit(4);
          }
        }
      } catch (...) {
        ::_exit(3);
      }
    }
    ::close(ready[1]);
    char byte = 0;
    const bool started = ::read(ready[0], &byte, 1) == 1;
    ::close(ready[0]);
    ::usleep(static_cast<useconds_t>(delay(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    REQUIRE(started);
    REQUIRE(WIFSIGNALED(status));  // the child never failed on its own
    check();
  }
}

/// Runs `a(i)` and `b(i)` for i < n in two processes at once; both must finish without error.
void twoWriters(int n, const std::function<void(int)>& a, const std::function<void(int)>& b,
                const std::function<void()>& read_while_writing) {
  std::vector<pid_t> pids;
  for (const auto* w : {&a, &b}) {
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      try {
        for (int i = 0; i < n; ++i) (*w)(i);
      } catch (...) {
        ::_exit(3);
      }
      ::_exit(0);
    }
    pids.push_back(pid);
  }
  int alive = 2;
  while (alive > 0) {
    read_while_writing();
    alive = 0;
    for (pid_t& p : pids) {
      if (p < 0) continue;
      int status = 0;
      if (::waitpid(p, &status, WNOHANG) == p) {
        CHECK(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 0);
        p = -1;
      } else {
        ++alive;
      }
    }
  }
}

/// The whole check for one writer: `save(v)` writes version v, `version()` reads what is on
/// disk (1, 2, 3; -1 for a torn file). `kills` SIGKILLs mid-save leave version 1 or 2; the next
/// save (version 3) leaves no temporary; two processes saving `writes` times each never fail,
/// and a reader meanwhile sees 1, 2 or 3.
void checkAllOrNothing(const fs::path& dir, int kills, int max_us, std::uint64_t seed, int writes,
                       const std::function<void(int)>& save, const std::function<int()>& version) {
  killDuringWrites(kills, max_us, seed, [&](int i) { save(1 + i % 2); }, [&] {
    const int v = version();
    CHECK((v == 1 || v == 2));
  });
  save(3);  // the next save removes what killed saves left
  CHECK(version() == 3);
  CHECK(temporariesIn(dir).empty());
  int reads = 0;
  twoWriters(writes, [&](int) { save(1); }, [&](int) { save(2); }, [&] {
    const int v = version();
    CHECK((v == 1 || v == 2 || v == 3));
    ++reads;
  });
  CHECK(reads > 0);
  CHECK(temporariesIn(dir).empty());
}

}  // namespace

TEST_CASE("weights and virtual-link saves are all-or-nothing under SIGKILL and two writers", "[hostile][write]") {
  const fs::path dir = scratchFolder("single_files");
  // Weights: version v holds a tensor of 20 000 values all equal to v (80 KB, so kills land mid-write).
  const std::string wpath = (dir / "w.kgw").string();
  auto saveW = [&](int v) {
    nn::Parameter<float> p("t", {20000}, false);
    p.value.setConstant(static_cast<float>(v));
    io::saveWeights(wpath, nn::ParameterList<float>{&p});
  };
  auto weightsVersion = [&]() -> int {  // 0: absent
    if (!fs::exists(wpath)) return 0;
    nn::Parameter<float> p("t", {20000}, false);
    io::loadWeights(wpath, nn::ParameterList<float>{&p});  // throws on a torn file
    const float v = p.value[0];
    return (p.value.array() == v).all() ? static_cast<int>(v) : -1;
  };
  checkAllOrNothing(dir, killCount(30), 20000, 1501, 15, saveW, weightsVersion);

  // Virtual links: version v has 2000 points at x = v.
  const std::string vpath = (dir / "v.kgvl").string();
  auto saveV = [&](int v) {
    schema::VirtualLinks vl;
    vl.parent_link = "ee";
    vl.phi = Eigen::Matrix3Xd::Constant(3, 2000, v);
    io::saveVirtualLinks(vpath, vl);
  };
  auto linksVersion = [&]() -> int {
    if (!fs::exists(vpath)) return 0;
    const schema::VirtualLinks vl = io::loadVirtualLinks(vpath);
    const double v = vl.phi(0, 0);
    return (vl.phi.array() == v).all() && vl.size() == 2000 ? static_cast<int>(v) : -1;
  };
  checkAllOrNothing(dir, killCount(30), 20000, 1502, 15, saveV, linksVersion);
}

#if defined(KINEGRAD_TEST_HAVE_IO)
TEST_CASE("PNG and transition-CSV writes are all-or-nothing under SIGKILL and two writers", "[hostile][write]") {
  const fs::path dir = scratchFolder("png_csv");
  // PNG: version v is a 200x150 RGB image filled with 40 v.
  const std::string png = (dir / "i.png").string();
  auto savePng = [&](int v) {
    RgbImage img(200, 150, 3);
    std::fill(img.pixels.begin(), img.pixels.end(), static_cast<std::uint8_t>(40 * v));
    io::writePng(png, img);
  };
  auto pngVersion = [&]() -> int {
    if (!fs::exists(png)) return 0;
    const RgbImage img = io::readPng(png);
    const std::uint8_t p = img.pixels[0];
    return std::all_of(img.pixels.begin(), img.pixels.end(), [&](std::uint8_t x) { return x == p; }) ? p / 40 : -1;
  };
  checkAllOrNothing(dir, killCount(30), 20000, 1504, 15, savePng, pngVersion);

  // Transitions CSV: version v has 500 rows whose every value is v.
  const std::string csv = (dir / "t.csv").string();
  auto saveCsv = [&](int v) {
    std::vector<Transition> ts(500, Transition{Eigen::Vector2d::Constant(v), Eigen::Vector2d::Constant(v),
                                               Eigen::Vector2d::Constant(v)});
    io::writeTransitionsCsv(csv, ts, {"a", "b"});
  };
  auto csvVersion = [&]() -> int {
    if (!fs::exists(csv)) return 0;
    const std::vector<Transition> ts = io::readTransitionsCsv(csv);
    if (ts.size() != 500) return -1;
    const double v = ts[0].theta[0];
    for (const Transition& t : ts)
      if (!(t.theta.array() == v).all() || !(t.u.array() == v).all() || !(t.theta_next.array() == v).all()) return -1;
    return static_cast<int>(v);
  };
  checkAllOrNothing(dir, killCount(30), 20000, 1505, 15, saveCsv, csvVersion);
}

TEST_CASE("data-set writes are all-or-nothing under SIGKILL and two writers", "[hostile][write][dataset]") {
  const fs::path dir = scratchFolder("dataset_kill");
  const std::string folder = (dir / "ds").string();
  const Dataset v1 = versionedDataset(1), v2 = versionedDataset(2);
  auto versionOnDisk = [&]() -> int {  // 0: no index yet
    if (!fs::exists(fs::path(folder) / "index.json")) return 0;
    return versionOf(io::readDataset(folder));  // a mix reads as 0 below
  };
  const Dataset v3 = versionedDataset(3);
  checkAllOrNothing(dir, killCount(40), 40000, 1503, 6,
                    [&](int v) { io::writeDataset(folder, v == 1 ? v1 : v == 2 ? v2 : v3); }, versionOnDisk);
  // Exactly the two samples' RGB and depth images remain: no image of an older or killed write.
  size_t files = 0;
  for (const char* sub : {"rgb", "depth"})
    for (const auto& e : fs::directory_iterator(fs::path(folder) / sub)) files += e.is_regular_file();
  CHECK(files == 4);
}

TEST_CASE("a data-set read holds a shared lock that writers wait for, readers do not", "[hostile][write][dataset]") {
  const fs::path dir = scratchFolder("dataset_lock");
  const std::string folder = (dir / "ds").string();
  const fs::path lock_file = fs::path(folder) / ".kinegrad-write.lock";
  using kinegrad::detail::FileLock;
  {  // No lock file yet (a folder never written by writeDataset): nothing is held or created.
    fs::create_directories(folder);
    const FileLock none(lock_file.string(), FileLock::Mode::SharedIfPresent);
    CHECK_FALSE(none.held());
    CHECK_FALSE(fs::exists(lock_file));
  }
  io::writeDataset(folder, versionedDataset(1));
  REQUIRE(fs::exists(lock_file));
  const int probe = ::open(lock_file.c_str(), O_RDONLY);
  REQUIRE(probe >= 0);
  {
    const FileLock reader(lock_file.string(), FileLock::Mode::SharedIfPresent);
    CHECK(reader.held());
    CHECK(::flock(probe, LOCK_EX | LOCK_NB) != 0);  // a writer would wait
    CHECK(errno == EWOULDBLOCK);
    CHECK(::flock(probe, LOCK_SH | LOCK_NB) == 0);  // another reader would not
    ::flock(probe, LOCK_UN);
  }
  CHECK(::flock(probe, LOCK_EX | LOCK_NB) == 0);  // released with the reader
  // While a writer holds the lock, a reader in another process waits for it.
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    int code = 3;
    try {
      code = versionOf(io::readDataset(folder)) == 2 ? 0 : 4;
    } catch (...) {
    }
    ::_exit(code);
  }
  io::writeDataset(dir.string() + "/scratch_other", versionedDataset(2));  // give the child time to block
  int status = 0;
  CHECK(::waitpid(child, &status, WNOHANG) == 0);  // still waiting
  // Commit version 2 by hand under the held lock: the waiting reader must see it whole.
  const fs::path other = dir / "scratch_other";
  for (const char* sub : {"rgb", "depth"})
    for (const auto& e : fs::directory_iterator(other / sub))
      fs::copy_file(e.path(), fs::path(folder) / sub / e.path().filename(), fs::copy_options::overwrite_existing);
  fs::copy_file(other / "index.json", fs::path(folder) / "index.json.new");
  fs::rename(fs::path(folder) / "index.json.new", fs::path(folder) / "index.json");
  ::flock(probe, LOCK_UN);
  ::close(probe);
  REQUIRE(::waitpid(child, &status, 0) == child);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
}
#endif

#endif  // KG_HOSTILE_HAVE_FORK
