// `kinegrad render`: renders a robot (a URDF file, or the built-in "iiwa14")
// holding an object in the synthetic scene and writes the RGB image, and
// optionally depth and labels. Prints the ground truth as JSON on stdout.
// Dispatched by tools/kinegrad.cpp (its own translation unit).

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinegrad/io/image.hpp"
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/draw.hpp"
#include "kinegrad/scene/renderer.hpp"
#include "cli_args.hpp"

#include "cli_args.hpp"

namespace {

const char* renderHelp() {
  return "usage: kinegrad render ROBOT.urdf|iiwa14 --out FRAME.png [options]\n"
         "Renders the robot holding an object above a table and prints the ground truth as JSON\n"
         "({\"ee_uvd\": [u, v, depth], \"keypoints_uvd\": [...], \"centre_line_uvd\": [...], ...}).\n"
         "options:\n"
         "  --q v1,v2,...         joint values in configuration order, within the joint limits (default: zeros; for\n"
         "                        iiwa14 a pose that shows the object)\n"
         "  --out FILE.png        RGB image (required)\n"
         "  --depth-out FILE      depth: .png = 16-bit millimetres, .pfm = float32 metres\n"
         "  --labels-out FILE.png 16-bit instance labels (0 background, 1 table, 2 object, 16+i link i)\n"
         "  --size N              square image of N pixels (default 128); or --width W --height H\n"
         "  --eye x,y,z           camera position (default 1.7,0.9,1.3)\n"
         "  --target x,y,z        point the camera looks at (default 0.05,0,0.5)\n"
         "  --fov DEG             horizontal field of view in degrees (default 50)\n"
         "  --object KIND         t | mug | box | cylinder | none (default t)\n"
         "  --ee LINK             link holding the object (default iiwa_link_ee, else the last link)\n"
         "  --grasp o,roll,pitch  grasp: offset along the flange axis (m), roll and pitch (rad)\n"
         "  --supersample S       S x S rays per pixel for RGB (default 3)\n"
         "  --rgb-noise SIGMA     Gaussian pixel noise (8-bit units); --depth-noise SIGMA (metres)\n"
         "  --seed N              noise seed (default 0)\n"
         "  --no-table            no table plane\n"
         "  --annotate            draw the keypoints (yellow), centre line (white) and end-effector (cyan)\n"
         "exit codes: 0 ok, 1 bad robot or unwritable file, 2 bad usage.\n";
}

using kinegrad_cli::endsWith;
using kinegrad_cli::numbers;
using kinegrad_cli::positiveInt;
using kinegrad_cli::Usage;

nlohmann::ordered_json vec(const Eigen::Vector3d& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (int i = 0; i < 3; ++i)
    a.push_back(std::isfinite(v[i]) ? nlohmann::ordered_json(v[i]) : nlohmann::ordered_json(nullptr));
  return a;
}

int run(int argc, char** argv) {
  using namespace kinegrad;
  std::string robot_arg, q_text, out, depth_out, labels_out, object = "t", ee, grasp_text;
  bool have_q = false, annotate = false, table = true;
  int width = 128, height = 128, supersample = 3;
  std::uint64_t seed = 0;
  scene::DefaultCameraPlacement place;
  double rgb_noise = 0, depth_noise = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw Usage(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << renderHelp();
      return 0;
    } else if (arg == "--q") {
      q_text = next();
      have_q = true;
    } else if (arg == "--out") {
      out = next();
    } else if (arg == "--depth-out") {
      depth_out = next();
    } else if (arg == "--labels-out") {
      labels_out = next();
    } else if (arg == "--size") {
      width = height = positiveInt(next(), arg, 1, 4096);
    } else if (arg == "--width") {
      width = positiveInt(next(), arg, 1, 4096);
    } else if (arg == "--height") {
      height = positiveInt(next(), arg, 1, 4096);
    } else if (arg == "--eye") {
      const auto v = numbers(next(), arg, 3);
      place.eye = Eigen::Vector3d(v[0], v[1], v[2]);
    } else if (arg == "--target") {
      const auto v = numbers(next(), arg, 3);
      place.target = Eigen::Vector3d(v[0], v[1], v[2]);
    } else if (arg == "--fov") {
      const double deg = numbers(next(), arg, 1)[0];
      if (!(deg > 0 && deg < 180)) throw Usage("--fov: expected degrees in (0, 180), got " + std::to_string(deg));
      place.horizontal_fov = deg * kinegrad::kPi / 180.0;
    } else if (arg == "--object") {
      object = next();
    } else if (arg == "--ee") {
      ee = next();
    } else if (arg == "--grasp") {
      grasp_text = next();
    } else if (arg == "--supersample") {
      supersample = positiveInt(next(), arg, 1, 8);
    } else if (arg == "--rgb-noise") {
      rgb_noise = numbers(next(), arg, 1)[0];
    } else if (arg == "--depth-noise") {
      depth_noise = numbers(next(), arg, 1)[0];
    } else if (arg == "--seed") {
      seed = static_cast<std::uint64_t>(positiveInt(next(), arg, 0, 2147483647));
    } else if (arg == "--no-table") {
      table = false;
    } else if (arg == "--annotate") {
      annotate = true;
    } else if (!arg.empty() && arg[0] == '-') {
      throw Usage("unknown option '" + arg + "' (see kinegrad render --help)");
    } else if (robot_arg.empty()) {
      robot_arg = arg;
    } else {
      throw Usage("unexpected argument '" + arg + "'");
    }
  }
  if (robot_arg.empty()) throw Usage("missing ROBOT.urdf (or iiwa14); see kinegrad render --help");
  if (out.empty()) throw Usage("missing --out FRAME.png");
  if (rgb_noise < 0 || depth_noise < 0) throw Usage("noise sigmas must be non-negative");
  if (!depth_out.empty() && !endsWith(depth_out, ".png") && !endsWith(depth_out, ".pfm"))
    throw Usage("--depth-out: expected a .png (16-bit mm) or .pfm (float metres) file name");
  if (!endsWith(out, ".png")) throw Usage("--out: expected a .png file name (the RGB image is a PNG), got '" + out + "'");
  if (!labels_out.empty() && !endsWith(labels_out, ".png"))
    throw Usage("--labels-out: expected a .png file name (16-bit labels), got '" + labels_out + "'");
  {
    // Two outputs under one name would leave only the last one written.
    namespace fs = std::filesystem;
    const std::vector<std::pair<std::string, std::string>> named{
        {"--out", out}, {"--depth-out", depth_out}, {"--labels-out", labels_out}};
    for (size_t i = 0; i < named.size(); ++i)
      for (size_t k = i + 1; k < named.size(); ++k) {
        if (named[i].second.empty() || named[k].second.empty()) continue;
        std::error_code e1, e2;
        const fs::path p1 = fs::weakly_canonical(named[i].second, e1), p2 = fs::weakly_canonical(named[k].second, e2);
        if (named[i].second == named[k].second || (!e1 && !e2 && p1 == p2))
          throw Usage(named[i].first + " and " + named[k].first + " name the same file '" + named[k].second + "'");
      }
  }

  const bool builtin = robot_arg == "iiwa14";
  UrdfModel robot = builtin ? UrdfModel{robots::iiwa14(), robots::iiwa14Geometry(), {}}
                            : kinegrad::loadUrdfWithGeometry(robot_arg);
  Model<double>& model = robot.model;
  if (ee.empty()) ee = model.findLink("iiwa_link_ee") >= 0 ? "iiwa_link_ee" : model.link(model.numLinks() - 1).name;
  if (model.findLink(ee) < 0) throw Usage("--ee: robot '" + model.name() + "' has no link '" + ee + "'");
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model.nq());
  if (have_q) {
    const auto v = numbers(q_text, "--q");
    if (static_cast<int>(v.size()) != model.nq())
      throw Usage("--q: expected " + std::to_string(model.nq()) + " values, got " + std::to_string(v.size()));
    for (int i = 0; i < model.nq(); ++i) {
      q[i] = v[static_cast<size_t>(i)];
      // As `kinegrad place --q0`: a configuration the robot cannot reach is not rendered silently.
      if (q[i] < model.lowerLimits()[i] || q[i] > model.upperLimits()[i])
        throw Usage("--q: value " + std::to_string(i) + " (joint '" + model.coordinateName(i) + "') = " +
                    std::to_string(q[i]) + " is outside the limits [" + std::to_string(model.lowerLimits()[i]) +
                    ", " + std::to_string(model.upperLimits()[i]) + "]");
    }
  } else if (builtin) {
    q = scene::defaultIiwaConfiguration();
  }
  const PinholeCamera cam = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(place.horizontal_fov, width, height),
                                                  place.eye, place.target, Eigen::Vector3d::UnitZ());
  scene::GraspedObject obj = object == "none" ? scene::makeTObject() : scene::makeObject(object);
  if (!grasp_text.empty()) {
    const auto g = numbers(grasp_text, "--grasp", 3);
    obj.ee_T_object = scene::flangeGrasp(g[0], g[1], g[2]);
  }
  scene::Scene sc(std::move(robot.model), std::move(robot.geometry), ee, cam, obj);
  sc.has_object = object != "none";
  sc.table.enabled = table;
  scene::RenderOptions ro;
  ro.supersample = supersample;
  ro.rgb_noise_sigma = rgb_noise;
  ro.depth_noise_sigma = depth_noise;
  ro.noise_seed = seed;
  const scene::RenderResult r = scene::render(sc, q, ro);
  for (const std::string& w : r.warnings) std::cerr << "kinegrad render: warning: " << w << "\n";
  const kinegrad::GroundTruth& gt = r.ground_truth;
  kinegrad::RgbImage img = r.rgb;
  if (annotate) {
    scene::drawLine(img, gt.centre_line_uvd[0].x(), gt.centre_line_uvd[0].y(), gt.centre_line_uvd[1].x(),
                    gt.centre_line_uvd[1].y(), {255, 255, 255});
    const int m = std::max(1, std::min(width, height) / 48);
    for (const auto& k : gt.keypoints_uvd) scene::drawMarker(img, k.x(), k.y(), m, {255, 230, 0});
    scene::drawBox(img, gt.ee_uvd.x(), gt.ee_uvd.y(), m + 1, {0, 255, 255});
  }
  // All or nothing: every output is written to a temporary first and renamed into place only when
  // all of them are written, so a failed render leaves existing files under those names untouched.
  auto bytesOf = [](const std::vector<std::uint8_t>& v) { return std::string(v.begin(), v.end()); };
  std::vector<std::pair<std::string, std::string>> files{{out, bytesOf(io::detail::encodePng(img))}};
  if (!depth_out.empty())
    files.emplace_back(depth_out, endsWith(depth_out, ".pfm")
                                      ? io::detail::encodeDepthPfm(r.depth)
                                      : bytesOf(io::detail::encodePng16(io::detail::depthToMillimetreImage(r.depth).pixels.data(),
                                                                        r.depth.width, r.depth.height)));
  if (!labels_out.empty())
    files.emplace_back(labels_out, bytesOf(io::detail::encodePng16(r.labels.pixels.data(), r.labels.width, r.labels.height)));
  kinegrad::detail::writeFilesAtomic(files);

  nlohmann::ordered_json j;
  j["robot"] = sc.robot.name();
  j["ee_link"] = ee;
  j["width"] = width;
  j["height"] = height;
  j["ee_uvd"] = vec(gt.ee_uvd);
  nlohmann::ordered_json kp = nlohmann::ordered_json::array(), kw = nlohmann::ordered_json::array(),
                         kee = nlohmann::ordered_json::array();
  for (const auto& k : gt.keypoints_uvd) kp.push_back(vec(k));
  for (const auto& k : gt.keypoints_world) kw.push_back(vec(k));
  if (sc.has_object)
    for (const auto& k : sc.object.keypointsInEe()) kee.push_back(vec(k));
  j["object"] = sc.has_object ? sc.object.name : "none";
  j["keypoints_uvd"] = kp;
  j["keypoints_world"] = kw;
  j["keypoints_in_ee"] = kee;
  if (sc.has_object) j["centre_line_uvd"] = {vec(gt.centre_line_uvd[0]), vec(gt.centre_line_uvd[1])};
  j["keypoints_in_image"] = sc.has_object && gt.keypointsInImage(sc.camera);
  std::cout << j.dump(2) << "\n";
  return 0;
}

}  // namespace

/// Entry point for `kinegrad render ...` (argv[0] == "render"), declared in tools/kinegrad.cpp.
int kinegrad_cmd_render(int argc, char** argv) { return kinegrad_cli::runSubcommand("render", run, argc, argv); }
