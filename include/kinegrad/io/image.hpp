#pragma once
// Image files (target kinegrad::io): 8-bit RGB PNG, 16-bit greyscale PNG (depth
// in millimetres, labels) and float32 PFM (exact depth in metres).
//
// Uses stb_image / stb_image_write (Debian libstb-dev) compiled into every
// including translation unit as static functions (STB_IMAGE_STATIC +
// STB_IMAGE_IMPLEMENTATION), so nobody has to define anything. stb_image_write
// has no 16-bit PNG writer, so 16-bit PNGs are assembled here (IHDR, one zlib
// IDAT from stb's compressor, IEND) and read back with stb_image.
//
// Every write is atomic (kinegrad/detail/atomic_file.hpp). Errors name the file:
// IoError when the disk or the OS fails, FileError for malformed content.
//
// Depth quantisation of the 16-bit PNG: stored value = round(depth · 1000)
// millimetres, clamped to [0, 65535]; reading gives value / 1000 m. Pixels that
// are NaN or ≤ 0 are stored as 0 ("no measurement") and read back as 0.

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "kinegrad/data/image.hpp"
#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/errors.hpp"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#ifndef KINEGRAD_STB_INCLUDED
#define KINEGRAD_STB_INCLUDED
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_NO_STDIO
#define STBI_NO_LINEAR
#define STBI_NO_HDR
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#endif
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace kinegrad {
namespace io {

/// Reads a whole file (IoError if it cannot be opened or read).
inline std::vector<std::uint8_t> readFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  KINEGRAD_CHECK(in.good(), IoError, path, ": cannot open file for reading (missing?)");
  const std::streamoff size = in.tellg();
  KINEGRAD_CHECK(size >= 0, IoError, path, ": cannot determine the file size");
  std::vector<std::uint8_t> bytes(static_cast<size_t>(size));
  in.seekg(0);
  if (size > 0) in.read(reinterpret_cast<char*>(bytes.data()), size);
  KINEGRAD_CHECK(in.good() || (size == 0), IoError, path, ": read error");
  return bytes;
}

namespace detail {

inline std::uint32_t crc32(const std::uint8_t* p, size_t n, std::uint32_t crc = 0) {
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

inline void putBe32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

inline void pngChunk(std::vector<std::uint8_t>& out, const char type[4], const std::uint8_t* data, size_t n) {
  putBe32(out, static_cast<std::uint32_t>(n));
  const size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  putBe32(out, crc32(out.data() + start, n + 4));
}

/// A 16-bit greyscale PNG (filter type 0 on every row, samples big-endian).
inline std::vector<std::uint8_t> encodePng16(const std::uint16_t* pixels, int w, int h) {
  std::vector<std::uint8_t> raw;
  raw.reserve(static_cast<size_t>(h) * (1 + 2 * static_cast<size_t>(w)));
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);
    for (int x = 0; x < w; ++x) {
      const std::uint16_t v = pixels[static_cast<size_t>(y) * w + x];
      raw.push_back(static_cast<std::uint8_t>(v >> 8));
      raw.push_back(static_cast<std::uint8_t>(v & 0xff));
    }
  }
  int zlen = 0;
  unsigned char* z = stbi_zlib_compress(raw.data(), static_cast<int>(raw.size()), &zlen, 6);
  KINEGRAD_CHECK(z != nullptr, FileError, "encodePng16: compression failed");
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> ihdr;
  putBe32(ihdr, static_cast<std::uint32_t>(w));
  putBe32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(), {16, 0, 0, 0, 0});  // bit depth 16, greyscale, deflate, adaptive filter, no interlace
  pngChunk(out, "IHDR", ihdr.data(), ihdr.size());
  pngChunk(out, "IDAT", z, static_cast<size_t>(zlen));
  STBIW_FREE(z);
  pngChunk(out, "IEND", nullptr, 0);
  return out;
}

inline void checkImage(const char* fn, const std::string& path, int w, int h, int c, size_t n, int want_c) {
  KINEGRAD_CHECK(w > 0 && h > 0, SizeError, fn, ": ", path, ": empty image (", w, "x", h, ")");
  KINEGRAD_CHECK(c == want_c, SizeError, fn, ": ", path, ": expected ", want_c, " channel(s), got ", c);
  KINEGRAD_CHECK(n == static_cast<size_t>(w) * h * c, SizeError, fn, ": ", path, ": pixel buffer has ", n,
                 " values, expected ", static_cast<size_t>(w) * h * c);
}

}  // namespace detail

/// Writes an 8-bit PNG (1, 3 or 4 channels).
inline void writePng(const std::string& path, const kinegrad::RgbImage& image) {
  KINEGRAD_CHECK(image.channels == 1 || image.channels == 3 || image.channels == 4, SizeError, "writePng: ", path,
                 ": expected 1, 3 or 4 channels, got ", image.channels);
  detail::checkImage("writePng", path, image.width, image.height, image.channels, image.pixels.size(), image.channels);
  int len = 0;
  unsigned char* png = stbi_write_png_to_mem(image.pixels.data(), image.width * image.channels, image.width,
                                             image.height, image.channels, &len);
  KINEGRAD_CHECK(png != nullptr, FileError, "writePng: ", path, ": encoding failed");
  try {
    kinegrad::detail::writeFileAtomic(path, png, static_cast<size_t>(len));
  } catch (...) {
    STBIW_FREE(png);
    throw;
  }
  STBIW_FREE(png);
}

/// Reads an 8-bit PNG converted to `channels` channels (3 = RGB). FileError for a
/// missing, corrupt or 16-bit file.
inline kinegrad::RgbImage readPng(const std::string& path, int channels = 3) {
  KINEGRAD_CHECK(channels >= 1 && channels <= 4, ValueError, "readPng: channels must be 1..4, got ", channels);
  const std::vector<std::uint8_t> bytes = readFileBytes(path);
  KINEGRAD_CHECK(bytes.size() <= 0x7fffffff, FileError, path, ": file too large");
  const int len = static_cast<int>(bytes.size());
  KINEGRAD_CHECK(!stbi_is_16_bit_from_memory(bytes.data(), len), FileError, path,
                 ": is a 16-bit PNG, expected an 8-bit colour image");
  int w = 0, h = 0, c = 0;
  unsigned char* p = stbi_load_from_memory(bytes.data(), len, &w, &h, &c, channels);
  KINEGRAD_CHECK(p != nullptr, FileError, path, ": not a readable PNG (", stbi_failure_reason(), ")");
  kinegrad::RgbImage img;
  img.width = w;
  img.height = h;
  img.channels = channels;
  img.pixels.assign(p, p + static_cast<size_t>(w) * h * channels);
  stbi_image_free(p);
  return img;
}

/// Writes a 16-bit greyscale PNG.
inline void writePng16(const std::string& path, const kinegrad::Image<std::uint16_t>& image) {
  detail::checkImage("writePng16", path, image.width, image.height, image.channels, image.pixels.size(), 1);
  const std::vector<std::uint8_t> png = detail::encodePng16(image.pixels.data(), image.width, image.height);
  kinegrad::detail::writeFileAtomic(path, png.data(), png.size());
}

/// Reads a 16-bit greyscale PNG (FileError for 8-bit or colour files: they are not depth images).
inline kinegrad::Image<std::uint16_t> readPng16(const std::string& path) {
  const std::vector<std::uint8_t> bytes = readFileBytes(path);
  KINEGRAD_CHECK(bytes.size() <= 0x7fffffff, FileError, path, ": file too large");
  const int len = static_cast<int>(bytes.size());
  int w = 0, h = 0, c = 0;
  KINEGRAD_CHECK(stbi_info_from_memory(bytes.data(), len, &w, &h, &c), FileError, path, ": not a readable PNG (",
                 stbi_failure_reason(), ")");
  KINEGRAD_CHECK(stbi_is_16_bit_from_memory(bytes.data(), len) && c == 1, FileError, path,
                 ": expected a 16-bit greyscale PNG, got ", stbi_is_16_bit_from_memory(bytes.data(), len) ? 16 : 8,
                 "-bit with ", c, " channel(s)");
  stbi_us* p = stbi_load_16_from_memory(bytes.data(), len, &w, &h, &c, 1);
  KINEGRAD_CHECK(p != nullptr, FileError, path, ": corrupt PNG (", stbi_failure_reason(), ")");
  kinegrad::Image<std::uint16_t> img;
  img.width = w;
  img.height = h;
  img.channels = 1;
  img.pixels.assign(p, p + static_cast<size_t>(w) * h);
  stbi_image_free(p);
  return img;
}

/// Depth (metres) → 16-bit millimetres: round(d · 1000) clamped to [0, 65535]; NaN or ≤ 0 → 0.
inline std::uint16_t depthToMillimetres(float depth) {
  if (!(depth > 0.0f)) return 0;
  const double mm = std::round(static_cast<double>(depth) * 1000.0);
  return static_cast<std::uint16_t>(mm > 65535.0 ? 65535.0 : mm);
}
inline float millimetresToDepth(std::uint16_t mm) { return static_cast<float>(mm / 1000.0); }

/// Writes metric depth as a 16-bit PNG in millimetres (see the quantisation above).
inline void writeDepthPng16(const std::string& path, const kinegrad::DepthImage& depth) {
  detail::checkImage("writeDepthPng16", path, depth.width, depth.height, depth.channels, depth.pixels.size(), 1);
  kinegrad::Image<std::uint16_t> mm(depth.width, depth.height, 1);
  for (size_t i = 0; i < depth.pixels.size(); ++i) mm.pixels[i] = depthToMillimetres(depth.pixels[i]);
  writePng16(path, mm);
}
inline kinegrad::DepthImage readDepthPng16(const std::string& path) {
  const kinegrad::Image<std::uint16_t> mm = readPng16(path);
  kinegrad::DepthImage d(mm.width, mm.height, 1);
  for (size_t i = 0; i < mm.pixels.size(); ++i) d.pixels[i] = millimetresToDepth(mm.pixels[i]);
  return d;
}

/// Writes a greyscale float32 PFM ("Pf", little-endian, rows bottom to top as the format says): exact metres.
inline void writeDepthPfm(const std::string& path, const kinegrad::DepthImage& depth) {
  detail::checkImage("writeDepthPfm", path, depth.width, depth.height, depth.channels, depth.pixels.size(), 1);
  std::string out = "Pf\n" + std::to_string(depth.width) + " " + std::to_string(depth.height) + "\n-1.0\n";
  const size_t header = out.size();
  out.resize(header + 4 * depth.pixels.size());
  for (int y = 0; y < depth.height; ++y)
    for (int x = 0; x < depth.width; ++x) {
      std::uint32_t bits;
      std::memcpy(&bits, &depth(x, depth.height - 1 - y), 4);
      char* dst = &out[header + 4 * (static_cast<size_t>(y) * depth.width + x)];
      for (int b = 0; b < 4; ++b) dst[b] = static_cast<char>((bits >> (8 * b)) & 0xff);
    }
  kinegrad::detail::writeFileAtomic(path, out);
}

inline kinegrad::DepthImage readDepthPfm(const std::string& path) {
  const std::vector<std::uint8_t> bytes = readFileBytes(path);
  size_t pos = 0;
  auto token = [&](const char* what) {
    while (pos < bytes.size() && std::isspace(bytes[pos])) ++pos;
    std::string t;
    while (pos < bytes.size() && !std::isspace(bytes[pos]) && t.size() < 32) t.push_back(static_cast<char>(bytes[pos++]));
    KINEGRAD_CHECK(!t.empty(), FileError, path, ": PFM header ends before the ", what);
    return t;
  };
  const std::string magic = token("magic");
  KINEGRAD_CHECK(magic == "Pf", FileError, path, ": expected a greyscale PFM ('Pf'), got '", magic, "'");
  int w = 0, h = 0;
  double scale = 0;
  try {
    w = std::stoi(token("width"));
    h = std::stoi(token("height"));
    scale = std::stod(token("scale"));
  } catch (const std::logic_error&) {
    KINEGRAD_THROW(FileError, path, ": malformed PFM header");
  }
  KINEGRAD_CHECK(w > 0 && h > 0 && w <= 65536 && h <= 65536, FileError, path, ": bad PFM size ", w, "x", h);
  KINEGRAD_CHECK(scale < 0, FileError, path, ": big-endian PFM (positive scale) is not supported");
  KINEGRAD_CHECK(pos < bytes.size() && std::isspace(bytes[pos]), FileError, path, ": malformed PFM header");
  ++pos;  // the single whitespace after the scale
  const size_t need = 4 * static_cast<size_t>(w) * h;
  KINEGRAD_CHECK(bytes.size() - pos == need, FileError, path, ": PFM data has ", bytes.size() - pos,
                 " bytes, expected ", need, " for ", w, "x", h);
  kinegrad::DepthImage d(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::uint8_t* src = &bytes[pos + 4 * (static_cast<size_t>(y) * w + x)];
      const std::uint32_t bits = std::uint32_t(src[0]) | (std::uint32_t(src[1]) << 8) | (std::uint32_t(src[2]) << 16) |
                                 (std::uint32_t(src[3]) << 24);
      float v;
      std::memcpy(&v, &bits, 4);
      d(x, h - 1 - y) = v;
    }
  return d;
}

}  // namespace io
}  // namespace kinegrad
