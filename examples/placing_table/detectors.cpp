// placing_table: the job's detectors and the sine-motion transitions they detect (see stages.hpp).

#include <cstdio>

#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/train_with_restarts.hpp"
#include "kinegrad/scene/self_render.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {

std::shared_ptr<perception::KeypointDetector> trainJobDetector(const Dataset& ds, const scene::Scene& sc,
                                                               bool multimodal, std::uint64_t seed, int steps,
                                                               int max_trainings, int threads, Json& info) {
  perception::TrainDetectorOptions to;
  to.multimodal = multimodal;
  to.seed = seed;
  to.threads = threads;
  if (steps > 0) to.steps = steps;
  // The multimodal detector (ours) is retrained from another seed while its label-free
  // self-check fails; the vision-only baselines are trained once, as Minderer et al.'s.
  perception::RestartOptions ro;
  ro.max_attempts = multimodal ? max_trainings : 1;
  perception::RestartResult rr = perception::trainDetectorWithRestarts(
      ds, to, sc.robot, scene::selfRenderer(sc.robot, sc.geometry, ds.ee_link, ds.camera(), ds.far_plane), ro);
  double seconds = 0;
  Json checks = Json::array();
  for (size_t a = 0; a < rr.checks.size(); ++a) {
    seconds += rr.seconds[a];
    checks.push_back({{"seed", rr.seeds[a]}, {"passed", rr.checks[a].passed()}, {"summary", rr.checks[a].summary()}});
  }
  info = {{"seconds", seconds},
          {"status", optim::toString(rr.training.status)},
          {"steps", to.steps},
          {"threads", to.threads},
          {"self_check", {{"max_trainings", ro.max_attempts}, {"chosen", rr.chosen}, {"attempts", checks}}}};
  return std::make_shared<perception::KeypointDetector>(std::move(rr.training.detector));
}

std::shared_ptr<perception::KeypointDetector> loadJobDetector(const std::string& path) {
  return std::make_shared<perception::KeypointDetector>(io::loadDetector(path));
}

void sineTransitions(const scene::Scene& sc, perception::KeypointDetector& mm, perception::KeypointDetector& vo,
                     std::uint64_t seed, int wanted, std::vector<DetectedTransition>& out_mm,
                     std::vector<DetectedTransition>& out_vo) {
  for (const perception::KeypointDetector* d : {&mm, &vo})
    KINEGRAD_CHECK(d->options().depth_far == kMissingDepth, ValueError, "sineTransitions: a detector's depth_far is ",
                   d->options().depth_far, " m; the networks' missing-depth value is ", kMissingDepth, " m");
  scene::SineMotionOptions so;
  so.num_transitions = 12 * wanted;
  so.seed = seed;
  const std::vector<Transition> all = scene::sineMotionDataset(sc.robot, so);
  scene::CollectionOptions accept;
  accept.min_height_above_table = 0.02;
  Data<double> data(sc.robot);
  auto ok = [&](const Eigen::VectorXd& q) {
    forwardKinematics(sc.robot, data, q);
    return scene::configurationAcceptable(sc, data, scene::computeGroundTruth(sc, data), accept);
  };
  std::vector<const Transition*> kept;
  for (const auto& t : all)
    if (static_cast<int>(kept.size()) < 2 * wanted && ok(t.theta) && ok(t.theta_next)) kept.push_back(&t);
  std::vector<Sample> frames;
  frames.reserve(2 * kept.size());
  for (const auto* t : kept)
    for (const Eigen::VectorXd* q : {&t->theta, &t->theta_next}) {
      Sample s;
      s.q = *q;
      scene::RenderResult r = scene::render(sc, *q);
      s.rgb = std::move(r.rgb);
      s.depth = std::move(r.depth);
      frames.push_back(std::move(s));
    }
  std::vector<const Sample*> ptrs;
  for (const auto& f : frames) ptrs.push_back(&f);
  const schema::KeypointDataset dm = detectFrames(mm, ptrs), dv = detectFrames(vo, ptrs);
  for (size_t i = 0; i < kept.size() && static_cast<int>(out_mm.size()) < wanted; ++i) {
    const auto &a = dm[2 * i], &b = dm[2 * i + 1], &c = dv[2 * i], &d = dv[2 * i + 1];
    out_mm.push_back({kept[i]->theta, kept[i]->u, kept[i]->theta_next, networkKeypoints(a.z), networkKeypoints(b.z)});
    out_vo.push_back({kept[i]->theta, kept[i]->u, kept[i]->theta_next, networkKeypoints(c.z), networkKeypoints(d.z)});
  }
}

}  // namespace kinegrad_examples::placing
