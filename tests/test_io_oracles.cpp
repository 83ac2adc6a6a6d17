// Image files against byte layouts written out by hand (not only write-then-read): the PFM's
// bottom-to-top rows and little-endian floats, and the depth quantisation to millimetres.

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#if defined(KINEGRAD_TEST_HAVE_IO)
#include "kinegrad/io/image.hpp"
#include "support/files.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;

void writeBytes(const std::string& path, const Bytes& b) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  REQUIRE(f.good());
}

Bytes readBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  REQUIRE(f.good());
  return Bytes(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

Bytes ascii(const std::string& s) { return Bytes(s.begin(), s.end()); }

Bytes concat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// A 2 x 3 depth image, d(x, y):   y = 0: 1.0  2.0
//                                 y = 1: 0.5  4.0
//                                 y = 2: 0.25 8.0
kinegrad::DepthImage handDepth() {
  kinegrad::DepthImage d(2, 3, 1);
  d(0, 0) = 1.0f, d(1, 0) = 2.0f, d(0, 1) = 0.5f, d(1, 1) = 4.0f, d(0, 2) = 0.25f, d(1, 2) = 8.0f;
  return d;
}

// Its PFM: "Pf\n2 3\n-1.0\n" (greyscale, width height, negative scale = little-endian), then the rows
// bottom to top (y = 2, 1, 0), each float's IEEE-754 bits least significant byte first:
// 0.25 = 0x3E800000, 8.0 = 0x41000000, 0.5 = 0x3F000000, 4.0 = 0x40800000, 1.0 = 0x3F800000, 2.0 = 0x40000000.
Bytes handPfm(const std::string& header = "Pf\n2 3\n-1.0\n") {
  return concat({ascii(header),
                 {0x00, 0x00, 0x80, 0x3E, 0x00, 0x00, 0x00, 0x41},    // y = 2: 0.25, 8.0
                 {0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0x40},    // y = 1: 0.5, 4.0
                 {0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x40}});  // y = 0: 1.0, 2.0
}

}  // namespace

TEST_CASE("PFM: the writer's bytes are the hand-built layout", "[io][pfm]") {
  const std::string path = kgtest::scratchPath("test_io_oracles_write.pfm");
  kinegrad::io::writeDepthPfm(path, handDepth());
  CHECK(readBytes(path) == handPfm());
  std::remove(path.c_str());
}

TEST_CASE("PFM: a hand-written file reads as the image it describes", "[io][pfm]") {
  const std::string path = kgtest::scratchPath("test_io_oracles_read.pfm");
  const kinegrad::DepthImage expected = handDepth();
  for (const std::string header : {"Pf\n2 3\n-1.0\n", "Pf 2 3 -1\n", "Pf\n2 3\n-0.5\n"}) {
    INFO("header " << header);
    writeBytes(path, handPfm(header));
    const kinegrad::DepthImage d = kinegrad::io::readDepthPfm(path);
    REQUIRE(d.width == 2);
    REQUIRE(d.height == 3);
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 2; ++x) CHECK(d(x, y) == expected(x, y));
  }
  // Positive scale (big-endian), a missing byte, an extra byte: FileErrors naming the file.
  const Bytes full = handPfm();
  for (const Bytes& bad : {handPfm("Pf\n2 3\n1.0\n"), Bytes(full.begin(), full.end() - 1), concat({full, {0x00}}), concat({ascii("PF\n2 3\n-1.0\n"), Bytes(24, 0)})}) {
    writeBytes(path, bad);
    CHECK_THROWS_AS(kinegrad::io::readDepthPfm(path), kinegrad::FileError);
    try {
      kinegrad::io::readDepthPfm(path);
    } catch (const kinegrad::FileError& e) {
      CHECK(std::string(e.what()).find("test_io_oracles_read.pfm") != std::string::npos);
    }
  }
  std::remove(path.c_str());
}

TEST_CASE("16-bit depth: round(d · 1000) millimetres, clamped, non-positive and NaN are 0", "[io]") {
  using kinegrad::io::depthToMillimetres;
  CHECK(depthToMillimetres(1.2345f) == 1235);  // the float is 1.2345000505: 1234.50005 mm rounds up
  CHECK(depthToMillimetres(0.0004f) == 0);
  CHECK(depthToMillimetres(0.0006f) == 1);
  CHECK(depthToMillimetres(65.535f) == 65535);
  CHECK(depthToMillimetres(100.0f) == 65535);
  CHECK(depthToMillimetres(0.0f) == 0);
  CHECK(depthToMillimetres(-2.0f) == 0);
  CHECK(depthToMillimetres(std::numeric_limits<float>::quiet_NaN()) == 0);
  CHECK(kinegrad::io::millimetresToDepth(1235) == 1.235f);
}
#else
#include "support/skip.hpp"
TEST_CASE("image files against hand-built bytes", "[io]") {
  KGTEST_SKIP("nlohmann-json or stb not found at configure time (kinegrad::io is not built)");
}
#endif

// Weight files (core, no third-party library): the byte layout of docs/nn_weights.md written out by
// hand, with the FNV-1a 64 checksum computed here and checked against the published test vectors.
#include <cstring>

#include "kinegrad/io/weights_file.hpp"
#include "support/files.hpp"

namespace {

std::uint64_t referenceFnv1a64(const std::vector<std::uint8_t>& b) {
  std::uint64_t h = 14695981039346656037ULL;  // offset basis
  for (const std::uint8_t c : b) h = (h ^ c) * 1099511628211ULL;  // FNV prime 2^40 + 2^8 + 0xb3
  return h;
}

}  // namespace

TEST_CASE("weight files against hand-built bytes and the FNV-1a 64 test vectors", "[io][weights]") {
  using B = std::vector<std::uint8_t>;
  // Published FNV-1a 64 vectors (Fowler, Noll, Vo): "" , "a", "foobar".
  const auto fnv = [](const std::string& s) {
    return kinegrad::io::fnv1a64(reinterpret_cast<const unsigned char*>(s.data()), s.size());
  };
  CHECK(fnv("") == 0xcbf29ce484222325ULL);
  CHECK(fnv("a") == 0xaf63dc4c8601ec8cULL);
  CHECK(fnv("foobar") == 0x85944171f73967e8ULL);
  CHECK(referenceFnv1a64(B{'f', 'o', 'o', 'b', 'a', 'r'}) == 0x85944171f73967e8ULL);

  // One tensor "w" of shape [2] holding (1.0f, -2.0f).
  B file = {'K', 'G', 'W', 'E', 'I', 'G', 'H', 'T',  // magic
            1, 0, 0, 0,                              // version 1
            1, 0, 0, 0,                              // 1 tensor
            1, 0, 0, 0, 'w',                         // name length 1, "w"
            1, 0, 0, 0,                              // rank 1
            2, 0, 0, 0,                              // dimension 2
            0x00, 0x00, 0x80, 0x3F,                  // 1.0f  = 0x3F800000
            0x00, 0x00, 0x00, 0xC0};                 // -2.0f = 0xC0000000
  const std::uint64_t h = referenceFnv1a64(file);
  for (int i = 0; i < 8; ++i) file.push_back(static_cast<std::uint8_t>(h >> (8 * i)));  // little-endian

  const std::string dir = kgtest::freshScratchFolder("weights_oracle").string();
  kinegrad::nn::Parameter<float> p("w", {2}, true);
  p.value << 1.0f, -2.0f;
  const std::string written = dir + "/written.kgw";
  kinegrad::io::saveWeights(written, kinegrad::nn::ParameterList<float>{&p});
  std::ifstream in(written, std::ios::binary);
  const B bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(bytes == file);

  const std::string hand = dir + "/hand.kgw";
  {
    std::ofstream out(hand, std::ios::binary);
    out.write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
    REQUIRE(out.good());
  }
  kinegrad::nn::Parameter<float> q("w", {2}, true);
  kinegrad::io::loadWeights(hand, kinegrad::nn::ParameterList<float>{&q});
  CHECK(q.value[0] == 1.0f);
  CHECK(q.value[1] == -2.0f);
}
