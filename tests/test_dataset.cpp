// Tests of the data-set files: images and the index round-trip exactly; every
// kind of bad file is a FileError naming the file and the entry or line.

#include <catch2/catch.hpp>

#if defined(KINEGRAD_TEST_HAVE_IO)

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/transitions_csv.hpp"
#include "kinegrad/kinematics/model_builder.hpp"
#include "kinegrad/scene/data_collection.hpp"

#include "support/files.hpp"

using namespace kinegrad;
namespace fs = std::filesystem;

namespace {

fs::path tempFolder(const std::string& name) { return kgtest::freshScratchFolder("dataset_" + name); }
std::string slurp(const fs::path& p) { return kgtest::readFile(p.string()); }
void spit(const fs::path& p, const std::string& s) { kgtest::writeFile(p.string(), s); }

struct Robot {
  Model<double> model;
  GeometryModel geometry;
};

Robot smallArm() {
  ModelBuilder<double> b("small_arm");
  Visual cyl;
  cyl.shape = Visual::Shape::Cylinder;
  cyl.size = {0.05, 0.4, 0};
  cyl.link_T_visual = RigidTransform<double>::fromTranslation({0, 0, 0.2});
  Visual ball;
  ball.shape = Visual::Shape::Sphere;
  ball.size = {0.04, 0, 0};
  b.addLink("base").addLink("l1").addLink("l2").addLink("ee");
  const Eigen::Vector3d z(0, 0, 1), y(0, 1, 0);
  b.addJoint("j1", JointType::Revolute, "base", "l1", RigidTransform<double>::fromTranslation({0, 0, 0.05}), z, -2.5, 2.5);
  b.addJoint("j2", JointType::Revolute, "l1", "l2", RigidTransform<double>::fromTranslation({0, 0, 0.4}), y, -1.5, 1.5);
  b.addJoint("j3", JointType::Revolute, "l2", "ee", RigidTransform<double>::fromTranslation({0, 0, 0.4}), y, -2.0, 2.0);
  Robot r{b.build(), {}};
  r.geometry.addVisual(r.model, "l1", cyl);
  r.geometry.addVisual(r.model, "l2", cyl);
  r.geometry.addVisual(r.model, "ee", ball);
  return r;
}

kinegrad::Dataset smallDataset(std::uint64_t seed = 5) {
  const PinholeCamera cam = PinholeCamera::lookAt(Intrinsics::fromFieldOfView(1.0, 32, 24), {1.8, 0.5, 0.9}, {0, 0, 0.4});
  Robot arm = smallArm();
  scene::Scene s(std::move(arm.model), std::move(arm.geometry), "ee", cam, scene::makeMugObject());
  scene::CollectionOptions opt;
  opt.num_sequences = 2;
  opt.frames_per_sequence = 3;
  opt.seed = seed;
  opt.render.depth_noise_sigma = 0.003;  // sub-millimetre values exercise the quantisation
  return scene::collectDataset(s, opt);
}

/// The file that index.json names for frames[frame].key (image files are named by content).
std::string imageName(const fs::path& dir, size_t frame, const char* key) {
  const nlohmann::json index = nlohmann::json::parse(slurp(dir / "index.json"));
  return index.at("frames").at(frame).at(key).get<std::string>();
}

/// Checks that f throws FileError whose message contains every fragment.
template <class F>
void requireFileError(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    FAIL("expected a FileError");
  } catch (const FileError& e) {
    const std::string msg = e.what();
    INFO("message: " << msg);
    for (const auto& frag : fragments) CHECK(msg.find(frag) != std::string::npos);
  }
}

}  // namespace

TEST_CASE("image files round-trip", "[dataset]") {
  const fs::path dir = tempFolder("images");
  kinegrad::RgbImage rgb(7, 5, 3);
  for (size_t i = 0; i < rgb.pixels.size(); ++i) rgb.pixels[i] = static_cast<std::uint8_t>((i * 37) % 256);
  io::writePng((dir / "a.png").string(), rgb);
  CHECK(io::readPng((dir / "a.png").string()) == rgb);

  kinegrad::Image<std::uint16_t> lab(9, 4, 1);
  for (size_t i = 0; i < lab.pixels.size(); ++i) lab.pixels[i] = static_cast<std::uint16_t>(i * 1811 % 65536);
  io::writePng16((dir / "l.png").string(), lab);
  CHECK(io::readPng16((dir / "l.png").string()) == lab);

  kinegrad::DepthImage d(6, 3, 1);
  for (size_t i = 0; i < d.pixels.size(); ++i) d.pixels[i] = 0.1234567f * float(i + 1);
  d.pixels[0] = std::nanf("");
  d.pixels[1] = 70.0f;  // beyond 65.535 m: clamps
  io::writeDepthPng16((dir / "d.png").string(), d);
  const kinegrad::DepthImage mm = io::readDepthPng16((dir / "d.png").string());
  CHECK(mm.pixels[0] == 0.0f);
  CHECK(mm.pixels[1] == 65.535f);
  for (size_t i = 2; i < d.pixels.size(); ++i) {
    CHECK(io::depthToMillimetres(mm.pixels[i]) == io::depthToMillimetres(d.pixels[i]));
    CHECK(std::abs(mm.pixels[i] - d.pixels[i]) <= 0.0005f + 1e-6f);
  }
  d.pixels[0] = 3.0f;
  io::writeDepthPfm((dir / "d.pfm").string(), d);
  CHECK(io::readDepthPfm((dir / "d.pfm").string()) == d);

  // No temporary files are left behind by the atomic writes.
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().string().find(".tmp.") == std::string::npos);
}

TEST_CASE("a data set round-trips exactly", "[dataset]") {
  const kinegrad::Dataset ds = smallDataset();
  REQUIRE(ds.samples.size() == 6);
  for (io::DepthFormat fmt : {io::DepthFormat::Png16Millimetres, io::DepthFormat::Float32Pfm}) {
    const bool pfm = fmt == io::DepthFormat::Float32Pfm;
    const fs::path dir = tempFolder(pfm ? "roundtrip_pfm" : "roundtrip_png");
    io::DatasetWriteOptions wo;
    wo.depth_format = fmt;
    io::writeDataset(dir.string(), ds, wo);
    const kinegrad::Dataset back = io::readDataset(dir.string());
    CHECK(back.robot_name == "small_arm");
    CHECK(back.ee_link == "ee");
    CHECK(back.joint_names == ds.joint_names);
    CHECK(back.intrinsics.fx == ds.intrinsics.fx);
    CHECK(back.intrinsics.cy == ds.intrinsics.cy);
    CHECK(back.intrinsics.width == 32);
    CHECK(back.world_T_camera.R == ds.world_T_camera.R);
    CHECK(back.world_T_camera.t == ds.world_T_camera.t);
    CHECK(back.far_plane == ds.far_plane);
    CHECK(back.object_name == "mug");
    REQUIRE(back.keypoints_in_ee.size() == ds.keypoints_in_ee.size());
    for (size_t k = 0; k < ds.keypoints_in_ee.size(); ++k) CHECK(back.keypoints_in_ee[k] == ds.keypoints_in_ee[k]);
    REQUIRE(back.samples.size() == ds.samples.size());
    for (size_t i = 0; i < ds.samples.size(); ++i) {
      const kinegrad::Sample &a = ds.samples[i], &b = back.samples[i];
      CHECK(a.sequence == b.sequence);
      CHECK(a.frame == b.frame);
      CHECK(a.time == b.time);
      CHECK(a.q == b.q);
      CHECK(a.rgb == b.rgb);
      CHECK(a.labels == b.labels);
      if (pfm) {
        CHECK(a.depth == b.depth);
      } else {
        bool mm_exact = true;
        for (size_t p = 0; p < a.depth.pixels.size(); ++p)
          mm_exact = mm_exact && io::depthToMillimetres(a.depth.pixels[p]) == io::depthToMillimetres(b.depth.pixels[p]) &&
                     b.depth.pixels[p] == io::millimetresToDepth(io::depthToMillimetres(a.depth.pixels[p]));
        CHECK(mm_exact);
      }
      REQUIRE(b.has_ground_truth);
      CHECK(a.ground_truth.ee_uvd == b.ground_truth.ee_uvd);
      CHECK(a.ground_truth.world_T_ee.R == b.ground_truth.world_T_ee.R);
      REQUIRE(a.ground_truth.keypoints_uvd.size() == b.ground_truth.keypoints_uvd.size());
      for (size_t k = 0; k < a.ground_truth.keypoints_uvd.size(); ++k) {
        CHECK(a.ground_truth.keypoints_uvd[k] == b.ground_truth.keypoints_uvd[k]);
        CHECK(a.ground_truth.keypoints_world[k] == b.ground_truth.keypoints_world[k]);
      }
      CHECK(a.ground_truth.centre_line_uvd[1] == b.ground_truth.centre_line_uvd[1]);
    }
    // Writing what was read gives the same files (idempotent).
    const fs::path dir2 = tempFolder(pfm ? "roundtrip_pfm2" : "roundtrip_png2");
    io::writeDataset(dir2.string(), back, wo);
    CHECK(slurp(dir / "index.json") == slurp(dir2 / "index.json"));
    CHECK(imageName(dir, 5, "depth") == imageName(dir2, 5, "depth"));
    CHECK(imageName(dir, 5, "depth").rfind(pfm ? ".pfm" : ".png") != std::string::npos);
    CHECK(slurp(dir / imageName(dir, 5, "depth")) == slurp(dir2 / imageName(dir2, 5, "depth")));
  }
}

TEST_CASE("a data set without images or ground truth (real-robot style) round-trips", "[dataset]") {
  kinegrad::Dataset ds;
  ds.robot_name = "real";
  ds.ee_link = "flange";
  ds.joint_names = {"a", "b"};
  ds.intrinsics = Intrinsics::fromFieldOfView(1.0, 16, 16);
  kinegrad::Sample s;
  s.q = Eigen::Vector2d(0.1, -1.0 / 3.0);
  s.time = 0.2;
  ds.samples.push_back(s);
  const fs::path dir = tempFolder("bare");
  io::writeDataset(dir.string(), ds);
  const kinegrad::Dataset back = io::readDataset(dir.string());
  REQUIRE(back.samples.size() == 1);
  CHECK(back.samples[0].q == s.q);
  CHECK_FALSE(back.samples[0].has_ground_truth);
  CHECK(back.samples[0].rgb.empty());
  CHECK_FALSE(back.has_object);
}

TEST_CASE("bad data-set files are clear FileErrors", "[dataset]") {
  const kinegrad::Dataset ds = smallDataset(9);
  const fs::path dir = tempFolder("bad");
  io::writeDataset(dir.string(), ds);
  const std::string index = slurp(dir / "index.json");
  const std::string folder = dir.string();
  auto restore = [&] {
    spit(dir / "index.json", index);
    io::writeDataset(folder, ds);
  };
  auto read = [&] { io::readDataset(folder); };

  SECTION("missing index") {
    fs::remove(dir / "index.json");
    requireFileError(read, {"index.json", "cannot open"});
  }
  SECTION("missing image file") {
    fs::remove(dir / imageName(dir, 4, "rgb"));
    requireFileError(read, {"index.json", "frames[4].rgb", "rgb/s0001_f0001.", "missing"});
  }
  SECTION("image of the wrong size") {
    io::writePng((dir / imageName(dir, 2, "rgb")).string(), kinegrad::RgbImage(31, 24, 3));
    requireFileError(read, {"rgb/s0000_f0002.", "31x24", "expected 32x24"});
  }
  SECTION("8-bit PNG where a 16-bit depth image is expected") {
    io::writePng((dir / imageName(dir, 0, "depth")).string(), kinegrad::RgbImage(32, 24, 1));
    requireFileError(read, {"depth/s0000_f0000.", "16-bit greyscale"});
  }
  SECTION("truncated PNG") {
    const std::string png = slurp(dir / imageName(dir, 1, "rgb"));
    spit(dir / imageName(dir, 1, "rgb"), png.substr(0, png.size() / 2));
    requireFileError(read, {"rgb/s0000_f0001."});
  }
  SECTION("corrupt JSON names the line") {
    std::string bad = index;
    const size_t pos = bad.find("\"frames\"");
    bad.insert(pos, "{{{");
    spit(dir / "index.json", bad);
    const size_t line = static_cast<size_t>(std::count(bad.begin(), bad.begin() + static_cast<long>(pos), '\n')) + 1;
    requireFileError(read, {"index.json:" + std::to_string(line) + ":", "corrupt JSON"});
  }
  SECTION("NaN joint value (null in JSON)") {
    nlohmann::json j = nlohmann::json::parse(index);
    j["frames"][3]["q"][1] = nullptr;
    spit(dir / "index.json", j.dump(1));
    requireFileError(read, {"index.json", "frames[3].q[1]", "NaN"});
  }
  SECTION("wrong number of joint values") {
    nlohmann::json j = nlohmann::json::parse(index);
    j["frames"][2]["q"].push_back(0.5);
    spit(dir / "index.json", j.dump(1));
    requireFileError(read, {"frames[2].q", "expected 3 values, got 4"});
  }
  SECTION("missing entry") {
    nlohmann::json j = nlohmann::json::parse(index);
    j["camera"].erase("fx");
    spit(dir / "index.json", j.dump(1));
    requireFileError(read, {"camera", "missing entry 'fx'"});
  }
  SECTION("wrong format name and bad rotation") {
    nlohmann::json j = nlohmann::json::parse(index);
    j["format"] = "something-else";
    spit(dir / "index.json", j.dump(1));
    requireFileError(read, {"format", "something-else"});
    j = nlohmann::json::parse(index);
    j["camera"]["world_T_camera"]["rotation"][0][0] = 2.0;
    spit(dir / "index.json", j.dump(1));
    requireFileError(read, {"camera.world_T_camera.rotation", "not a proper rotation"});
  }
  SECTION("file names may not leave the folder") {
    nlohmann::json j = nlohmann::json::parse(index);
    j["frames"][0]["rgb"] = "../../etc/passwd.png";
    spit(dir / "index.json", j.dump(1));
    requireFileError(read, {"frames[0].rgb", "bad relative file name"});
  }
  SECTION("corrupt PFM") {
    io::DatasetWriteOptions wo;
    wo.depth_format = io::DepthFormat::Float32Pfm;
    io::writeDataset(folder, ds, wo);
    const std::string pfm = slurp(dir / imageName(dir, 0, "depth"));
    spit(dir / imageName(dir, 0, "depth"), pfm.substr(0, pfm.size() - 4));
    requireFileError(read, {"depth/s0000_f0000.", "expected"});
  }
  restore();
  CHECK_NOTHROW(read());
  CHECK_THROWS_AS(io::readPng((dir / "nothing.png").string()), FileError);
  // Writing checks its input too.
  kinegrad::Dataset nan_ds = ds;
  nan_ds.samples[0].q[0] = std::nan("");
  CHECK_THROWS_AS(io::writeDataset((dir / "nan").string(), nan_ds), ValueError);
}

TEST_CASE("sine-motion transitions round-trip through CSV, bad lines are named", "[dataset]") {
  scene::SineMotionOptions opt;
  opt.num_transitions = 150;
  opt.steps_per_episode = 60;
  const Model<double> arm = smallArm().model;
  const auto tr = scene::sineMotionDataset(arm, opt);
  const fs::path dir = tempFolder("csv");
  const std::string path = (dir / "sine.csv").string();
  io::writeTransitionsCsv(path, tr, {"j1", "j2", "j3"});
  std::vector<std::string> names;
  const auto back = io::readTransitionsCsv(path, &names);
  CHECK(names == std::vector<std::string>{"j1", "j2", "j3"});
  REQUIRE(back.size() == tr.size());
  for (size_t i = 0; i < tr.size(); ++i) {
    CHECK(back[i].theta == tr[i].theta);
    CHECK(back[i].u == tr[i].u);
    CHECK(back[i].theta_next == tr[i].theta_next);
  }
  std::string text = slurp(path);
  std::string bad = text;
  const size_t line3 = bad.find('\n', bad.find('\n', bad.find('\n') + 1) + 1) + 1;  // start of line 4
  bad.insert(line3, "0.1,nan,");
  spit(path, bad);
  requireFileError([&] { io::readTransitionsCsv(path); }, {"sine.csv:4:", "column 2", "not finite"});
  bad = text;
  bad.insert(line3, "0.5,");
  spit(path, bad);
  requireFileError([&] { io::readTransitionsCsv(path); }, {"sine.csv:4:", "expected 9 values, got 10"});
  bad = text;
  bad.insert(line3, "x");
  spit(path, bad);
  requireFileError([&] { io::readTransitionsCsv(path); }, {"sine.csv:4:", "not a number"});
  requireFileError([&] { io::readTransitionsCsv((dir / "missing.csv").string()); }, {"missing.csv"});
}

TEST_CASE("atomic writes: unique temporaries, concurrent writers, nothing left behind", "[dataset][io]") {
  const fs::path dir = tempFolder("atomic");
  const std::string path = (dir / "shared.txt").string();
  // Two temporaries of one path are never the same name.
  CHECK(kinegrad::detail::uniqueTemporaryPath(path) != kinegrad::detail::uniqueTemporaryPath(path));
  // Eight threads write the same path at once: every write succeeds, the file is one
  // writer's complete text, and no temporary is left.
  std::vector<std::string> texts;
  for (int t = 0; t < 8; ++t) texts.push_back(std::string(20000 + 1000 * t, static_cast<char>('a' + t)));
  std::vector<std::thread> writers;
  std::atomic<int> failures{0};
  for (int t = 0; t < 8; ++t)
    writers.emplace_back([&, t] {
      for (int k = 0; k < 20; ++k) {
        try {
          kinegrad::detail::writeFileAtomic(path, texts[static_cast<size_t>(t)]);
        } catch (const kinegrad::Error&) {
          ++failures;
        }
      }
    });
  for (auto& w : writers) w.join();
  CHECK(failures == 0);
  const std::string back = slurp(path);
  CHECK(std::find(texts.begin(), texts.end(), back) != texts.end());
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++entries;
    CHECK(e.path().filename() == "shared.txt");
  }
  CHECK(entries == 1);
  // A folder that does not exist: IoError (a FileError, a kinegrad::Error) naming the writer.
  const std::string missing = (dir / "no_such_folder" / "x.txt").string();
  CHECK_THROWS_AS(kinegrad::detail::writeFileAtomic(missing, std::string("x"), "saveX(x.txt)"), kinegrad::IoError);
  CHECK_THROWS_WITH(kinegrad::detail::writeFileAtomic(missing, std::string("x"), "saveX(x.txt)"),
                    Catch::StartsWith("saveX(x.txt)") && Catch::Contains("cannot open"));
  // Renaming onto a folder fails after the temporary was written: it is removed.
  fs::create_directories(dir / "a_folder" / "child");
  CHECK_THROWS_AS(kinegrad::detail::writeFileAtomic((dir / "a_folder").string(), std::string("x")), kinegrad::IoError);
  entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path().string().find(".tmp.") != std::string::npos;
  CHECK(entries == 0);
}

#endif  // KINEGRAD_TEST_HAVE_IO
