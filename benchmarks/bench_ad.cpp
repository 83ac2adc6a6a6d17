// Forward-mode AD against a hand-written Jacobian, all in the same run.
//
// Test function (self-contained here, templated on the scalar): a 7-revolute
// chain with the KUKA LBR iiwa 14 R820 geometry (URDF joint origins and rpy),
// three points fixed to the flange, projected by a pinhole camera (fx = fy =
// 500, cx = cy = 320) that looks at the arm from about 2 m, to (u, v, depth).
// Output: 9 values; the benchmark computes the 9 x 7 Jacobian J_uvd_q with
//   * analytic:   forward kinematics in double + geometric Jacobian columns
//                 z_i x (p_k - o_i) through the projection derivative (baseline)
//   * kinegrad::Dual<double, 7> (stored padded to 8) and Dual<double, 8>
//   * Eigen::AutoDiffScalar with 7 and 8 fixed derivative lanes
//   * ceres::Jet<double, 7> and <double, 8>   (if Ceres was found)
// A summary at the end prints each as a ratio to the analytic baseline (the
// minimum CPU time over repetitions, which is robust to other load).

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

#if defined(KINEGRAD_BENCH_HAVE_CERES)
#include <ceres/jet.h>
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
    const Vec3 eye(2.0, 0.3, 0.8), target(0.0, 0.0, 0.6), up(0, 0, 1);
    const Vec3 zc = (target - eye).normalized();
    const Vec3 xc = zc.cross(up).normalized();
    const Vec3 yc = zc.cross(xc);
    camR.row(0) = xc.transpose();
    camR.row(1) = yc.transpose();
    camR.row(2) = zc.transpose();
    camT = -camR * eye;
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

template <typename S>
void adJacobian(const Config& q, Output& y, Jacobian& J) {
  using T = AdTraits<S>;
  Eigen::Matrix<S, 7, 1> qd;
  for (int i = 0; i < 7; ++i) qd(i) = T::seed(q(i), i);
  Eigen::Matrix<S, 9, 1> yd;
  projectFlangePoints(qd, yd);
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
  const char* name;
  JacobianFn fn;
};

const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = {
      {"analytic", &analyticJacobian},
      {"kinegrad_Dual7", &adJacobian<kinegrad::Dual<double, 7>>},
      {"kinegrad_Dual8", &adJacobian<kinegrad::Dual<double, 8>>},
      {"Eigen_AutoDiff7", &adJacobian<Eigen::AutoDiffScalar<Eigen::Matrix<double, 7, 1>>>},
      {"Eigen_AutoDiff8", &adJacobian<Eigen::AutoDiffScalar<Eigen::Matrix<double, 8, 1>>>},
#if defined(KINEGRAD_BENCH_HAVE_CERES)
      {"ceres_Jet7", &adJacobian<ceres::Jet<double, 7>>},
      {"ceres_Jet8", &adJacobian<ceres::Jet<double, 8>>},
#endif
  };
  return v;
}

// Every variant must agree with the analytic Jacobian before anything is timed.
bool verifyVariants() {
  bool ok = true;
  for (const auto& q : configs()) {
    Output y0;
    Jacobian J0;
    analyticJacobian(q, y0, J0);
    for (const auto& v : variants()) {
      Output y;
      Jacobian J;
      v.fn(q, y, J);
      const double ey = (y - y0).cwiseAbs().maxCoeff(), eJ = (J - J0).cwiseAbs().maxCoeff();
      if (!(ey < 1e-9 && eJ < 1e-8 * (1.0 + J0.cwiseAbs().maxCoeff()))) {
        std::fprintf(stderr, "bench_ad: %s disagrees with analytic: |dy| = %g, |dJ| = %g\n", v.name, ey, eJ);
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
    const auto base = best_.find("analytic");
    if (base == best_.end()) return;
    std::printf("\nSummary (min CPU time over repetitions; ratio = time / analytic):\n");
    for (const auto& v : variants()) {
      const auto it = best_.find(v.name);
      if (it == best_.end()) continue;
      std::printf("  %-18s %9.1f ns   %6.2fx analytic\n", v.name, it->second, it->second / base->second);
    }
    const auto dual7 = best_.find("kinegrad_Dual7"), eig7 = best_.find("Eigen_AutoDiff7");
    if (dual7 != best_.end() && eig7 != best_.end())
      std::printf("  Eigen_AutoDiff7 / kinegrad_Dual7 = %.2fx\n", eig7->second / dual7->second);
  }

 private:
  std::map<std::string, double> best_;
};

}  // namespace

int main(int argc, char** argv) {
  if (!verifyVariants()) return 1;
  for (const auto& v : variants())
    benchmark::RegisterBenchmark(v.name, [fn = v.fn](benchmark::State& st) { runJacobian(st, fn); });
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
  benchmark::Shutdown();
  return 0;
}
