#pragma once
// Jacobians through forward kinematics with dual numbers, the model cast once.
//
//   DualKinematics<> dk(model);                   // model.cast<Dual<double, 8>>() once
//   Matrix6X<double> J = dk.linkJacobian(q, "iiwa_link_ee");
//
// Each call seeds q's dual lanes (q[i] = Dual(q_i, i − begin) for the coordinates of
// one pass, constants elsewhere) and runs forward kinematics on the cast model:
// ceil(nq / Lanes) passes. The result is the same as the analytic linkJacobian /
// frameJacobian / pointJacobian (kinematics/jacobian.hpp) to rounding; use it to check
// those, or as the template for differentiating your own function of the poses:
//   v_i = ∂p/∂q_i (the lanes of the position), [ω_i]× = (∂R/∂q_i) Rᵀ.
// One DualKinematics per thread (it owns a Data).

#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <type_traits>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/kinematics/model.hpp"

namespace kinegrad {

template <int Lanes = 8>
class DualKinematics {
  static_assert(Lanes > 0, "kinegrad::DualKinematics<Lanes>: Lanes must be a positive lane count");

 public:
  using D = Dual<double, Lanes>;

  explicit DualKinematics(const Model<double>& model) : model_(model.template cast<D>()), data_(model_) {}

  /// The cast model and the workspace of the last pass (its poses are those of q).
  const Model<D>& model() const { return model_; }
  const Data<D>& data() const { return data_; }

  /// 6×nq world-aligned (or rf) Jacobian of a link, as linkJacobian.
  template <class Q>
  Matrix6X<double> linkJacobian(const Eigen::MatrixBase<Q>& q, int link,
                                ReferenceFrame rf = ReferenceFrame::WorldAligned) {
    detail::checkLinkIndex(model_, link, "DualKinematics::linkJacobian");
    return poseJacobian(q, [link](const Data<D>& d) -> const RigidTransform<D>& { return d.world_T_link[link]; },
                        rf);
  }
  template <class Q>
  Matrix6X<double> linkJacobian(const Eigen::MatrixBase<Q>& q, const std::string& link,
                                ReferenceFrame rf = ReferenceFrame::WorldAligned) {
    return linkJacobian(q, model_.linkIndex(link), rf);
  }

  /// 6×nq Jacobian of an extra frame, as frameJacobian.
  template <class Q>
  Matrix6X<double> frameJacobian(const Eigen::MatrixBase<Q>& q, int frame,
                                 ReferenceFrame rf = ReferenceFrame::WorldAligned) {
    detail::checkFrameIndex(model_, frame, "DualKinematics::frameJacobian");
    return poseJacobian(
        q, [frame](const Data<D>& d) -> const RigidTransform<D>& { return d.world_T_frame[frame]; }, rf);
  }
  template <class Q>
  Matrix6X<double> frameJacobian(const Eigen::MatrixBase<Q>& q, const std::string& frame,
                                 ReferenceFrame rf = ReferenceFrame::WorldAligned) {
    return frameJacobian(q, model_.frameIndex(frame), rf);
  }

  /// 3×nq Jacobian of the point p_link fixed to a link, as pointJacobian.
  template <class Q, class P>
  Matrix3X<double> pointJacobian(const Eigen::MatrixBase<Q>& q, int link, const Eigen::MatrixBase<P>& p_link) {
    detail::checkLinkIndex(model_, link, "DualKinematics::pointJacobian");
    KINEGRAD_CHECK(p_link.rows() == 3 && p_link.cols() == 1, SizeError,
                   "DualKinematics::pointJacobian: p_link: expected 3x1, got ", p_link.rows(), "x", p_link.cols());
    const Vector3<D> p = p_link.template cast<double>().template cast<D>();
    Matrix3X<double> J(3, model_.nq());
    forEachPass(q, [&](int begin, int width) {
      const Vector3<D> p_world = data_.world_T_link[link] * p;
      for (int l = 0; l < width; ++l)
        for (int r = 0; r < 3; ++r) J(r, begin + l) = p_world[r].v[l];
    });
    return J;
  }
  template <class Q, class P>
  Matrix3X<double> pointJacobian(const Eigen::MatrixBase<Q>& q, const std::string& link,
                                 const Eigen::MatrixBase<P>& p_link) {
    return pointJacobian(q, model_.linkIndex(link), p_link);
  }

 private:
  /// Runs one seeded forward-kinematics pass per chunk of Lanes coordinates and calls
  /// read(begin, width) after each (lanes 0..width-1 are coordinates begin..begin+width-1).
  template <class Q, class Read>
  void forEachPass(const Eigen::MatrixBase<Q>& q, Read&& read) {
    static_assert(std::is_arithmetic<typename Q::Scalar>::value,
                  "kinegrad::DualKinematics: pass q as plain numbers (e.g. Eigen::VectorXd); it seeds the lanes");
    detail::checkConfiguration(model_, q, "DualKinematics");
    const int nq = model_.nq();
    VectorX<D> qd(nq);
    for (int begin = 0; begin < nq; begin += Lanes) {
      const int width = std::min(Lanes, nq - begin);
      for (int i = 0; i < nq; ++i) {
        const double qi = static_cast<double>(q[i]);
        qd[i] = (i >= begin && i < begin + width) ? D(qi, i - begin) : D(qi);
      }
      forwardKinematicsUnchecked(model_, data_, qd);
      read(begin, width);
    }
  }

  template <class Q, class Pose>
  Matrix6X<double> poseJacobian(const Eigen::MatrixBase<Q>& q, Pose&& pose, ReferenceFrame rf) {
    Matrix6X<double> J(6, model_.nq());
    RigidTransform<double> world_T_x;
    forEachPass(q, [&](int begin, int width) {
      const RigidTransform<D>& T = pose(data_);
      for (int r = 0; r < 3; ++r) {
        world_T_x.t[r] = T.t[r].a;
        for (int c = 0; c < 3; ++c) world_T_x.R(r, c) = T.R(r, c).a;
      }
      for (int l = 0; l < width; ++l) {
        Eigen::Matrix3d dR;
        for (int r = 0; r < 3; ++r) {
          J(r, begin + l) = T.t[r].v[l];
          for (int c = 0; c < 3; ++c) dR(r, c) = T.R(r, c).v[l];
        }
        const Eigen::Matrix3d W = dR * world_T_x.R.transpose();  // [ω]×, antisymmetric up to rounding
        J(3, begin + l) = 0.5 * (W(2, 1) - W(1, 2));
        J(4, begin + l) = 0.5 * (W(0, 2) - W(2, 0));
        J(5, begin + l) = 0.5 * (W(1, 0) - W(0, 1));
      }
    });
    detail::convertReference(world_T_x, rf, J);
    return J;
  }

  Model<D> model_;
  Data<D> data_;
};

}  // namespace kinegrad
