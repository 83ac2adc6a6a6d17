// The training half of `kinegrad train-keypoints`; see train_detector.hpp.

#include "train_detector.hpp"

#include <stdexcept>

#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/optim/solver_types.hpp"

namespace kinegrad_cli {

TrainedDetectorSummary trainAndSaveDetector(const kinegrad::Dataset& dataset,
                                            const kinegrad::perception::TrainDetectorOptions& options,
                                            const kinegrad::Model<double>* robot, const std::string& out) {
  using namespace kinegrad;
  perception::TrainDetectorResult r = perception::trainDetector(dataset, options, robot);
  if (r.status == optim::Status::NonFiniteCost) throw std::runtime_error("training failed: " + r.message);
  io::saveDetector(out, r.detector);
  TrainedDetectorSummary s;
  s.fusion = perception::toString(r.detector.options().fusion);
  s.status = optim::toString(r.status);
  s.converged = r.converged();
  s.message = r.message;
  s.seconds = r.seconds;
  s.final_loss = r.history.empty() ? 0.0 : r.history.back().total;
  return s;
}

}  // namespace kinegrad_cli
