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

#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "kinegrad/data/image.hpp"
#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/detail/read_file.hpp"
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

/// The largest file readFileBytes accepts by default (1 GiB): anything bigger is refused
/// before any allocation.
constexpr std::uint64_t kMaxFileBytes = kinegrad::detail::kMaxReadFileBytes;

/// The largest image the readers decode: 2^24 pixels (e.g. 4096 x 4096). Checked on the PNG
/// header, before stb allocates.
constexpr std::uint64_t kMaxImagePixels = std::uint64_t(1) << 24;

/// Reads a whole regular file of at most `max_bytes` bytes. IoError (message starting with the
/// path) if it is missing, not a regular file (a directory, a device), too large, or unreadable;
/// the size is checked before anything is allocated.
inline std::vector<std::uint8_t> readFileBytes(const std::string& path, std::uint64_t max_bytes = kMaxFileBytes) {
  return kinegrad::detail::readRegularFile<std::vector<std::uint8_t>>(path, "", max_bytes);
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

inline std::uint32_t getBe32(const std::uint8_t* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}

/// stb's reason for the last failure ("unknown" when it gives none).
inline const char* stbReason() {
  const char* r = stbi_failure_reason();
  return r ? r : "unknown reason";
}

/// CRC-32 of the PNG spec by a 256-entry table (crc32 above is bitwise, for the writer's few chunks).
inline std::uint32_t crc32Table(const std::uint8_t* p, size_t n) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t crc = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
  return ~crc;
}

inline std::uint32_t adler32(const std::uint8_t* p, size_t n) {
  std::uint32_t a = 1, b = 0;
  while (n > 0) {
    const size_t block = n < 5552 ? n : 5552;  // the largest run before b can overflow 32 bits
    for (size_t i = 0; i < block; ++i) {
      a += p[i];
      b += a;
    }
    a %= 65521u;
    b %= 65521u;
    p += block;
    n -= block;
  }
  return (b << 16) | a;
}

/// Adam7's seven passes: the first column and row of each, and its column and row steps.
constexpr int kAdam7X0[7] = {0, 4, 0, 2, 0, 1, 0}, kAdam7Y0[7] = {0, 0, 4, 0, 2, 0, 1};
constexpr int kAdam7Dx[7] = {8, 8, 4, 4, 2, 2, 1}, kAdam7Dy[7] = {8, 8, 8, 4, 4, 2, 2};

/// A palette image must have a PLTE chunk, and every pixel an index below its entry count: stb
/// reads a larger index from an uninitialised part of its palette, so such a file would decode
/// to whatever was on the stack. Unfilters the inflated image data (`raw`, already checked to be
/// the declared size) row by row, every Adam7 pass for an interlaced one, and reads each index.
inline void checkPaletteIndices(const std::string& path, const std::vector<std::uint8_t>& raw, std::uint64_t w,
                                std::uint64_t h, unsigned depth, bool interlaced, long entries) {
  KINEGRAD_CHECK(entries > 0, FileError, path, ": corrupt PNG (a palette image without a PLTE chunk)");
  const int *x0 = kAdam7X0, *y0 = kAdam7Y0, *dx = kAdam7Dx, *dy = kAdam7Dy;
  const int passes = interlaced ? 7 : 1;
  size_t pos = 0;
  std::vector<std::uint8_t> prev, cur;
  for (int p = 0; p < passes; ++p) {
    const std::uint64_t sx = interlaced ? x0[p] : 0, sy = interlaced ? y0[p] : 0;
    const std::uint64_t ix = interlaced ? dx[p] : 1, iy = interlaced ? dy[p] : 1;
    const std::uint64_t pw = w > sx ? (w - sx + ix - 1) / ix : 0, ph = h > sy ? (h - sy + iy - 1) / iy : 0;
    if (pw == 0 || ph == 0) continue;
    const size_t row = static_cast<size_t>((pw * depth + 7) / 8);
    prev.assign(row, 0);
    cur.assign(row, 0);
    for (std::uint64_t y = 0; y < ph; ++y) {
      const unsigned filter = raw[pos++];
      KINEGRAD_CHECK(filter <= 4, FileError, path, ": corrupt PNG (row ", sy + iy * y, " has filter type ", filter,
                     ", PNG defines 0 to 4)");
      for (size_t i = 0; i < row; ++i) {  // one byte per filter unit at bit depths <= 8
        const int a = i > 0 ? cur[i - 1] : 0, b = prev[i], c = i > 0 ? prev[i - 1] : 0;
        int pred = 0;
        if (filter == 1) pred = a;
        else if (filter == 2) pred = b;
        else if (filter == 3) pred = (a + b) / 2;
        else if (filter == 4) {
          const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
        }
        cur[i] = static_cast<std::uint8_t>(raw[pos + i] + pred);
      }
      pos += row;
      for (std::uint64_t x = 0; x < pw; ++x) {
        const std::uint64_t bit = x * depth;
        const unsigned index = (cur[static_cast<size_t>(bit / 8)] >> (8 - depth - bit % 8)) & ((1u << depth) - 1u);
        KINEGRAD_CHECK(long(index) < entries, FileError, path, ": corrupt PNG (pixel (", sx + ix * x, ", ",
                       sy + iy * y, ") uses palette entry ", index, ", the PLTE chunk has ", entries, ")");
      }
      std::swap(prev, cur);
    }
  }
}

/// Checks a PNG before stb sees it, so that no declared size is trusted and no corruption passes
/// (stb checks neither CRCs nor Adler-32): the signature, an IHDR of 13 bytes first, 0 < width,
/// height and width x height <= kMaxImagePixels, every chunk's declared length inside the file and
/// its CRC, an IEND, at least one IDAT and no empty one (stb would memcpy from NULL), a
/// decompressed size that deflate could produce from the IDAT bytes (at most 1032:1), and the image
/// data inflating to exactly the bytes the header declares (interlaced or not) with a matching
/// Adler-32, and for a palette image a PLTE chunk and every index below its entry count
/// (checkPaletteIndices). It is inflated into a buffer of the declared size, so a "decompression
/// bomb" (a few MB that inflate to GB) fails at that size instead of growing stb's buffer. Throws
/// FileError naming the file.
inline void checkPngStructure(const std::string& path, const std::vector<std::uint8_t>& b) {
  static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  KINEGRAD_CHECK(b.size() >= 8 && std::memcmp(b.data(), sig, 8) == 0, FileError, path,
                 ": not a readable PNG (no PNG signature)");
  size_t pos = 8;
  std::uint64_t raw_bytes = 0;
  std::vector<std::uint8_t> idat;
  bool first = true, end = false;
  std::uint64_t img_w = 0, img_h = 0;
  unsigned img_depth = 0, img_colour = 0, img_interlace = 0;
  long palette_entries = -1;  // PLTE's entry count; -1 without one
  while (!end) {
    KINEGRAD_CHECK(b.size() - pos >= 12, FileError, path, ": not a readable PNG (truncated at byte ", pos, ")");
    const std::uint32_t len = getBe32(&b[pos]);
    const std::string type(reinterpret_cast<const char*>(&b[pos + 4]), 4);
    KINEGRAD_CHECK(len <= b.size() - pos - 12, FileError, path, ": not a readable PNG (chunk '", type,
                   "' declares ", len, " bytes, but only ", b.size() - pos - 12, " remain)");
    const std::uint8_t* data = &b[pos + 8];
    KINEGRAD_CHECK(crc32Table(&b[pos + 4], static_cast<size_t>(len) + 4) == getBe32(data + len), FileError, path,
                   ": corrupt PNG (the CRC of chunk '", type, "' at byte ", pos, " does not match its data)");
    if (first) {
      KINEGRAD_CHECK(type == "IHDR" && len == 13, FileError, path, ": not a readable PNG (no IHDR chunk first)");
      const std::uint64_t w = getBe32(data), h = getBe32(data + 4);
      const unsigned depth = data[8], colour = data[9], interlace = data[12];
      img_w = w;
      img_h = h;
      img_depth = depth;
      img_colour = colour;
      img_interlace = interlace;
      KINEGRAD_CHECK(w > 0 && h > 0 && w * h <= kMaxImagePixels, FileError, path, ": PNG is ", w, "x", h,
                     ": empty or more than ", kMaxImagePixels, " pixels");
      KINEGRAD_CHECK(interlace <= 1, FileError, path, ": not a readable PNG (unknown interlace method ", interlace, ")");
      const bool depth_ok = colour == 0   ? (depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16)
                            : colour == 3 ? (depth == 1 || depth == 2 || depth == 4 || depth == 8)
                            : (colour == 2 || colour == 4 || colour == 6) && (depth == 8 || depth == 16);
      KINEGRAD_CHECK(depth_ok, FileError, path, ": not a readable PNG (bit depth ", depth, " with colour type ", colour,
                     " is not a combination PNG allows)");
      const unsigned channels = colour == 0 ? 1 : colour == 2 ? 3 : colour == 3 ? 1 : colour == 4 ? 2 : 4;
      const std::uint64_t bits = std::uint64_t(channels) * (depth ? depth : 1);
      auto passBytes = [&](std::uint64_t pw, std::uint64_t ph) {
        return pw == 0 || ph == 0 ? std::uint64_t(0) : ph * (1 + (pw * bits + 7) / 8);
      };
      if (interlace == 0) {
        raw_bytes = passBytes(w, h);
      } else {  // Adam7: seven sub-images, each row with its own filter byte
        const int *x0 = kAdam7X0, *y0 = kAdam7Y0, *dx = kAdam7Dx, *dy = kAdam7Dy;
        for (int p = 0; p < 7; ++p)
          raw_bytes += passBytes(w > std::uint64_t(x0[p]) ? (w - x0[p] + dx[p] - 1) / dx[p] : 0,
                                 h > std::uint64_t(y0[p]) ? (h - y0[p] + dy[p] - 1) / dy[p] : 0);
      }
      first = false;
    } else if (type == "IDAT") {
      KINEGRAD_CHECK(len > 0, FileError, path, ": not a readable PNG (empty IDAT chunk)");
      idat.insert(idat.end(), data, data + len);
    } else if (type == "PLTE") {
      KINEGRAD_CHECK(len > 0 && len % 3 == 0 && len <= 768 && palette_entries < 0, FileError, path,
                     ": corrupt PNG (a PLTE chunk of ", len, " bytes", palette_entries >= 0 ? ", the second one" : "",
                     ": 1 to 256 entries of 3 bytes expected)");
      palette_entries = static_cast<long>(len / 3);
    } else if (type == "IEND") {
      end = true;
    }
    pos += 12 + static_cast<size_t>(len);
    KINEGRAD_CHECK(end || pos < b.size(), FileError, path, ": not a readable PNG (truncated: no IEND chunk)");
  }
  KINEGRAD_CHECK(!idat.empty(), FileError, path, ": not a readable PNG (no image data)");
  KINEGRAD_CHECK(raw_bytes <= 1032 * std::uint64_t(idat.size()) + 1024, FileError, path, ": not a readable PNG (",
                 idat.size(), " compressed bytes cannot hold the ", raw_bytes, " bytes the header declares)");
  KINEGRAD_CHECK(idat.size() >= 6 && idat.size() <= 0x7fffffff, FileError, path,
                 ": not a readable PNG (the image data is not a zlib stream)");
  // One byte more than declared, so that data beyond the declared image is seen, not ignored.
  std::vector<std::uint8_t> raw(static_cast<size_t>(raw_bytes) + 1);
  const int got = stbi_zlib_decode_buffer(reinterpret_cast<char*>(raw.data()), static_cast<int>(raw.size()),
                                          reinterpret_cast<const char*>(idat.data()), static_cast<int>(idat.size()));
  KINEGRAD_CHECK(got >= 0, FileError, path, ": corrupt PNG (the image data does not inflate to the ", raw_bytes,
                 " bytes the header declares: ", stbReason(), ")");
  KINEGRAD_CHECK(std::uint64_t(got) == raw_bytes, FileError, path, ": corrupt PNG (the image data inflates to ", got,
                 std::uint64_t(got) > raw_bytes ? " or more" : "", " bytes, the header declares ", raw_bytes, ")");
  KINEGRAD_CHECK(adler32(raw.data(), static_cast<size_t>(raw_bytes)) == getBe32(&idat[idat.size() - 4]), FileError,
                 path, ": corrupt PNG (the Adler-32 checksum of the image data does not match)");
  if (img_colour == 3) checkPaletteIndices(path, raw, img_w, img_h, img_depth, img_interlace == 1, palette_entries);
}

/// An 8-bit PNG (1, 3 or 4 channels), encoded by stb.
inline std::vector<std::uint8_t> encodePng(const kinegrad::RgbImage& image) {
  int len = 0;
  unsigned char* png = stbi_write_png_to_mem(image.pixels.data(), image.width * image.channels, image.width,
                                             image.height, image.channels, &len);
  KINEGRAD_CHECK(png != nullptr, FileError, "writePng: encoding failed");
  std::vector<std::uint8_t> out(png, png + len);
  STBIW_FREE(png);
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
  const std::vector<std::uint8_t> png = detail::encodePng(image);
  kinegrad::detail::removeStaleTemporaries(path);  // left by a killed earlier write
  kinegrad::detail::writeFileAtomic(path, png.data(), png.size());
}

/// Decodes an 8-bit PNG held in memory (`path` names it in errors), converted to `channels` channels (3 = RGB). FileError for a
/// missing, corrupt or 16-bit file.
inline kinegrad::RgbImage decodePng(const std::vector<std::uint8_t>& bytes, const std::string& path, int channels = 3) {
  KINEGRAD_CHECK(channels >= 1 && channels <= 4, ValueError, "readPng: channels must be 1..4, got ", channels);
  KINEGRAD_CHECK(bytes.size() <= 0x7fffffff, FileError, path, ": file too large");
  detail::checkPngStructure(path, bytes);
  const int len = static_cast<int>(bytes.size());
  KINEGRAD_CHECK(!stbi_is_16_bit_from_memory(bytes.data(), len), FileError, path,
                 ": is a 16-bit PNG, expected an 8-bit colour image");
  int w = 0, h = 0, c = 0;
  unsigned char* p = stbi_load_from_memory(bytes.data(), len, &w, &h, &c, channels);
  KINEGRAD_CHECK(p != nullptr, FileError, path, ": not a readable PNG (", detail::stbReason(), ")");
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
  kinegrad::detail::removeStaleTemporaries(path);  // left by a killed earlier write
  kinegrad::detail::writeFileAtomic(path, png.data(), png.size());
}

/// Reads a 16-bit greyscale PNG (FileError for 8-bit or colour files: they are not depth images).
inline kinegrad::Image<std::uint16_t> decodePng16(const std::vector<std::uint8_t>& bytes, const std::string& path) {
  KINEGRAD_CHECK(bytes.size() <= 0x7fffffff, FileError, path, ": file too large");
  detail::checkPngStructure(path, bytes);
  const int len = static_cast<int>(bytes.size());
  int w = 0, h = 0, c = 0;
  KINEGRAD_CHECK(stbi_info_from_memory(bytes.data(), len, &w, &h, &c), FileError, path, ": not a readable PNG (",
                 detail::stbReason(), ")");
  KINEGRAD_CHECK(stbi_is_16_bit_from_memory(bytes.data(), len) && c == 1, FileError, path,
                 ": expected a 16-bit greyscale PNG, got ", stbi_is_16_bit_from_memory(bytes.data(), len) ? 16 : 8,
                 "-bit with ", c, " channel(s)");
  stbi_us* p = stbi_load_16_from_memory(bytes.data(), len, &w, &h, &c, 1);
  KINEGRAD_CHECK(p != nullptr, FileError, path, ": corrupt PNG (", detail::stbReason(), ")");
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

namespace detail {
/// Depth as the 16-bit millimetre image writeDepthPng16 stores.
inline kinegrad::Image<std::uint16_t> depthToMillimetreImage(const kinegrad::DepthImage& depth) {
  kinegrad::Image<std::uint16_t> mm(depth.width, depth.height, 1);
  for (size_t i = 0; i < depth.pixels.size(); ++i) mm.pixels[i] = depthToMillimetres(depth.pixels[i]);
  return mm;
}
}  // namespace detail

/// Writes metric depth as a 16-bit PNG in millimetres (see the quantisation above).
inline void writeDepthPng16(const std::string& path, const kinegrad::DepthImage& depth) {
  detail::checkImage("writeDepthPng16", path, depth.width, depth.height, depth.channels, depth.pixels.size(), 1);
  writePng16(path, detail::depthToMillimetreImage(depth));
}
inline kinegrad::DepthImage readDepthPng16(const std::string& path) {
  const kinegrad::Image<std::uint16_t> mm = decodePng16(readFileBytes(path), path);
  kinegrad::DepthImage d(mm.width, mm.height, 1);
  for (size_t i = 0; i < mm.pixels.size(); ++i) d.pixels[i] = millimetresToDepth(mm.pixels[i]);
  return d;
}

namespace detail {
/// A greyscale float32 PFM ("Pf", little-endian, rows bottom to top as the format says).
inline std::string encodeDepthPfm(const kinegrad::DepthImage& depth) {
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
  return out;
}
}  // namespace detail

/// Writes a greyscale float32 PFM ("Pf", little-endian, rows bottom to top as the format says): exact metres.
inline void writeDepthPfm(const std::string& path, const kinegrad::DepthImage& depth) {
  detail::checkImage("writeDepthPfm", path, depth.width, depth.height, depth.channels, depth.pixels.size(), 1);
  kinegrad::detail::removeStaleTemporaries(path);  // left by a killed earlier write
  kinegrad::detail::writeFileAtomic(path, detail::encodeDepthPfm(depth));
}

inline kinegrad::DepthImage decodeDepthPfm(const std::vector<std::uint8_t>& bytes, const std::string& path) {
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
  KINEGRAD_CHECK(w > 0 && h > 0 && static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h) <= kMaxImagePixels,
                 FileError, path, ": bad PFM size ", w, "x", h, " (empty or more than ", kMaxImagePixels, " pixels)");
  KINEGRAD_CHECK(scale < 0, FileError, path, ": big-endian PFM (positive scale) is not supported");
  KINEGRAD_CHECK(pos < bytes.size() && std::isspace(bytes[pos]), FileError, path, ": malformed PFM header");
  ++pos;  // the single whitespace after the scale
  const size_t need = 4 * static_cast<size_t>(w) * static_cast<size_t>(h);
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

/// Reads an 8-bit PNG converted to `channels` channels (3 = RGB). FileError for a
/// corrupt, oversized or 16-bit file; IoError when it cannot be read.
inline kinegrad::RgbImage readPng(const std::string& path, int channels = 3) {
  return decodePng(readFileBytes(path), path, channels);
}
/// Reads a 16-bit greyscale PNG.
inline kinegrad::Image<std::uint16_t> readPng16(const std::string& path) { return decodePng16(readFileBytes(path), path); }
/// Reads a greyscale float32 PFM.
inline kinegrad::DepthImage readDepthPfm(const std::string& path) { return decodeDepthPfm(readFileBytes(path), path); }

}  // namespace io
}  // namespace kinegrad
