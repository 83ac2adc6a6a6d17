// placing_table: the three tasks (see stages.hpp).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "kinegrad/io/image.hpp"
#include "kinegrad/random.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "placing_table/stages.hpp"

namespace kinegrad_examples::placing {
namespace {

/// Lowest object keypoint above the table, or -inf when a link origin beyond the first two is below 2 cm.
double heightAboveTable(const scene::Scene& sc, const Data<double>& data, const GroundTruth& gt) {
  for (int li = 2; li < sc.robot.numLinks(); ++li)
    if (data.world_T_link[static_cast<size_t>(li)].t.z() < sc.table.height + 0.02)
      return -std::numeric_limits<double>::infinity();
  double h = std::numeric_limits<double>::infinity();
  for (const auto& k : gt.keypoints_world) h = std::min(h, k.z() - sc.table.height);
  return h;
}

}  // namespace

/// Seeded search for the three tasks on the default scene. Goal: the object put down on the table
/// (its lowest keypoint 0.5–8 cm above it, every link origin beyond the base at least 2 cm above it,
/// the keypoints at least 4 px inside the 64×64 image and the object covering >= 1 % of it), drawn
/// uniformly within the joint limits less 0.1 rad. Start: the goal perturbed by up to ±0.5 rad per
/// joint with the object lifted (lowest keypoint >= 12 cm) and in view, such that the largest keypoint
/// motion start -> goal is in [6, 12), [12, 20), [20, 32) px: increasing difficulty.
std::vector<PlacingTask> placingTasks() {
  const scene::Scene sc = scene::defaultIiwaScene(kImageSize);
  Eigen::VectorXd lo, hi;
  jointLimits(sc.robot, 0.1, lo, hi);
  const double bands[3][2] = {{6, 12}, {12, 20}, {20, 32}};
  const char* names[3] = {"task 1 (near)", "task 2 (middle)", "task 3 (far)"};
  std::vector<PlacingTask> tasks;
  Data<double> data(sc.robot);
  scene::CollectionOptions view;
  view.image_margin = 4;
  view.min_height_above_table = 0.0;
  for (int i = 0; i < 3; ++i) {
    Rng rng(1000 + static_cast<std::uint64_t>(i));
    bool found = false;
    for (int attempt = 0; attempt < 200000 && !found; ++attempt) {
      Eigen::VectorXd goal(sc.robot.nq());
      for (Eigen::Index j = 0; j < goal.size(); ++j) goal[j] = rng.uniform(lo[j], hi[j]);
      forwardKinematics(sc.robot, data, goal);
      const GroundTruth gg = scene::computeGroundTruth(sc, data);
      if (!scene::configurationAcceptable(sc, data, gg, view)) continue;
      const double h = heightAboveTable(sc, data, gg);
      if (h < 0.005 || h > 0.08) continue;
      const scene::RenderResult r = scene::render(sc, data);
      if (std::count(r.labels.pixels.begin(), r.labels.pixels.end(), scene::kLabelObject) <
          0.01 * double(r.labels.pixels.size()))
        continue;
      for (int g = 0; g < 300 && !found; ++g) {
        Eigen::VectorXd start = goal;
        for (Eigen::Index j = 0; j < start.size(); ++j) start[j] = std::clamp(goal[j] + rng.uniform(-0.5, 0.5), lo[j], hi[j]);
        forwardKinematics(sc.robot, data, start);
        const GroundTruth gs = scene::computeGroundTruth(sc, data);
        if (!scene::configurationAcceptable(sc, data, gs, view) || heightAboveTable(sc, data, gs) < 0.12) continue;
        double moved = 0;
        for (size_t k = 0; k < gg.keypoints_uvd.size(); ++k)
          moved = std::max(moved, (gg.keypoints_uvd[k] - gs.keypoints_uvd[k]).head<2>().norm());
        if (moved < bands[i][0] || moved >= bands[i][1]) continue;
        tasks.push_back({names[i], start, goal, moved, h});
        found = true;
      }
    }
    KINEGRAD_CHECK(found, ValueError, "placingTasks: no configuration pair found for ", names[i]);
  }
  return tasks;
}

namespace {

RgbImage annotatedRender(const scene::Scene& sc64, const Eigen::VectorXd& q, const Eigen::Matrix3Xd* goal) {
  const scene::Scene big = scene::defaultIiwaScene(256, sc64.object);
  scene::RenderOptions ro;
  ro.supersample = 3;
  scene::RenderResult r = scene::render(big, q, ro);
  for (const auto& k : r.ground_truth.keypoints_uvd) scene::drawBox(r.rgb, k.x(), k.y(), 7, {0, 255, 255});
  if (goal)
    for (Eigen::Index k = 0; k < goal->cols(); ++k)
      scene::drawMarker(r.rgb, (*goal)(0, k) * 4.0 + 1.5, (*goal)(1, k) * 4.0 + 1.5, 6, {255, 230, 0});
  return std::move(r.rgb);
}

}  // namespace

int drawTasks(const std::string& out) {
  std::filesystem::create_directories(out);
  const std::vector<PlacingTask> tasks = placingTasks();
  const scene::Scene sc = scene::defaultIiwaScene(kImageSize);
  std::vector<RgbImage> tiles;
  for (const PlacingTask& t : tasks) {
    const Eigen::Matrix3Xd goal = toMatrix(scene::computeGroundTruth(sc, t.goal).keypoints_uvd);
    tiles.push_back(annotatedRender(sc, t.start, &goal));
    tiles.push_back(annotatedRender(sc, t.goal, nullptr));
    std::printf("%s: keypoints move up to %.1f px (64x64); the object's lowest keypoint ends %.1f cm above the table\n"
                "  start (", t.name.c_str(), t.displacement_px, 100 * t.goal_height);
    for (Eigen::Index j = 0; j < t.start.size(); ++j) std::printf("%s%.3f", j ? ", " : "", t.start[j]);
    std::printf(")\n  goal  (");
    for (Eigen::Index j = 0; j < t.goal.size(); ++j) std::printf("%s%.3f", j ? ", " : "", t.goal[j]);
    std::printf(")\n");
  }
  io::writePng(out + "/placing_tasks.png", scene::contactSheet(tiles, 2, 4));
  std::printf("wrote %s/placing_tasks.png (rows: tasks 1-3; left: start with the goal keypoints (yellow +) and "
              "the true keypoints (cyan), right: goal)\n", out.c_str());
  return 0;
}

}  // namespace kinegrad_examples::placing
