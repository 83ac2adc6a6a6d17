// The training half of `kinegrad train-keypoints`; see train_detector.hpp.

#include "train_detector.hpp"

#include <stdexcept>

#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/optim/solver_types.hpp"
#include "kinegrad/perception/train_with_restarts.hpp"
#include "kinegrad/scene/self_render.hpp"

namespace kinegrad_cli {

TrainedDetectorSummary trainAndSaveDetector(const kinegrad::Dataset& dataset,
                                            const kinegrad::perception::TrainDetectorOptions& options,
                                            const kinegrad::Model<double>* robot,
                                            const kinegrad::GeometryModel* geometry, int max_trainings,
                                            const std::string& out) {
  using namespace kinegrad;
  TrainedDetectorSummary s;
  auto finish = [&](perception::TrainDetectorResult& r) {
    if (r.status == optim::Status::NonFiniteCost) throw std::runtime_error("training failed: " + r.message);
    io::saveDetector(out, r.detector);
    s.fusion = perception::toString(r.detector.options().fusion);
    s.status = optim::toString(r.status);
    s.converged = r.converged();
    s.message = r.message;
    s.final_loss = r.history.empty() ? 0.0 : r.history.back().total;
  };
  if (robot && geometry) {
    perception::RestartOptions ro;
    ro.max_attempts = max_trainings;
    perception::RestartResult rr = perception::trainDetectorWithRestarts(
        dataset, options, *robot,
        scene::selfRenderer(*robot, *geometry, dataset.ee_link, dataset.camera(), dataset.far_plane), ro);
    finish(rr.training);
    s.seconds = 0;
    for (double t : rr.seconds) s.seconds += t;
    s.self_checked = true;
    s.self_check_passed = rr.passed();
    s.self_check = rr.checks[size_t(rr.chosen)].summary();
    s.trainings = int(rr.checks.size());
    s.kept = rr.chosen + 1;
    s.seed = rr.seeds[size_t(rr.chosen)];
    return s;
  }
  perception::TrainDetectorResult r = perception::trainDetector(dataset, options, robot);
  finish(r);
  s.seconds = r.seconds;
  s.seed = options.seed;
  return s;
}

}  // namespace kinegrad_cli
