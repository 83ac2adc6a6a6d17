// Forward-mode AD against a hand-written Jacobian, all in the same run, on a corpus of
// differently written functions (issue 12: a dual number must be fast on code we did not
// write, at the flags users build with).
//
// The function: a 7-revolute chain with the KUKA LBR iiwa 14 R820 geometry (URDF joint
// origins and rpy), three points fixed to the flange, projected by a pinhole camera
// (fx = fy = 500, cx = cy = 320) that looks at the arm from about 2 m, to (u, v, depth):
// 9 outputs, a 9 x 7 Jacobian J_uvd_q. Written four ways (the corpus):
//   eigen    Eigen fixed-size 3x3 / 3-vector code (the original benchmark)
//   arrays   plain scalar code: rotations as C arrays of 9 scalars, for loops, sin/cos
//   mixed    scalar code that mixes double constants and duals heavily: each joint's
//            rotation by Rodrigues' formula c I + s K + (1 - c) a a^T with constant
//            double matrices, u = (fx x + cx z) / z
//   kinegrad kinegrad's own FK and projection (projectVirtualPoints) through a model
//            cast once with Model::cast<Dual>() (Dual only: the model takes no other scalar)
// Each is differentiated by
//   * kinegrad::Dual<double, 7> (stored padded to 8), and Dual<double, 8> on `eigen`
//   * Eigen::AutoDiffScalar with 7 (and 8 on `eigen`) fixed derivative lanes
//   * ceres::Jet<double, 7> (and 8 on `eigen`)   (if Ceres was found)
// against the analytic baseline: for eigen / arrays / mixed the hand-written Jacobian
// below (FK in double + geometric columns z_i x (p_k - o_i) through the projection
// derivative), for kinegrad its analytic pointPosition Jacobian through the camera's.
// Every variant is checked against its baseline before anything is timed. The summary
// prints each as a ratio to its function's analytic baseline (minimum CPU time over
// repetitions, which is robust to other load), and one `corpus` line per cell for
// scripts/bench_ad_corpus.sh, which builds the table over the four flag sets.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <unsupported/Eigen/AutoDiff>

#include "kinegrad/ad/dual.hpp"
#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/schema/virtual_links.hpp"

#if defined(KINEGRAD_BENCH_HAVE_CERES)
#include <ceres/jet.h>
#endif

#ifndef KINEGRAD_BENCH_FLAGS
#define KINEGRAD_BENCH_FLAGS "unknown flags"
#endif

namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Jacobian = Eigen::Matrix<double, 9, 7>;
using Output = Eigen::Matrix<double, 9, 1>;
using Config = Eigen::Matrix<double, 7, 1>;

Mat3 rpyToMatrix(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

struct Scene {
  std::array<Mat3, 7> jointR;  // parent_R_joint (fixed part of each joint's origin)
  std::array<Vec3, 7> jointT;  // parent_t_joint
  Vec3 flangeT;                // link7_t_flange
  std::array<Vec3, 3> points;  // flange_p_k
  Mat3 camR;                   // camera_R_world
  Vec3 camT;                   // camera_t_world
  double fx = 500, fy = 500, cx = 320, cy = 320;
  // The same as plain row-major arrays, for the scalar-code functions.
  double jr[7][9], jt[7][3], ft[3], pts[3][3], cr[9], ct[3];
  // Eye, target and up of the camera (the kinegrad function builds a PinholeCamera from them).
  Vec3 eye{2.0, 0.3, 0.8}, target{0.0, 0.0, 0.6}, up{0, 0, 1};

  Scene() {
    const double h = 1.5707963267948966, pi = 3.141592653589793;
    const double rpy[7][3] = {{0, 0, 0}, {h, 0, pi}, {h, 0, pi}, {h, 0, 0}, {-h, pi, 0}, {h, 0, 0}, {-h, pi, 0}};
    const double xyz[7][3] = {{0, 0, 0.1575}, {0, 0, 0.2025}, {0, 0.2045, 0}, {0, 0, 0.2155},
                              {0, 0.1845, 0}, {0, 0, 0.2155}, {0, 0.081, 0}};
    for (int i = 0; i < 7; ++i) {
      jointR[i] = rpyToMatrix(rpy[i][0], rpy[i][1], rpy[i][2]);
      jointT[i] = Vec3(xyz[i][0], xyz[i][1], xyz[i][2]);
    }
    flangeT = Vec3(0, 0, 0.045);
    points = {Vec3(0.05, 0.0, 0.03), Vec3(0.0, 0.06, 0.05), Vec3(-0.04, -0.03, 0.08)};
    // Camera 2 m in front of the arm, looking at its middle; image y points down.
    const Vec3 zc = (target - eye).normalized();
    const Vec3 xc = zc.cross(up).normalized();
    const Vec3 yc = zc.cross(xc);
    camR.row(0) = xc.transpose();
    camR.row(1) = yc.transpose();
    camR.row(2) = zc.transpose();
    camT = -camR * eye;
    for (int i = 0; i < 7; ++i)
      for (int r = 0; r < 3; ++r) {
        jt[i][r] = jointT[i](r);
        for (int c = 0; c < 3; ++c) jr[i][3 * r + c] = jointR[i](r, c);
      }
    for (int r = 0; r < 3; ++r) {
      ft[r] = flangeT(r);
      ct[r] = camT(r);
      for (int k = 0; k < 3; ++k) pts[k][r] = points[k](r);
      for (int c = 0; c < 3; ++c) cr[3 * r + c] = camR(r, c);
    }
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

// The test function, generic in the scalar S: y = (u_k, v_k, depth_k) for k = 0..2.
template <typename S>
void projectFlangePoints(const Eigen::Matrix<S, 7, 1>& q, Eigen::Matrix<S, 9, 1>& y) {
  using std::cos;
  using std::sin;
  const Scene& sc = scene();
  Eigen::Matrix<S, 3, 3> R = Eigen::Matrix<S, 3, 3>::Identity();  // world_R_link
  Eigen::Matrix<S, 3, 1> p = Eigen::Matrix<S, 3, 1>::Zero();      // world_p_link
  for (int i = 0; i < 7; ++i) {
    p += R * sc.jointT[i];
    const Eigen::Matrix<S, 3, 3> Rf = R * sc.jointR[i];
    const S c = cos(q(i)), s = sin(q(i));
    // R = Rf * Rz(q_i): only the first two columns change.
    R.col(0) = Rf.col(0) * c + Rf.col(1) * s;
    R.col(1) = Rf.col(1) * c - Rf.col(0) * s;
    R.col(2) = Rf.col(2);
  }
  p += R * sc.flangeT;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix<S, 3, 1> pw = p + R * sc.points[k];
    const Eigen::Matrix<S, 3, 1> pc = sc.camR * pw + sc.camT;
    const S invZ = S(1.0) / pc(2);
    y(3 * k + 0) = sc.fx * pc(0) * invZ + sc.cx;
    y(3 * k + 1) = sc.fy * pc(1) * invZ + sc.cy;
    y(3 * k + 2) = pc(2);
  }
}

// The same function as plain scalar code: rotations as arrays of 9 scalars (row-major),
// for loops, sin/cos of the joint angles, no Eigen types (how a user often writes it).
template <typename S>
void projectScalarArrays(const S* q, S* y) {
  using std::cos;
  using std::sin;
  const Scene& sc = scene();
  S R[9] = {S(1), S(0), S(0), S(0), S(1), S(0), S(0), S(0), S(1)};
  S p[3] = {S(0), S(0), S(0)};
  for (int i = 0; i < 7; ++i) {
    const double* t = sc.jt[i];
    const double* F = sc.jr[i];
    for (int r = 0; r < 3; ++r) p[r] += R[3 * r] * t[0] + R[3 * r + 1] * t[1] + R[3 * r + 2] * t[2];
    S Rf[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Rf[3 * r + c] = R[3 * r] * F[c] + R[3 * r + 1] * F[3 + c] + R[3 * r + 2] * F[6 + c];
    const S c = cos(q[i]), s = sin(q[i]);
    for (int r = 0; r < 3; ++r) {
      R[3 * r] = Rf[3 * r] * c + Rf[3 * r + 1] * s;
      R[3 * r + 1] = Rf[3 * r + 1] * c - Rf[3 * r] * s;
      R[3 * r + 2] = Rf[3 * r + 2];
    }
  }
  for (int r = 0; r < 3; ++r) p[r] += R[3 * r] * sc.ft[0] + R[3 * r + 1] * sc.ft[1] + R[3 * r + 2] * sc.ft[2];
  for (int k = 0; k < 3; ++k) {
    S pw[3], pc[3];
    for (int r = 0; r < 3; ++r)
      pw[r] = p[r] + R[3 * r] * sc.pts[k][0] + R[3 * r + 1] * sc.pts[k][1] + R[3 * r + 2] * sc.pts[k][2];
    for (int r = 0; r < 3; ++r) pc[r] = sc.cr[3 * r] * pw[0] + sc.cr[3 * r + 1] * pw[1] + sc.cr[3 * r + 2] * pw[2] + sc.ct[r];
    const S invZ = 1.0 / pc[2];
    y[3 * k + 0] = sc.fx * pc[0] * invZ + sc.cx;
    y[3 * k + 1] = sc.fy * pc[1] * invZ + sc.cy;
    y[3 * k + 2] = pc[2];
  }
}

// The same function again, written with double constants everywhere: each joint rotation
// by Rodrigues' formula Rz = c I + s K + (1 - c) a a^T (a = z, constant double matrices,
// so most products are dual x double and many lanes multiply zeros), R <- (R F) Rz as a
// full 3x3 product, and u = (fx x + cx z) / z.
template <typename S>
void projectMixedConstants(const S* q, S* y) {
  using std::cos;
  using std::sin;
  static constexpr double kI[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  static constexpr double kK[9] = {0, -1, 0, 1, 0, 0, 0, 0, 0};
  static constexpr double kA[9] = {0, 0, 0, 0, 0, 0, 0, 0, 1};
  const Scene& sc = scene();
  S R[9], p[3];
  for (int j = 0; j < 9; ++j) R[j] = S(kI[j]);
  for (int r = 0; r < 3; ++r) p[r] = S(0.0);
  for (int i = 0; i < 7; ++i) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) p[r] = p[r] + sc.jt[i][c] * R[3 * r + c];
    const S c = cos(q[i]), s = sin(q[i]);
    const S one_minus_c = 1.0 - c;
    S Rz[9];
    for (int j = 0; j < 9; ++j) Rz[j] = kI[j] * c + kK[j] * s + kA[j] * one_minus_c;
    S Rf[9];
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) {
        S acc = S(0.0);
        for (int m = 0; m < 3; ++m) acc = acc + R[3 * r + m] * sc.jr[i][3 * m + col];
        Rf[3 * r + col] = acc;
      }
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) {
        S acc = S(0.0);
        for (int m = 0; m < 3; ++m) acc = acc + Rf[3 * r + m] * Rz[3 * m + col];
        R[3 * r + col] = acc;
      }
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) p[r] = p[r] + sc.ft[c] * R[3 * r + c];
  for (int k = 0; k < 3; ++k) {
    S pc[3];
    for (int r = 0; r < 3; ++r) {
      pc[r] = S(sc.ct[r]);
      for (int m = 0; m < 3; ++m) {
        S pw = p[m];
        for (int c = 0; c < 3; ++c) pw = pw + sc.pts[k][c] * R[3 * m + c];
        pc[r] = pc[r] + sc.cr[3 * r + m] * pw;
      }
    }
    y[3 * k + 0] = (sc.fx * pc[0] + sc.cx * pc[2]) / pc[2];
    y[3 * k + 1] = (sc.fy * pc[1] + sc.cy * pc[2]) / pc[2];
    y[3 * k + 2] = 0.5 * (pc[2] + pc[2]);
  }
}

// Hand-written Jacobian: FK in double, keeping each joint's world origin o_i and
// axis z_i; dp_k/dq_i = z_i x (p_k - o_i); chained with d(u, v, d)/d p_world.
void analyticJacobian(const Config& q, Output& y, Jacobian& J) {
  const Scene& sc = scene();
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  std::array<Vec3, 7> origin, axis;
  for (int i = 0; i < 7; ++i) {
    p += R * sc.jointT[i];
    const Mat3 Rf = R * sc.jointR[i];
    const double c = std::cos(q(i)), s = std::sin(q(i));
    R.col(0) = Rf.col(0) * c + Rf.col(1) * s;
    R.col(1) = Rf.col(1) * c - Rf.col(0) * s;
    R.col(2) = Rf.col(2);
    origin[i] = p;
    axis[i] = R.col(2);
  }
  p += R * sc.flangeT;
  for (int k = 0; k < 3; ++k) {
    const Vec3 pw = p + R * sc.points[k];
    const Vec3 pc = sc.camR * pw + sc.camT;
    const double invZ = 1.0 / pc(2);
    y(3 * k + 0) = sc.fx * pc(0) * invZ + sc.cx;
    y(3 * k + 1) = sc.fy * pc(1) * invZ + sc.cy;
    y(3 * k + 2) = pc(2);
    // d(u, v, depth)/d pc, then through camR: A = D * camR.
    Mat3 D;
    D << sc.fx * invZ, 0, -sc.fx * pc(0) * invZ * invZ, 0, sc.fy * invZ, -sc.fy * pc(1) * invZ * invZ, 0, 0, 1;
    const Mat3 A = D * sc.camR;
    for (int i = 0; i < 7; ++i) J.block<3, 1>(3 * k, i) = A * axis[i].cross(pw - origin[i]);
  }
}

// kinegrad's own FK and projection: the iiwa14 model, three points on its flange link
// (iiwa_link_ee, whose origin is the benchmark's flange), the same camera.
struct KinegradScene {
  kinegrad::Model<double> model = kinegrad::robots::iiwa14();
  int flange = model.linkIndex("iiwa_link_ee");
  kinegrad::PinholeCamera camera;
  Eigen::Matrix3Xd phi{3, 3};
  KinegradScene()
      : camera(kinegrad::PinholeCamera::lookAt(kinegrad::Intrinsics{500, 500, 320, 320, 640, 640}, scene().eye,
                                               scene().target, scene().up)) {
    for (int k = 0; k < 3; ++k) phi.col(k) = scene().points[k];
  }
};

const KinegradScene& kinegradScene() {
  static const KinegradScene s;
  return s;
}

// Analytic baseline of the kinegrad function: FK in double, pointPosition's analytic 3 x 7
// Jacobian, the camera's d(u, v, depth)/dp.
void kinegradAnalytic(const Config& q, Output& y, Jacobian& J) {
  const KinegradScene& ks = kinegradScene();
  static thread_local kinegrad::Data<double> data(ks.model);
  kinegrad::forwardKinematics(ks.model, data, q);
  kinegrad::Matrix3X<double> Jp;
  Mat3 Juvd;
  for (int k = 0; k < 3; ++k) {
    const Vec3 pw = kinegrad::pointPosition(ks.model, data, ks.flange, ks.phi.col(k), &Jp);
    const kinegrad::Projection<double> pr = ks.camera.project(pw, &Juvd);
    y.segment<3>(3 * k) = pr.uvd;
    J.middleRows<3>(3 * k).noalias() = Juvd * Jp;
  }
}

// The same by a dual number: the model cast once, seeded q, projectVirtualPoints.
template <typename S>
void kinegradDual(const Config& q, Output& y, Jacobian& J) {
  const KinegradScene& ks = kinegradScene();
  static const kinegrad::Model<S> model = ks.model.cast<S>();
  static const kinegrad::Matrix3X<S> phi = ks.phi.cast<S>();
  static thread_local kinegrad::Data<S> data(model);
  Eigen::Matrix<S, 7, 1> qd;
  for (int i = 0; i < 7; ++i) qd(i) = S(q(i), i);
  kinegrad::Matrix3X<S> z;
  kinegrad::schema::projectVirtualPoints(model, data, ks.camera, ks.flange, phi, qd, z);
  for (int k = 0; k < 3; ++k)
    for (int r = 0; r < 3; ++r) {
      y(3 * k + r) = z(r, k).a;
      for (int i = 0; i < 7; ++i) J(3 * k + r, i) = z(r, k).v[i];
    }
}

// ---------------------------------------------------------------------------
// The arithmetic floor. OpCount is a scalar that counts the operations a function performs
// (each is what a forward-mode dual must carry through its lanes); opFloor turns the counts
// into the fewest floating-point instructions any 8-lane dual (Dual<double, 7> padded, or 7
// lanes as 3 SSE2 packets + 1 scalar, as Eigen 3.4 vectorises AutoDiffScalar) needs, and those
// into a throughput floor in cycles for a core with two multiply/FMA and two add pipes as wide as
// the registers (Zen 5, this machine; on Zen 4, whose 512-bit operations take a 256-bit pipe for
// two cycles, the AVX-512 floor is the AVX2 one). libm's sincos is left out: the analytic
// Jacobian calls it too (docs/benchmarks.md, "The floor").
struct OpCounts {
  long mul_dd = 0, mul_ds = 0, add_dd = 0, add_ds = 0, div = 0, neg = 0, trig = 0;
};
OpCounts g_ops;
struct OpCount {
  double a = 0;
  OpCount() = default;
  OpCount(double x) : a(x) {}  // NOLINT: implicit, as a dual's constant
};
inline OpCount operator*(OpCount x, OpCount y) { return ++g_ops.mul_dd, OpCount(x.a * y.a); }
inline OpCount operator*(OpCount x, double y) { return ++g_ops.mul_ds, OpCount(x.a * y); }
inline OpCount operator*(double y, OpCount x) { return ++g_ops.mul_ds, OpCount(x.a * y); }
inline OpCount operator+(OpCount x, OpCount y) { return ++g_ops.add_dd, OpCount(x.a + y.a); }
inline OpCount operator-(OpCount x, OpCount y) { return ++g_ops.add_dd, OpCount(x.a - y.a); }
inline OpCount operator+(OpCount x, double y) { return ++g_ops.add_ds, OpCount(x.a + y); }
inline OpCount operator+(double y, OpCount x) { return ++g_ops.add_ds, OpCount(x.a + y); }
inline OpCount operator-(OpCount x, double y) { return ++g_ops.add_ds, OpCount(x.a - y); }
inline OpCount operator-(double y, OpCount x) { return ++g_ops.neg, OpCount(y - x.a); }
inline OpCount operator-(OpCount x) { return ++g_ops.neg, OpCount(-x.a); }
inline OpCount operator/(OpCount x, OpCount y) { return ++g_ops.div, OpCount(x.a / y.a); }
inline OpCount operator/(double y, OpCount x) { return ++g_ops.div, OpCount(y / x.a); }
inline OpCount& operator+=(OpCount& x, OpCount y) { return ++g_ops.add_dd, x.a += y.a, x; }
inline OpCount cos(OpCount x) { return ++g_ops.trig, OpCount(std::cos(x.a)); }
inline OpCount sin(OpCount x) { return ++g_ops.trig, OpCount(std::sin(x.a)); }

}  // namespace

namespace Eigen {
template <>
struct NumTraits<OpCount> : NumTraits<double> {
  using Real = OpCount;
  using NonInteger = OpCount;
  using Nested = OpCount;
  enum { IsComplex = 0, RequireInitialization = 1, ReadCost = 1, AddCost = 1, MulCost = 3 };
};
template <typename Op>
struct ScalarBinaryOpTraits<OpCount, double, Op> {
  using ReturnType = OpCount;
};
template <typename Op>
struct ScalarBinaryOpTraits<double, OpCount, Op> {
  using ReturnType = OpCount;
};
}  // namespace Eigen

namespace {

template <class F>
OpCounts countOps(F f) {
  g_ops = OpCounts{};
  f();
  return g_ops;
}

// Floor in cycles of the lane work for 8 lanes in `bytes`-wide registers; fma: a*b + c in one.
double laneFloorCycles(const OpCounts& c, int bytes, bool fma) {
  const double n = 64.0 / bytes;  // register operations per 8-lane operation
  // (x y)' = x' y + x y': two multiplies and an add, or a multiply and an FMA.
  const double mul = n * (c.mul_dd * 2.0 + c.mul_ds + c.div * 2.0 + c.trig);
  const double add = n * ((fma ? 0.0 : c.mul_dd + c.div) + c.add_dd + c.neg);
  // The values: one scalar operation each (multiplies and adds on their pipes).
  const double vmul = double(c.mul_dd + c.mul_ds + 2 * c.div), vadd = double(c.add_dd + c.add_ds + c.neg);
  return std::max((mul + vmul) / 2.0, (add + vadd) / 2.0);
}

void printFloor() {
  std::array<OpCount, 7> qc;  // the counts do not depend on q (the functions have no branches)
  std::array<OpCount, 9> yc;
  for (int i = 0; i < 7; ++i) qc[size_t(i)] = OpCount(0.1 * (i + 1));
  struct Row {
    const char* name;
    OpCounts c;
  };
  const Row rows[] = {
      {"eigen", countOps([&] {
         Eigen::Matrix<OpCount, 7, 1> qe;
         Eigen::Matrix<OpCount, 9, 1> ye;
         for (int i = 0; i < 7; ++i) qe(i) = qc[size_t(i)];
         projectFlangePoints(qe, ye);
       })},
      {"arrays", countOps([&] { projectScalarArrays(qc.data(), yc.data()); })},
      {"mixed", countOps([&] { projectMixedConstants(qc.data(), yc.data()); })},
  };
  std::printf("\nOperations per Jacobian (each carried through every lane by a forward-mode dual), and the\n"
              "floor in cycles of that lane work on two multiply/FMA + two add pipes (libm's sincos not included):\n");
  for (const Row& r : rows)
    std::printf("  %-7s dual*dual %3ld  dual*double %3ld  dual+-dual %3ld  dual+-double %3ld  neg %ld  div %ld  "
                "sin/cos %ld   floor: SSE2 %4.0f, AVX2+FMA %4.0f, AVX-512 %4.0f cycles\n",
                r.name, r.c.mul_dd, r.c.mul_ds, r.c.add_dd, r.c.add_ds, r.c.neg, r.c.div, r.c.trig,
                laneFloorCycles(r.c, 16, false), laneFloorCycles(r.c, 32, true), laneFloorCycles(r.c, 64, true));
}

// Seeding and read-back for each AD type.
template <typename S>
struct AdTraits;

template <int N>
struct AdTraits<kinegrad::Dual<double, N>> {
  using S = kinegrad::Dual<double, N>;
  static S seed(double x, int i) { return S(x, i); }
  static double value(const S& y) { return y.a; }
  static double d(const S& y, int i) { return y.v[i]; }
};

template <int N>
struct AdTraits<Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>> {
  using S = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
  static S seed(double x, int i) { return S(x, N, i); }
  static double value(const S& y) { return y.value(); }
  static double d(const S& y, int i) { return y.derivatives()(i); }
};

#if defined(KINEGRAD_BENCH_HAVE_CERES)
template <int N>
struct AdTraits<ceres::Jet<double, N>> {
  using S = ceres::Jet<double, N>;
  static S seed(double x, int i) { return S(x, i); }
  static double value(const S& y) { return y.a; }
  static double d(const S& y, int i) { return y.v[i]; }
};
#endif

// The corpus' generic functions, as types, so one adJacobian serves them all.
struct EigenFn {
  template <typename S>
  static void eval(const Eigen::Matrix<S, 7, 1>& q, Eigen::Matrix<S, 9, 1>& y) {
    projectFlangePoints(q, y);
  }
};
struct ArraysFn {
  template <typename S>
  static void eval(const Eigen::Matrix<S, 7, 1>& q, Eigen::Matrix<S, 9, 1>& y) {
    projectScalarArrays(q.data(), y.data());
  }
};
struct MixedFn {
  template <typename S>
  static void eval(const Eigen::Matrix<S, 7, 1>& q, Eigen::Matrix<S, 9, 1>& y) {
    projectMixedConstants(q.data(), y.data());
  }
};

template <typename F, typename S>
void adJacobian(const Config& q, Output& y, Jacobian& J) {
  using T = AdTraits<S>;
  Eigen::Matrix<S, 7, 1> qd;
  for (int i = 0; i < 7; ++i) qd(i) = T::seed(q(i), i);
  Eigen::Matrix<S, 9, 1> yd;
  F::eval(qd, yd);
  for (int r = 0; r < 9; ++r) {
    y(r) = T::value(yd(r));
    for (int i = 0; i < 7; ++i) J(r, i) = T::d(yd(r), i);
  }
}

using JacobianFn = void (*)(const Config&, Output&, Jacobian&);

const std::vector<Config>& configs() {
  static const std::vector<Config> qs = [] {
    std::mt19937 rng(20201106u);
    std::uniform_real_distribution<double> u(-1.2, 1.2);
    std::vector<Config> out(64);
    for (auto& q : out)
      for (int i = 0; i < 7; ++i) q(i) = u(rng);
    return out;
  }();
  return qs;
}

void runJacobian(benchmark::State& state, JacobianFn fn) {
  const auto& qs = configs();
  Output y;
  Jacobian J;
  std::size_t k = 0;
  for (auto _ : state) {
    fn(qs[k], y, J);
    benchmark::DoNotOptimize(y.data());
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
    k = (k + 1) & 63;
  }
}

struct Variant {
  std::string function;  // eigen, arrays, mixed, kinegrad
  std::string method;    // analytic, kinegrad_Dual7, ...
  JacobianFn fn;
  std::string name() const { return function + "/" + method; }
};

template <typename F>
void addGeneric(std::vector<Variant>& v, const char* function, bool eight_lanes) {
  using AutoDiff7 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 7, 1>>;
  using AutoDiff8 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 8, 1>>;
  v.push_back({function, "analytic", &analyticJacobian});
  v.push_back({function, "kinegrad_Dual7", &adJacobian<F, kinegrad::Dual<double, 7>>});
  if (eight_lanes) v.push_back({function, "kinegrad_Dual8", &adJacobian<F, kinegrad::Dual<double, 8>>});
  v.push_back({function, "Eigen_AutoDiff7", &adJacobian<F, AutoDiff7>});
  if (eight_lanes) v.push_back({function, "Eigen_AutoDiff8", &adJacobian<F, AutoDiff8>});
#if defined(KINEGRAD_BENCH_HAVE_CERES)
  v.push_back({function, "ceres_Jet7", &adJacobian<F, ceres::Jet<double, 7>>});
  if (eight_lanes) v.push_back({function, "ceres_Jet8", &adJacobian<F, ceres::Jet<double, 8>>});
#endif
}

const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = [] {
    std::vector<Variant> out;
    addGeneric<EigenFn>(out, "eigen", true);
    addGeneric<ArraysFn>(out, "arrays", false);
    addGeneric<MixedFn>(out, "mixed", false);
    out.push_back({"kinegrad", "analytic", &kinegradAnalytic});
    out.push_back({"kinegrad", "kinegrad_Dual7", &kinegradDual<kinegrad::Dual<double, 7>>});
    return out;
  }();
  return v;
}

// Every variant must agree with the analytic Jacobian before anything is timed.
bool verifyVariants() {
  bool ok = true;
  for (const auto& q : configs()) {
    Output y0, y0k;
    Jacobian J0, J0k;
    analyticJacobian(q, y0, J0);
    kinegradAnalytic(q, y0k, J0k);
    // The two baselines compute different cameras; each is checked against central differences.
    for (const auto& base : {std::make_pair(&analyticJacobian, "analytic"), std::make_pair(&kinegradAnalytic, "kinegrad/analytic")}) {
      Output yp, ym, yb;
      Jacobian Jb, Jn;
      base.first(q, yb, Jb);
      for (int i = 0; i < 7; ++i) {
        Config qp = q, qm = q;
        qp(i) += 1e-6;
        qm(i) -= 1e-6;
        base.first(qp, yp, Jn);
        base.first(qm, ym, Jn);
        const double e = ((yp - ym) / 2e-6 - Jb.col(i)).cwiseAbs().maxCoeff();
        if (!(e < 1e-4 * (1.0 + Jb.cwiseAbs().maxCoeff()))) {
          std::fprintf(stderr, "bench_ad: %s disagrees with central differences in column %d: %g\n", base.second, i, e);
          ok = false;
        }
      }
    }
    for (const auto& v : variants()) {
      if (v.method == "analytic") continue;
      const bool own = v.function == "kinegrad";
      const Output& yr = own ? y0k : y0;
      const Jacobian& Jr = own ? J0k : J0;
      Output y;
      Jacobian J;
      v.fn(q, y, J);
      const double ey = (y - yr).cwiseAbs().maxCoeff(), eJ = (J - Jr).cwiseAbs().maxCoeff();
      if (!(ey < 1e-9 && eJ < 1e-8 * (1.0 + Jr.cwiseAbs().maxCoeff()))) {
        std::fprintf(stderr, "bench_ad: %s disagrees with its analytic baseline: |dy| = %g, |dJ| = %g\n",
                     v.name().c_str(), ey, eJ);
        ok = false;
      }
    }
  }
  return ok;
}

// Collects per-benchmark minimum CPU time while printing as usual.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type != Run::RT_Iteration || r.error_occurred) continue;
      const std::string name = r.run_name.function_name;
      const double t = r.GetAdjustedCPUTime();
      auto it = best_.find(name);
      if (it == best_.end() || t < it->second) best_[name] = t;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void printSummary() const {
    std::printf("\nSummary, built with %s (min CPU time over repetitions; ratio = time / the function's analytic):\n",
                KINEGRAD_BENCH_FLAGS);
    for (const auto& v : variants()) {
      const auto it = best_.find(v.name()), base = best_.find(v.function + "/analytic");
      if (it == best_.end() || base == best_.end()) continue;
      std::printf("  %-26s %9.1f ns   %6.2fx analytic\n", v.name().c_str(), it->second, it->second / base->second);
    }
    for (const char* f : {"eigen", "arrays", "mixed"}) {
      const auto d = best_.find(std::string(f) + "/kinegrad_Dual7");
      for (const char* other : {"Eigen_AutoDiff7", "ceres_Jet7"}) {
        const auto o = best_.find(std::string(f) + "/" + other);
        if (d != best_.end() && o != best_.end())
          std::printf("  %-8s %s / kinegrad_Dual7 = %.2fx\n", f, other, o->second / d->second);
      }
    }
    // One machine-readable line per cell, for scripts/bench_ad_corpus.sh.
    for (const auto& v : variants()) {
      const auto it = best_.find(v.name()), base = best_.find(v.function + "/analytic");
      if (it == best_.end() || base == best_.end()) continue;
      std::printf("corpus\t%s\t%s\t%s\t%.1f\t%.3f\n", KINEGRAD_BENCH_FLAGS, v.function.c_str(), v.method.c_str(),
                  it->second, it->second / base->second);
    }
  }

 private:
  std::map<std::string, double> best_;
};

}  // namespace

int main(int argc, char** argv) {
  if (!verifyVariants()) return 1;
  for (const auto& v : variants())
    benchmark::RegisterBenchmark(v.name().c_str(), [fn = v.fn](benchmark::State& st) { runJacobian(st, fn); });
  // Default: 5 repetitions, so the summary can take the minimum.
  std::vector<char*> args(argv, argv + argc);
  std::string reps = "--benchmark_repetitions=5";
  bool hasReps = false;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--benchmark_repetitions", 0) == 0) hasReps = true;
  if (!hasReps) args.push_back(&reps[0]);
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.printSummary();
  printFloor();
  benchmark::Shutdown();
  return 0;
}
