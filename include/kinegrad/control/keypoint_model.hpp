#pragma once
// The paper's predictive model of keypoints: the robot, the camera and the
// learned virtual links, h_φ(θ) = project(world_T_frame_k(θ)) for the K
// virtual-point frames of an extended model. Immutable; the mutable state
// lives in a per-thread KeypointModel::Workspace.
//
// The model is also held cast to the dual types the rollout gradients use:
// Dual<double, 7> (one lane per joint of a 7-DoF arm, the fast path) and
// Dual<double, Dynamic> (any nq).

#include <Eigen/Core>
#include <optional>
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
  static constexpr int kFastLanes = 7;
  using DualFast = Dual<double, kFastLanes>;
  using DualDyn = Dual<double, Eigen::Dynamic>;

  /// From a robot model and learned virtual links (extends the model with their frames).
  KeypointModel(const Model<double>& model, const PinholeCamera& camera, const schema::VirtualLinks& links)
      : KeypointModel(schema::extendModel(model, links), camera, namesOf(links)) {}

  /// From an already extended model and the names of its keypoint frames.
  KeypointModel(Model<double> extended, const PinholeCamera& camera, const std::vector<std::string>& frame_names)
      : model_(std::move(extended)), camera_(camera) {
    KINEGRAD_CHECK(!frame_names.empty(), SizeError, "KeypointModel: expected at least 1 keypoint frame, got 0");
    KINEGRAD_CHECK(model_.nq() > 0, SizeError, "KeypointModel: the model has no joints (nq = 0)");
    for (const auto& n : frame_names) frames_.push_back(model_.frameIndex(n));
    model_dyn_ = model_.cast<DualDyn>();
    if (model_.nq() == kFastLanes) model_fast_ = model_.cast<DualFast>();
  }

  int nq() const { return model_.nq(); }
  int numKeypoints() const { return static_cast<int>(frames_.size()); }
  const Model<double>& model() const { return model_; }
  const Model<DualDyn>& modelDyn() const { return model_dyn_; }
  /// Only when nq() == 7.
  const Model<DualFast>& modelFast() const {
    KINEGRAD_CHECK(model_fast_.has_value(), Error, "KeypointModel::modelFast: nq is ", nq(), ", not 7");
    return *model_fast_;
  }
  bool hasFastPath() const { return model_fast_.has_value(); }
  const PinholeCamera& camera() const { return camera_; }
  const std::vector<int>& frames() const { return frames_; }

  /// Per-thread workspace.
  struct Workspace {
    explicit Workspace(const KeypointModel& km)
        : data(km.model_), data_dyn(km.model_dyn_) {
      if (km.model_fast_) data_fast.emplace(*km.model_fast_);
    }
    Data<double> data;
    Data<DualDyn> data_dyn;
    std::optional<Data<DualFast>> data_fast;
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
  Model<DualDyn> model_dyn_;
  std::optional<Model<DualFast>> model_fast_;
};

}  // namespace control
}  // namespace kinegrad
