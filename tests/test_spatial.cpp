// Spatial algebra: skew, rotations (axis-angle, URDF rpy and back, gimbal lock
// included), RigidTransform (compose, inverse, act, matrix) and sinCos.
// Oracles are independent of the code under test: matrices written out element
// by element, elementary rotations multiplied by hand, closed forms at
// gimbal lock, and finite differences for every derivative. Every template is
// instantiated for double, float and a dual number.

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/LU>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/port.hpp"
#include "kinegrad/scalar.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"
#include "kinegrad/spatial/rotation.hpp"
#include "kinegrad/spatial/sincos.hpp"
#include "support/eigen_matchers.hpp"
#include "support/gradient_check.hpp"
#include "support/random.hpp"

namespace {

using kinegrad::Matrix3;
using kinegrad::RigidTransform;
using kinegrad::Vector3;
using D3 = kinegrad::Dual<double, 3>;
using kinegrad::kPi;

/// The double values of a matrix of any scalar.
template <class S, int R, int C>
Eigen::Matrix<double, R, C> values(const Eigen::Matrix<S, R, C>& m) {
  Eigen::Matrix<double, R, C> out(m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.size(); ++i) out.data()[i] = kinegrad::value(m.data()[i]);
  return out;
}

/// Comparison tolerance: a few ulps of the scalar's value type.
template <class S>
double tolerance() {
  return std::is_same<S, float>::value ? 2e-6 : 1e-14;
}

// Elementary rotations written out element by element (the oracle for rpy).
Eigen::Matrix3d Rx(double a) {
  Eigen::Matrix3d R;
  R << 1, 0, 0,  //
      0, std::cos(a), -std::sin(a),  //
      0, std::sin(a), std::cos(a);
  return R;
}
Eigen::Matrix3d Ry(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), 0, std::sin(a),  //
      0, 1, 0,  //
      -std::sin(a), 0, std::cos(a);
  return R;
}
Eigen::Matrix3d Rz(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0,  //
      std::sin(a), std::cos(a), 0,  //
      0, 0, 1;
  return R;
}

Eigen::Matrix3d matrix3(double a00, double a01, double a02, double a10, double a11, double a12, double a20, double a21,
                        double a22) {
  Eigen::Matrix3d M;
  M << a00, a01, a02, a10, a11, a12, a20, a21, a22;
  return M;
}

}  // namespace

TEMPLATE_TEST_CASE("skew(w) is the cross-product matrix", "[spatial]", double, float, D3) {
  using S = TestType;
  const Vector3<S> w(S(1), S(2), S(3));
  const Matrix3<S> K = kinegrad::skew(w);
  CHECK_THAT(values(K), kgtest::isApprox(matrix3(0, -3, 2, 3, 0, -1, -2, 1, 0), 0.0));
  // (1, 2, 3) × (4, 5, 6) = (2·6 − 3·5, 3·4 − 1·6, 1·5 − 2·4).
  const Vector3<S> v(S(4), S(5), S(6));
  CHECK_THAT(values(Vector3<S>(K * v)), kgtest::isApprox(Eigen::Vector3d(-3, 6, -3), tolerance<S>()));
  CHECK_THAT(values(Matrix3<S>(kinegrad::skew(Vector3<S>::Zero().eval()))), kgtest::isApprox(Eigen::Matrix3d::Zero(), 0.0));
}

TEMPLATE_TEST_CASE("rotationAboutAxis against hand-computed rotations", "[spatial]", double, float, D3) {
  using S = TestType;
  const double a = 0.7, c = std::cos(a), s = std::sin(a);
  const double tol = 4 * tolerance<S>();
  CHECK_THAT(values(kinegrad::rotationAboutAxis(Vector3<S>::UnitZ().eval(), S(a))),
             kgtest::isApprox(matrix3(c, -s, 0, s, c, 0, 0, 0, 1), tol));
  CHECK_THAT(values(kinegrad::rotationAboutAxis(Vector3<S>::UnitY().eval(), S(a))),
             kgtest::isApprox(matrix3(c, 0, s, 0, 1, 0, -s, 0, c), tol));
  CHECK_THAT(values(kinegrad::rotationAboutAxis(Vector3<S>::UnitX().eval(), S(a))),
             kgtest::isApprox(matrix3(1, 0, 0, 0, c, -s, 0, s, c), tol));
  // Zero angle: the identity; π about x: diag(1, −1, −1).
  const Vector3<S> oblique = Vector3<S>(S(1), S(-2), S(2)) / S(3);
  CHECK_THAT(values(kinegrad::rotationAboutAxis(oblique, S(0))), kgtest::isApprox(Eigen::Matrix3d::Identity(), 0.0));
  CHECK_THAT(values(kinegrad::rotationAboutAxis(Vector3<S>::UnitX().eval(), S(kPi))),
             kgtest::isApprox(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(), tol));
  // 120° about (1, 1, 1)/√3 cycles the axes: x → y → z → x.
  const Vector3<S> diagonal = Vector3<S>(S(1), S(1), S(1)) / S(std::sqrt(3.0));
  CHECK_THAT(values(kinegrad::rotationAboutAxis(diagonal, S(2 * kPi / 3))),
             kgtest::isApprox(matrix3(0, 0, 1, 1, 0, 0, 0, 1, 0), tol));
  // Proper rotation for an oblique axis: orthonormal, det +1, the axis fixed.
  const Eigen::Matrix3d R = values(kinegrad::rotationAboutAxis(oblique, S(-2.1)));
  CHECK_THAT(Eigen::Matrix3d(R.transpose() * R), kgtest::isApprox(Eigen::Matrix3d::Identity(), tol));
  CHECK(R.determinant() == Approx(1.0).margin(tol));
  CHECK_THAT(Eigen::Vector3d(R * values(oblique)), kgtest::isApprox(values(oblique), tol));
}

TEMPLATE_TEST_CASE("rotationFromRpy is Rz(yaw) Ry(pitch) Rx(roll), written out by hand", "[spatial]", double, float,
                   D3) {
  using S = TestType;
  const double tol = 4 * tolerance<S>();
  // Quarter turns, whose products are exact signed permutations.
  const double h = kPi / 2;
  CHECK_THAT(values(kinegrad::rotationFromRpy(S(h), S(0), S(0))), kgtest::isApprox(matrix3(1, 0, 0, 0, 0, -1, 0, 1, 0), tol));
  CHECK_THAT(values(kinegrad::rotationFromRpy(S(0), S(h), S(0))), kgtest::isApprox(matrix3(0, 0, 1, 0, 1, 0, -1, 0, 0), tol));
  CHECK_THAT(values(kinegrad::rotationFromRpy(S(0), S(0), S(h))), kgtest::isApprox(matrix3(0, -1, 0, 1, 0, 0, 0, 0, 1), tol));
  // Rz(90°) Rx(90°) (URDF order) = [[0 0 1] [1 0 0] [0 1 0]]; the reverse order would give
  // Rx(90°) Rz(90°) = [[0 −1 0] [0 0 −1] [1 0 0]].
  CHECK_THAT(values(kinegrad::rotationFromRpy(S(h), S(0), S(h))), kgtest::isApprox(matrix3(0, 0, 1, 1, 0, 0, 0, 1, 0), tol));
  // Ordinary angles and the zero rotation.
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 20; ++trial) {
    const double r = kgtest::uniform(rng, -kPi, kPi), p = kgtest::uniform(rng, -kPi, kPi),
                 y = kgtest::uniform(rng, -kPi, kPi);
    INFO("rpy " << r << " " << p << " " << y);
    CHECK_THAT(values(kinegrad::rotationFromRpy(S(r), S(p), S(y))), kgtest::isApprox(Rz(y) * Ry(p) * Rx(r), tol));
  }
  CHECK_THAT(values(kinegrad::rotationFromRpy(S(0), S(0), S(0))), kgtest::isApprox(Eigen::Matrix3d::Identity(), 0.0));
  // RigidTransform::fromXyzRpy is the URDF <origin>.
  const RigidTransform<S> T = RigidTransform<S>::fromXyzRpy(Vector3<S>(S(1), S(2), S(3)), Vector3<S>(S(h), S(0), S(h)));
  CHECK_THAT(values(T.R), kgtest::isApprox(matrix3(0, 0, 1, 1, 0, 0, 0, 1, 0), tol));
  CHECK_THAT(values(T.t), kgtest::isApprox(Eigen::Vector3d(1, 2, 3), 0.0));
}

TEMPLATE_TEST_CASE("rpyFromRotation inverts rotationFromRpy, gimbal lock has the closed form", "[spatial]", double,
                   float, D3) {
  using S = TestType;
  const double tol = std::is_same<S, float>::value ? 5e-5 : 1e-12;
  KGTEST_SEEDED_RNG(rng);
  for (int trial = 0; trial < 50; ++trial) {
    // Pitch inside (−90°, 90°): the angles themselves come back.
    const double r = kgtest::uniform(rng, -3.1, 3.1), p = kgtest::uniform(rng, -1.5, 1.5),
                 y = kgtest::uniform(rng, -3.1, 3.1);
    INFO("rpy " << r << " " << p << " " << y);
    const Matrix3<S> R = (Rz(y) * Ry(p) * Rx(r)).cast<S>();
    CHECK_THAT(values(kinegrad::rpyFromRotation(R)), kgtest::isApprox(Eigen::Vector3d(r, p, y), tol));
  }
  CHECK_THAT(values(kinegrad::rpyFromRotation(Matrix3<S>::Identity().eval())),
             kgtest::isApprox(Eigen::Vector3d::Zero(), 0.0));
  // Gimbal lock. Multiplying out Rz(y) Ry(±90°) Rx(r) by hand:
  //   pitch = +90°: [[0, sin(r − y), cos(r − y)], [0, cos(r − y), −sin(r − y)], [−1, 0, 0]]
  //   pitch = −90°: [[0, −sin(r + y), −cos(r + y)], [0, cos(r + y), −sin(r + y)], [1, 0, 0]]
  // Only r − y (resp. r + y) is determined; the convention is roll = 0, so yaw = y − r (y + r).
  const double r = 0.4, y = -1.1;
  const Eigen::Matrix3d up = matrix3(0, std::sin(r - y), std::cos(r - y), 0, std::cos(r - y), -std::sin(r - y), -1, 0, 0);
  const Eigen::Matrix3d down = matrix3(0, -std::sin(r + y), -std::cos(r + y), 0, std::cos(r + y), -std::sin(r + y), 1, 0, 0);
  CHECK_THAT(up, kgtest::isApprox(Rz(y) * Ry(kPi / 2) * Rx(r), 1e-15));  // the hand product, checked once
  CHECK_THAT(down, kgtest::isApprox(Rz(y) * Ry(-kPi / 2) * Rx(r), 1e-15));
  const Eigen::Vector3d rpy_up = values(kinegrad::rpyFromRotation(Matrix3<S>(up.cast<S>())));
  const Eigen::Vector3d rpy_down = values(kinegrad::rpyFromRotation(Matrix3<S>(down.cast<S>())));
  CHECK_THAT(rpy_up, kgtest::isApprox(Eigen::Vector3d(0, kPi / 2, y - r), tol));
  CHECK_THAT(rpy_down, kgtest::isApprox(Eigen::Vector3d(0, -kPi / 2, y + r), tol));
  // Whatever the split, the angles rebuild the rotation.
  CHECK_THAT(Eigen::Matrix3d(Rz(rpy_up.z()) * Ry(rpy_up.y()) * Rx(rpy_up.x())), kgtest::isApprox(up, tol));
  CHECK_THAT(Eigen::Matrix3d(Rz(rpy_down.z()) * Ry(rpy_down.y()) * Rx(rpy_down.x())), kgtest::isApprox(down, tol));
}

TEMPLATE_TEST_CASE("RigidTransform compose, act, inverse and matrix against hand-computed values", "[spatial]", double,
                   float, D3) {
  using S = TestType;
  const double tol = 4 * tolerance<S>();
  // a_T_b: 90° about z, then (1, 0, 0); b_T_c: 90° about x, then (0, 2, 3).
  const Matrix3<S> Rz90 = matrix3(0, -1, 0, 1, 0, 0, 0, 0, 1).cast<S>();
  const Matrix3<S> Rx90 = matrix3(1, 0, 0, 0, 0, -1, 0, 1, 0).cast<S>();
  const RigidTransform<S> a_T_b(Rz90, Vector3<S>(S(1), S(0), S(0)));
  const RigidTransform<S> b_T_c(Rx90, Vector3<S>(S(0), S(2), S(3)));
  // a_T_c = (Rz90 Rx90, Rz90 (0, 2, 3) + (1, 0, 0)) = ([[0 0 1] [1 0 0] [0 1 0]], (−1, 0, 3)).
  const RigidTransform<S> a_T_c = a_T_b * b_T_c;
  CHECK_THAT(values(a_T_c.R), kgtest::isApprox(matrix3(0, 0, 1, 1, 0, 0, 0, 1, 0), tol));
  CHECK_THAT(values(a_T_c.t), kgtest::isApprox(Eigen::Vector3d(-1, 0, 3), tol));
  // Act: Rz90 (1, 2, 3) + (1, 0, 0) = (−1, 1, 3); and through c: a_T_c (1, 2, 3) = (3 − 1, 1, 2 + 3).
  const Vector3<S> p(S(1), S(2), S(3));
  CHECK_THAT(values(Vector3<S>(a_T_b * p)), kgtest::isApprox(Eigen::Vector3d(-1, 1, 3), tol));
  CHECK_THAT(values(Vector3<S>(a_T_c * p)), kgtest::isApprox(Eigen::Vector3d(2, 1, 5), tol));
  CHECK_THAT(values(Vector3<S>(a_T_b * (b_T_c * p))), kgtest::isApprox(Eigen::Vector3d(2, 1, 5), tol));
  // Inverse: b_T_a = (Rz90ᵀ, −Rz90ᵀ (1, 0, 0)) = ([[0 1 0] [−1 0 0] [0 0 1]], (0, 1, 0)).
  const RigidTransform<S> b_T_a = a_T_b.inverse();
  CHECK_THAT(values(b_T_a.R), kgtest::isApprox(matrix3(0, 1, 0, -1, 0, 0, 0, 0, 1), tol));
  CHECK_THAT(values(b_T_a.t), kgtest::isApprox(Eigen::Vector3d(0, 1, 0), tol));
  CHECK_THAT(values(Vector3<S>(b_T_a * Vector3<S>(S(-1), S(1), S(3)))), kgtest::isApprox(Eigen::Vector3d(1, 2, 3), tol));
  const RigidTransform<S> id = a_T_c * a_T_c.inverse();
  CHECK_THAT(values(id.R), kgtest::isApprox(Eigen::Matrix3d::Identity(), tol));
  CHECK_THAT(values(id.t), kgtest::isApprox(Eigen::Vector3d::Zero(), tol));
  // matrix(): the homogeneous 4 × 4, element by element; composition is its product.
  Eigen::Matrix4d M_ab;
  M_ab << 0, -1, 0, 1,  //
      1, 0, 0, 0,  //
      0, 0, 1, 0,  //
      0, 0, 0, 1;
  CHECK_THAT(values(a_T_b.matrix()), kgtest::isApprox(M_ab, 0.0));
  Eigen::Matrix4d M_bc;
  M_bc << 1, 0, 0, 0,  //
      0, 0, -1, 2,  //
      0, 1, 0, 3,  //
      0, 0, 0, 1;
  CHECK_THAT(values(b_T_c.matrix()), kgtest::isApprox(M_bc, 0.0));
  CHECK_THAT(values(a_T_c.matrix()), kgtest::isApprox(Eigen::Matrix4d(M_ab * M_bc), tol));
  CHECK_THAT(values(b_T_a.matrix()), kgtest::isApprox(Eigen::Matrix4d(M_ab.inverse()), tol));
  // Constructors and cast.
  CHECK_THAT(values(RigidTransform<S>::Identity().matrix()), kgtest::isApprox(Eigen::Matrix4d::Identity(), 0.0));
  const RigidTransform<S> tr = RigidTransform<S>::fromTranslation(Vector3<S>(S(1), S(-2), S(0.5)));
  CHECK_THAT(values(Vector3<S>(tr * p)), kgtest::isApprox(Eigen::Vector3d(2, 0, 3.5), tol));
  const RigidTransform<S> rot = RigidTransform<S>::fromRotation(Rz90);
  CHECK_THAT(values(Vector3<S>(rot * p)), kgtest::isApprox(Eigen::Vector3d(-2, 1, 3), tol));
  CHECK_THAT(values(a_T_c.template cast<D3>().t), kgtest::isApprox(Eigen::Vector3d(-1, 0, 3), tol));
}

TEST_CASE("rotation and transform derivatives match finite differences, at zero and ordinary points", "[spatial]") {
  kgtest::GradientCheckOptions fd;
  fd.abs_tol = 1e-9;
  fd.rel_tol = 1e-9;
  auto flat = [](const auto& M) {
    using S = typename std::decay_t<decltype(M)>::Scalar;
    return Eigen::Matrix<S, Eigen::Dynamic, 1>(Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>>(M.data(), M.size()));
  };
  // x = (axis (3), angle): Rodrigues, with the axis not normalised inside (so all four inputs matter).
  auto about_axis = [&](const auto& x) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    return flat(kinegrad::rotationAboutAxis(Vector3<S>(x.template head<3>()), x[3]));
  };
  auto rpy = [&](const auto& x) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    return flat(kinegrad::rotationFromRpy<S>(x[0], x[1], x[2]));
  };
  auto rpy_back = [&](const auto& x) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    return Eigen::Matrix<S, Eigen::Dynamic, 1>(kinegrad::rpyFromRotation(kinegrad::rotationFromRpy<S>(x[0], x[1], x[2])));
  };
  // x = (rpy, xyz of a_T_b, point): a_T_b⁻¹ (a_T_b a_T_b p) — compose, act and inverse together.
  auto transforms = [&](const auto& x) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    const RigidTransform<S> T = RigidTransform<S>::fromXyzRpy(Vector3<S>(x.template segment<3>(3)),
                                                              Vector3<S>(x.template head<3>()));
    const Vector3<S> p = x.template tail<3>();
    Eigen::Matrix<S, Eigen::Dynamic, 1> out(6);
    out << Vector3<S>(T.inverse() * ((T * T) * p)), Vector3<S>((T * T).inverse() * p);
    return out;
  };
  KGTEST_SEEDED_RNG(rng);
  Eigen::Vector4d axis_zero(0.6, 0.0, 0.8, 0.0), axis_any;
  axis_any << kgtest::uniformVector(rng, 3, -1, 1), kgtest::uniform(rng, -3, 3);
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(about_axis, axis_zero, fd));
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(about_axis, axis_any, fd));
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero(), any = kgtest::uniformVector(rng, 3, -1.4, 1.4);
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(rpy, zero, fd));
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(rpy, any, fd));
  // rpyFromRotation ∘ rotationFromRpy is the identity away from gimbal lock: its Jacobian is I.
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(rpy_back, zero, fd));
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(rpy_back, any, fd));
  CHECK_THAT(kinegrad::jacobian(rpy_back, any).jacobian, kgtest::isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  Eigen::VectorXd tx(9);
  tx << any, kgtest::uniformVector(rng, 6, -1, 1);
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(transforms, tx, fd));
  KGTEST_CHECK_GRADIENT(kgtest::checkAutodiffJacobian(transforms, Eigen::VectorXd::Zero(9).eval(), fd));
}

TEST_CASE("sinCos agrees with std::sin and std::cos", "[spatial]") {
  KGTEST_SEEDED_RNG(rng);
  double worst = 0;
  for (int k = 0; k < 20000; ++k) {
    const double x = k < 10000 ? kgtest::uniform(rng, -7.0, 7.0) : kgtest::uniform(rng, -2e4, 2e4);
    double s, c;
    kinegrad::sinCos(x, s, c);
    worst = std::max({worst, std::abs(s - std::sin(x)), std::abs(c - std::cos(x))});
  }
  CHECK(worst < 4e-16);
  for (double x : {0.0, -0.0, kPi / 4, kPi / 2, kPi, -kPi, 1e6, -3e7}) {
    double s, c;
    kinegrad::sinCos(x, s, c);
    CHECK(std::abs(s - std::sin(x)) < 4e-16);
    CHECK(std::abs(c - std::cos(x)) < 4e-16);
  }
  double s, c;
  kinegrad::sinCos(std::numeric_limits<double>::quiet_NaN(), s, c);
  CHECK((std::isnan(s) && std::isnan(c)));
}

TEST_CASE("sinCos of a dual number equals sin and cos of it, nested and dynamic duals included", "[spatial]") {
  KGTEST_SEEDED_RNG(rng);
  for (int k = 0; k < 200; ++k) {
    const double x = kgtest::uniform(rng, -20.0, 20.0);
    const kinegrad::Dual<double, 3> d(x, 1);
    kinegrad::Dual<double, 3> s, c;
    kinegrad::sinCos(d, s, c);
    const kinegrad::Dual<double, 3> s_ref = sin(d), c_ref = cos(d);
    CHECK(std::abs(s.a - s_ref.a) < 4e-16);
    CHECK(std::abs(c.a - c_ref.a) < 4e-16);
    for (int i = 0; i < 3; ++i) {
      CHECK(std::abs(s.v.lane(i) - s_ref.v.lane(i)) < 4e-16);
      CHECK(std::abs(c.v.lane(i) - c_ref.v.lane(i)) < 4e-16);
    }
    // Second order: d²/dx² sin = −sin, through a nested dual.
    using D2 = kinegrad::Dual<kinegrad::Dual<double, 1>, 1>;
    const D2 dd(kinegrad::Dual<double, 1>(x, 0), 0);
    D2 s2, c2;
    kinegrad::sinCos(dd, s2, c2);
    CHECK(std::abs(s2.v.lane(0).v.lane(0) + std::sin(x)) < 1e-15);
    CHECK(std::abs(c2.v.lane(0).v.lane(0) + std::cos(x)) < 1e-15);
    const kinegrad::Dual<double, Eigen::Dynamic> dyn(x, 1, 4);
    kinegrad::Dual<double, Eigen::Dynamic> sd, cd;
    kinegrad::sinCos(dyn, sd, cd);
    CHECK(std::abs(sd.v.lane(1) - std::cos(x)) < 4e-16);
    CHECK(std::abs(cd.v.lane(1) + std::sin(x)) < 4e-16);
    CHECK(sd.v.lane(0) == 0.0);
  }
}

TEST_CASE("sinCosArray gives sinCos's values, bit for bit, on every path", "[spatial]") {
  KGTEST_SEEDED_RNG(rng);
  // Within the reduced range (the vectorised loop) and with one entry outside it (the fallback).
  for (const double outlier : {0.0, 3e5, std::numeric_limits<double>::infinity()}) {
    std::vector<double> x(37), s(37), c(37);
    for (double& v : x) v = kgtest::uniform(rng, -50.0, 50.0);
    x[3] = -0.0;
    x[5] = kPi / 2;
    x[7] = -kPi;
    if (outlier != 0.0) x[20] = outlier;
    kinegrad::sinCosArray(x.data(), s.data(), c.data(), static_cast<int>(x.size()));
    for (size_t i = 0; i < x.size(); ++i) {
      double s1, c1;
      kinegrad::sinCos(x[i], s1, c1);
      if (std::isnan(s1)) {
        CHECK((std::isnan(s[i]) && std::isnan(c[i])));
        continue;
      }
      CHECK(s[i] == s1);
      CHECK(c[i] == c1);
      CHECK(std::signbit(s[i]) == std::signbit(s1));
    }
  }
  kinegrad::sinCosArray(nullptr, nullptr, nullptr, 0);  // an empty batch touches nothing
}
