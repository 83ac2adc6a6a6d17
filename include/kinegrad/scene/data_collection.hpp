#pragma once
// The paper's data-collection protocol on the synthetic scene, producing the
// in-memory data set of data/dataset.hpp (io/dataset_file.hpp writes and reads it).
//
// Protocol (arXiv 2011.03882, Sec. V): move the arm to N random joint
// configurations within its limits, keeping those where the object is in view
// (every keypoint in front of the camera and inside the image, with a margin)
// and the arm and object are above the table; from each, hold the arm and move
// only the wrist joints in a smooth sinusoidal motion, recording at 5 Hz. A
// start configuration is kept only if the whole wrist motion keeps the object
// in view and above the table and, when images are rendered, every frame shows
// the object on at least `min_object_fraction` of its pixels. Everything is seeded and deterministic.
//
// Also the "sine motion" transitions (θ_t, u_t, θ_{t+1}) used to train the
// paper's neural dynamics baselines: every joint follows its own sinusoid within
// its limits, and u_t = θ_{t+1} − θ_t is the commanded joint displacement.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/data/transition.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/ground_truth.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "kinegrad/scene/scene.hpp"

namespace kinegrad {
namespace scene {

struct CollectionOptions {
  /// Number of start configurations (sequences).
  int num_sequences = 60;
  /// Frames recorded per sequence, at `rate_hz` (25 frames at 5 Hz = 5 s of wrist motion).
  int frames_per_sequence = 25;
  double rate_hz = 5.0;
  std::uint64_t seed = 0;
  /// Coordinates that move during a sequence; empty = the last three (the iiwa's wrist).
  std::vector<int> wrist_coordinates;
  /// Peak wrist amplitude (rad) and the range of wrist frequencies (Hz).
  double wrist_amplitude = 0.6;
  double wrist_min_frequency = 0.1;
  double wrist_max_frequency = 0.3;
  /// Distance kept from each joint limit (rad or m).
  double limit_margin = 0.1;
  /// Keypoints must be at least this many pixels inside the image.
  double image_margin = 2.0;
  /// Link origins and keypoints must be at least this far above the table (m); the base link is exempt.
  double min_height_above_table = 0.05;
  /// With render_images: every frame must show the object on at least this fraction of
  /// its pixels (12 pixels at 64×64; rejects poses where the arm hides the object).
  double min_object_fraction = 0.003;
  /// Give up (ValueError) after this many rejected start configurations per sequence.
  int max_attempts_per_sequence = 20000;
  /// Render RGB-D and labels (false: joint angles and ground truth only).
  bool render_images = true;
  bool keep_labels = true;
  RenderOptions render;
};

namespace detail {

inline std::vector<int> wristCoordinates(const Model<double>& model, const std::vector<int>& requested) {
  std::vector<int> w = requested;
  if (w.empty())
    for (int i = std::max(0, model.nq() - 3); i < model.nq(); ++i) w.push_back(i);
  for (int c : w)
    KINEGRAD_CHECK(c >= 0 && c < model.nq(), LookupError, "collectDataset: wrist coordinate ", c,
                   " out of range [0, ", model.nq(), ")");
  return w;
}

/// Finite sampling bounds for coordinate i: the limits less the margin, or ±π for unlimited joints.
inline void samplingBounds(const Model<double>& model, int i, double margin, double& lo, double& hi) {
  lo = std::isfinite(model.lowerLimits()[i]) ? model.lowerLimits()[i] + margin : -kPi;
  hi = std::isfinite(model.upperLimits()[i]) ? model.upperLimits()[i] - margin : kPi;
  if (lo > hi) lo = hi = 0.5 * (model.lowerLimits()[i] + model.upperLimits()[i]);
}

}  // namespace detail

/// True when, after forwardKinematics, the end-effector is in front of the camera,
/// every keypoint is in view (at least `image_margin` pixels inside the image) and
/// the end-effector, the keypoints and every link origin are at least
/// `min_height_above_table` above the table (the root link and links fixed to it
/// are exempt: the base stands on the table).
inline bool configurationAcceptable(const Scene& scene, const Data<double>& data, const GroundTruth& gt,
                                    const CollectionOptions& opt) {
  if (!gt.ee_in_front) return false;
  if (scene.has_object && !gt.keypointsInImage(scene.camera, opt.image_margin)) return false;
  if (!scene.table.enabled) return true;
  const double floor = scene.table.height + opt.min_height_above_table;
  for (int li = 1; li < scene.robot.numLinks(); ++li) {
    const Joint<double>& j = scene.robot.joint(scene.robot.link(li).parent_joint);
    if (j.parent_link == 0 && !j.isMoving()) continue;
    if (data.world_T_link[static_cast<size_t>(li)].t.z() < floor) return false;
  }
  for (const auto& k : gt.keypoints_world)
    if (k.z() < floor) return false;
  return gt.world_T_ee.t.z() >= floor;
}

/// Runs the protocol; the images are rendered with scene.camera (its size is the data set's).
inline Dataset collectDataset(const Scene& scene, const CollectionOptions& opt = {}) {
  KINEGRAD_CHECK(opt.num_sequences >= 0 && opt.frames_per_sequence > 0, ValueError,
                 "collectDataset: need num_sequences >= 0 and frames_per_sequence > 0, got ", opt.num_sequences, ", ",
                 opt.frames_per_sequence);
  KINEGRAD_CHECK(std::isfinite(opt.rate_hz) && opt.rate_hz > 0, ValueError,
                 "collectDataset: rate_hz must be positive, got ", opt.rate_hz);
  KINEGRAD_CHECK(opt.wrist_min_frequency > 0 && opt.wrist_min_frequency <= opt.wrist_max_frequency &&
                     opt.wrist_amplitude >= 0,
                 ValueError, "collectDataset: need 0 < wrist_min_frequency <= wrist_max_frequency and amplitude >= 0");
  const Model<double>& model = scene.robot;
  const std::vector<int> wrist = detail::wristCoordinates(model, opt.wrist_coordinates);
  const int nq = model.nq();
  const int T = opt.frames_per_sequence;

  Dataset ds;
  ds.robot_name = model.name();
  ds.ee_link = scene.eeLinkName();
  for (int i = 0; i < nq; ++i) ds.joint_names.push_back(model.coordinateName(i));
  ds.intrinsics = scene.camera.intrinsics();
  ds.world_T_camera = scene.camera.world_T_camera();
  ds.far_plane = scene.far_plane;
  ds.rate_hz = opt.rate_hz;
  ds.has_object = scene.has_object;
  if (scene.has_object) {
    ds.object_name = scene.object.name;
    ds.ee_T_object = scene.object.ee_T_object;
    ds.keypoints_in_ee = scene.object.keypointsInEe();
  }
  ds.samples.reserve(static_cast<size_t>(opt.num_sequences) * T);

  Data<double> data(model);
  std::vector<Eigen::VectorXd> qs(static_cast<size_t>(T));
  std::vector<GroundTruth> gts(static_cast<size_t>(T));
  std::vector<RenderResult> frames(static_cast<size_t>(opt.render_images ? T : 0));
  RenderWorkspace workspace;
  for (int seq = 0; seq < opt.num_sequences; ++seq) {
    Rng rng = Rng::forStream(opt.seed, static_cast<std::uint64_t>(seq));
    bool found = false;
    for (int attempt = 0; attempt < opt.max_attempts_per_sequence && !found; ++attempt) {
      Eigen::VectorXd q0(nq);
      for (int i = 0; i < nq; ++i) {
        double lo, hi;
        detail::samplingBounds(model, i, opt.limit_margin, lo, hi);
        q0[i] = rng.uniform(lo, hi);
      }
      // Wrist motion: q_w(t) = c + a · sin(2π f t + φ), kept inside the limits by
      // clipping the amplitude to the distance from the centre c to the bounds.
      Eigen::VectorXd centre = q0, amp = Eigen::VectorXd::Zero(nq), freq = Eigen::VectorXd::Zero(nq),
                      phase = Eigen::VectorXd::Zero(nq);
      for (int c : wrist) {
        double lo, hi;
        detail::samplingBounds(model, c, opt.limit_margin, lo, hi);
        amp[c] = rng.uniform(0.5, 1.0) * opt.wrist_amplitude;
        freq[c] = rng.uniform(opt.wrist_min_frequency, opt.wrist_max_frequency);
        phase[c] = rng.uniform(0.0, 2.0 * kPi);
        // Start at q0: choose the centre so that c + a sin(φ) = q0, then fit in bounds.
        centre[c] = q0[c] - amp[c] * std::sin(phase[c]);
        if (centre[c] - amp[c] < lo || centre[c] + amp[c] > hi) {
          centre[c] = std::min(std::max(centre[c], lo), hi);
          amp[c] = std::max(0.0, std::min({amp[c], centre[c] - lo, hi - centre[c]}));
        }
      }
      bool ok = true;
      for (int f = 0; f < T && ok; ++f) {
        const double t = f / opt.rate_hz;
        Eigen::VectorXd q = q0;
        for (int c : wrist) q[c] = centre[c] + amp[c] * std::sin(2.0 * kPi * freq[c] * t + phase[c]);
        forwardKinematics(model, data, q);
        gts[static_cast<size_t>(f)] = computeGroundTruth(scene, data);
        ok = configurationAcceptable(scene, data, gts[static_cast<size_t>(f)], opt);
        qs[static_cast<size_t>(f)] = q;
      }
      // Rendered frames (only for candidates that passed the cheap kinematic checks).
      for (int f = 0; f < T && ok && opt.render_images; ++f) {
        RenderOptions ro = opt.render;
        ro.noise_seed = opt.render.noise_seed ^ (static_cast<std::uint64_t>(seq) * 1000003ULL + static_cast<std::uint64_t>(f));
        forwardKinematics(model, data, qs[static_cast<size_t>(f)]);
        render(scene, data, ro, frames[static_cast<size_t>(f)], workspace);
        if (scene.has_object && opt.min_object_fraction > 0) {
          const auto& lp = frames[static_cast<size_t>(f)].labels.pixels;
          ok = double(std::count(lp.begin(), lp.end(), kLabelObject)) >= opt.min_object_fraction * double(lp.size());
        }
      }
      found = ok;
    }
    KINEGRAD_CHECK(found, ValueError, "collectDataset: no acceptable start configuration for sequence ", seq, " after ",
                   opt.max_attempts_per_sequence, " attempts (seed ", opt.seed,
                   "); is the object in the camera's view for some configurations?");
    for (int f = 0; f < T; ++f) {
      Sample s;
      s.sequence = seq;
      s.frame = f;
      s.time = f / opt.rate_hz;
      s.q = qs[static_cast<size_t>(f)];
      s.has_ground_truth = true;
      s.ground_truth = gts[static_cast<size_t>(f)];
      if (opt.render_images) {
        RenderResult& r = frames[static_cast<size_t>(f)];
        s.rgb = std::move(r.rgb);
        s.depth = std::move(r.depth);
        if (opt.keep_labels) s.labels = std::move(r.labels);
      }
      ds.samples.push_back(std::move(s));
    }
  }
  return ds;
}

struct SineMotionOptions {
  int num_transitions = 2000;
  /// Transitions per episode; each episode draws new sinusoids (the last one may be shorter).
  int steps_per_episode = 100;
  double dt = 0.2;  // 5 Hz, as the image data
  std::uint64_t seed = 0;
  double limit_margin = 0.1;
  /// Per-joint amplitude as a fraction of its half range, drawn from [min, max].
  double min_amplitude_fraction = 0.1;
  double max_amplitude_fraction = 0.5;
  double min_frequency = 0.05;  // Hz
  double max_frequency = 0.4;
};

/// θ_j(t) = c_j + a_j sin(2π f_j t + φ_j) within [lower + margin, upper − margin]
/// (±π for unlimited joints); u_t = θ_{t+1} − θ_t.
inline std::vector<Transition> sineMotionDataset(const Model<double>& model, const SineMotionOptions& opt = {}) {
  KINEGRAD_CHECK(opt.num_transitions >= 0 && opt.steps_per_episode > 0, ValueError,
                 "sineMotionDataset: need num_transitions >= 0 and steps_per_episode > 0");
  KINEGRAD_CHECK(std::isfinite(opt.dt) && opt.dt > 0, ValueError, "sineMotionDataset: dt must be positive, got ",
                 opt.dt);
  KINEGRAD_CHECK(0 <= opt.min_amplitude_fraction && opt.min_amplitude_fraction <= opt.max_amplitude_fraction &&
                     opt.max_amplitude_fraction <= 1.0 && 0 < opt.min_frequency &&
                     opt.min_frequency <= opt.max_frequency,
                 ValueError, "sineMotionDataset: amplitude fractions must satisfy 0 <= min <= max <= 1 and "
                             "frequencies 0 < min <= max");
  const int nq = model.nq();
  std::vector<Transition> out;
  out.reserve(static_cast<size_t>(opt.num_transitions));
  for (int episode = 0; static_cast<int>(out.size()) < opt.num_transitions; ++episode) {
    Rng rng = Rng::forStream(opt.seed, 0x51DE0000ULL + static_cast<std::uint64_t>(episode));
    Eigen::VectorXd c(nq), a(nq), f(nq), ph(nq);
    for (int j = 0; j < nq; ++j) {
      double lo, hi;
      detail::samplingBounds(model, j, opt.limit_margin, lo, hi);
      const double half = 0.5 * (hi - lo);
      a[j] = half * rng.uniform(opt.min_amplitude_fraction, opt.max_amplitude_fraction);
      c[j] = rng.uniform(lo + a[j], hi - a[j]);
      f[j] = rng.uniform(opt.min_frequency, opt.max_frequency);
      ph[j] = rng.uniform(0.0, 2.0 * kPi);
    }
    auto theta = [&](int step) {
      Eigen::VectorXd th(nq);
      for (int j = 0; j < nq; ++j) th[j] = c[j] + a[j] * std::sin(2.0 * kPi * f[j] * step * opt.dt + ph[j]);
      return th;
    };
    Eigen::VectorXd cur = theta(0);
    for (int s = 0; s < opt.steps_per_episode && static_cast<int>(out.size()) < opt.num_transitions; ++s) {
      Transition tr;
      tr.theta = cur;
      tr.theta_next = theta(s + 1);
      tr.u = tr.theta_next - tr.theta;
      cur = tr.theta_next;
      out.push_back(std::move(tr));
    }
  }
  return out;
}

}  // namespace scene
}  // namespace kinegrad
