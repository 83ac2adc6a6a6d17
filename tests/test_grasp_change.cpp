// Noticing a re-grasp from the schema's residuals: calibration, no false alarm
// over 1 000 frames without a change (with detector-like noise and occasional
// gross errors), an alarm within 5 frames of a re-grasp, re-learning φ from a
// few frames after the alarm, and bad input.

#include <catch2/catch.hpp>

#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/schema/grasp_change.hpp"
#include "kinegrad/schema/regression.hpp"

using namespace kinegrad;

namespace {

/// Frames of the protocol's motion (no images) with noisy "detections": σ px noise in (u, v),
/// 5 mm in depth and a gross error (10–20 px) on one keypoint of `bad_fraction` of the frames.
schema::KeypointDataset observedFrames(const scene::Scene& sc, int sequences, std::uint64_t seed, double sigma_px,
                                       double bad_fraction) {
  scene::CollectionOptions o;
  o.num_sequences = sequences;
  o.seed = seed;
  o.render_images = false;
  const Dataset ds = scene::collectDataset(sc, o);
  Rng rng(seed + 99);
  schema::KeypointDataset out;
  for (const Sample& s : ds.samples) {
    schema::KeypointSample k;
    k.q = s.q;
    k.z.resize(3, static_cast<Eigen::Index>(s.ground_truth.keypoints_uvd.size()));
    for (Eigen::Index j = 0; j < k.z.cols(); ++j)
      k.z.col(j) = s.ground_truth.keypoints_uvd[static_cast<size_t>(j)] +
                   Eigen::Vector3d(sigma_px * rng.normal(), sigma_px * rng.normal(), 0.005 * rng.normal());
    if (rng.uniform() < bad_fraction) {
      const Eigen::Index j = static_cast<Eigen::Index>(rng.uniform(0.0, double(k.z.cols()) - 1e-9));
      const double a = rng.uniform(0.0, 6.283), d = rng.uniform(10.0, 20.0);
      k.z(0, j) += d * std::cos(a);
      k.z(1, j) += d * std::sin(a);
    }
    out.push_back(std::move(k));
  }
  return out;
}

schema::VirtualLinks trueLinks(const scene::Scene& sc) {
  schema::VirtualLinks l;
  l.parent_link = sc.eeLinkName();
  const auto p = sc.object.keypointsInEe();
  l.phi.resize(3, static_cast<Eigen::Index>(p.size()));
  for (size_t k = 0; k < p.size(); ++k) l.phi.col(static_cast<Eigen::Index>(k)) = p[k];
  return l;
}

}  // namespace

TEST_CASE("grasp change: no false alarm in 1000 frames, a re-grasp noticed within 5 frames, phi re-learned",
          "[schema][grasp_change]") {
  const std::uint64_t seed = 4;
  INFO("seed " << seed);
  const scene::Scene sc = scene::defaultIiwaScene(64);
  const scene::Scene sc_re = scene::defaultIiwaScene(64, sc.object.regrasped(scene::flangeGrasp(0.05, 0.6, 0.35)));
  const double sigma = 0.7;
  schema::GraspChangeMonitor monitor(sc.robot, sc.camera, trueLinks(sc));
  CHECK(monitor.falseAlarmProbability() == Approx(7.76e-5).epsilon(0.01));
  monitor.calibrate(observedFrames(sc, 8, seed, sigma, 0.02));  // 200 frames
  CHECK(monitor.sigmaPixels() == Approx(sigma).epsilon(0.2));

  const schema::KeypointDataset quiet = observedFrames(sc, 40, seed + 1, sigma, 0.02);  // 1000 frames
  REQUIRE(quiet.size() == 1000);
  int false_alarms = 0;
  for (const auto& f : quiet) false_alarms += monitor.update(f).alarm ? 1 : 0;
  CHECK(false_alarms == 0);

  monitor.reset();
  const schema::KeypointDataset changed = observedFrames(sc_re, 2, seed + 2, sigma, 0.02);
  int noticed_after = -1;
  for (size_t t = 0; t < changed.size() && noticed_after < 0; ++t)
    if (monitor.update(changed[t]).alarm) noticed_after = static_cast<int>(t) + 1;
  CHECK(noticed_after >= monitor.options().min_exceeding);
  CHECK(noticed_after <= 5);

  // Re-learn from the 25 frames after the alarm, starting from the old φ.
  schema::KeypointDataset fresh(changed.begin() + noticed_after, changed.begin() + noticed_after + 25);
  schema::RegressionOptions ro;
  ro.parent_link = sc.eeLinkName();
  ro.sigma = Eigen::Vector3d(sigma, sigma, 0.005);
  ro.loss = optim::RobustLoss::cauchy(3.0);
  ro.initial_phi = trueLinks(sc).phi;
  const schema::RegressionResult fit = schema::fitVirtualLinks(sc.robot, sc.camera, fresh, ro);
  const Eigen::Matrix3Xd truth = trueLinks(sc_re).phi;
  CHECK((fit.links.phi - truth).colwise().norm().maxCoeff() < 0.01);
  monitor.setLinks(fit.links);
  int after_relearn = 0;
  for (size_t t = static_cast<size_t>(noticed_after) + 25; t < changed.size(); ++t)
    after_relearn += monitor.update(changed[t]).alarm ? 1 : 0;
  CHECK(after_relearn == 0);
}

TEST_CASE("grasp change: bad input is a kinegrad error", "[schema][grasp_change]") {
  const scene::Scene sc = scene::defaultIiwaScene(64);
  schema::GraspMonitorOptions o;
  o.exceed_probability = 0;
  CHECK_THROWS_AS(schema::GraspChangeMonitor(sc.robot, sc.camera, trueLinks(sc), o), ValueError);
  o = {};
  o.min_exceeding = 6;
  CHECK_THROWS_AS(schema::GraspChangeMonitor(sc.robot, sc.camera, trueLinks(sc), o), ValueError);
  schema::GraspChangeMonitor m(sc.robot, sc.camera, trueLinks(sc));
  const schema::KeypointDataset frames = observedFrames(sc, 1, 1, 0.5, 0.0);
  CHECK_THROWS_AS(m.update(frames[0]), ValueError);  // not calibrated
  CHECK_THROWS_AS(m.calibrate(frames), SizeError);   // 25 < 50 frames
  m.calibrate(observedFrames(sc, 3, 2, 0.5, 0.0));
  schema::KeypointSample bad = frames[0];
  bad.q.resize(3);
  CHECK_THROWS_AS(m.update(bad), SizeError);
  bad = frames[0];
  bad.z = Eigen::Matrix3Xd::Zero(3, 2);
  CHECK_THROWS_AS(m.update(bad), SizeError);
  bad = frames[0];
  bad.z(0, 1) = std::nan("");
  CHECK_THROWS_AS(m.update(bad), ValueError);
  bad.visible = {true, false, true};  // the NaN keypoint marked missing: fine
  CHECK_NOTHROW(m.update(bad));
  bad.visible = {false, false, false};
  CHECK(std::isnan(m.update(bad).statistic));
}
