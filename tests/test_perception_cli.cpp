// The detector's CLI commands, `kinegrad train-keypoints` and `kinegrad keypoints`, through the
// built binary (tests/support/cli.hpp): their output, and one-line errors with nothing
// half-written for bad data sets, images and detector files. Split from test_perception.cpp,
// whose detection, file and scoring cases need neither the data-set files nor the scene: the
// two in one file needed 2.1 GB of compiler memory under ASan + UBSan (docs/benchmarks.md).

#include <catch2/catch.hpp>

#if defined(KINEGRAD_TEST_HAVE_IO) && defined(KINEGRAD_TEST_HAVE_URDF) && defined(KINEGRAD_TEST_CLI)

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/kinematics/forward_kinematics.hpp"
#include "kinegrad/perception/detector.hpp"
#include "kinegrad/robots/iiwa14.hpp"
#include "support/cli.hpp"
#include "support/files.hpp"
#include "support/scene_dataset.hpp"

using namespace kinegrad;
using namespace kinegrad::perception;

namespace {

std::string tempPath(const std::string& name) { return std::string(KINEGRAD_BINARY_DIR) + "/test_perception_cli_" + name; }

bool exists(const std::string& p) { return kgtest::fileExists(p); }

int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST_CASE("perception CLI: train-keypoints and keypoints, and their errors", "[perception][cli]") {
  const int S = 16;
  const std::string dir = tempPath("dataset");
  const Dataset ds = kgtest::smallSceneDataset(S, 2, 7);
  io::writeDataset(dir, ds);
  const std::string det = tempPath("cli.kgw");
  std::remove(det.c_str());
  kgtest::CliResult r = kgtest::runCli("train-keypoints " + dir + " --out " + det + " --steps 4 --keypoints 2 --multimodal --seed 3");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.err, Catch::Contains("step 4/4") && Catch::Contains("img/s") && Catch::Contains("ETA"));
  const auto summary = nlohmann::json::parse(r.out);
  CHECK(summary["keypoints"] == 2);
  CHECK(summary["multimodal"] == true);
  // A multimodal training is self-checked; 4 steps cannot pass it, and one training is the default.
  REQUIRE(summary.contains("self_check"));
  CHECK(summary["self_check"]["trainings"] == 1);
  CHECK(summary["self_check"]["kept"] == 1);
  CHECK(summary["self_check"]["seed"] == 3);
  CHECK(summary["self_check"]["summary"].get<std::string>().size() > 0);
  CHECK(summary["rigidity_pairs"] == "sequence");
  REQUIRE(exists(det));
  {
    // The same seed and steps with extra options: the training's JSON summary (exit 0, file written).
    const std::string det_variant = tempPath("cli_variant.kgw");
    auto trainWith = [&](const std::string& extra) {
      std::remove(det_variant.c_str());
      const kgtest::CliResult rv = kgtest::runCli("train-keypoints " + dir + " --out " + det_variant +
                                                  " --steps 4 --keypoints 2 --multimodal --seed 3 " + extra);
      INFO(rv.err);
      REQUIRE(rv.code == 0);
      CHECK(exists(det_variant));
      return nlohmann::json::parse(rv.out);
    };
    // --rigidity-pairs batch reaches the training: another rigidity loss.
    const auto sb = trainWith("--rigidity-pairs batch");
    CHECK(sb["rigidity_pairs"] == "batch");
    CHECK(sb["final_loss"].get<double>() != summary["final_loss"].get<double>());
    // --rigidity-final and --arm-maps reach the training too (4 steps: the ramp starts at step 3).
    const auto sa = trainWith("--rigidity-final 50 --arm-maps");
    CHECK(sa["rigidity_final"] == 50.0);
    CHECK(sa["arm_maps"] == true);
    CHECK(sa["final_loss"].get<double>() != summary["final_loss"].get<double>());
    CHECK(summary["arm_maps"] == false);
    CHECK_FALSE(summary.contains("rigidity_final"));
  }

  const std::string rgb = tempPath("rgb.png"), depth = tempPath("depth.png"), depth_pfm = tempPath("depth.pfm");
  io::writePng(rgb, ds.samples[0].rgb);
  io::writeDepthPng16(depth, ds.samples[0].depth);
  io::writeDepthPfm(depth_pfm, ds.samples[0].depth);
  r = kgtest::runCli("keypoints " + det + " " + rgb + " " + depth + " --json");
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["keypoints"].size() == 2);
  // The same numbers as the library on the same (millimetre-quantised) depth.
  KeypointDetector loaded = io::loadDetector(det);
  const auto kps = loaded.detect(ds.samples[0].rgb, io::readDepthPng16(depth));
  for (size_t k = 0; k < 2; ++k) {
    const auto& e = j["keypoints"][k];
    CHECK(e["u"].get<double>() == Approx(kps[k].u).epsilon(1e-12));
    CHECK(e["v"].get<double>() == Approx(kps[k].v).epsilon(1e-12));
    CHECK(e["intensity"].get<double>() == Approx(kps[k].intensity).epsilon(1e-12));
    CHECK(e["valid"].get<bool>() == kps[k].valid);
    if (kps[k].valid)
      CHECK(e["depth"].get<double>() == Approx(kps[k].depth).epsilon(1e-12));
    else
      CHECK(e["depth"].is_null());
  }
  CHECK(kgtest::runCli("keypoints " + det + " " + rgb + " " + depth_pfm).code == 0);

  // Bad inputs: one line on stderr naming the file and the problem, non-zero exit, nothing on stdout.
  auto bad = [&](const std::string& args, int code, const std::string& a, const std::string& b) {
    const kgtest::CliResult e = kgtest::runCli(args);
    INFO(args << "\n" << e.err);
    CHECK(e.code == code);
    CHECK(lines(e.err) == 1);
    CHECK(e.out.empty());
    CHECK_THAT(e.err, Catch::Contains(a) && Catch::Contains(b));
  };
  bad("keypoints " + det + " " + rgb + " " + rgb, 1, rgb, "expected a 16-bit greyscale PNG, got 8-bit");
  bad("keypoints " + det + " " + depth + " " + depth, 1, depth, "expected an RGB image (3 channels), got 1");
  RgbImage big(S + 4, S + 4, 3, 7);
  io::writePng(tempPath("big.png"), big);
  bad("keypoints " + det + " " + tempPath("big.png") + " " + depth, 1, "big.png", "image is 20x20, the detector expects 16x16");
  io::writePng(tempPath("rgba.png"), RgbImage(S, S, 4, 9));
  bad("keypoints " + det + " " + tempPath("rgba.png") + " " + depth, 1, "rgba.png", "expected an RGB image (3 channels), got 4");
  std::string bytes = kgtest::readFile(det);
  bytes[bytes.size() / 3] ^= 0x11;
  kgtest::writeFile(tempPath("corrupt_cli.kgw"), bytes);
  bad("keypoints " + tempPath("corrupt_cli.kgw") + " " + rgb + " " + depth, 1, "corrupt_cli.kgw", "checksum mismatch");
  bad("keypoints " + det + " " + rgb, 2, "keypoints", "expected DETECTOR.kgw RGB.png DEPTH.png");
  // Bad data-set folders: nothing is written.
  const std::string never = tempPath("never.kgw");
  std::remove(never.c_str());
  bad("train-keypoints " + tempPath("no_such_dir") + " --out " + never, 1, "no_such_dir", "index.json");
  {
    const std::string broken = tempPath("dataset_broken");
    io::writeDataset(broken, ds);
    // Images are named by content (s0001_f0003.<hash>.png, docs/dataset_format.md): overwrite that file.
    std::string frame_png;
    for (const auto& entry : std::filesystem::directory_iterator(broken + "/rgb"))
      if (entry.path().filename().string().rfind("s0001_f0003.", 0) == 0) frame_png = entry.path().string();
    REQUIRE_FALSE(frame_png.empty());
    io::writePng(frame_png, big);
    bad("train-keypoints " + broken + " --out " + never + " --steps 2", 1, "s0001_f0003.", "20x20");
  }
  CHECK_FALSE(exists(never));
  CHECK_FALSE(exists(never + ".tmp"));
  bad("train-keypoints " + dir, 2, "train-keypoints", "missing --out");
  bad("train-keypoints " + dir + " --out " + never + " --proprio-share 2 --multimodal", 2, "--proprio-share", "[0, 1]");
  bad("train-keypoints " + dir + " --out " + never + " --rigidity -1 --multimodal", 2, "--rigidity", ">= 0");
  bad("train-keypoints " + dir + " --out " + never + " --trainings 2", 2, "--trainings", "--multimodal");
  bad("train-keypoints " + dir + " --out " + never + " --trainings 0 --multimodal", 2, "--trainings", "[1, 100]");
  bad("train-keypoints " + dir + " --out " + never + " --rigidity-pairs all --multimodal", 2, "--rigidity-pairs",
      "expected sequence or batch, got 'all'");
  bad("train-keypoints " + dir + " --out " + never + " --rigidity-pairs batch", 2, "--rigidity-pairs", "--multimodal");
  bad("train-keypoints " + dir + " --out " + never + " --rigidity-final 100", 2, "--rigidity-final", "--multimodal");
  bad("train-keypoints " + dir + " --out " + never + " --rigidity-final -1 --multimodal", 2, "--rigidity-final",
      ">= 0");
  bad("train-keypoints " + dir + " --out " + never + " --arm-maps", 2, "--arm-maps", "--multimodal");
  bad("train-keypoints " + dir + " --out " + never + " --metric-separation -0.5 --multimodal", 2,
      "--metric-separation", ">= 0");
  // The output cannot be one of the data set's own files, and an unwritable folder is reported
  // before training (the index is untouched either way).
  const std::string index_before = kgtest::readFile(dir + "/index.json");
  bad("train-keypoints " + dir + " --out " + dir + "/index.json --steps 2", 2, "--out", "expected a .kgw file name");
  CHECK(kgtest::readFile(dir + "/index.json") == index_before);
  bad("train-keypoints " + dir + " --out " + tempPath("no_such_folder") + "/d.kgw --steps 100000", 1, "no_such_folder",
      "cannot open temporary file");
  CHECK_FALSE(exists(never));

  // kinegrad place: detects the goal image's keypoints and plans from --q0 with the schema file.
  // Its output is checked against the library: the goal keypoints are the detector's on the goal
  // image, final_q is q0 plus the actions within the limits, and the predicted keypoints are
  // h_phi(final_q) through the detector's camera.
  {
    const std::string schema_file = tempPath("links.txt");
    schema::VirtualLinks vl;
    vl.parent_link = ds.ee_link;
    vl.phi = Eigen::Matrix3Xd(3, 2);
    vl.phi << 0.0, 0.05, 0.0, 0.0, 0.1, 0.1;
    io::saveVirtualLinks(schema_file, vl);
    const Model<double> iiwa = robots::iiwa14();
    const Eigen::VectorXd q0 = ds.samples[3].q;
    std::string q0_text;
    for (Eigen::Index i = 0; i < q0.size(); ++i) q0_text += (i ? "," : "") + kgtest::joined(q0.segment(i, 1));
    const std::string place = "place iiwa14 --schema " + schema_file + " --detector " + det + " --goal " + rgb + " " +
                              depth + " --q0 " + q0_text;
    const kgtest::CliResult p = kgtest::runCli(place + " --horizon 4 --json");
    INFO(p.err);
    REQUIRE(p.code == 0);
    const auto pj = nlohmann::json::parse(p.out);
    REQUIRE(pj["actions"].size() == 4);
    REQUIRE(pj["goal_keypoints_uvd"].size() == 2);
    REQUIRE(pj["predicted_keypoints_uvd"].size() == 2);
    Eigen::VectorXd sum = q0, final_q(q0.size());
    for (const auto& a : pj["actions"]) {
      REQUIRE(a.size() == size_t(q0.size()));
      for (Eigen::Index i = 0; i < q0.size(); ++i) sum[i] += a[size_t(i)].get<double>();
    }
    for (Eigen::Index i = 0; i < q0.size(); ++i) {
      final_q[i] = pj["final_q"][size_t(i)].get<double>();
      CHECK(final_q[i] == Approx(sum[i]).margin(1e-9));
      CHECK(final_q[i] >= iiwa.lowerLimits()[i]);
      CHECK(final_q[i] <= iiwa.upperLimits()[i]);
    }
    const auto goal_kps = loaded.detect(ds.samples[0].rgb, io::readDepthPng16(depth));
    Data<double> d(iiwa);
    forwardKinematics(iiwa, d, final_q);
    double worst = 0;
    for (size_t k = 0; k < 2; ++k) {
      CHECK(pj["goal_keypoints_uvd"][k][0].get<double>() == Approx(goal_kps[k].u).epsilon(1e-12));
      CHECK(pj["goal_keypoints_uvd"][k][1].get<double>() == Approx(goal_kps[k].v).epsilon(1e-12));
      const Eigen::Vector3d pw = d.world_T_link[size_t(iiwa.linkIndex(ds.ee_link))] * Eigen::Vector3d(vl.phi.col(Eigen::Index(k)));
      const Eigen::Vector3d uvd = loaded.camera().projectOrThrow(pw);
      for (int c = 0; c < 3; ++c)
        CHECK(pj["predicted_keypoints_uvd"][k][size_t(c)].get<double>() == Approx(uvd[c]).margin(1e-6));
      worst = std::max(worst, std::hypot(uvd[0] - goal_kps[k].u, uvd[1] - goal_kps[k].v));
    }
    CHECK(pj["predicted_max_error_px"].get<double>() == Approx(worst).margin(1e-6));
    // The table form prints the same plan.
    const kgtest::CliResult t = kgtest::runCli(place + " --horizon 4");
    REQUIRE(t.code == 0);
    CHECK_THAT(t.out, Catch::Contains("final_q:") && Catch::Contains("keypoint 1: goal"));
    // Bad usage and bad files: one line, nothing on stdout.
    bad(place + " --horizon 0", 2, "--horizon", "");
    bad("place iiwa14 --schema " + schema_file + " --detector " + det + " --goal " + rgb + " " + depth + " --q0 0,0", 2,
        "--q0", "expected 7 values");
    bad("place iiwa14 --schema " + schema_file + " --detector " + det + " --goal " + rgb + " " + depth +
            " --q0 9,0,0,0,0,0,0", 2, "--q0", "outside the limits");
    bad(place + " --schema " + tempPath("no_such_links.txt"), 1, "no_such_links.txt", "");
    bad("place iiwa14 --schema " + schema_file + " --detector " + det + " --goal " + tempPath("big.png") + " " + depth +
            " --q0 " + q0_text, 1, "big.png", "");
    schema::VirtualLinks three = vl;
    three.phi = Eigen::Matrix3Xd::Zero(3, 3);
    io::saveVirtualLinks(tempPath("links3.txt"), three);
    bad("place iiwa14 --schema " + tempPath("links3.txt") + " --detector " + det + " --goal " + rgb + " " + depth +
            " --q0 " + q0_text, 1, "links3.txt", "");
  }
}

#endif
