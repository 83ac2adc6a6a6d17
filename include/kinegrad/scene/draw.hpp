#pragma once
// Small drawing helpers for looking at renders: nearest-neighbour upscaling,
// markers and lines (for projected keypoints and centre lines), tiling images
// into a contact sheet, and a false-colour view of depth.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kinegrad/data/image.hpp"
#include "kinegrad/errors.hpp"

namespace kinegrad {
namespace scene {

using Rgb = std::array<std::uint8_t, 3>;

/// Each pixel becomes a factor × factor block.
inline RgbImage upscale(const RgbImage& in, int factor) {
  KINEGRAD_CHECK(factor >= 1, ValueError, "upscale: factor must be >= 1, got ", factor);
  RgbImage out(in.width * factor, in.height * factor, in.channels);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < in.channels; ++c) out(x, y, c) = in(x / factor, y / factor, c);
  return out;
}

inline void putPixel(RgbImage& img, int x, int y, const Rgb& colour) {
  if (!img.contains(x, y)) return;
  for (int c = 0; c < 3 && c < img.channels; ++c) img(x, y, c) = colour[static_cast<size_t>(c)];
}

/// A line from (u0, v0) to (u1, v1) in pixel coordinates (pixel centres at integers).
inline void drawLine(RgbImage& img, double u0, double v0, double u1, double v1, const Rgb& colour) {
  if (!std::isfinite(u0) || !std::isfinite(v0) || !std::isfinite(u1) || !std::isfinite(v1)) return;
  const double len = std::max(std::abs(u1 - u0), std::abs(v1 - v0));
  const int n = static_cast<int>(std::ceil(std::min(len, 1e5))) + 1;
  for (int i = 0; i <= n; ++i) {
    const double s = double(i) / n;
    putPixel(img, static_cast<int>(std::lround(u0 + s * (u1 - u0))), static_cast<int>(std::lround(v0 + s * (v1 - v0))),
             colour);
  }
}

/// A "+" marker of half-size r with a dark outline, at (u, v).
inline void drawMarker(RgbImage& img, double u, double v, int r, const Rgb& colour) {
  if (!std::isfinite(u) || !std::isfinite(v)) return;
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  const Rgb dark{0, 0, 0};
  for (int d = -r - 1; d <= r + 1; ++d)
    for (int o = -1; o <= 1; ++o) {
      putPixel(img, x + d, y + o, dark);
      putPixel(img, x + o, y + d, dark);
    }
  for (int d = -r; d <= r; ++d) {
    putPixel(img, x + d, y, colour);
    putPixel(img, x, y + d, colour);
  }
}

/// A square outline of half-size r at (u, v).
inline void drawBox(RgbImage& img, double u, double v, int r, const Rgb& colour) {
  if (!std::isfinite(u) || !std::isfinite(v)) return;
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  for (int d = -r; d <= r; ++d) {
    putPixel(img, x + d, y - r, colour);
    putPixel(img, x + d, y + r, colour);
    putPixel(img, x - r, y + d, colour);
    putPixel(img, x + r, y + d, colour);
  }
}

/// Tiles equally sized RGB images into a grid of `columns`, `gap` pixels apart on `fill`.
inline RgbImage contactSheet(const std::vector<RgbImage>& tiles, int columns, int gap = 2, const Rgb& fill = {255, 255, 255}) {
  KINEGRAD_CHECK(!tiles.empty() && columns >= 1, ValueError, "contactSheet: need tiles and columns >= 1");
  const int w = tiles[0].width, h = tiles[0].height;
  for (const auto& t : tiles)
    KINEGRAD_CHECK(t.width == w && t.height == h && t.channels == 3, SizeError,
                   "contactSheet: tiles must all be ", w, "x", h, " RGB, got ", t.width, "x", t.height, "x", t.channels);
  const int n = static_cast<int>(tiles.size());
  const int cols = std::min(columns, n), rows = (n + cols - 1) / cols;
  RgbImage sheet(cols * w + (cols + 1) * gap, rows * h + (rows + 1) * gap, 3);
  for (int y = 0; y < sheet.height; ++y)
    for (int x = 0; x < sheet.width; ++x) putPixel(sheet, x, y, fill);
  for (int i = 0; i < n; ++i) {
    const int ox = gap + (i % cols) * (w + gap), oy = gap + (i / cols) * (h + gap);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) sheet(ox + x, oy + y, c) = tiles[static_cast<size_t>(i)](x, y, c);
  }
  return sheet;
}

/// Depth as grey levels: near = white, `far` and beyond = black.
inline RgbImage depthToRgb(const DepthImage& depth, double near, double far) {
  KINEGRAD_CHECK(far > near, ValueError, "depthToRgb: need far > near, got ", near, ", ", far);
  RgbImage out(depth.width, depth.height, 3);
  for (int y = 0; y < depth.height; ++y)
    for (int x = 0; x < depth.width; ++x) {
      const double s = std::min(1.0, std::max(0.0, (far - depth(x, y)) / (far - near)));
      const auto g = static_cast<std::uint8_t>(std::lround(255.0 * s));
      putPixel(out, x, y, {g, g, g});
    }
  return out;
}

}  // namespace scene
}  // namespace kinegrad
