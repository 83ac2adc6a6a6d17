// support/pipeline_support.hpp, the kinematic half: joint limits, feedforward execution, the
// schema's prediction errors (see the header).

#include <algorithm>
#include <limits>

#include "kinegrad/control/action_optimization.hpp"
#include "pipeline_support.hpp"

namespace kinegrad_examples {

void jointLimits(const Model<double>& model, double margin, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  control::detail::limitsWithMargin(model, margin, lo, hi);
}

std::vector<Eigen::VectorXd> executeClamped(const Model<double>& model, const Eigen::VectorXd& q0,
                                            const Eigen::MatrixXd& actions) {
  Eigen::VectorXd lo, hi;
  control::detail::limitsWithMargin(model, 0.0, lo, hi);
  return control::executeFeedforward(q0, actions, [&](const Eigen::VectorXd& q, const Eigen::VectorXd& u) {
    return Eigen::VectorXd((q + u).cwiseMax(lo).cwiseMin(hi));
  });
}

std::vector<double> predictionErrors(const Model<double>& model, const PinholeCamera& cam,
                                     const schema::VirtualLinks& links, const schema::KeypointDataset& frames) {
  Data<double> data(model);
  const int parent = model.linkIndex(links.parent_link);
  std::vector<double> e;
  Matrix3X<double> h;
  for (const auto& f : frames) {
    schema::projectVirtualPoints(model, data, cam, parent, links.phi, f.q, h);
    for (int k = 0; k < links.size(); ++k)
      if (f.isVisible(k)) e.push_back((f.z.col(k).head<2>() - h.col(k).head<2>()).norm());
  }
  std::sort(e.begin(), e.end());
  return e;
}


double quantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  return sorted[static_cast<size_t>(std::min<double>(double(sorted.size() - 1), std::floor(p * double(sorted.size()))))];
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / double(v.size()));
}

}  // namespace kinegrad_examples
