#pragma once
// The detector's keypoint encoder with the kinematic feature map o_kin, and
// the kinematic-consistency loss L_kin (arXiv 2011.03882, Sec. III).
//
//   input x [n, S, S, C] (+ o_kin [n, S, S, 1] for InputConcat) + coordinate channels
//     → nn::ImageEncoder → f [n, fm, fm, Cf]
//     → FeatureAdd: f + P o_kin, P a learned 1×1 projection (1 → Cf), o_kin [n, fm, fm, 1]
//     → 3×3 fusion conv (leaky ReLU) → 1×1 conv K + softplus (heat maps) → keypoints [n, 1, K, 3]
//
// The fusion conv sits after the fusion so that the blob is mixed with the
// visual features before the (linear) heat-map head; without it, f + P o_kin
// followed by a 1×1 head would be the same as adding a learned multiple of the
// blob to the heat maps themselves, which pulls every keypoint onto the
// end-effector (issue 10). The vision-only network has the same layers, minus P.
//
// L_kin = λ (1/n) Σ_i m_i Σ_k [(x_ik − x_ee,i)² + (y_ik − y_ee,i)² + ((D_i(x_ik, y_ik) − d_ee,i) / s)²]
// with (x, y) on the network's [-1, 1] grid, D_i the clamped depth image of
// frame i (metres, holes and background at depth_far) sampled bilinearly at
// the keypoint (so its depth term has a gradient: ∂D/∂x = ∂D/∂u (S − 1)/2,
// ∂D/∂y = −∂D/∂v (S − 1)/2), d_ee the end-effector's depth, s the depth scale
// (metres per grid unit) and m_i = 1 for frames that carry joint angles.
// Beyond the paper, two losses on the keypoints back-projected with their depth
// (defined at their functions): rigidityLoss (one fixed point of the
// end-effector's frame per keypoint, on pairs of frames of one sequence, and
// rigidityLossAcrossBatch on every two frames of the batch) and
// metricSeparationLoss (keypoints at least d₀ apart in metres).

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "kinegrad/camera/heatmap.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/nn/conv2d.hpp"
#include "kinegrad/nn/keypoint_autoencoder_options.hpp"
#include "kinegrad/nn/keypoint_networks.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/nn/keypoint_ops.hpp"
#include "kinegrad/nn/parameter.hpp"
#include "kinegrad/nn/tensor.hpp"
#include "kinegrad/nn/tensor_ops.hpp"

namespace kinegrad {
namespace perception {

/// The end-effector target of L_kin for one frame: grid (x, y), depth (m), and whether the frame has it.
struct KinematicTarget {
  double x = 0, y = 0, depth = 0;
  bool present = false;
  /// ee_T_camera of the frame (from FK and the camera's extrinsics), for the rigidity loss.
  Eigen::Matrix3d ee_R_camera = Eigen::Matrix3d::Identity();
  Eigen::Vector3d ee_t_camera = Eigen::Vector3d::Zero();
};

namespace detail {

/// The nn/ configuration the encoder, appearance encoder and decoder are built from.
inline nn::KeypointAutoencoderOptions autoencoderOptions(int image_size, int channels, int num_keypoints,
                                                       int initial_filters, int feature_map_size, int layers_per_scale,
                                                       double keypoint_sigma) {
  nn::KeypointAutoencoderOptions c;
  c.image_size = image_size;
  c.input_channels = channels;
  c.num_keypoints = num_keypoints;
  c.initial_filters = initial_filters;
  c.feature_map_size = feature_map_size;
  c.layers_per_scale = layers_per_scale;
  c.keypoint_sigma = keypoint_sigma;
  c.appearance_coordinates = true;  // as every detector in docs/experiments.md was trained
  c.validate();
  return c;
}

/// Gaussian blob (amplitude 1) at pixel (u, v) of a size × size map, written into channel 0 of image i of `out`.
template <class T>
void renderBlob(double u, double v, double sigma, int size, nn::Tensor<T>& out, int i) {
  HeatMap<double> map;
  renderGaussianHeatmap(Vector2<double>(u, v), sigma, size, size, map);
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) out(i, r, c, 0) = T(map(r, c));
}

/// Bilinear sample of channel 0 of image i at pixel (u, v) (clamped to the image) and its derivatives.
template <class T>
T bilinear(const nn::Tensor<T>& img, int i, double u, double v, double* d_du, double* d_dv) {
  const int H = img.h(), W = img.w();
  const double uc = std::min(std::max(u, 0.0), double(W - 1)), vc = std::min(std::max(v, 0.0), double(H - 1));
  const int u0 = std::min(int(std::floor(uc)), std::max(W - 2, 0)), v0 = std::min(int(std::floor(vc)), std::max(H - 2, 0));
  const int u1 = std::min(u0 + 1, W - 1), v1 = std::min(v0 + 1, H - 1);
  const double a = uc - u0, b = vc - v0;
  const double p00 = double(img(i, v0, u0, 0)), p01 = double(img(i, v0, u1, 0)), p10 = double(img(i, v1, u0, 0)),
               p11 = double(img(i, v1, u1, 0));
  // Outside the image the sample is constant (clamped), so its derivative is 0 there.
  const bool inU = u >= 0 && u <= W - 1, inV = v >= 0 && v <= H - 1;
  if (d_du) *d_du = inU ? (1 - b) * (p01 - p00) + b * (p11 - p10) : 0.0;
  if (d_dv) *d_dv = inV ? (1 - a) * (p10 - p00) + a * (p11 - p01) : 0.0;
  return T((1 - a) * (1 - b) * p00 + a * (1 - b) * p01 + (1 - a) * b * p10 + a * b * p11);
}

}  // namespace detail

/// L_kin (see the header comment) on keypoints [n, 1, K, 3]; adds dL/dkeypoints to *grad when given.
/// `radius` > 0 (grid units) makes it a hinge: a keypoint within `radius` of s_ee (in the
/// scaled (x, y, depth) space) costs nothing, one further out costs (r − radius)². The paper's
/// loss is radius = 0; a positive radius lets the keypoints spread over an object of about that
/// size around the end-effector instead of collapsing onto it.
template <class T>
T kinematicConsistencyLoss(const nn::Tensor<T>& keypoints, const std::vector<KinematicTarget>& targets,
                           const nn::Tensor<T>& depth_metres, double weight, double depth_scale,
                           nn::Tensor<T>* grad = nullptr, double radius = 0.0) {
  const int n = keypoints.n(), K = keypoints.w();
  KINEGRAD_CHECK(int(targets.size()) == n, SizeError, "kinematicConsistencyLoss: expected ", n,
                 " kinematic targets, got ", targets.size());
  nn::checkShape("kinematicConsistencyLoss", "depth images", depth_metres.shape(),
                 nn::Shape{n, depth_metres.h(), depth_metres.w(), 1});
  KINEGRAD_CHECK(depth_scale > 0, ValueError, "kinematicConsistencyLoss: depth scale must be positive, got ",
                 depth_scale);
  KINEGRAD_CHECK(std::isfinite(radius) && radius >= 0, ValueError,
                 "kinematicConsistencyLoss: radius must be finite and >= 0, got ", radius);
  if (grad) nn::checkShape("kinematicConsistencyLoss", "gradient", grad->shape(), keypoints.shape());
  const double su = 0.5 * (depth_metres.w() - 1), sv = 0.5 * (depth_metres.h() - 1);
  const double scale = weight / std::max(1, n);
  double loss = 0;
  for (int i = 0; i < n; ++i) {
    if (!targets[size_t(i)].present) continue;
    const KinematicTarget& t = targets[size_t(i)];
    for (int k = 0; k < K; ++k) {
      const double x = double(keypoints(i, 0, k, 0)), y = double(keypoints(i, 0, k, 1));
      double dD_du = 0, dD_dv = 0;
      const double D = double(detail::bilinear(depth_metres, i, (x + 1) * su, (1 - y) * sv, &dD_du, &dD_dv));
      double rx = x - t.x, ry = y - t.y, rd = (D - t.depth) / depth_scale;
      if (radius > 0) {
        // (r − ρ)² for r > ρ: its gradient is the plain one scaled by (r − ρ) / r.
        const double r = std::sqrt(rx * rx + ry * ry + rd * rd);
        if (r <= radius) continue;
        const double f = (r - radius) / r;
        rx *= f;
        ry *= f;
        rd *= f;
      }
      loss += scale * (rx * rx + ry * ry + rd * rd);
      if (grad) {
        (*grad)(i, 0, k, 0) += T(scale * 2 * (rx + rd * dD_du * su / depth_scale));
        (*grad)(i, 0, k, 1) += T(scale * 2 * (ry - rd * dD_dv * sv / depth_scale));
      }
    }
  }
  return T(loss);
}

namespace detail {
/// Keypoint k of frame f back-projected into the camera frame with the depth read (bilinearly)
/// at it, and the derivatives of that point with respect to the keypoint's grid coordinates
/// x, y ∈ [−1, 1] with the depth held constant (what L_rig and L_sep3 differentiate).
struct BackProjectedKeypoint {
  Eigen::Vector3d point, d_dx, d_dy;
  double depth = 0;
};
template <class T>
BackProjectedKeypoint backProjectKeypoint(const nn::Tensor<T>& keypoints, const nn::Tensor<T>& depth_metres, int f,
                                          int k, double fx, double fy, double cx, double cy) {
  const double su = 0.5 * (depth_metres.w() - 1), sv = 0.5 * (depth_metres.h() - 1);
  const double u = (double(keypoints(f, 0, k, 0)) + 1) * su, v = (1 - double(keypoints(f, 0, k, 1))) * sv;
  BackProjectedKeypoint b;
  b.depth = double(bilinear(depth_metres, f, u, v, nullptr, nullptr));
  b.point = Eigen::Vector3d((u - cx) / fx * b.depth, (v - cy) / fy * b.depth, b.depth);
  b.d_dx = Eigen::Vector3d(b.depth * su / fx, 0, 0);
  b.d_dy = Eigen::Vector3d(0, -b.depth * sv / fy, 0);
  return b;
}

/// Σ over the frame pairs `pairs` (rows of `keypoints`, both carrying joint angles) and the
/// keypoints of w c² log(1 + ‖(P_a − P_b)/s‖² / c²): the kernel of rigidityLoss and
/// rigidityLossAcrossBatch. The back-projections are computed once per frame and keypoint.
template <class T>
double rigidityOverPairs(const nn::Tensor<T>& keypoints, const std::vector<KinematicTarget>& targets,
                         const nn::Tensor<T>& depth_metres, double fx, double fy, double cx, double cy,
                         const std::vector<std::pair<int, int>>& pairs, double w, double scale, double robust,
                         nn::Tensor<T>* grad) {
  const int n = keypoints.n(), K = keypoints.w();
  struct Point {
    Eigen::Vector3d P, dPx, dPy;
  };
  std::vector<Point> pts(size_t(n) * size_t(std::max(K, 0)));
  std::vector<char> done(size_t(n), 0);
  for (const auto& [a, b] : pairs)
    for (int f : {a, b}) {
      if (done[size_t(f)]) continue;
      done[size_t(f)] = 1;
      const KinematicTarget& t = targets[size_t(f)];
      for (int k = 0; k < K; ++k) {
        const BackProjectedKeypoint bp = backProjectKeypoint(keypoints, depth_metres, f, k, fx, fy, cx, cy);
        Point& q = pts[size_t(f) * size_t(K) + size_t(k)];
        q.P = t.ee_R_camera * bp.point + t.ee_t_camera;
        q.dPx = t.ee_R_camera * bp.d_dx;
        q.dPy = t.ee_R_camera * bp.d_dy;
      }
    }
  const double c2 = robust * robust;
  double loss = 0;
  for (const auto& [a, b] : pairs)
    for (int k = 0; k < K; ++k) {
      const Point &p = pts[size_t(a) * size_t(K) + size_t(k)], &q = pts[size_t(b) * size_t(K) + size_t(k)];
      const Eigen::Vector3d d = (p.P - q.P) / scale;
      const double e = d.squaredNorm();
      loss += w * c2 * std::log1p(e / c2);
      if (grad) {
        const double g = 2 * w / (1 + e / c2) / scale;  // d(c² log(1 + e/c²))/dP = 2 d / (1 + e/c²) / s
        (*grad)(a, 0, k, 0) += T(g * d.dot(p.dPx));
        (*grad)(a, 0, k, 1) += T(g * d.dot(p.dPy));
        (*grad)(b, 0, k, 0) -= T(g * d.dot(q.dPx));
        (*grad)(b, 0, k, 1) -= T(g * d.dot(q.dPy));
      }
    }
  return loss;
}

template <class T>
void checkRigidityArguments(const char* fn, const nn::Tensor<T>& keypoints, const std::vector<KinematicTarget>& targets,
                            const nn::Tensor<T>& depth_metres, double fx, double fy, double scale, double robust,
                            const nn::Tensor<T>* grad) {
  const int n = keypoints.n();
  KINEGRAD_CHECK(int(targets.size()) == n, SizeError, fn, ": expected ", n, " kinematic targets, got ", targets.size());
  nn::checkShape(fn, "depth images", depth_metres.shape(), nn::Shape{n, depth_metres.h(), depth_metres.w(), 1});
  KINEGRAD_CHECK(scale > 0 && robust > 0 && fx > 0 && fy > 0, ValueError, fn,
                 ": scale, robust, fx and fy must be positive, got ", scale, ", ", robust, ", ", fx, ", ", fy);
  if (grad) nn::checkShape(fn, "gradient", grad->shape(), keypoints.shape());
}
}  // namespace detail

/// L_rig, the rigidity loss on pairs of frames of one sequence (same grasp): a keypoint,
/// back-projected with its depth and moved into the end-effector frame (ee_T_camera from FK),
/// should be the same point of the end-effector's frame in both frames. With
///   P = ee_R_camera · D(u, v) K⁻¹ (u, v, 1)ᵀ + ee_t_camera,   e = ‖P(target) − P(reference)‖² / s²,
///   L_rig = λ (1/B) Σ_pairs Σ_k c² log(1 + e / c²)      (Cauchy; c = `robust`, in units of s),
/// s in metres (1 m ≈ one grid unit, half the image, at 2 m from a 64-pixel camera). Rows
/// 0..B−1 of `keypoints` are the targets and B..2B−1 their references; a pair counts where
/// both frames carry joint angles. The depth is read bilinearly and held constant in the
/// gradient: the loss moves keypoints in the image (a keypoint on a depth edge gets no
/// gradient from the edge). A keypoint off the end-effector's rigid body (background, other
/// links) has a large e and, through the Cauchy kernel, a small pull: the term asks what
/// phase 2 needs (one fixed point per keypoint) without a hard gate that a keypoint could
/// escape into. The paper's L_kin only pulls keypoints towards the end-effector.
template <class T>
T rigidityLoss(const nn::Tensor<T>& keypoints, const std::vector<KinematicTarget>& targets,
               const nn::Tensor<T>& depth_metres, double fx, double fy, double cx, double cy, double weight,
               double scale, double robust, nn::Tensor<T>* grad = nullptr) {
  const int n = keypoints.n(), B = n / 2;
  KINEGRAD_CHECK(n % 2 == 0, SizeError, "rigidityLoss: expected an even number of frames (target, reference), got ", n);
  detail::checkRigidityArguments("rigidityLoss", keypoints, targets, depth_metres, fx, fy, scale, robust, grad);
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < B; ++i)
    if (targets[size_t(i)].present && targets[size_t(B + i)].present) pairs.emplace_back(i, B + i);
  return T(detail::rigidityOverPairs(keypoints, targets, depth_metres, fx, fy, cx, cy, pairs, weight / std::max(1, B),
                                     scale, robust, grad));
}

/// L_rig across the batch: the same kernel as rigidityLoss over every two frames of the batch
/// that carry joint angles, whichever sequences they come from,
///   L = λ (2 / (n (n − 1))) Σ_{f<g} Σ_k c² log(1 + ‖P_k(f) − P_k(g)‖² / (s² c²)),
/// so λ weighs the mean pair as in rigidityLoss (each frame is pulled about as hard). The frames
/// of one sequence differ only by the wrist's motion, so the within-sequence loss cannot see a
/// keypoint that slides over the object as the configuration (and the object's appearance)
/// changes between sequences; this one can, and that is what the rigid score and phase 2's
/// fit measure over many configurations. It assumes every frame of the batch shows the same
/// grasp (one grasp per training data set, as the scene's protocol collects).
template <class T>
T rigidityLossAcrossBatch(const nn::Tensor<T>& keypoints, const std::vector<KinematicTarget>& targets,
                          const nn::Tensor<T>& depth_metres, double fx, double fy, double cx, double cy,
                          double weight, double scale, double robust, nn::Tensor<T>* grad = nullptr) {
  const int n = keypoints.n();
  detail::checkRigidityArguments("rigidityLossAcrossBatch", keypoints, targets, depth_metres, fx, fy, scale, robust,
                                 grad);
  std::vector<std::pair<int, int>> pairs;
  for (int f = 0; f < n; ++f)
    for (int g = f + 1; g < n; ++g)
      if (targets[size_t(f)].present && targets[size_t(g)].present) pairs.emplace_back(f, g);
  const double w = n > 1 ? 2.0 * weight / (double(n) * double(n - 1)) : 0.0;
  return T(detail::rigidityOverPairs(keypoints, targets, depth_metres, fx, fy, cx, cy, pairs, w, scale, robust, grad));
}

/// L_sep3, a separation loss in metres: each keypoint, back-projected with its depth, should be
/// at least d₀ from every other keypoint of the same frame,
///   L_sep3 = λ (1/n) Σ_frames Σ_{k<l} max(0, 1 − ‖P_k − P_l‖ / d₀)²,   P = D(u, v) K⁻¹ (u, v, 1)ᵀ.
/// Distances are the same in the camera and the end-effector frame, so a detector whose
/// keypoints satisfy it on every frame has fixed points (phase 2's virtual links) at least d₀
/// apart: it targets the collapse of several keypoints onto one spot of a small object, which
/// Minderer's image-plane separation (λ_sep) leaves alone once the keypoints move together.
/// As in L_rig, the depth is read bilinearly and held constant in the gradient. `keypoints` is
/// [n, 1, K, 3] in grid units; every frame counts (it needs no joint angles).
template <class T>
T metricSeparationLoss(const nn::Tensor<T>& keypoints, const nn::Tensor<T>& depth_metres, double fx, double fy,
                       double cx, double cy, double weight, double min_distance, nn::Tensor<T>* grad = nullptr) {
  const int n = keypoints.n(), K = keypoints.w();
  nn::checkShape("metricSeparationLoss", "depth images", depth_metres.shape(),
                 nn::Shape{n, depth_metres.h(), depth_metres.w(), 1});
  KINEGRAD_CHECK(std::isfinite(min_distance) && min_distance > 0 && fx > 0 && fy > 0, ValueError,
                 "metricSeparationLoss: min_distance, fx and fy must be positive, got ", min_distance, ", ", fx,
                 ", ", fy);
  if (grad) nn::checkShape("metricSeparationLoss", "gradient", grad->shape(), keypoints.shape());
  const double w = weight / std::max(1, n);
  double loss = 0;
  std::vector<detail::BackProjectedKeypoint> P(size_t(std::max(K, 0)));
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < K; ++k)
      P[size_t(k)] = detail::backProjectKeypoint(keypoints, depth_metres, i, k, fx, fy, cx, cy);
    for (int k = 0; k < K; ++k)
      for (int l = k + 1; l < K; ++l) {
        const detail::BackProjectedKeypoint &a = P[size_t(k)], &b = P[size_t(l)];
        const Eigen::Vector3d d = a.point - b.point;
        const double r = d.norm(), h = 1 - r / min_distance;
        if (h <= 0) continue;
        loss += w * h * h;
        if (!grad || r <= 0) continue;  // coincident points: no direction to push along
        // dL/dP_k = −2 w h / (d₀ r) · d = −dL/dP_l, chained through each point's dP/dx and dP/dy.
        const double g = -2 * w * h / (min_distance * r);
        (*grad)(i, 0, k, 0) += T(g * d.dot(a.d_dx));
        (*grad)(i, 0, k, 1) += T(g * d.dot(a.d_dy));
        (*grad)(i, 0, l, 0) -= T(g * d.dot(b.d_dx));
        (*grad)(i, 0, l, 1) -= T(g * d.dot(b.d_dy));
      }
  }
  return T(loss);
}

/// Shape of the encoder's network.
struct EncoderShape {
  int image_size = 64, channels = 4, num_keypoints = 3, initial_filters = 8, feature_map_size = 16,
      layers_per_scale = 1;
  bool kinematic_branch = false;
  bool feature_add = true;  ///< FeatureAdd (true) or InputConcat (false)
};

/// Images (+ o_kin) → heat maps → keypoints, with its backward pass.
template <class T>
class FusedKeypointEncoder {
 public:
  explicit FusedKeypointEncoder(const EncoderShape& s)
      : s_(s),
        cfg_(detail::autoencoderOptions(s.image_size, s.channels, s.num_keypoints, s.initial_filters,
                                       s.feature_map_size, s.layers_per_scale, 1.5)),
        encoder_("keypoint_encoder", s.channels + (inputConcat() ? 1 : 0) + 2, cfg_) {
    const int cf = encoder_.outChannels();
    if (featureAdd()) projection_ = nn::Conv2d<T>("keypoint_encoder/kinematic_projection", conv(1, cf, 1, nn::Activation::None));
    fusion_ = nn::Conv2d<T>("keypoint_encoder/fusion", conv(cf, cf, 3, nn::Activation::LeakyRelu));
    heat_ = nn::Conv2d<T>("keypoint_encoder/heatmaps", conv(cf, s.num_keypoints, 1, nn::Activation::Softplus));
  }
  FusedKeypointEncoder(const FusedKeypointEncoder&) = delete;
  FusedKeypointEncoder& operator=(const FusedKeypointEncoder&) = delete;

  const EncoderShape& shape() const { return s_; }
  bool featureAdd() const { return s_.kinematic_branch && s_.feature_add; }
  bool inputConcat() const { return s_.kinematic_branch && !s_.feature_add; }
  /// Side of the o_kin map this encoder takes: feature-map size (FeatureAdd), image size (InputConcat), 0 (none).
  int kinematicMapSize() const { return featureAdd() ? s_.feature_map_size : inputConcat() ? s_.image_size : 0; }
  const nn::KeypointAutoencoderOptions& autoencoderOptions() const { return cfg_; }

  void initialize(Rng& rng) {
    encoder_.initialize(rng);
    if (featureAdd()) projection_.initialize(rng);
    fusion_.initialize(rng);
    heat_.initialize(rng);
  }
  void parameters(nn::ParameterList<T>& out) {
    encoder_.parameters(out);
    if (featureAdd()) projection_.parameters(out);
    fusion_.parameters(out);
    heat_.parameters(out);
  }

  /// Keypoints [n, 1, K, 3] of images [n, S, S, C]; `kinematic` is o_kin
  /// [n, m, m, 1] with m = kinematicMapSize(), or null for o_kin = 0.
  const nn::Tensor<T>& forward(const nn::Tensor<T>& images, const nn::Tensor<T>* kinematic, nn::ConvWorkspace<T>& ws) {
    const int n = images.n(), S = s_.image_size;
    nn::checkShape("FusedKeypointEncoder", "images", images.shape(), nn::Shape{n, S, S, s_.channels});
    const int m = kinematicMapSize();
    if (m > 0) {
      if (kinematic) {
        nn::checkShape("FusedKeypointEncoder", "kinematic map", kinematic->shape(), nn::Shape{n, m, m, 1});
        kin_.resize(kinematic->shape());
        std::copy(kinematic->data(), kinematic->data() + kinematic->size(), kin_.data());
      } else {
        kin_.resize(n, m, m, 1);
        kin_.setZero();
      }
    }
    if (inputConcat()) {
      nn::concatChannels<T>({&images, &kin_}, joined_);
      nn::addCoordChannels(joined_, input_);
    } else {
      nn::addCoordChannels(images, input_);
    }
    const nn::Tensor<T>& f = encoder_.forward(input_, ws);
    if (featureAdd()) {
      projection_.forward(kin_, projected_, ws);
      nn::add(f, projected_, fused_);
    } else {
      fused_.resize(f.shape());
      std::copy(f.data(), f.data() + f.size(), fused_.data());
    }
    fusion_.forward(fused_, mixed_, ws);
    heat_.forward(mixed_, heatmaps_, ws);
    nn::heatmapsToKeypoints(heatmaps_, keypoints_);
    return keypoints_;
  }
  const nn::Tensor<T>& heatmaps() const { return heatmaps_; }
  const nn::Tensor<T>& keypoints() const { return keypoints_; }

  /// Parameter gradients (accumulated) from dL/dkeypoints and an optional extra dL/dheatmaps.
  void backward(const nn::Tensor<T>& d_keypoints, const nn::Tensor<T>* d_heatmaps_extra, nn::ConvWorkspace<T>& ws) {
    nn::heatmapsToKeypointsBackward(heatmaps_, keypoints_, d_keypoints, d_heat_);
    if (d_heatmaps_extra) d_heat_.array() += d_heatmaps_extra->array();
    heat_.backward(mixed_, heatmaps_, d_heat_, &d_mixed_, ws);
    fusion_.backward(fused_, mixed_, d_mixed_, &d_fused_, ws);
    if (featureAdd()) {
      // d(f + P o)/dP: the projection sees the same gradient as the features.
      d_projected_.resize(d_fused_.shape());
      std::copy(d_fused_.data(), d_fused_.data() + d_fused_.size(), d_projected_.data());
      projection_.backward(kin_, projected_, d_projected_, nullptr, ws);
    }
    encoder_.backward(input_, d_fused_, ws);
  }

 private:
  static nn::Conv2dOptions conv(int in, int out, int k, nn::Activation a) {
    nn::Conv2dOptions o;
    o.in_channels = in;
    o.out_channels = out;
    o.kernel = k;
    o.activation = a;
    return o;
  }

  EncoderShape s_;
  nn::KeypointAutoencoderOptions cfg_;
  nn::ImageEncoder<T> encoder_;
  nn::Conv2d<T> projection_, fusion_, heat_;
  nn::Tensor<T> kin_, joined_, input_, projected_, fused_, mixed_, heatmaps_, keypoints_;
  nn::Tensor<T> d_heat_, d_mixed_, d_fused_, d_projected_;
};

namespace detail {

/// The detector's network: the encoder and its parameter list (stable addresses).
template <class T>
class DetectorNetwork {
 public:
  explicit DetectorNetwork(const EncoderShape& s) : encoder(s) { encoder.parameters(params); }
  FusedKeypointEncoder<T> encoder;
  nn::ParameterList<T> params;
  nn::ConvWorkspace<T> ws;
};

}  // namespace detail
}  // namespace perception
}  // namespace kinegrad
