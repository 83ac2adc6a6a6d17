#pragma once
// Virtual links: the paper's extended body schema. K points φ_k rigidly
// attached to one link of the robot (the end-effector by default), whose
// camera projections are the object's keypoints:
//
//   h_φ(θ)_k = project(world_T_parent(θ) · φ_k) = (u, v, depth).
//
// φ is stored as a 3×K matrix (column k = φ_k, metres, parent-link
// coordinates). The learned points become extra frames of the model
// (withFrame, kinematics/model_builder.hpp), so forward kinematics, Jacobians, the camera and the
// planner see them like any other frame.

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/kinematics/model_builder.hpp"

namespace kinegrad {
namespace schema {

struct VirtualLinks {
  std::string parent_link;          ///< link the points hang from
  Eigen::Matrix3Xd phi;             ///< 3×K translations in parent-link coordinates
  std::vector<std::string> names;   ///< frame names; empty = "virtual_0" … "virtual_{K-1}"
  Eigen::MatrixXd covariance;       ///< optional 3K×3K covariance of vec(φ) (empty = unknown)

  int size() const { return static_cast<int>(phi.cols()); }
  std::string name(int k) const {
    return names.empty() ? "virtual_" + std::to_string(k) : names.at(static_cast<size_t>(k));
  }
  /// Per-coordinate standard deviations (3×K) from the covariance diagonal (NaN if unknown).
  Eigen::Matrix3Xd stddev() const {
    Eigen::Matrix3Xd s = Eigen::Matrix3Xd::Constant(3, phi.cols(), std::numeric_limits<double>::quiet_NaN());
    if (covariance.rows() == 3 * phi.cols() && covariance.cols() == 3 * phi.cols())
      for (Eigen::Index i = 0; i < 3 * phi.cols(); ++i) s.data()[i] = std::sqrt(std::max(0.0, covariance(i, i)));
    return s;
  }
  /// Throws if the fields are inconsistent (names/covariance sizes, NaN in φ, empty parent).
  void validate(const char* fn = "VirtualLinks") const {
    KINEGRAD_CHECK(!parent_link.empty(), ValueError, fn, ": parent_link is empty");
    KINEGRAD_CHECK(phi.cols() > 0, SizeError, fn, ": phi: expected at least 1 point, got 0");
    KINEGRAD_CHECK(phi.allFinite(), ValueError, fn, ": phi contains NaN or infinite values");
    // A point 1000 km from its link is no grasped object; such numbers overflow the projection.
    KINEGRAD_CHECK(phi.cwiseAbs().maxCoeff() <= 1e6, ValueError, fn,
                   ": phi has a coordinate of ", phi.cwiseAbs().maxCoeff(), " m; at most 1e6 m is accepted");
    KINEGRAD_CHECK(names.empty() || static_cast<Eigen::Index>(names.size()) == phi.cols(), SizeError, fn,
                   ": names: expected ", phi.cols(), " (or none), got ", names.size());
    KINEGRAD_CHECK(covariance.size() == 0 || (covariance.rows() == 3 * phi.cols() && covariance.cols() == 3 * phi.cols()),
                   SizeError, fn, ": covariance: expected ", 3 * phi.cols(), "x", 3 * phi.cols(), " (or empty), got ",
                   covariance.rows(), "x", covariance.cols());
  }
};

/// The link virtual points hang from when none is named: the robot's one leaf link (its
/// end-effector, the last link of a chain). A branched robot (more than one leaf) has no
/// such default: ValueError naming the leaves, so that the wrong hand is never picked.
inline int defaultParentLink(const Model<double>& model, const char* fn) {
  const std::vector<int> leaves = model.leafLinks();
  if (KINEGRAD_UNLIKELY(leaves.size() != 1)) {
    std::string names;
    for (int l : leaves) names += (names.empty() ? "'" : ", '") + model.link(l).name + "'";
    KINEGRAD_THROW(ValueError, fn, ": model '", model.name(), "' has ", leaves.size(), " leaf links (", names,
                   "), so there is no default parent link: name the link that holds the object (parent_link)");
  }
  return leaves.front();
}

/// The model plus one extra frame per virtual point (translation φ_k, identity rotation).
inline Model<double> extendModel(const Model<double>& model, const VirtualLinks& links) {
  links.validate("extendModel");
  Model<double> out = model;
  const int parent = model.linkIndex(links.parent_link);
  for (int k = 0; k < links.size(); ++k)
    out = withFrame(out, links.name(k), parent, RigidTransform<double>::fromTranslation(links.phi.col(k)));
  return out;
}

/// Indices of the virtual-point frames in an extended model (LookupError if missing).
template <class S>
std::vector<int> virtualFrameIndices(const Model<S>& extended, const VirtualLinks& links) {
  std::vector<int> idx;
  for (int k = 0; k < links.size(); ++k) idx.push_back(extended.frameIndex(links.name(k)));
  return idx;
}

/// Projects the given frames' origins: z (3×K) = (u, v, depth) per frame, after
/// forwardKinematics(model, data, q). Returns false if any point is not in front
/// of the camera (its u, v are NaN). Optionally the stacked 3K×nq Jacobian J_z_q
/// (analytic: camera Jacobian · point Jacobian).
template <class S>
bool projectFrames(const Model<S>& model, const Data<S>& data, const PinholeCamera& camera,
                   const std::vector<int>& frames, Matrix3X<S>& z, MatrixX<S>* J_z_q = nullptr) {
  const Eigen::Index K = static_cast<Eigen::Index>(frames.size());
  z.resize(3, K);
  Matrix3X<S> points;
  MatrixX<S> J_p_q;
  framePositions(model, data, frames, points, J_z_q ? &J_p_q : nullptr);
  if (J_z_q) J_z_q->resize(3 * K, model.nq());
  bool all_in_front = true;
  Matrix3<S> J_uvd_p;
  for (Eigen::Index k = 0; k < K; ++k) {
    const Projection<S> pr = camera.project<S>(points.col(k), J_z_q ? &J_uvd_p : nullptr);
    z.col(k) = pr.uvd;
    all_in_front = all_in_front && pr.in_front;
    if (J_z_q) J_z_q->middleRows(3 * k, 3).noalias() = J_uvd_p * J_p_q.middleRows(3 * k, 3);
  }
  return all_in_front;
}

/// h_φ(θ) for points φ (3×K) on `parent_link` of a (non-extended) model, any scalar:
/// runs forwardKinematics(model, data, q) and projects world_T_parent · φ_k.
template <class S, class Q>
bool projectVirtualPoints(const Model<S>& model, Data<S>& data, const PinholeCamera& camera, int parent_link,
                          const Matrix3X<S>& phi, const Eigen::MatrixBase<Q>& q, Matrix3X<S>& z) {
  KINEGRAD_CHECK(parent_link >= 0 && parent_link < model.numLinks(), LookupError,
                 "projectVirtualPoints: parent_link: expected a link index in 0..", model.numLinks() - 1, " of model '",
                 model.name(), "', got ", parent_link);
  forwardKinematics(model, data, q);
  const RigidTransform<S>& world_T_parent = data.world_T_link.at(static_cast<size_t>(parent_link));
  z.resize(3, phi.cols());
  bool all_in_front = true;
  for (Eigen::Index k = 0; k < phi.cols(); ++k) {
    const Projection<S> pr = camera.project<S>(world_T_parent * phi.col(k));
    z.col(k) = pr.uvd;
    all_in_front = all_in_front && pr.in_front;
  }
  return all_in_front;
}

}  // namespace schema
}  // namespace kinegrad
