// Shared by test_schema.cpp and test_schema_solvers.cpp: iiwa14 configurations and exact or
// noisy keypoint samples of known virtual points on iiwa_link_ee.
#pragma once

#include <catch2/catch.hpp>

#include <algorithm>
#include <random>

#include "kinegrad/camera/pinhole_camera.hpp"
#include "kinegrad/kinematics/data.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/schema/keypoint_dataset.hpp"
#include "kinegrad/schema/virtual_links.hpp"
#include "support/iiwa_fixtures.hpp"

namespace kgtest {

using kinegrad::Data;
using kinegrad::Matrix3X;
using kinegrad::Model;
using kinegrad::PinholeCamera;
using kinegrad::schema::KeypointDataset;
using kinegrad::schema::KeypointSample;
using kinegrad::schema::projectVirtualPoints;

// A configuration near a typical pose, within half the joint ranges.
inline Eigen::VectorXd randomConfiguration(const Model<double>& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::VectorXd q0 = kgtest::iiwaTypicalConfiguration();
  Eigen::VectorXd q(m.nq());
  for (int i = 0; i < m.nq(); ++i) q[i] = std::min(std::max(q0[i] + 0.6 * u(rng), m.lowerLimits()[i]), m.upperLimits()[i]);
  return q;
}

// N samples of exact (optionally noisy) keypoints of the virtual points phi on iiwa_link_ee.
inline KeypointDataset makeDataset(const Model<double>& m, const PinholeCamera& cam, const Eigen::Matrix3Xd& phi, int N,
                            std::mt19937& rng, double sigma_px = 0, double sigma_depth = 0) {
  std::normal_distribution<double> n01;
  Data<double> d(m);
  const int ee = m.linkIndex("iiwa_link_ee");
  KeypointDataset ds;
  for (int t = 0; t < N; ++t) {
    KeypointSample s;
    s.q = randomConfiguration(m, rng);
    Matrix3X<double> z;
    const bool ok = projectVirtualPoints(m, d, cam, ee, Matrix3X<double>(phi), s.q, z);
    REQUIRE(ok);
    for (int k = 0; k < z.cols(); ++k) {
      z(0, k) += sigma_px * n01(rng);
      z(1, k) += sigma_px * n01(rng);
      z(2, k) += sigma_depth * n01(rng);
    }
    s.z = z;
    ds.push_back(s);
  }
  return ds;
}

}  // namespace kgtest
