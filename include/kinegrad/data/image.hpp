#pragma once
// The one image type: plain buffers shared by the scene renderer, the detector
// and the image/data-set files (data/ sits below all of them): row-major, channels interleaved, pixel (x, y) with x to the right and y down
// (the camera's u and v).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kinegrad/errors.hpp"

namespace kinegrad {

template <class T>
struct Image {
  using value_type = T;
  int width = 0, height = 0, channels = 1;
  std::vector<T> pixels;  // size width · height · channels

  Image() = default;
  Image(int w, int h, int c, T fill = T(0)) : width(w), height(h), channels(c) {
    KINEGRAD_CHECK(w > 0 && h > 0 && c > 0, SizeError, "Image: size must be positive, got ", w, "x", h, "x", c);
    pixels.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(c), fill);
  }

  bool empty() const { return pixels.empty(); }
  std::size_t index(int x, int y, int c = 0) const {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) *
               static_cast<std::size_t>(channels) +
           static_cast<std::size_t>(c);
  }
  T& operator()(int x, int y, int c = 0) { return pixels[index(x, y, c)]; }
  const T& operator()(int x, int y, int c = 0) const { return pixels[index(x, y, c)]; }
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }

  /// Same size and bit-identical pixels.
  bool operator==(const Image& o) const {
    return width == o.width && height == o.height && channels == o.channels && pixels == o.pixels;
  }
  bool operator!=(const Image& o) const { return !(*this == o); }
};

/// 8-bit colour, 3 channels (R, G, B).
using RgbImage = Image<std::uint8_t>;
/// Metric depth along the optical axis (camera z), metres; background = the far plane.
using DepthImage = Image<float>;
/// Per-pixel instance labels (the renderer's are in scene/renderer.hpp).
using LabelImage = Image<std::uint16_t>;

}  // namespace kinegrad
