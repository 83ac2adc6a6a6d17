// `kinegrad train-keypoints`: trains the phase-1 keypoint detector on a data-set folder and
// writes one detector file. Dispatched by tools/kinegrad.cpp; output format: docs/cli.md.
// The training itself and the detector file are tools/train_detector.cpp (training instantiates
// the network's backward passes; detection, in cmd_keypoints.cpp, only the forward ones), so
// that no TU of the CLI needs much compiler memory.

#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_args.hpp"
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/urdf.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "train_detector.hpp"

namespace {

using kinegrad_cli::numbers;
using kinegrad_cli::positiveInt;
using kinegrad_cli::splitArgs;
using kinegrad_cli::Usage;

const char* trainHelp() {
  return "usage: kinegrad train-keypoints DATASET_DIR --out DETECTOR.kgw [options]\n"
         "Trains the keypoint detector on a data-set folder (docs/dataset_format.md) and writes one\n"
         "detector file. Progress (step, loss terms, images/s, ETA) goes to stderr.\n"
         "options:\n"
         "  --multimodal          kinematic feature map + kinematic-consistency loss (needs the robot)\n"
         "  --proprio-share P     fraction of training frames with joint angles, 0..1 (default 1)\n"
         "  --rigidity W          weight of the rigidity loss (with --multimodal; default 2, 0: off)\n"
         "  --rigidity-pairs P    frame pairs of the rigidity loss: sequence (default; pairs within one\n"
         "                        sequence) or batch (every pair of frames in the batch)\n"
         "  --rigidity-final W    raise the rigidity weight linearly to W over a tenth of the steps from\n"
         "                        half-way (with --multimodal; default: off)\n"
         "  --arm-maps            give the training decoder a map of every link from the joint angles, so\n"
         "                        that no keypoint is needed for the arm (with --multimodal; default: off)\n"
         "  --metric-separation W weight of the metric separation loss (with --multimodal; default 0: off)\n"
         "  --keypoints K         number of keypoints (default 3)\n"
         "  --steps N             Adam steps (default 6000)\n"
         "  --threads N           threads for the network (default: all)\n"
         "  --seed S              initialisation and sampling seed (default 1)\n"
         "  --fusion F            feature-add (default) or input-concat\n"
         "  --filters F           encoder filters at full resolution (default 16)\n"
         "  --robot ROBOT.urdf    the robot for --multimodal (default: the built-in iiwa14 when the\n"
         "                        data set's robot is iiwa14)\n"
         "  --trainings N         with --multimodal: train again from seed + 1000, + 2000, ... while the\n"
         "                        detector fails its self-check (a keypoint on the robot, drifting, or\n"
         "                        without depth), N trainings at most (default 1: train once, check)\n";
}

int train(int argc, char** argv) {
  using namespace kinegrad;
  std::string dataset_dir, out, robot_arg;
  bool rigidity_given = false, rigidity_pairs_given = false, rigidity_final_given = false;
  int trainings = 1;
  perception::TrainDetectorOptions opt;
  const std::vector<std::string> args = splitArgs(argc, argv);
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= args.size()) throw Usage(arg + " needs a value");
      return args[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << trainHelp();
      return 0;
    } else if (arg == "--out") {
      out = next();
    } else if (arg == "--multimodal") {
      opt.multimodal = true;
    } else if (arg == "--proprio-share") {
      opt.proprio_share = numbers(next(), arg, 1)[0];
      if (opt.proprio_share < 0 || opt.proprio_share > 1) throw Usage("--proprio-share: expected a value in [0, 1]");
    } else if (arg == "--rigidity") {
      rigidity_given = true;
      opt.rigidity_weight = numbers(next(), arg, 1)[0];
      if (!(opt.rigidity_weight >= 0)) throw Usage("--rigidity: expected a weight >= 0");
    } else if (arg == "--rigidity-pairs") {
      rigidity_pairs_given = true;
      const std::string p = next();
      if (p == "sequence")
        opt.rigidity_pairs = perception::RigidityPairs::Sequence;
      else if (p == "batch")
        opt.rigidity_pairs = perception::RigidityPairs::Batch;
      else
        throw Usage("--rigidity-pairs: expected sequence or batch, got '" + p + "'");
    } else if (arg == "--rigidity-final") {
      rigidity_final_given = true;
      opt.rigidity_final_weight = numbers(next(), arg, 1)[0];
      if (!(opt.rigidity_final_weight >= 0)) throw Usage("--rigidity-final: expected a weight >= 0");
    } else if (arg == "--arm-maps") {
      opt.arm_maps = true;
    } else if (arg == "--metric-separation") {
      opt.metric_separation_weight = numbers(next(), arg, 1)[0];
      if (!(opt.metric_separation_weight >= 0)) throw Usage("--metric-separation: expected a weight >= 0");
    } else if (arg == "--keypoints") {
      opt.network.num_keypoints = positiveInt(next(), arg, 1, 64);
    } else if (arg == "--steps") {
      opt.steps = positiveInt(next(), arg, 1, 100000000);
    } else if (arg == "--threads") {
      opt.threads = positiveInt(next(), arg, 1, 1024);
    } else if (arg == "--seed") {
      opt.seed = static_cast<std::uint64_t>(positiveInt(next(), arg, 0, 2147483647));
    } else if (arg == "--filters") {
      opt.network.initial_filters = positiveInt(next(), arg, 1, 256);
    } else if (arg == "--fusion") {
      const std::string f = next();
      if (f == "feature-add")
        opt.network.fusion = perception::FusionVariant::FeatureAdd;
      else if (f == "input-concat")
        opt.network.fusion = perception::FusionVariant::InputConcat;
      else
        throw Usage("--fusion: expected feature-add or input-concat, got '" + f + "'");
    } else if (arg == "--robot") {
      robot_arg = next();
    } else if (arg == "--trainings") {
      trainings = positiveInt(next(), arg, 1, 100);
    } else if (!arg.empty() && arg[0] == '-') {
      throw Usage("unknown option '" + arg + "' (see kinegrad train-keypoints --help)");
    } else if (dataset_dir.empty()) {
      dataset_dir = arg;
    } else {
      throw Usage("unexpected argument '" + arg + "'");
    }
  }
  if (dataset_dir.empty()) throw Usage("missing DATASET_DIR; see kinegrad train-keypoints --help");
  if (out.empty()) throw Usage("missing --out DETECTOR.kgw");
  if (opt.proprio_share != 1.0 && !opt.multimodal) throw Usage("--proprio-share needs --multimodal");
  if (trainings != 1 && !opt.multimodal) throw Usage("--trainings needs --multimodal");
  // The rigidity and metric separation losses and the arm maps use the joint angles: a vision-only
  // detector has none.
  if (rigidity_given && !opt.multimodal) throw Usage("--rigidity needs --multimodal");
  if (rigidity_pairs_given && !opt.multimodal) throw Usage("--rigidity-pairs needs --multimodal");
  if (rigidity_final_given && !opt.multimodal) throw Usage("--rigidity-final needs --multimodal");
  if (opt.arm_maps && !opt.multimodal) throw Usage("--arm-maps needs --multimodal");
  if (opt.metric_separation_weight != 0 && !opt.multimodal) throw Usage("--metric-separation needs --multimodal");

  // The detector file: a .kgw name (so it cannot be the data set's index.json or one of its
  // PNGs), in a folder that can be written to, checked now rather than after minutes of training.
  if (!kinegrad_cli::endsWith(out, ".kgw")) throw Usage("--out: expected a .kgw file name (the detector file), got '" + out + "'");
  std::remove(kinegrad::detail::writeTemporary(out, "", 0, "--out " + out).c_str());

  const Dataset ds = io::readDataset(dataset_dir);
  KINEGRAD_CHECK(!ds.samples.empty(), FileError, dataset_dir, ": the data set has no frames");
  // The detector's input size is the data set's camera (square images only).
  KINEGRAD_CHECK(ds.intrinsics.width == ds.intrinsics.height, FileError, dataset_dir, ": images are ",
                 ds.intrinsics.width, "x", ds.intrinsics.height, ", the detector needs square images");
  opt.network.image_size = ds.intrinsics.width;
  opt.network.feature_map_size = std::max(2, ds.intrinsics.width / 4);
  UrdfModel robot;
  const Model<double>* robot_ptr = nullptr;
  if (opt.multimodal) {
    if (robot_arg.empty()) {
      if (ds.robot_name != "iiwa14")
        throw Usage("--multimodal: the data set's robot is '" + ds.robot_name + "'; give it with --robot ROBOT.urdf");
      robot_arg = "iiwa14";
    }
    robot = robot_arg == "iiwa14" ? UrdfModel{robots::iiwa14(), robots::iiwa14Geometry(), {}}
                                  : kinegrad::loadUrdfWithGeometry(robot_arg);
    if (robot.model.findLink(ds.ee_link) < 0)
      throw Usage("--robot: robot '" + robot.model.name() + "' has no link '" + ds.ee_link +
                  "' (the data set's ee_link)");
    robot_ptr = &robot.model;
  }
  const bool tty = isatty(fileno(stderr)) != 0;
  opt.progress = [tty](const perception::TrainProgress& p) {
    std::fprintf(stderr,
                 "%strain-keypoints: step %d/%d  loss %.4f (rec %.4f spa %.4f sep %.4f kin %.4f rig %.4f msep %.4f)  "
                 "%.1f img/s  ETA %.0f s%s",
                 tty ? "\r" : "", p.step, p.steps, p.total, p.reconstruction, p.sparsity, p.separation, p.kinematic,
                 p.rigidity, p.metric_separation, p.images_per_second, p.eta_seconds,
                 tty && p.step < p.steps ? "   " : "\n");
    std::fflush(stderr);
  };
  kinegrad_cli::TrainedDetectorSummary r;
  try {
    r = kinegrad_cli::trainAndSaveDetector(ds, opt, robot_ptr, robot_ptr ? &robot.geometry : nullptr, trainings, out);
  } catch (const kinegrad::IoError&) {
    throw;
  } catch (const kinegrad::Error& e) {
    // What trainDetector finds wrong with the frames ("sample 0 ...: no image", "no sequence has two
    // frames") is a fault of the data set: name it.
    const std::string what = e.what();
    if (what.rfind("trainDetector", 0) == 0) throw kinegrad::FileError(dataset_dir + ": " + what);
    throw;
  }
  nlohmann::ordered_json j{{"detector", out},
                           {"keypoints", opt.network.num_keypoints},
                           {"multimodal", opt.multimodal},
                           {"fusion", r.fusion},
                           {"proprio_share", opt.multimodal ? opt.proprio_share : 0.0},
                           {"steps", opt.steps},
                           {"seconds", r.seconds},
                           {"status", r.status},
                           {"converged", r.converged},
                           {"message", r.message},
                           {"final_loss", r.final_loss}};
  if (opt.multimodal) {
    j["rigidity_pairs"] = perception::toString(opt.rigidity_pairs);
    if (opt.rigidity_final_weight >= 0) j["rigidity_final"] = opt.rigidity_final_weight;
    j["arm_maps"] = opt.arm_maps;
  }
  if (r.self_checked)
    j["self_check"] = {{"passed", r.self_check_passed}, {"summary", r.self_check}, {"trainings", r.trainings},
                       {"kept", r.kept}, {"seed", r.seed}};
  std::cout << j.dump(2) << "\n";
  return 0;
}

}  // namespace

/// Entry point for `kinegrad train-keypoints ...` (argv[0] is the command).
int kinegrad_cmd_train_keypoints(int argc, char** argv) {
  return kinegrad_cli::runSubcommand("train-keypoints", train, argc, argv);
}
