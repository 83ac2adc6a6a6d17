#pragma once
// Detector files: a perception::KeypointDetector as ONE version-1 weight file
// (docs/nn_weights.md#detector-files) whose first tensor, "detector/config",
// holds the configuration and the camera; the keypoint encoder's tensors follow.
//
//   io::saveDetector("detector.kgw", detector);     // atomic (temporary file + rename)
//   perception::KeypointDetector det = io::loadDetector("detector.kgw");
//
// loadDetector checks the magic and the checksum, then reads and validates the
// configuration, builds the network from it and only then decodes every tensor
// against it (names, shapes, no extra tensors, finite values): any problem is a
// FileError naming the file and the problem, and nothing half-loaded is returned.

#include <Eigen/Core>
#include <Eigen/SVD>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/io/weights_file.hpp"

namespace kinegrad {
namespace io {
namespace detail {

// The configuration tensor: each double d stored as the float pair (hi, lo),
// hi = float(d), lo = float(d − hi) (about 48 significant bits; integers exact).
constexpr double kDetectorFileVersion = 1;
constexpr const char* kConfigTensorName = "detector/config";
constexpr int kConfigValues = 36;

inline std::vector<double> encodeConfig(const perception::DetectorOptions& o, const PinholeCamera& cam) {
  const Intrinsics& k = cam.intrinsics();
  const RigidTransform<double>& T = cam.world_T_camera();
  std::vector<double> v = {kDetectorFileVersion,
                           double(o.image_size),
                           double(o.num_keypoints),
                           o.use_depth ? 1.0 : 0.0,
                           double(o.initial_filters),
                           double(o.feature_map_size),
                           double(o.layers_per_scale),
                           o.keypoint_sigma,
                           o.kinematic_branch ? 1.0 : 0.0,
                           o.fusion == perception::FusionVariant::FeatureAdd ? 0.0 : 1.0,
                           o.kinematic_sigma,
                           o.depth_near,
                           o.depth_far,
                           double(o.depth_window_radius),
                           o.far_plane,
                           k.fx,
                           k.fy,
                           k.cx,
                           k.cy,
                           double(k.width),
                           double(k.height)};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v.push_back(T.R(r, c));
  for (int r = 0; r < 3; ++r) v.push_back(T.t[r]);
  v.resize(kConfigValues, 0.0);  // reserved
  return v;
}

/// The configuration values from the first tensor of a detector file (checksum verified first).
inline std::vector<double> readConfig(const std::string& path, const std::vector<unsigned char>& bytes) {
  KINEGRAD_CHECK(bytes.size() >= 24 && std::memcmp(bytes.data(), kWeightsMagic, 8) == 0, FileError, path,
                 ": not a kinegrad detector file (bad magic; expected \"KGWEIGHT\")");
  std::uint64_t stored = 0;
  for (int i = 0; i < 8; ++i) stored |= std::uint64_t(bytes[bytes.size() - 8 + std::size_t(i)]) << (8 * i);
  KINEGRAD_CHECK(stored == fnv1a64(bytes.data(), bytes.size() - 8), FileError, path,
                 ": checksum mismatch (file corrupt or truncated)");
  ByteReader r(path, bytes.data(), bytes.size() - 8);
  r.bytes(8, "magic");
  const std::uint32_t version = r.u32("version");
  KINEGRAD_CHECK(version == kWeightsVersion, FileError, path, ": unsupported weight-file version ", version);
  KINEGRAD_CHECK(r.u32("tensor count") >= 1, FileError, path, ": no tensors (not a detector file)");
  const std::uint32_t len = r.u32("name length");
  KINEGRAD_CHECK(len == std::strlen(kConfigTensorName), FileError, path, ": first tensor is not '", kConfigTensorName,
                 "' (a plain weight file, not a detector file?)");
  const unsigned char* name = r.bytes(len, "name");
  KINEGRAD_CHECK(std::memcmp(name, kConfigTensorName, len) == 0, FileError, path, ": first tensor is not '",
                 kConfigTensorName, "' (a plain weight file, not a detector file?)");
  KINEGRAD_CHECK(r.u32("rank") == 2 && r.u32("dimension") == std::uint32_t(kConfigValues) && r.u32("dimension") == 2,
                 FileError, path, ": '", kConfigTensorName, "' has the wrong shape (expected [", kConfigValues, ", 2])");
  const unsigned char* p = r.bytes(std::size_t(kConfigValues) * 8, "configuration values");
  std::vector<double> v(kConfigValues);
  for (int i = 0; i < kConfigValues; ++i) {
    float f[2];
    for (int h = 0; h < 2; ++h) {
      std::uint32_t u = 0;
      for (int b = 0; b < 4; ++b) u |= std::uint32_t(p[std::size_t(8 * i + 4 * h + b)]) << (8 * b);
      std::memcpy(&f[h], &u, 4);
    }
    v[size_t(i)] = double(f[0]) + double(f[1]);
    KINEGRAD_CHECK(std::isfinite(v[size_t(i)]), FileError, path, ": configuration value ", i, " is not finite");
  }
  return v;
}

inline int configInteger(const std::string& path, double v, const char* what) {
  KINEGRAD_CHECK(v == std::floor(v) && std::abs(v) < 1e6, FileError, path, ": configuration: ", what,
                 " must be an integer, got ", v);
  return int(v);
}

inline bool configBool(const std::string& path, double v, const char* what) {
  KINEGRAD_CHECK(v == 0 || v == 1, FileError, path, ": configuration: ", what, " must be 0 or 1, got ", v);
  return v == 1;
}

inline void decodeConfig(const std::string& path, const std::vector<double>& v, perception::DetectorOptions& o, Intrinsics& k,
                         RigidTransform<double>& T) {
  KINEGRAD_CHECK(v[0] == kDetectorFileVersion, FileError, path, ": unsupported detector file version ", v[0],
                 " (expected ", kDetectorFileVersion, ")");
  o.image_size = configInteger(path, v[1], "image_size");
  o.num_keypoints = configInteger(path, v[2], "num_keypoints");
  o.use_depth = configBool(path, v[3], "use_depth");
  o.initial_filters = configInteger(path, v[4], "initial_filters");
  o.feature_map_size = configInteger(path, v[5], "feature_map_size");
  o.layers_per_scale = configInteger(path, v[6], "layers_per_scale");
  o.keypoint_sigma = v[7];
  o.kinematic_branch = configBool(path, v[8], "kinematic_branch");
  const int fusion = configInteger(path, v[9], "fusion");
  KINEGRAD_CHECK(fusion == 0 || fusion == 1, FileError, path, ": configuration: unknown fusion variant ", fusion);
  o.fusion = fusion == 0 ? perception::FusionVariant::FeatureAdd : perception::FusionVariant::InputConcat;
  o.kinematic_sigma = v[10];
  o.depth_near = v[11];
  o.depth_far = v[12];
  o.depth_window_radius = configInteger(path, v[13], "depth_window_radius");
  o.far_plane = v[14];
  k.fx = v[15];
  k.fy = v[16];
  k.cx = v[17];
  k.cy = v[18];
  k.width = configInteger(path, v[19], "camera width");
  k.height = configInteger(path, v[20], "camera height");
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T.R(r, c) = v[size_t(21 + 3 * r + c)];
  for (int r = 0; r < 3; ++r) T.t[r] = v[size_t(30 + r)];
  for (size_t i = 33; i < v.size(); ++i)
    KINEGRAD_CHECK(v[i] == 0, FileError, path, ": configuration value ", i, " is reserved and must be 0, got ", v[i]);
  // Rotations lose ~1e-15 in the float pair; re-orthonormalise so the camera check passes exactly.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  T.R = svd.matrixU() * svd.matrixV().transpose();
}

}  // namespace detail

inline void saveDetector(const std::string& path, const perception::KeypointDetector& detector) {
  const std::vector<double> v = detail::encodeConfig(detector.options(), detector.camera());
  nn::Parameter<float> config(detail::kConfigTensorName, {detail::kConfigValues, 2}, false);
  for (int i = 0; i < detail::kConfigValues; ++i) {
    const float hi = float(v[size_t(i)]);
    config.value[2 * i] = hi;
    config.value[2 * i + 1] = float(v[size_t(i)] - double(hi));
  }
  nn::ParameterList<float> params{&config};
  params.insert(params.end(), detector.parameters().begin(), detector.parameters().end());
  saveWeights(path, params);
}

namespace detail {
/// Sizes read from the file are bounded, and checked against the file length, before the
/// network is allocated: with F initial filters doubling over L = log2(image / feature map)
/// levels, the convolution into the deepest level alone holds 9 (F 2^(L-2)) (F 2^(L-1)) float
/// weights (L >= 2; else at least 9 F), which the file must contain.
inline void checkConfigSize(const std::string& path, const perception::DetectorOptions& o, const Intrinsics& k,
                            std::size_t file_bytes) {
  KINEGRAD_CHECK(o.image_size >= 1 && o.image_size <= 4096 && o.feature_map_size >= 1 &&
                     o.feature_map_size <= o.image_size && o.initial_filters >= 1 && o.initial_filters <= 4096 &&
                     o.num_keypoints >= 1 && o.num_keypoints <= 4096 && o.layers_per_scale >= 0 &&
                     o.layers_per_scale <= 64 && o.depth_window_radius >= 0 && o.depth_window_radius <= 1024 &&
                     k.width >= 1 && k.width <= 65536 && k.height >= 1 && k.height <= 65536,
                 FileError, path, ": configuration: sizes out of range (image ", o.image_size, ", feature map ",
                 o.feature_map_size, ", filters ", o.initial_filters, ", keypoints ", o.num_keypoints,
                 ", layers per scale ", o.layers_per_scale, ", depth window ", o.depth_window_radius, ", camera ",
                 k.width, "x", k.height, ")");
  int levels = 0;
  while ((o.feature_map_size << levels) < o.image_size && levels < 12) ++levels;
  const double deepest = double(o.initial_filters) * std::ldexp(1.0, levels > 0 ? levels - 1 : 0);
  const double min_weights = levels >= 2 ? 4.5 * deepest * deepest : 9.0 * double(o.initial_filters);
  KINEGRAD_CHECK(4.0 * min_weights <= double(file_bytes), FileError, path, ": configuration: a network of ",
                 o.initial_filters, " filters over ", levels, " levels needs at least ", min_weights,
                 " weights, more than the file's ", file_bytes, " bytes hold");
}
}  // namespace detail

/// Decodes a detector file held in memory (`path` names it in errors); see loadDetector.
inline perception::KeypointDetector detectorFromBytes(const std::string& path, const std::vector<unsigned char>& bytes) {
  const std::vector<double> v = detail::readConfig(path, bytes);
  perception::DetectorOptions o;
  Intrinsics k;
  RigidTransform<double> T;
  detail::decodeConfig(path, v, o, k, T);
  detail::checkConfigSize(path, o, k, bytes.size());
  std::unique_ptr<perception::KeypointDetector> det;
  try {
    o.validate();
    det = std::make_unique<perception::KeypointDetector>(o, PinholeCamera(k, T));
  } catch (const FileError&) {
    throw;
  } catch (const Error& e) {
    KINEGRAD_THROW(FileError, path, ": invalid configuration: ", e.what());
  }
  nn::Parameter<float> config(detail::kConfigTensorName, {detail::kConfigValues, 2}, false);
  nn::ParameterList<float> params{&config};
  params.insert(params.end(), det->parameters().begin(), det->parameters().end());
  decodeWeights(path, bytes, params);  // every name, shape and the checksum, before anything is used
  for (const auto* p : det->parameters())
    KINEGRAD_CHECK(p->value.allFinite(), FileError, path, ": tensor '", p->name, "' holds NaN or infinite values");
  return std::move(*det);
}

inline perception::KeypointDetector loadDetector(const std::string& path) {
  return detectorFromBytes(path, readWeightFileBytes(path, "loadDetector"));
}

}  // namespace io
}  // namespace kinegrad
