// `kinegrad keypoints`: runs a detector file on one RGB-D frame (vision alone). Dispatched by
// tools/kinegrad.cpp; output format: docs/cli.md. Training is tools/cmd_train_keypoints.cpp.

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_args.hpp"
#include "kinegrad/io/detector_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/perception/detector.hpp"

namespace {

using kinegrad_cli::endsWith;
using kinegrad_cli::splitArgs;
using kinegrad_cli::Usage;

const char* detectHelp() {
  return "usage: kinegrad keypoints DETECTOR.kgw RGB.png DEPTH.png|DEPTH.pfm [--json]\n"
         "Detects the keypoints of one frame from vision alone. RGB: 8-bit, 3 channels; depth: 16-bit\n"
         "PNG in millimetres or float PFM in metres (what kinegrad render --out/--depth-out write), both\n"
         "of the detector's image size. u, v are pixels (pixel (0, 0) is centred at (0, 0)), depth metres.\n"
         "--json  {\"keypoints\": [{\"u\":, \"v\":, \"depth\":, \"intensity\":, \"valid\":}, ...]}\n"
         "        (depth null when not valid)\n";
}

/// The RGB image of `path`: must be an 8-bit PNG with exactly 3 channels.
kinegrad::RgbImage readRgb(const std::string& path) {
  using namespace kinegrad;
  const std::vector<std::uint8_t> bytes = io::readFileBytes(path);
  int w = 0, h = 0, c = 0;
  KINEGRAD_CHECK(bytes.size() < 0x7fffffff &&
                     stbi_info_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &c),
                 FileError, path, ": not a readable PNG");
  KINEGRAD_CHECK(c == 3, FileError, path, ": expected an RGB image (3 channels), got ", c, " channel(s)");
  return io::readPng(path, 3);
}

kinegrad::DepthImage readDepth(const std::string& path) {
  return endsWith(path, ".pfm") ? kinegrad::io::readDepthPfm(path) : kinegrad::io::readDepthPng16(path);
}

int detect(int argc, char** argv) {
  using namespace kinegrad;
  std::vector<std::string> files;
  bool json = false;
  for (const std::string& arg : splitArgs(argc, argv)) {
    if (arg == "--help" || arg == "-h") {
      std::cout << detectHelp();
      return 0;
    } else if (arg == "--json") {
      json = true;
    } else if (!arg.empty() && arg[0] == '-') {
      throw Usage("unknown option '" + arg + "' (see kinegrad keypoints --help)");
    } else {
      files.push_back(arg);
    }
  }
  if (files.size() != 3)
    throw Usage("expected DETECTOR.kgw RGB.png DEPTH.png, got " + std::to_string(files.size()) + " file(s)");
  perception::KeypointDetector det = io::loadDetector(files[0]);
  const RgbImage rgb = readRgb(files[1]);
  const DepthImage depth = readDepth(files[2]);
  const int S = det.imageSize();
  KINEGRAD_CHECK(rgb.width == S && rgb.height == S, FileError, files[1], ": image is ", rgb.width, "x", rgb.height,
                 ", the detector expects ", S, "x", S);
  KINEGRAD_CHECK(depth.width == S && depth.height == S, FileError, files[2], ": image is ", depth.width, "x",
                 depth.height, ", the detector expects ", S, "x", S);
  const std::vector<perception::DetectedKeypoint> kps = det.detect(rgb, depth);
  if (json) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const auto& k : kps)
      a.push_back({{"u", k.u},
                   {"v", k.v},
                   {"depth", k.valid ? nlohmann::ordered_json(k.depth) : nlohmann::ordered_json(nullptr)},
                   {"intensity", k.intensity},
                   {"valid", k.valid}});
    std::cout << nlohmann::ordered_json{{"keypoints", a}}.dump(2) << "\n";
  } else {
    std::printf("%-3s %9s %9s %9s %9s\n", "k", "u", "v", "depth", "intensity");
    for (size_t k = 0; k < kps.size(); ++k) {
      if (kps[k].valid)
        std::printf("%-3zu %9.3f %9.3f %9.4f %9.4f\n", k, kps[k].u, kps[k].v, kps[k].depth, kps[k].intensity);
      else
        std::printf("%-3zu %9.3f %9.3f %9s %9.4f\n", k, kps[k].u, kps[k].v, "-", kps[k].intensity);
    }
  }
  return 0;
}

}  // namespace

/// Entry point for `kinegrad keypoints ...` (argv[0] is the command).
int kinegrad_cmd_keypoints(int argc, char** argv) { return kinegrad_cli::runSubcommand("keypoints", detect, argc, argv); }
