// Kinematics on the KUKA iiwa14 at random configurations, against Orocos KDL in
// the same run: FK of all link frames, FK to the end-effector, the 6×7
// end-effector Jacobian and the projection of 3 end-effector points with its
// 9×7 Jacobian. Prints each kinegrad time as a ratio of KDL's.
//
//   build-X/benchmarks/bench_kinematics [--benchmark_min_time=0.5]

#include <benchmark/benchmark.h>

#ifndef KINEGRAD_BENCH_FLAGS
#define KINEGRAD_BENCH_FLAGS "unknown flags"
#endif

#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/io/builtin_robots.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/kinematics/jacobian.hpp"
#include "kinegrad/robots/iiwa14.hpp"

#if defined(KINEGRAD_BENCH_HAVE_KDL)
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

namespace {

using kinegrad::Data;
using kinegrad::Model;

constexpr int kPool = 1024;

const Model<double>& iiwa() {
  static const Model<double> m = kinegrad::robots::iiwa14();
  return m;
}

const std::vector<Eigen::VectorXd>& configurations() {
  static const std::vector<Eigen::VectorXd> pool = [] {
    std::mt19937 rng(12345);
    const Model<double>& m = iiwa();
    std::vector<Eigen::VectorXd> out;
    for (int k = 0; k < kPool; ++k) {
      Eigen::VectorXd q(m.nq());
      for (int i = 0; i < m.nq(); ++i)
        q[i] = std::uniform_real_distribution<double>(m.lowerLimits()[i], m.upperLimits()[i])(rng);
      out.push_back(q);
    }
    return out;
  }();
  return pool;
}

// Three points on the end-effector (link coordinates) and a camera seeing them.
const Eigen::Matrix3d kPointsEe = (Eigen::Matrix3d() << 0.05, 0.0, 0.0, 0.0, 0.05, 0.0, 0.1, 0.1, 0.15).finished();

const kinegrad::PinholeCamera& camera() {
  static const kinegrad::PinholeCamera cam = kinegrad::PinholeCamera::lookAt(
      kinegrad::Intrinsics::fromFieldOfView(1.2, 640, 480), Eigen::Vector3d(2.5, 0.5, 1.5),
      Eigen::Vector3d(0, 0, 0.6));
  return cam;
}

void BM_Kinegrad_FkAllFrames(benchmark::State& state) {
  const Model<double>& m = iiwa();
  Data<double> d(m);
  const auto& qs = configurations();
  size_t k = 0;
  for (auto _ : state) {
    kinegrad::forwardKinematics(m, d, qs[k++ & (kPool - 1)]);
    benchmark::DoNotOptimize(d.world_T_link.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Kinegrad_FkAllFrames);

void BM_Kinegrad_FkEndEffector(benchmark::State& state) {
  const Model<double>& m = iiwa();
  const int ee = m.linkIndex("iiwa_link_ee");
  const auto& qs = configurations();
  size_t k = 0;
  for (auto _ : state) {
    kinegrad::RigidTransform<double> T = kinegrad::linkPlacement(m, qs[k++ & (kPool - 1)], ee);
    benchmark::DoNotOptimize(T);
  }
}
BENCHMARK(BM_Kinegrad_FkEndEffector);

void BM_Kinegrad_Jacobian(benchmark::State& state) {
  const Model<double>& m = iiwa();
  Data<double> d(m);
  const int ee = m.linkIndex("iiwa_link_ee");
  kinegrad::Matrix6X<double> J(6, m.nq());
  const auto& qs = configurations();
  size_t k = 0;
  for (auto _ : state) {
    kinegrad::forwardKinematics(m, d, qs[k++ & (kPool - 1)]);
    kinegrad::linkJacobian(m, d, ee, kinegrad::ReferenceFrame::WorldAligned, J);
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Kinegrad_Jacobian);

void BM_Kinegrad_Project3(benchmark::State& state) {
  const Model<double>& m = iiwa();
  Data<double> d(m);
  const int ee = m.linkIndex("iiwa_link_ee");
  const std::vector<int> links(3, ee);
  const kinegrad::PinholeCamera& cam = camera();
  kinegrad::Matrix3X<double> world_points(3, 3);
  Eigen::MatrixXd J_p_q(9, m.nq()), J_uvd_q(9, m.nq());
  Eigen::Matrix<double, 3, 3> uvd;
  const auto& qs = configurations();
  size_t k = 0;
  for (auto _ : state) {
    kinegrad::forwardKinematics(m, d, qs[k++ & (kPool - 1)]);
    kinegrad::pointSetPositions(m, d, links, kPointsEe, world_points, &J_p_q);
    for (int i = 0; i < 3; ++i) {
      Eigen::Matrix3d J_uvd_p;
      uvd.col(i) = cam.project<double>(world_points.col(i), &J_uvd_p).uvd;
      J_uvd_q.middleRows<3>(3 * i).noalias() = J_uvd_p * J_p_q.middleRows<3>(3 * i);
    }
    benchmark::DoNotOptimize(J_uvd_q.data());
    benchmark::DoNotOptimize(uvd.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Kinegrad_Project3);

#if defined(KINEGRAD_BENCH_HAVE_KDL)
struct KdlIiwa {
  KDL::Chain chain;
  KdlIiwa() {
    KDL::Tree tree;
    if (!kdl_parser::treeFromString(kinegrad::robots::iiwa14Urdf(), tree) ||
        !tree.getChain("iiwa_link_0", "iiwa_link_ee", chain))
      throw std::runtime_error("kdl_parser failed on the iiwa14");
  }
};
const KdlIiwa& kdlIiwa() {
  static const KdlIiwa k;
  return k;
}
std::vector<KDL::JntArray> kdlConfigurations() {
  std::vector<KDL::JntArray> out;
  for (const auto& q : configurations()) {
    KDL::JntArray a(static_cast<unsigned>(q.size()));
    a.data = q;
    out.push_back(a);
  }
  return out;
}

void BM_Kdl_FkAllFrames(benchmark::State& state) {
  KDL::ChainFkSolverPos_recursive fk(kdlIiwa().chain);
  std::vector<KDL::Frame> frames(kdlIiwa().chain.getNrOfSegments());
  const auto qs = kdlConfigurations();
  size_t k = 0;
  for (auto _ : state) {
    fk.JntToCart(qs[k++ & (kPool - 1)], frames);
    benchmark::DoNotOptimize(frames.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Kdl_FkAllFrames);

void BM_Kdl_FkEndEffector(benchmark::State& state) {
  KDL::ChainFkSolverPos_recursive fk(kdlIiwa().chain);
  KDL::Frame F;
  const auto qs = kdlConfigurations();
  size_t k = 0;
  for (auto _ : state) {
    fk.JntToCart(qs[k++ & (kPool - 1)], F);
    benchmark::DoNotOptimize(F);
  }
}
BENCHMARK(BM_Kdl_FkEndEffector);

void BM_Kdl_Jacobian(benchmark::State& state) {
  KDL::ChainJntToJacSolver jac(kdlIiwa().chain);
  KDL::Jacobian J(kdlIiwa().chain.getNrOfJoints());
  const auto qs = kdlConfigurations();
  size_t k = 0;
  for (auto _ : state) {
    jac.JntToJac(qs[k++ & (kPool - 1)], J);
    benchmark::DoNotOptimize(J.data.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Kdl_Jacobian);

// KDL has no camera: FK + the end-effector Jacobian, shifted to each point
// (changeRefPoint), then the same pinhole chain rule as kinegrad.
void BM_Kdl_Project3(benchmark::State& state) {
  KDL::ChainFkSolverPos_recursive fk(kdlIiwa().chain);
  KDL::ChainJntToJacSolver jac(kdlIiwa().chain);
  const unsigned n = kdlIiwa().chain.getNrOfJoints();
  KDL::Jacobian J(n), Jp(n);
  KDL::Frame F;
  const kinegrad::PinholeCamera& cam = camera();
  Eigen::MatrixXd J_uvd_q(9, n);
  Eigen::Matrix3d uvd;
  const auto qs = kdlConfigurations();
  size_t k = 0;
  for (auto _ : state) {
    const KDL::JntArray& q = qs[k++ & (kPool - 1)];
    fk.JntToCart(q, F);
    jac.JntToJac(q, J);
    for (int i = 0; i < 3; ++i) {
      const KDL::Vector offset = F.M * KDL::Vector(kPointsEe(0, i), kPointsEe(1, i), kPointsEe(2, i));
      KDL::changeRefPoint(J, offset, Jp);
      const KDL::Vector p = F.p + offset;
      Eigen::Matrix3d J_uvd_p;
      uvd.col(i) = cam.project<double>(Eigen::Vector3d(p.x(), p.y(), p.z()), &J_uvd_p).uvd;
      J_uvd_q.middleRows<3>(3 * i).noalias() = J_uvd_p * Jp.data.topRows<3>();
    }
    benchmark::DoNotOptimize(J_uvd_q.data());
    benchmark::DoNotOptimize(uvd.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Kdl_Project3);
#endif

// Console output plus a ratio table (kinegrad time / KDL time) at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration) times_[r.benchmark_name()] = r.GetAdjustedCPUTime();
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    // Issue 12's goals: FK to the end-effector <= 0.20 x KDL and the 6x7 Jacobian <= 0.12 x at
    // -O3 -march=native, <= 0.30 and <= 0.20 at -O2; the all-frames FK goal (0.25) is older.
    const std::string flags = KINEGRAD_BENCH_FLAGS;
    const bool native = flags.find("-march=native") != std::string::npos;
    const bool o2 = flags == "-O2";
    std::printf("\nkinegrad CPU time / KDL CPU time (same run, iiwa14, %s):\n", flags.c_str());
    const char* names[][2] = {{"FkAllFrames", native ? "0.25" : "-"},
                              {"FkEndEffector", native ? "0.20" : o2 ? "0.30" : "-"},
                              {"Jacobian", native ? "0.12" : o2 ? "0.20" : "-"},
                              {"Project3", "-"}};
    for (const auto& n : names) {
      const auto a = times_.find(std::string("BM_Kinegrad_") + n[0]);
      const auto b = times_.find(std::string("BM_Kdl_") + n[0]);
      if (a == times_.end() || b == times_.end()) {
        std::printf("  %-14s (KDL baseline not available)\n", n[0]);
        continue;
      }
      std::printf("  %-14s %7.1f ns vs %7.1f ns  ratio %.3f  (goal %s)\n", n[0], a->second, b->second,
                  a->second / b->second, n[1]);
    }
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
