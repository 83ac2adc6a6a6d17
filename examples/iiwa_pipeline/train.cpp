// iiwa_pipeline, step 2: the multimodal detector (see stages.hpp).

#include <cstdio>

#include "iiwa_pipeline/stages.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/perception/train_with_restarts.hpp"
#include "kinegrad/scene/self_render.hpp"

namespace kinegrad_examples::pipeline {

std::string detectorFeatureMapError(int image_size, int feature_map_size) {
  perception::DetectorOptions o;
  o.image_size = image_size;
  o.feature_map_size = feature_map_size;
  try {
    o.validate();
  } catch (const ValueError& e) {
    return e.what();
  }
  return {};
}

std::shared_ptr<perception::KeypointDetector> trainPipelineDetector(const Dataset& ds, const scene::Scene& sc,
                                                                    std::uint64_t seed, int steps,
                                                                    int feature_map_size, int max_trainings,
                                                                    const std::string& save_path,
                                                                    std::string& summary) {
  perception::TrainDetectorOptions to;
  to.multimodal = true;
  to.seed = seed;
  if (steps > 0) to.steps = steps;
  if (feature_map_size > 0) to.network.feature_map_size = feature_map_size;
  to.progress = [](const perception::TrainProgress& p) {
    std::fprintf(stderr, "\r  detector step %d/%d loss %.4f (rec %.4f, kin %.4f) %.0f img/s ETA %.0f s   ", p.step,
                 p.steps, p.total, p.reconstruction, p.kinematic, p.images_per_second, p.eta_seconds);
    if (p.step == p.steps) std::fprintf(stderr, "\n");
  };
  // Seeded restarts while the label-free self-check fails (a keypoint on the robot's own
  // links, drifting, or without depth): perception::trainDetectorWithRestarts.
  perception::RestartOptions ro;
  ro.max_attempts = max_trainings;
  ro.on_check = [](int a, std::uint64_t s, const perception::SelfCheckReport& rep) {
    std::printf("  training %d (seed %llu): self-check %s\n", a + 1, static_cast<unsigned long long>(s),
                rep.summary().c_str());
  };
  perception::RestartResult rr = perception::trainDetectorWithRestarts(
      ds, to, sc.robot, scene::selfRenderer(sc.robot, sc.geometry, ds.ee_link, ds.camera(), ds.far_plane), ro);
  perception::TrainDetectorResult& tr = rr.training;
  double seconds = 0;
  for (double t : rr.seconds) seconds += t;
  const double first = tr.history.empty() ? 0.0 : tr.history.front().total;
  const double last = tr.history.empty() ? 0.0 : tr.history.back().total;
  std::printf("\n2. multimodal detector: %d steps, batch %d, K = %d, %s (%s) in %.1f s; loss %.4f -> %.4f; "
              "training %d of %zu kept (self-check %s)\n",
              to.steps, to.batch_size, tr.detector.numKeypoints(), optim::toString(tr.status), tr.message.c_str(),
              tr.seconds, first, last, rr.chosen + 1, rr.checks.size(), rr.passed() ? "passed" : "failed");
  char buf[320];
  std::snprintf(buf, sizeof buf, "%zu training(s) of %d steps in %.0f s, kept %d (self-check %s), %s, loss %.4f -> %.4f",
                rr.checks.size(), to.steps, seconds, rr.chosen + 1, rr.passed() ? "passed" : "failed",
                optim::toString(tr.status), first, last);
  summary = buf;
  auto detector = std::make_shared<perception::KeypointDetector>(std::move(tr.detector));
  io::saveDetector(save_path, *detector);
  std::printf("  saved to %s\n", save_path.c_str());
  return detector;
}

}  // namespace kinegrad_examples::pipeline
