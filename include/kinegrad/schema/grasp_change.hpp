#pragma once
// Noticing that the grasp has changed, from the schema's residuals on fresh
// detections (beyond the paper, whose future work it is).
//
// Per frame t with joint angles θ_t and detected keypoints z_t, the residual of
// keypoint k is r_tk = (u, v)_tk − h_φ(θ_t)_k^(u,v) (pixels; depth is left out:
// it has holes and depends on the surface the keypoint lands on). The frame's
// statistic is the mean over the visible keypoints of min(|r_tk|²/σ², c²): each
// keypoint's squared residual in units of the detector's pixel noise σ, clipped
// at c = clip_sigma so that one gross detection error adds at most c²/K. σ is
// estimated on calibration frames taken under the current grasp, robustly:
// σ² = median_tk |r_tk|² / (2 ln 2) (for Gaussian noise |r|²/σ² is χ²₂, whose
// median is 2 ln 2). Without the clipping this is χ²_{2K}/K; averaging over the
// keypoints (rather than taking their median) keeps the power to see a shift of a
// few σ that every keypoint shares, which is what a re-grasp causes.
//
// Decision (a windowed run test): frame t "exceeds" when its statistic is above
// τ, the (1 − α) quantile of the statistic over the calibration frames; an
// alarm is raised when at least m of the last W frames exceed. With independent
// frames and no change, the per-frame false-alarm probability is then the
// binomial tail P(Bin(W, α) ≥ m) (falseAlarmProbability()); the defaults
// α = 0.02, W = 5, m = 3 give 7.8e-5 per frame, 0.075 expected false alarms in
// 1 000 frames, and a change noticed after 3 frames at the earliest.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad {
namespace schema {

struct GraspMonitorOptions {
  double exceed_probability = 0.02;  ///< α: per-frame probability of exceeding τ under the current grasp
  int window = 5;                    ///< W: frames in the decision window
  int min_exceeding = 3;             ///< m: exceeding frames in the window that raise the alarm
  int min_calibration_frames = 50;   ///< calibrate() needs at least this many frames with a visible keypoint
  double clip_sigma = 4.0;           ///< c: a keypoint's |r|/σ is clipped here (one gross error adds at most c²/K)
};

/// One frame's outcome.
struct GraspMonitorUpdate {
  double statistic = 0;   ///< mean_k min(|r_k|²/σ², c²) (NaN when no keypoint is visible: then not counted)
  bool exceeded = false;  ///< statistic > τ
  int exceeding_in_window = 0;
  bool alarm = false;     ///< at least m of the last W frames exceeded
};

class GraspChangeMonitor {
 public:
  GraspChangeMonitor(const Model<double>& model, const PinholeCamera& camera, const VirtualLinks& links,
                     const GraspMonitorOptions& options = {})
      : model_(model), data_(model_), camera_(camera), options_(options) {
    KINEGRAD_CHECK(options.exceed_probability > 0 && options.exceed_probability < 1, ValueError,
                   "GraspChangeMonitor: exceed_probability must be in (0, 1), got ", options.exceed_probability);
    KINEGRAD_CHECK(options.clip_sigma > 0, ValueError, "GraspChangeMonitor: clip_sigma must be positive, got ",
                   options.clip_sigma);
    KINEGRAD_CHECK(options.window >= 1 && options.min_exceeding >= 1 && options.min_exceeding <= options.window,
                   ValueError, "GraspChangeMonitor: need 1 <= min_exceeding <= window, got ", options.min_exceeding,
                   " and ", options.window);
    setLinks(links);
  }

  /// Replaces the schema (after re-learning φ); keeps the calibration (the detector's noise) and clears the window.
  void setLinks(const VirtualLinks& links) {
    KINEGRAD_CHECK(links.size() >= 1, SizeError, "GraspChangeMonitor: expected at least 1 virtual link, got 0");
    parent_ = links.parent_link.empty() ? defaultParentLink(model_, "GraspChangeMonitor")
                                         : model_.linkIndex(links.parent_link);
    phi_ = links.phi;
    reset();
  }

  /// Estimates σ and τ from frames under the current grasp (held out from the fit when possible).
  void calibrate(const KeypointDataset& frames) {
    std::vector<double> r2_all;
    std::vector<std::vector<double>> per_frame;
    for (size_t t = 0; t < frames.size(); ++t) {
      std::vector<double> r2 = squaredResiduals(frames[t], "GraspChangeMonitor::calibrate");
      if (r2.empty()) continue;
      r2_all.insert(r2_all.end(), r2.begin(), r2.end());
      per_frame.push_back(std::move(r2));
    }
    KINEGRAD_CHECK(static_cast<int>(per_frame.size()) >= options_.min_calibration_frames, SizeError,
                   "GraspChangeMonitor::calibrate: expected at least ", options_.min_calibration_frames,
                   " frames with a visible keypoint, got ", per_frame.size());
    sigma2_ = std::max(median(r2_all) / (2.0 * std::log(2.0)), 1e-12);
    std::vector<double> stats;
    for (auto& r2 : per_frame) stats.push_back(frameStatistic(r2));
    std::sort(stats.begin(), stats.end());
    const double pos = (1.0 - options_.exceed_probability) * double(stats.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos)), hi = std::min(lo + 1, stats.size() - 1);
    threshold_ = stats[lo] + (pos - double(lo)) * (stats[hi] - stats[lo]);
    calibrated_ = true;
    reset();
  }

  /// One new frame (q, detected z, visibility); returns the decision after it.
  GraspMonitorUpdate update(const KeypointSample& frame) {
    KINEGRAD_CHECK(calibrated_, ValueError, "GraspChangeMonitor::update: call calibrate() first");
    GraspMonitorUpdate u;
    const std::vector<double> r2 = squaredResiduals(frame, "GraspChangeMonitor::update");
    if (r2.empty()) {
      u.statistic = std::numeric_limits<double>::quiet_NaN();
    } else {
      u.statistic = frameStatistic(r2);
      u.exceeded = u.statistic > threshold_;
      window_.push_back(u.exceeded);
      if (static_cast<int>(window_.size()) > options_.window) window_.pop_front();
    }
    u.exceeding_in_window = static_cast<int>(std::count(window_.begin(), window_.end(), true));
    u.alarm = u.exceeding_in_window >= options_.min_exceeding;
    return u;
  }

  void reset() { window_.clear(); }
  bool calibrated() const { return calibrated_; }
  double sigmaPixels() const { return std::sqrt(sigma2_); }
  double threshold() const { return threshold_; }
  const GraspMonitorOptions& options() const { return options_; }

  /// P(Bin(W, α) ≥ m): the per-frame false-alarm probability for independent frames without a change.
  double falseAlarmProbability() const {
    const int W = options_.window;
    const double a = options_.exceed_probability;
    double p = 0;
    for (int j = options_.min_exceeding; j <= W; ++j) p += binomial(W, j) * std::pow(a, j) * std::pow(1 - a, W - j);
    return p;
  }

 private:
  double frameStatistic(const std::vector<double>& r2) const {
    const double c2 = options_.clip_sigma * options_.clip_sigma;
    double s = 0;
    for (double x : r2) s += std::min(x / sigma2_, c2);
    return s / double(r2.size());
  }
  static double binomial(int n, int k) {
    double c = 1;
    for (int i = 1; i <= k; ++i) c = c * double(n - k + i) / double(i);
    return c;
  }
  static double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  }
  std::vector<double> squaredResiduals(const KeypointSample& s, const char* fn) {
    const Eigen::Index K = phi_.cols();
    KINEGRAD_CHECK(s.q.size() == model_.nq(), SizeError, fn, ": q: expected ", model_.nq(), ", got ", s.q.size());
    KINEGRAD_CHECK(s.q.allFinite(), ValueError, fn, ": q is not finite");
    KINEGRAD_CHECK(s.z.cols() == K, SizeError, fn, ": keypoints: expected 3x", K, ", got 3x", s.z.cols());
    KINEGRAD_CHECK(s.visible.empty() || static_cast<Eigen::Index>(s.visible.size()) == K, SizeError, fn,
                   ": visibility mask: expected ", K, " entries, got ", s.visible.size());
    Matrix3X<double> h;
    projectVirtualPoints(model_, data_, camera_, parent_, phi_, s.q, h);
    std::vector<double> r2;
    for (Eigen::Index k = 0; k < K; ++k) {
      if (!s.isVisible(static_cast<int>(k))) continue;
      KINEGRAD_CHECK(std::isfinite(s.z(0, k)) && std::isfinite(s.z(1, k)), ValueError, fn, ": keypoint ", k,
                     " is visible but its (u, v) is not finite (mark it not visible)");
      if (!std::isfinite(h(0, k)) || !std::isfinite(h(1, k))) continue;  // predicted behind the camera
      r2.push_back((s.z.col(k).head<2>() - h.col(k).head<2>()).squaredNorm());
    }
    return r2;
  }

  Model<double> model_;
  Data<double> data_;
  PinholeCamera camera_;
  GraspMonitorOptions options_;
  int parent_ = 0;
  Matrix3X<double> phi_;
  double sigma2_ = 1, threshold_ = 0;
  bool calibrated_ = false;
  std::deque<bool> window_;
};

}  // namespace schema
}  // namespace kinegrad
