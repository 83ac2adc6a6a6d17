#pragma once
// The synthetic RGB-D renderer: per-pixel ray casting against the scene's
// analytic primitives with a z-buffer, each primitive bounded by its projected
// screen bounding box.
//
// Outputs an 8-bit RGB image, a metric depth image (float metres, camera z;
// background at scene.far_plane) and per-pixel instance labels. Depth is exact
// for the analytic shapes (up to float rounding): the ray through pixel (u, v)
// is d = ((u − cx)/fx, (v − cy)/fy, 1), so its hit parameter is the depth.
// Depth and labels come from the pixel-centre ray; RGB can be supersampled.
// Rendering is deterministic: the same inputs give bit-identical images.
//
// No hidden state: scratch buffers live in a RenderWorkspace the caller owns
// (one per thread; the overloads without one make a local one), and remarks
// such as skipped mesh visuals come back in RenderResult::warnings, never printed.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "kinegrad/data/image.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/ground_truth.hpp"
#include "kinegrad/scene/raycast.hpp"
#include "kinegrad/scene/scene.hpp"

namespace kinegrad {
namespace scene {

/// Instance labels: 0 background, 1 table, 2 object, kLabelRobotFirst + i robot link i.
constexpr std::uint16_t kLabelBackground = 0;
constexpr std::uint16_t kLabelTable = 1;
constexpr std::uint16_t kLabelObject = 2;
constexpr std::uint16_t kLabelRobotFirst = 16;
inline std::uint16_t robotLinkLabel(int link) { return static_cast<std::uint16_t>(kLabelRobotFirst + link); }
inline bool isRobotLabel(std::uint16_t label) { return label >= kLabelRobotFirst; }
/// Link index of a robot label (−1 for other labels).
inline int linkOfLabel(std::uint16_t label) { return isRobotLabel(label) ? int(label) - kLabelRobotFirst : -1; }

struct RenderOptions {
  /// RGB supersampling: s × s rays per pixel, averaged (1 = none). Depth and labels always use the pixel centre.
  int supersample = 1;
  /// Gaussian pixel noise, standard deviation in 8-bit units (0 = none), per channel.
  double rgb_noise_sigma = 0.0;
  /// Gaussian depth noise, metres (0 = none); background pixels keep the far plane.
  double depth_noise_sigma = 0.0;
  /// Seed of both noises.
  std::uint64_t noise_seed = 0;
  bool draw_robot = true;
  bool draw_object = true;
  bool draw_table = true;
};

struct RenderResult {
  RgbImage rgb;
  DepthImage depth;
  LabelImage labels;
  GroundTruth ground_truth;
  /// Remarks about this frame (e.g. mesh visuals skipped); empty when there are none.
  std::vector<std::string> warnings;
};

namespace detail {

enum class PrimKind { Box, Cylinder, Sphere };

/// One primitive in camera terms: the camera centre and the ray directions
/// are moved into the primitive frame (local_R_camera), light likewise.
struct Primitive {
  PrimKind kind = PrimKind::Box;
  Eigen::Matrix3d local_R_camera = Eigen::Matrix3d::Identity();
  Eigen::Vector3d origin_local = Eigen::Vector3d::Zero();  // camera centre in the primitive frame
  Eigen::Vector3d half = Eigen::Vector3d::Zero();          // box half extents; cylinder (r, r, h/2); sphere (r, r, r)
  Eigen::Vector3d light_local = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d rgb = Eigen::Vector3d::Zero();
  std::uint16_t label = 0;
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;  // inclusive pixel bounds
};

inline void addPrimitive(std::vector<Primitive>& out, const PinholeCamera& cam, const Lighting& light,
                         const RigidTransform<double>& world_T_local, Visual::Shape shape, const Eigen::Vector3d& size,
                         const Eigen::Vector3d& rgb, std::uint16_t label) {
  Primitive p;
  switch (shape) {
    case Visual::Shape::Box:
      p.kind = PrimKind::Box;
      p.half = 0.5 * size;
      break;
    case Visual::Shape::Cylinder:
      p.kind = PrimKind::Cylinder;
      p.half = Eigen::Vector3d(size[0], size[0], 0.5 * size[1]);
      break;
    case Visual::Shape::Sphere:
      p.kind = PrimKind::Sphere;
      p.half = Eigen::Vector3d::Constant(size[0]);
      break;
    case Visual::Shape::Mesh: return;
  }
  if (!(p.half.minCoeff() > 0.0) || !p.half.allFinite()) return;  // degenerate visual: nothing to see
  const RigidTransform<double> camera_T_local = cam.cameraTWorld() * world_T_local;
  p.local_R_camera = camera_T_local.R.transpose();
  p.origin_local = -(p.local_R_camera * camera_T_local.t);
  p.light_local = world_T_local.R.transpose() * light.direction_to_light;
  p.rgb = rgb;
  p.label = label;
  // Screen bounds from the 8 corners of the local bounding box (1 px margin for
  // supersample offsets); a corner near or behind the camera: the whole image.
  const Intrinsics& k = cam.intrinsics();
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  bool full = false;
  for (int c = 0; c < 8 && !full; ++c) {
    const Eigen::Vector3d corner((c & 1 ? 1 : -1) * p.half.x(), (c & 2 ? 1 : -1) * p.half.y(),
                                 (c & 4 ? 1 : -1) * p.half.z());
    const Eigen::Vector3d q = camera_T_local * corner;
    if (q.z() < 1e-3) {
      full = true;
      break;
    }
    const double u = k.fx * q.x() / q.z() + k.cx, v = k.fy * q.y() / q.z() + k.cy;
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  if (full) {
    p.x0 = 0;
    p.y0 = 0;
    p.x1 = k.width - 1;
    p.y1 = k.height - 1;
  } else {
    if (umax < -1.5 || vmax < -1.5 || umin > k.width + 0.5 || vmin > k.height + 0.5) return;  // off screen
    p.x0 = std::max(0, static_cast<int>(std::floor(umin)) - 1);
    p.y0 = std::max(0, static_cast<int>(std::floor(vmin)) - 1);
    p.x1 = std::min(k.width - 1, static_cast<int>(std::ceil(umax)) + 1);
    p.y1 = std::min(k.height - 1, static_cast<int>(std::ceil(vmax)) + 1);
  }
  out.push_back(p);
}

inline bool intersect(const Primitive& p, const Eigen::Vector3d& d_local, RayHit& hit) {
  constexpr double t_min = 1e-4;
  switch (p.kind) {
    case PrimKind::Box: return intersectBox(p.origin_local, d_local, p.half, t_min, hit);
    case PrimKind::Cylinder: return intersectCylinder(p.origin_local, d_local, p.half.x(), p.half.z(), t_min, hit);
    case PrimKind::Sphere: return intersectSphere(p.origin_local, d_local, p.half.x(), t_min, hit);
  }
  return false;
}

inline double lambert(const Lighting& light, double n_dot_l) {
  return light.ambient + light.diffuse * std::max(0.0, n_dot_l);
}

/// One ray per pixel at sub-pixel offset (du, dv): fills depth, labels and linear colour.
inline void renderPass(const Scene& scene, const std::vector<Primitive>& prims, bool draw_table, double du, double dv,
                       std::vector<float>& depth, std::vector<std::uint16_t>& labels, std::vector<float>& colour,
                       std::vector<double>& zbuf) {
  const PinholeCamera& cam = scene.camera;
  const Intrinsics& k = cam.intrinsics();
  const int W = k.width, H = k.height;
  const float far = static_cast<float>(scene.far_plane);
  zbuf.assign(static_cast<size_t>(W) * H, scene.far_plane);
  // Background.
  for (int y = 0; y < H; ++y) {
    const double s = H > 1 ? double(y) / (H - 1) : 0.0;
    const Eigen::Vector3d c = (1.0 - s) * scene.background.top + s * scene.background.bottom;
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      depth[i] = far;
      labels[i] = kLabelBackground;
      for (int ch = 0; ch < 3; ++ch) colour[3 * i + ch] = static_cast<float>(c[ch]);
    }
  }
  // Table: the plane z = h in the world; t = (h − c_z) / d_z with d = world_R_camera · ray.
  if (draw_table && scene.table.enabled) {
    const Table& tb = scene.table;
    const Eigen::Matrix3d& R = cam.world_T_camera().R;
    const Eigen::Vector3d& c = cam.world_T_camera().t;
    const double shade = lambert(scene.light, scene.light.direction_to_light.z() * (c.z() >= tb.height ? 1.0 : -1.0));
    for (int y = 0; y < H; ++y) {
      const double yn = (y + dv - k.cy) / k.fy;
      for (int x = 0; x < W; ++x) {
        const double xn = (x + du - k.cx) / k.fx;
        const Eigen::Vector3d d = R.col(0) * xn + R.col(1) * yn + R.col(2);
        if (std::abs(d.z()) < 1e-300) continue;
        const double t = (tb.height - c.z()) / d.z();
        const size_t i = static_cast<size_t>(y) * W + x;
        if (!(t > 1e-4) || t >= zbuf[i]) continue;
        const double px = c.x() + t * d.x(), py = c.y() + t * d.y();
        if (std::abs(px - tb.centre.x()) > tb.half_extents.x() || std::abs(py - tb.centre.y()) > tb.half_extents.y())
          continue;
        double f = 1.0;
        if (tb.checker_size > 0) {
          const long cx = static_cast<long>(std::floor((px - tb.centre.x()) / tb.checker_size));
          const long cy = static_cast<long>(std::floor((py - tb.centre.y()) / tb.checker_size));
          if ((cx + cy) & 1) f = 0.85;
        }
        zbuf[i] = t;
        depth[i] = static_cast<float>(t);
        labels[i] = kLabelTable;
        for (int ch = 0; ch < 3; ++ch) colour[3 * i + ch] = static_cast<float>(tb.rgb[ch] * f * shade);
      }
    }
  }
  RayHit hit;
  for (const Primitive& p : prims) {
    for (int y = p.y0; y <= p.y1; ++y) {
      const double yn = (y + dv - k.cy) / k.fy;
      const Eigen::Vector3d row = p.local_R_camera.col(1) * yn + p.local_R_camera.col(2);
      for (int x = p.x0; x <= p.x1; ++x) {
        const double xn = (x + du - k.cx) / k.fx;
        const Eigen::Vector3d d = p.local_R_camera.col(0) * xn + row;
        if (!intersect(p, d, hit)) continue;
        const size_t i = static_cast<size_t>(y) * W + x;
        if (hit.t >= zbuf[i]) continue;
        zbuf[i] = hit.t;
        depth[i] = static_cast<float>(hit.t);
        labels[i] = p.label;
        const double shade = lambert(scene.light, hit.normal.dot(p.light_local));
        for (int ch = 0; ch < 3; ++ch) colour[3 * i + ch] = static_cast<float>(p.rgb[ch] * shade);
      }
    }
  }
}

}  // namespace detail

/// Scratch buffers of the renderer, reused from frame to frame: fresh pages for
/// every frame cost more than the ray casting (page faults) at 128×128 and up.
/// One per thread; the contents between calls mean nothing.
struct RenderWorkspace {
  std::vector<double> zbuf;
  std::vector<float> colour, sub_colour, acc, sub_depth;
  std::vector<std::uint16_t> sub_labels;
  std::vector<detail::Primitive> primitives;
};

/// Renders the scene from a Data on which forwardKinematics(scene.robot, data, q) has run,
/// into `out`, with scratch buffers in `ws` (both reused when the size matches:
/// no allocation per frame).
inline void render(const Scene& scene, const Data<double>& data, const RenderOptions& options, RenderResult& out,
                   RenderWorkspace& ws) {
  KINEGRAD_CHECK(options.supersample >= 1 && options.supersample <= 8, ValueError,
                 "render: supersample must be in [1, 8], got ", options.supersample);
  KINEGRAD_CHECK(std::isfinite(options.rgb_noise_sigma) && options.rgb_noise_sigma >= 0 &&
                     std::isfinite(options.depth_noise_sigma) && options.depth_noise_sigma >= 0,
                 ValueError, "render: noise sigmas must be finite and non-negative, got rgb ", options.rgb_noise_sigma,
                 ", depth ", options.depth_noise_sigma);
  KINEGRAD_CHECK(data.num_links == scene.robot.numLinks(), SizeError,
                 "render: Data was made for another model (links: expected ", scene.robot.numLinks(), ", got ",
                 data.num_links, ")");
  const PinholeCamera& cam = scene.camera;
  const int W = cam.width(), H = cam.height();

  scene.geometry.checkMatches(scene.robot, "render");
  out.warnings.clear();
  std::vector<detail::Primitive>& prims = ws.primitives;
  prims.clear();
  if (options.draw_robot) {
    int meshes = 0;
    const Visual* first_mesh = nullptr;
    for (const Visual& v : scene.geometry.visuals) {
      const int li = v.parent_link;
      if (v.shape == Visual::Shape::Mesh) {
        if (meshes++ == 0) first_mesh = &v;
        continue;
      }
      detail::addPrimitive(prims, cam, scene.light, data.world_T_link[static_cast<size_t>(li)] * v.link_T_visual,
                           v.shape, v.size, v.rgba.head<3>(), robotLinkLabel(li));
    }
    if (meshes > 0)
      out.warnings.push_back("render: " + std::to_string(meshes) + " mesh visual(s) not rendered (first: link '" +
                             scene.robot.link(first_mesh->parent_link).name + "', '" + first_mesh->mesh_filename +
                             "'); use boxes, cylinders or spheres");
  }
  if (options.draw_object && scene.has_object) {
    const RigidTransform<double> world_T_object =
        data.world_T_link[static_cast<size_t>(scene.ee_link)] * scene.object.ee_T_object;
    for (const ObjectPart& part : scene.object.parts)
      detail::addPrimitive(prims, cam, scene.light, world_T_object * part.object_T_part, part.shape, part.size, part.rgb,
                           kLabelObject);
  }

  const size_t n = static_cast<size_t>(W) * H;
  auto resize = [](auto& img, int w, int h, int c) {
    img.width = w;
    img.height = h;
    img.channels = c;
    img.pixels.resize(static_cast<size_t>(w) * h * c);
  };
  resize(out.rgb, W, H, 3);
  resize(out.depth, W, H, 1);
  resize(out.labels, W, H, 1);
  std::vector<float>& depth = out.depth.pixels;
  std::vector<std::uint16_t>& labels = out.labels.pixels;
  std::vector<float>& colour = ws.colour;
  std::vector<float>& sub_colour = ws.sub_colour;
  std::vector<float>& acc = ws.acc;
  std::vector<float>& sub_depth = ws.sub_depth;
  std::vector<std::uint16_t>& sub_labels = ws.sub_labels;
  colour.resize(3 * n);
  const int s = options.supersample;
  detail::renderPass(scene, prims, options.draw_table, 0.0, 0.0, depth, labels, colour, ws.zbuf);
  if (s > 1) {
    sub_depth.resize(n);
    sub_labels.resize(n);
    sub_colour.resize(3 * n);
    acc.assign(3 * n, 0.0f);
    for (int j = 0; j < s; ++j)
      for (int i = 0; i < s; ++i) {
        const double du = (i + 0.5) / s - 0.5, dv = (j + 0.5) / s - 0.5;
        detail::renderPass(scene, prims, options.draw_table, du, dv, sub_depth, sub_labels, sub_colour, ws.zbuf);
        for (size_t c = 0; c < 3 * n; ++c) acc[c] += sub_colour[c];
      }
    const float inv = 1.0f / float(s * s);
    for (size_t c = 0; c < 3 * n; ++c) colour[c] = acc[c] * inv;
  }

  Rng rng = Rng::forStream(options.noise_seed, 1);
  for (size_t c = 0; c < 3 * n; ++c) {
    double val = 255.0 * colour[c];
    if (options.rgb_noise_sigma > 0) val += options.rgb_noise_sigma * rng.normal();
    out.rgb.pixels[c] = static_cast<std::uint8_t>(std::min(255.0, std::max(0.0, val)) + 0.5);  // round half up
  }
  if (options.depth_noise_sigma > 0) {
    Rng drng = Rng::forStream(options.noise_seed, 2);
    for (size_t i = 0; i < n; ++i)
      if (labels[i] != kLabelBackground)
        depth[i] = static_cast<float>(std::max(1e-4, depth[i] + options.depth_noise_sigma * drng.normal()));
  }
  out.ground_truth = computeGroundTruth(scene, data);
}

/// As above with a local workspace (allocates its buffers on every call).
inline void render(const Scene& scene, const Data<double>& data, const RenderOptions& options, RenderResult& out) {
  RenderWorkspace ws;
  render(scene, data, options, out, ws);
}

/// Renders the scene from a Data on which forwardKinematics(scene.robot, data, q) has run.
inline RenderResult render(const Scene& scene, const Data<double>& data, const RenderOptions& options = {}) {
  RenderResult out;
  render(scene, data, options, out);
  return out;
}

/// Renders the scene at configuration q (size robot.nq(), finite).
inline RenderResult render(const Scene& scene, const Eigen::VectorXd& q, const RenderOptions& options = {}) {
  Data<double> data(scene.robot);
  forwardKinematics(scene.robot, data, q);
  return render(scene, data, options);
}

}  // namespace scene
}  // namespace kinegrad
