// Writes the seed corpora of tests/fuzz/corpus/<parser>/ with the library's own writers, plus
// one hand-made regression input per bug class of issue 15. Not part of the build: compile it
// by hand (docs/fuzzing.md) and commit what it writes.
//   g++ -std=c++17 -O1 -Iinclude -I/usr/include/eigen3 tests/fuzz/make_seed_corpus.cpp \
//       -o /tmp/make_seed_corpus -lurdfdom_model -ltinyxml -lconsole_bridge
//   /tmp/make_seed_corpus tests/fuzz/corpus .
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/io/virtual_links_file.hpp"
#include "kinegrad/io/weights_file.hpp"

namespace fs = std::filesystem;
using namespace kinegrad;

static void put(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << bytes;
}
static std::string str(const std::vector<std::uint8_t>& b) { return std::string(b.begin(), b.end()); }
static std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_seed_corpus <corpus folder> <source tree>\n");
    return 2;
  }
  const fs::path out(argv[1]), src(argv[2]);
  // URDF: the repository's small robots.
  for (const char* f : {"data/robots/iiwa14.urdf", "tests/support/urdf/planar2.urdf",
                        "tests/support/urdf/tree_gripper.urdf", "tests/support/urdf/oblique_prismatic.urdf"})
    put(out / "urdf" / ("seed_" + fs::path(f).filename().string()), slurp(src / f));

  // Data set: a 2-frame set with images (the index is the fuzzed file).
  Dataset ds;
  ds.robot_name = "r";
  ds.ee_link = "ee";
  ds.joint_names = {"a", "b"};
  ds.intrinsics = Intrinsics::fromFieldOfView(1.0, 8, 6);
  ds.has_object = true;
  ds.object_name = "mug";
  ds.keypoints_in_ee = {Eigen::Vector3d(0, 0, 0.1)};
  for (int i = 0; i < 2; ++i) {
    Sample s;
    s.frame = i;
    s.time = 0.2 * i;
    s.q = Eigen::Vector2d(0.1 * i, -0.5);
    s.rgb = RgbImage(8, 6, 3);
    s.depth = DepthImage(8, 6, 1);
    for (size_t p = 0; p < s.depth.pixels.size(); ++p) s.depth.pixels[p] = 0.5f + 0.01f * float(p);
    s.has_ground_truth = true;
    s.ground_truth.keypoints_world = {Eigen::Vector3d(0.1, 0.2, 0.3)};
    s.ground_truth.keypoints_uvd = {Eigen::Vector3d(3, 2, 1)};
    ds.samples.push_back(s);
  }
  const fs::path tmp = fs::temp_directory_path() / "kinegrad_seed_dataset";
  fs::remove_all(tmp);
  io::writeDataset(tmp.string(), ds);
  put(out / "dataset_index" / "seed_index.json", slurp(tmp / "index.json"));
  io::DatasetWriteOptions pfm;
  pfm.depth_format = io::DepthFormat::Float32Pfm;
  io::writeDataset(tmp.string(), ds, pfm);
  put(out / "dataset_index" / "seed_index_pfm.json", slurp(tmp / "index.json"));

  // Images: selector byte (0: 16-bit PNG, 1: PFM, 2..5: 8-bit PNG at 1..4 channels) + the file.
  const RgbImage rgb = ds.samples[0].rgb;
  put(out / "image" / "seed_rgb.bin", std::string(1, '\x04') + str(io::detail::encodePng(rgb)));
  RgbImage grey(5, 3, 1);
  for (size_t p = 0; p < grey.pixels.size(); ++p) grey.pixels[p] = std::uint8_t(17 * p);
  put(out / "image" / "seed_grey.bin", std::string(1, '\x02') + str(io::detail::encodePng(grey)));
  const Image<std::uint16_t> mm = io::detail::depthToMillimetreImage(ds.samples[0].depth);
  put(out / "image" / "seed_png16.bin",
      std::string(1, '\x00') + str(io::detail::encodePng16(mm.pixels.data(), mm.width, mm.height)));
  put(out / "image" / "seed_pfm.bin", std::string(1, '\x01') + io::detail::encodeDepthPfm(ds.samples[0].depth));

  // Virtual links, with and without a covariance.
  schema::VirtualLinks vl;
  vl.parent_link = "iiwa_link_ee";
  vl.phi = Eigen::Matrix3Xd(3, 2);
  vl.phi << 0.1, -0.2, 0, 0.05, 1.0 / 3, 2e-3;
  put(out / "virtual_links" / "seed_plain.kgvl", io::virtualLinksToString(vl));
  vl.covariance = Eigen::MatrixXd::Identity(6, 6) * 1e-4;
  put(out / "virtual_links" / "seed_covariance.kgvl", io::virtualLinksToString(vl));

  // Weights: the harness's model (net/kernel [3, 2], net/bias [2]).
  nn::Parameter<float> kernel("net/kernel", {3, 2}, true), bias("net/bias", {2}, false);
  for (int i = 0; i < 6; ++i) kernel.value[i] = 0.25f * float(i) - 0.5f;
  bias.value << 1.5f, -2.0f;
  put(out / "weights" / "seed_model.kgw", str(io::encodeWeights(nn::ParameterList<float>{&kernel, &bias})));

  // Detector: the smallest valid configuration.
  perception::DetectorOptions o;
  o.image_size = 16;
  o.feature_map_size = 8;
  o.initial_filters = 2;
  o.num_keypoints = 1;
  const PinholeCamera cam = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 16, 16), {1.5, 0, 1}, {0, 0, 0.3});
  const perception::KeypointDetector det(o, cam);
  io::saveDetector((tmp / "d.kgd").string(), det);
  put(out / "detector" / "seed_small.kgd", slurp(tmp / "d.kgd"));
  fs::remove_all(tmp);
  return 0;
}
