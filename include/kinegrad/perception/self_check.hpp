#pragma once
// A detector's self-check, from what the robot knows of itself: its joint angles, its
// kinematic model, what its links look like (GeometryModel) and the camera. No labels,
// no object model, no ground truth.
//
// Per keypoint k, over the frames checked:
//  * on_robot_fraction: of the frames where k has a valid depth, the share whose pixel
//    shows the robot itself. The robot's self-rendering (a SelfRenderer: the depth image of
//    the robot alone, no object, no table, at the frame's joint angles; scene::selfRenderer
//    makes one from the robot's visuals) says where the robot would be seen; the pixel shows
//    the robot when the measured depth there is within robot_depth_tolerance of it (nothing
//    in front of the link).
//    A keypoint on the wrist passes the rigidity test (the wrist moves with the
//    end-effector) but not this one.
//  * rigid_rms_px: the RMS reprojection error of k's best fixed point in the
//    end-effector frame (scoreDetections' rigid score, with the end-effector pose from
//    FK of the frame's joint angles). A keypoint that drifts over the scene fails it.
//  * valid_fraction: the share of frames where k has a valid depth.
// The detector passes when no keypoint is on the robot, drifting or without depth.
// perception/ does not see scene/ (docs/design.md): the self-rendering comes in as a function.

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/scoring.hpp"

namespace kinegrad {
namespace perception {

/// The robot alone at joint angles q, as the data's camera sees it: fills `depth` (the
/// camera's size, metres) with the depth of the robot's own surfaces, and the far plane (or
/// anything ≥ far_plane − kBackgroundMargin, or 0) where the robot does not cover the pixel.
using SelfRenderer = std::function<void(const Eigen::VectorXd& q, DepthImage& depth)>;

struct SelfCheckOptions {
  int frame_stride = 4;                ///< selfCheck: every n-th of the given samples
  double robot_depth_tolerance = 0.015;  ///< metres between the measured and the self-rendered depth
  double max_on_robot_fraction = 0.5;  ///< a keypoint on the robot in more of its frames fails
  /// A keypoint whose fixed point reprojects worse than this fails (pixels at a 64-pixel-wide
  /// image; scaled with the image width). Keypoints on the object score 0.5–4 px at 64×64 with
  /// the library's detector defaults, drifting ones 20–30 px (docs/experiments.md).
  double max_rigid_px = 6.0;
  double min_valid_fraction = 0.5;     ///< a keypoint with a valid depth on fewer frames fails
  void validate() const {
    KINEGRAD_CHECK(frame_stride >= 1, ValueError, "SelfCheckOptions: frame_stride must be >= 1, got ", frame_stride);
    KINEGRAD_CHECK(std::isfinite(robot_depth_tolerance) && robot_depth_tolerance > 0, ValueError,
                   "SelfCheckOptions: robot_depth_tolerance must be positive, got ", robot_depth_tolerance);
    KINEGRAD_CHECK(std::isfinite(max_on_robot_fraction) && max_on_robot_fraction >= 0 && max_on_robot_fraction <= 1,
                   ValueError, "SelfCheckOptions: max_on_robot_fraction must be in [0, 1], got ",
                   max_on_robot_fraction);
    KINEGRAD_CHECK(std::isfinite(max_rigid_px) && max_rigid_px > 0, ValueError,
                   "SelfCheckOptions: max_rigid_px must be positive, got ", max_rigid_px);
    KINEGRAD_CHECK(std::isfinite(min_valid_fraction) && min_valid_fraction >= 0 && min_valid_fraction <= 1, ValueError,
                   "SelfCheckOptions: min_valid_fraction must be in [0, 1], got ", min_valid_fraction);
  }
};

struct KeypointSelfCheck {
  double on_robot_fraction = 0;
  double rigid_rms_px = 0;   ///< in pixels of the checked images
  double valid_fraction = 0;
  Eigen::Vector3d fixed_point_in_ee = Eigen::Vector3d::Zero();
  bool on_robot = false, drifting = false, no_depth = false;
  bool passed() const { return !on_robot && !drifting && !no_depth; }
};

struct SelfCheckReport {
  int frames = 0;
  /// Frames whose self-rendering shows the robot at all. 0: the self-rendering is empty (with
  /// scene::selfRenderer: no visuals it draws, e.g. meshes only), so no keypoint is found on it.
  int frames_showing_robot = 0;
  std::vector<KeypointSelfCheck> keypoints;
  double rigid_rms_px = 0;  ///< over all keypoints and frames
  int failures() const {
    int n = 0;
    for (const KeypointSelfCheck& k : keypoints) n += k.passed() ? 0 : 1;
    return n;
  }
  bool passed() const { return failures() == 0; }
  /// "passed", or the failing keypoints, e.g. "keypoint 2 on the robot (91 % of frames)".
  std::string summary() const;
};

/// One frame to check: the detections, the joint angles, and the measured depth image.
struct SelfCheckFrame {
  std::vector<DetectedKeypoint> keypoints;
  Eigen::VectorXd q;
  const DepthImage* depth = nullptr;
};

/// Checks given detections. `camera` is the images' camera, `far_plane` their background
/// depth, `ee_link` the link the object is held by, `self_render` the robot's self-rendering
/// for that camera. Throws ValueError for no frames, a null depth image, joint angles that
/// are not finite or an empty `self_render`, SizeError when the frames disagree on K, on the
/// joint count or on the image size (or the self-rendering on the size), LookupError for an
/// unknown link.
inline SelfCheckReport selfCheckDetections(const std::vector<SelfCheckFrame>& frames, const Model<double>& robot,
                                           const std::string& ee_link, const PinholeCamera& camera, double far_plane,
                                           const SelfRenderer& self_render, const SelfCheckOptions& options = {});

/// Detects (vision only) on every options.frame_stride-th of `samples` of `dataset` and checks
/// the detections with the data set's camera, far plane and end-effector link.
inline SelfCheckReport selfCheck(KeypointDetector& detector, const Dataset& dataset, const std::vector<int>& samples,
                                 const Model<double>& robot, const SelfRenderer& self_render,
                                 const SelfCheckOptions& options = {});

// ---------------------------------------------------------------------------
// Implementation

inline std::string SelfCheckReport::summary() const {
  std::string out;
  for (size_t k = 0; k < keypoints.size(); ++k) {
    const KeypointSelfCheck& c = keypoints[k];
    char buf[160];
    if (c.on_robot) {
      std::snprintf(buf, sizeof buf, "keypoint %zu on the robot (%.0f %% of frames)", k, 100 * c.on_robot_fraction);
      out += (out.empty() ? "" : "; ") + std::string(buf);
    }
    if (c.drifting) {
      std::snprintf(buf, sizeof buf, "keypoint %zu not rigid to the end-effector (%.1f px)", k, c.rigid_rms_px);
      out += (out.empty() ? "" : "; ") + std::string(buf);
    }
    if (c.no_depth) {
      std::snprintf(buf, sizeof buf, "keypoint %zu without depth (valid on %.0f %% of frames)", k,
                    100 * c.valid_fraction);
      out += (out.empty() ? "" : "; ") + std::string(buf);
    }
  }
  if (out.empty())
    return frames_showing_robot > 0 ? "passed"
                                    : "passed (the robot's self-rendering is empty, so no keypoint can be found on it)";
  return out;
}

inline SelfCheckReport selfCheckDetections(const std::vector<SelfCheckFrame>& frames, const Model<double>& robot,
                                           const std::string& ee_link, const PinholeCamera& camera, double far_plane,
                                           const SelfRenderer& self_render, const SelfCheckOptions& options) {
  const char* fn = "selfCheckDetections";
  options.validate();
  KINEGRAD_CHECK(!frames.empty(), ValueError, fn, ": no frames");
  KINEGRAD_CHECK(std::isfinite(far_plane) && far_plane > 0, ValueError, fn, ": far_plane must be positive, got ",
                 far_plane);
  KINEGRAD_CHECK(static_cast<bool>(self_render), ValueError, fn, ": no self-rendering function");
  const int K = int(frames.front().keypoints.size());
  KINEGRAD_CHECK(K > 0, SizeError, fn, ": frame 0 has no keypoints");
  const int ee = robot.linkIndex(ee_link);
  DepthImage rendered;
  Data<double> data(robot);

  const int W = camera.width(), H = camera.height();
  std::vector<int> on(size_t(K), 0), valid(size_t(K), 0);
  int frames_showing_robot = 0;
  std::vector<ScoringFrame> scoring;
  scoring.reserve(frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    const SelfCheckFrame& fr = frames[f];
    KINEGRAD_CHECK(int(fr.keypoints.size()) == K, SizeError, fn, ": frame ", f, ": expected ", K,
                   " keypoints, got ", fr.keypoints.size());
    KINEGRAD_CHECK(fr.depth != nullptr, ValueError, fn, ": frame ", f, " has no depth image");
    KINEGRAD_CHECK(fr.depth->width == W && fr.depth->height == H && fr.depth->channels == 1, SizeError, fn,
                   ": frame ", f, ": expected a ", W, "x", H, " 1-channel depth image, got ", fr.depth->width, "x",
                   fr.depth->height, "x", fr.depth->channels);
    KINEGRAD_CHECK(fr.q.size() == robot.nq(), SizeError, fn, ": frame ", f, ": expected ", robot.nq(),
                   " joint angles, got ", fr.q.size());
    KINEGRAD_CHECK(fr.q.allFinite(), ValueError, fn, ": frame ", f, ": joint angles are not finite");
    forwardKinematics(robot, data, fr.q);
    self_render(fr.q, rendered);
    KINEGRAD_CHECK(rendered.width == W && rendered.height == H && rendered.channels == 1, SizeError, fn,
                   ": the self-rendering is ", rendered.width, "x", rendered.height, "x", rendered.channels,
                   ", expected ", W, "x", H, "x1");
    auto robotAt = [&](double d) { return std::isfinite(d) && d > 0 && d < far_plane - kBackgroundMargin; };
    bool shows_robot = false;
    for (float d : rendered.pixels)
      if (robotAt(d)) {
        shows_robot = true;
        break;
      }
    frames_showing_robot += shows_robot ? 1 : 0;
    for (int k = 0; k < K; ++k) {
      const DetectedKeypoint& d = fr.keypoints[size_t(k)];
      if (!d.valid || !std::isfinite(d.u) || !std::isfinite(d.v)) continue;
      ++valid[size_t(k)];
      const int x = int(std::lround(d.u)), y = int(std::lround(d.v));
      if (x < 0 || y < 0 || x >= W || y >= H) continue;
      const double robot_depth = rendered(x, y), measured = (*fr.depth)(x, y);
      if (robotAt(robot_depth) && robotAt(measured) && std::abs(measured - robot_depth) < options.robot_depth_tolerance)
        ++on[size_t(k)];
    }
    ScoringFrame s;
    s.keypoints = fr.keypoints;
    s.world_T_ee = data.world_T_link[size_t(ee)];
    scoring.push_back(std::move(s));
  }
  const DetectorScores sc = scoreDetections(scoring, camera);
  SelfCheckReport rep;
  rep.frames = int(frames.size());
  rep.frames_showing_robot = frames_showing_robot;
  rep.rigid_rms_px = sc.rigid_rms_px;
  const double max_rigid = options.max_rigid_px * W / 64.0;
  for (int k = 0; k < K; ++k) {
    KeypointSelfCheck c;
    c.valid_fraction = double(valid[size_t(k)]) / frames.size();
    c.on_robot_fraction = valid[size_t(k)] ? double(on[size_t(k)]) / valid[size_t(k)] : 0.0;
    c.rigid_rms_px = sc.rigid_rms_px_per_keypoint[size_t(k)];
    c.fixed_point_in_ee = sc.fixed_points_in_ee[size_t(k)];
    c.no_depth = c.valid_fraction < options.min_valid_fraction;
    c.on_robot = c.on_robot_fraction > options.max_on_robot_fraction;
    c.drifting = !(c.rigid_rms_px <= max_rigid);
    rep.keypoints.push_back(c);
  }
  return rep;
}

inline SelfCheckReport selfCheck(KeypointDetector& detector, const Dataset& dataset, const std::vector<int>& samples,
                                 const Model<double>& robot, const SelfRenderer& self_render,
                                 const SelfCheckOptions& options) {
  options.validate();
  std::vector<int> chosen;
  for (size_t j = 0; j < samples.size(); j += size_t(options.frame_stride)) {
    const int i = samples[j];
    KINEGRAD_CHECK(i >= 0 && i < int(dataset.samples.size()), LookupError, "selfCheck: sample ", i,
                   " out of range [0, ", dataset.samples.size(), ")");
    chosen.push_back(i);
  }
  KINEGRAD_CHECK(!chosen.empty(), ValueError, "selfCheck: no samples to check");
  std::vector<SelfCheckFrame> frames;
  frames.reserve(chosen.size());
  detail::detectInChunks(detector, dataset, chosen, /*ee_of=*/nullptr,  // vision alone, as at test time
                         [&frames](const Sample& s, std::vector<DetectedKeypoint> dets) {
                           frames.push_back(SelfCheckFrame{std::move(dets), s.q, &s.depth});
                         });
  return selfCheckDetections(frames, robot, dataset.ee_link, dataset.camera(), dataset.far_plane, self_render, options);
}

}  // namespace perception
}  // namespace kinegrad
