// `kinegrad place`: the paper's placing step from the command line. Detects the
// keypoints of a goal image with a trained detector, plans from q0 with a
// learned schema (virtual links; T steps of gradient descent on the final-step
// pixel cost, restarts from random actions when the predicted error stays above
// 0.1 px) and prints the plan. Dispatched by tools/kinegrad.cpp (its own translation unit).
//
// The planning itself is tools/place_plan.cpp (its own translation unit).
//
// The camera is the detector's, at the goal image's size: a goal image larger than
// the detector's input (an integer multiple) is box-filtered down for detection and
// the keypoints are mapped back to its pixels; their depth is read from the full-size
// depth image.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/scene/scene.hpp"
#include "cli_args.hpp"
#include "place_plan.hpp"

namespace {

using namespace kinegrad;
using kinegrad_cli::endsWith;
using kinegrad_cli::numbers;
using kinegrad_cli::Usage;

const char* placeHelp() {
  return "usage: kinegrad place ROBOT.urdf|iiwa14 --schema virtual_links.txt --detector detector.kgw\n"
         "                      --goal GOAL.png GOAL_DEPTH.png --q0 v1,v2,... [--horizon T] [--json]\n"
         "Detects the goal image's keypoints, plans T steps from q0 with the schema (gradient descent on\n"
         "the final-step pixel error, as kinegrad's placing planner) and prints the plan.\n"
         "  --schema FILE     virtual links (kinegrad_virtual_links 1), e.g. out/virtual_links.txt\n"
         "  --detector FILE   trained detector, e.g. out/detector.kgw; its camera is used, scaled to the goal size\n"
         "  --goal RGB DEPTH  goal image (8-bit RGB PNG) and depth (16-bit PNG in mm, or .pfm in m), as\n"
         "                    `kinegrad render --out --depth-out` writes; the size must be the detector's\n"
         "                    or an integer multiple of it\n"
         "  --q0 v1,...       start configuration (configuration order, within the joint limits)\n"
         "  --horizon T       planning horizon (default 10)\n"
         "  --json            {\"status\", \"actions\" (T rows of nq), \"final_q\", \"goal_keypoints_uvd\",\n"
         "                    \"predicted_keypoints_uvd\", \"predicted_max_error_px\", \"restarts\"}\n"
         "exit codes: 0 ok (also when the planner did not converge: see status), 1 bad robot, schema,\n"
         "detector or image file, 2 bad usage.\n";
}

/// Box filter by an integer factor (RGB).
RgbImage shrink(const RgbImage& in, int f) {
  RgbImage out(in.width / f, in.height / f, 3);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int dy = 0; dy < f; ++dy)
          for (int dx = 0; dx < f; ++dx) sum += in(x * f + dx, y * f + dy, c);
        out(x, y, c) = static_cast<std::uint8_t>((sum + f * f / 2) / (f * f));
      }
  return out;
}

/// Depth by an integer factor: the median of the valid (finite, > 0) depths of each block; 0 (a hole) if none.
DepthImage shrink(const DepthImage& in, int f) {
  DepthImage out(in.width / f, in.height / f, 1);
  std::vector<float> block;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      block.clear();
      for (int dy = 0; dy < f; ++dy)
        for (int dx = 0; dx < f; ++dx) {
          const float d = in(x * f + dx, y * f + dy);
          if (std::isfinite(d) && d > 0) block.push_back(d);
        }
      if (block.empty()) {
        out(x, y) = 0.0f;
      } else {
        std::nth_element(block.begin(), block.begin() + long(block.size() / 2), block.end());
        out(x, y) = block[block.size() / 2];
      }
    }
  return out;
}

nlohmann::ordered_json row(const Eigen::VectorXd& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

nlohmann::ordered_json keypointRows(const Eigen::Matrix3Xd& z) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (Eigen::Index k = 0; k < z.cols(); ++k) {
    nlohmann::ordered_json r = nlohmann::ordered_json::array();
    for (int c = 0; c < 3; ++c) {
      if (std::isfinite(z(c, k)))
        r.push_back(z(c, k));
      else
        r.push_back(nullptr);
    }
    a.push_back(r);
  }
  return a;
}

/// Reads a file-level problem as a FileError naming the option and the file.
template <class F>
auto readFile(const std::string& option, const std::string& path, F&& read) {
  try {
    return read();
  } catch (const kinegrad::FileError&) {
    throw;
  } catch (const std::exception& e) {
    throw kinegrad::FileError(option + " " + path + ": " + e.what());
  }
}

int run(int argc, char** argv) {
  std::string robot_arg, schema_path, detector_path, goal_rgb, goal_depth, q0_text;
  int horizon = 10;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i], value;
    const size_t eq = arg.find('=');
    const bool inline_value = arg.rfind("--", 0) == 0 && eq != std::string::npos;
    if (inline_value) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    }
    auto next = [&](const char* what) {
      if (inline_value) return value;
      if (i + 1 >= argc) throw Usage(std::string("missing value for ") + what);
      return std::string(argv[++i]);
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << placeHelp();
      return 0;
    } else if (arg == "--schema") {
      schema_path = next("--schema");
    } else if (arg == "--detector") {
      detector_path = next("--detector");
    } else if (arg == "--goal") {
      if (inline_value) throw Usage("--goal takes two files: --goal GOAL.png GOAL_DEPTH.png");
      if (i + 2 >= argc) throw Usage("--goal takes two files: --goal GOAL.png GOAL_DEPTH.png");
      goal_rgb = argv[++i];
      goal_depth = argv[++i];
      for (const std::string& g : {goal_rgb, goal_depth})
        if (g.rfind("--", 0) == 0)
          throw Usage("--goal takes two files: --goal GOAL.png GOAL_DEPTH.png (got the option '" + g + "' for a file)");
    } else if (arg == "--q0") {
      q0_text = next("--q0");
    } else if (arg == "--horizon") {
      horizon = kinegrad_cli::positiveInt(next("--horizon"), "--horizon", 1, 1000);
    } else if (arg == "--json") {
      json = true;
    } else if (!arg.empty() && arg[0] == '-') {
      throw Usage("unknown option '" + arg + "' (see kinegrad place --help)");
    } else if (robot_arg.empty()) {
      robot_arg = arg;
    } else {
      throw Usage("unexpected argument '" + arg + "'");
    }
  }
  if (robot_arg.empty()) throw Usage("missing ROBOT.urdf (or iiwa14); see kinegrad place --help");
  if (schema_path.empty()) throw Usage("missing --schema virtual_links.txt");
  if (detector_path.empty()) throw Usage("missing --detector detector.kgw");
  if (goal_rgb.empty()) throw Usage("missing --goal GOAL.png GOAL_DEPTH.png");
  if (q0_text.empty()) throw Usage("missing --q0 v1,v2,...");

  const Model<double> model = robot_arg == "iiwa14" ? robots::iiwa14() : kinegrad::loadUrdf(robot_arg);
  const std::vector<double> q0v = numbers(q0_text, "--q0");
  if (static_cast<int>(q0v.size()) != model.nq())
    throw Usage("--q0: expected " + std::to_string(model.nq()) + " values, got " + std::to_string(q0v.size()));
  Eigen::VectorXd q0(model.nq());
  for (int i = 0; i < model.nq(); ++i) {
    q0[i] = q0v[static_cast<size_t>(i)];
    if (q0[i] < model.lowerLimits()[i] || q0[i] > model.upperLimits()[i])
      throw Usage("--q0: value " + std::to_string(i) + " (joint '" + model.coordinateName(i) + "') = " +
                  std::to_string(q0[i]) + " is outside the limits [" + std::to_string(model.lowerLimits()[i]) + ", " +
                  std::to_string(model.upperLimits()[i]) + "]");
  }
  const schema::VirtualLinks links = io::loadVirtualLinks(schema_path);
  if (!links.parent_link.empty() && model.findLink(links.parent_link) < 0)
    throw kinegrad::FileError(schema_path + ": the schema's parent link '" + links.parent_link +
                              "' is not a link of robot '" + model.name() + "'");
  perception::KeypointDetector detector = io::loadDetector(detector_path);
  if (detector.numKeypoints() != links.size())
    throw kinegrad::FileError(detector_path + ": the detector has " + std::to_string(detector.numKeypoints()) +
                              " keypoints, the schema " + schema_path + " has " + std::to_string(links.size()));
  const RgbImage rgb = readFile("--goal", goal_rgb, [&] { return io::readPng(goal_rgb, 3); });
  const DepthImage depth = readFile("--goal", goal_depth, [&] {
    return endsWith(goal_depth, ".pfm") ? io::readDepthPfm(goal_depth) : io::readDepthPng16(goal_depth);
  });
  if (depth.width != rgb.width || depth.height != rgb.height)
    throw kinegrad::FileError(goal_depth + ": depth image is " + std::to_string(depth.width) + "x" +
                              std::to_string(depth.height) + ", the goal image " + goal_rgb + " is " +
                              std::to_string(rgb.width) + "x" + std::to_string(rgb.height));
  const int S = detector.imageSize();
  if (rgb.width != rgb.height || rgb.width % S != 0)
    throw kinegrad::FileError(goal_rgb + ": the goal image is " + std::to_string(rgb.width) + "x" +
                              std::to_string(rgb.height) + "; expected a square multiple of the detector's " +
                              std::to_string(S) + "x" + std::to_string(S));
  const int f = rgb.width / S;
  const std::vector<perception::DetectedKeypoint> det =
      f == 1 ? detector.detect(rgb, depth) : detector.detect(shrink(rgb, f), shrink(depth, f));
  Eigen::Matrix3Xd goal(3, static_cast<Eigen::Index>(det.size()));
  for (size_t k = 0; k < det.size(); ++k) {
    // Pixel centres: u_big = (u_small + 0.5) f − 0.5.
    const double u = (det[k].u + 0.5) * f - 0.5, v = (det[k].v + 0.5) * f - 0.5;
    const double d = f == 1 ? det[k].depth
                            : perception::lookupDepth(depth, u, v, detector.options().depth_window_radius * f,
                                                      detector.options().far_plane);
    goal.col(static_cast<Eigen::Index>(k)) << u, v, d;
    // A keypoint over the background or a hole: the goal image may not show the object at all.
    if (!std::isfinite(d))
      std::cerr << "kinegrad place: warning: goal keypoint " << k << " at (" << u << ", " << v
                << ") has no valid depth in " << goal_depth << " (is the object in the goal image?)\n";
  }
  const PinholeCamera camera = scene::withImageSize(detector.camera(), rgb.width, rgb.height);
  const kinegrad_cli::PlacePlan plan = kinegrad_cli::planPlace(model, camera, links, q0, goal, horizon);
  const Eigen::VectorXd& final_q = plan.final_q;
  const Eigen::Matrix3Xd& predicted = plan.predicted;
  const int restarts = plan.restarts;
  // A plan whose cost is not finite is no plan (a schema that does not fit this robot and camera):
  // an error, not exit 0 with null predictions.
  if (plan.status == "NonFiniteCost" || !predicted.allFinite() || !final_q.allFinite() || !plan.actions.allFinite())
    throw kinegrad::ValueError("the plan from --q0 has a non-finite cost (planner status " + plan.status +
                               "): the schema " + schema_path +
                               " predicts keypoints that are not finite numbers; is it the schema of this robot?");
  if (json) {
    nlohmann::ordered_json j;
    j["status"] = plan.status;
    nlohmann::ordered_json actions = nlohmann::ordered_json::array();
    for (Eigen::Index t = 0; t < plan.actions.cols(); ++t) actions.push_back(row(plan.actions.col(t)));
    j["actions"] = actions;
    j["final_q"] = row(final_q);
    j["goal_keypoints_uvd"] = keypointRows(goal);
    j["predicted_keypoints_uvd"] = keypointRows(predicted);
    j["predicted_max_error_px"] = plan.max_pixel_error;
    j["restarts"] = restarts;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "planner: " << plan.status << " after " << plan.iterations
              << " iterations (" << restarts << " restarts), predicted max error " << plan.max_pixel_error
              << " px at " << rgb.width << "x" << rgb.height << "\n";
    for (Eigen::Index k = 0; k < goal.cols(); ++k)
      std::cout << "keypoint " << k << ": goal (" << goal(0, k) << ", " << goal(1, k) << ") predicted ("
                << predicted(0, k) << ", " << predicted(1, k) << ")\n";
    std::cout << "final_q:";
    for (Eigen::Index i = 0; i < final_q.size(); ++i) std::cout << " " << final_q[i];
    std::cout << "\n";
  }
  return 0;
}

}  // namespace

/// Entry point for `kinegrad place ...` (argv[0] == "place"), declared in tools/kinegrad.cpp.
int kinegrad_cmd_place(int argc, char** argv) { return kinegrad_cli::runSubcommand("place", run, argc, argv); }
