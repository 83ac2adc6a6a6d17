#pragma once
// The paper's predictive model of keypoints: the robot, the camera and the
// learned virtual links, h_φ(θ) = project(world_T_frame_k(θ)) for the K
// virtual-point frames of an extended model. Immutable; the mutable state
// lives in a per-thread KeypointModel::Workspace.
//
// The model is also held cast to Dual<double, 7>, the dual type the rollout
// gradients use: one lane per joint of a 7-DoF arm, and for other arms nq lanes
// of 7 (nq < 7) or passes of 7 lanes each (nq > 7). No TU that includes control/
// instantiates kinematics over Dual<double, Dynamic> (it heap-allocates every
// temporary and cost a placing program about 11 s of compile time).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/virtual_links.hpp"

namespace kinegrad {
namespace control {

class KeypointModel {
 public:
  static constexpr int kDualLanes = 7;
  using DualScalar = Dual<double, kDualLanes>;

  /// From a robot model and learned virtual links (extends the model with their frames).
  KeypointModel(const Model<double>& model, const PinholeCamera& camera, const schema::VirtualLinks& links)
      : KeypointModel(schema::extendModel(model, links), camera, namesOf(links)) {}

  /// From an already extended model and the names of its keypoint frames.
  KeypointModel(Model<double> extended, const PinholeCamera& camera, const std::vector<std::string>& frame_names)
      : model_(std::move(extended)), camera_(camera) {
    KINEGRAD_CHECK(!frame_names.empty(), SizeError, "KeypointModel: expected at least 1 keypoint frame, got 0");
    KINEGRAD_CHECK(model_.nq() > 0, SizeError, "KeypointModel: the model has no joints (nq = 0)");
    for (const auto& n : frame_names) frames_.push_back(model_.frameIndex(n));
    model_dual_ = model_.cast<DualScalar>();
  }

  int nq() const { return model_.nq(); }
  int numKeypoints() const { return static_cast<int>(frames_.size()); }
  const Model<double>& model() const { return model_; }
  /// The model cast to Dual<double, 7> (any nq: the gradients seed up to 7 joints per pass).
  const Model<DualScalar>& dualModel() const { return model_dual_; }
  const PinholeCamera& camera() const { return camera_; }
  const std::vector<int>& frames() const { return frames_; }

  /// Per-thread workspace.
  struct Workspace {
    explicit Workspace(const KeypointModel& km)
        : data(km.model_), data_dual(km.model_dual_) {}
    Data<double> data;
    Data<DualScalar> data_dual;
    Matrix3X<double> points;   // scratch for the analytic Jacobian
    MatrixX<double> J_points_q;
  };
  Workspace makeWorkspace() const { return Workspace(*this); }

  /// h_φ(θ): 3×K (u, v, depth). A point not in front of the camera has NaN u, v
  /// (and `all_in_front`, if given, is set false). Optionally J_z_q (3K×nq, analytic).
  Eigen::Matrix3Xd keypoints(Workspace& ws, const Eigen::VectorXd& q, Eigen::MatrixXd* J_z_q = nullptr,
                             bool* all_in_front = nullptr) const {
    forwardKinematics(model_, ws.data, q);
    Matrix3X<double> z;
    const bool ok = schema::projectFrames(model_, ws.data, camera_, frames_, z, J_z_q);
    if (all_in_front) *all_in_front = ok;
    return z;
  }

 private:
  static std::vector<std::string> namesOf(const schema::VirtualLinks& links) {
    std::vector<std::string> n;
    for (int k = 0; k < links.size(); ++k) n.push_back(links.name(k));
    return n;
  }
  Model<double> model_;
  PinholeCamera camera_;
  std::vector<int> frames_;
  Model<DualScalar> model_dual_;
};

}  // namespace control
}  // namespace kinegrad
