// Collects a small data set with the paper's protocol on the default iiwa scene
// and writes contact sheets of it: RGB frames of one sequence with the projected
// end-effector (cyan square), object keypoints (yellow) and centre line (white)
// drawn on them, the matching depth images, and the first frame of several
// sequences.
//
//   contact_sheet [OUT_DIR] [IMAGE_SIZE] [OBJECT]     (defaults: . 64 t)
//
// Writes OUT_DIR/contact_sheet.png, contact_sheet_depth.png, contact_sheet_starts.png,
// and the data set itself in OUT_DIR/dataset/ (see docs/dataset_format.md).

#include <cstdlib>
#include <iostream>
#include <string>

#include "kinegrad/io/dataset_file.hpp"
#include "kinegrad/io/image.hpp"
#include "kinegrad/scene/data_collection.hpp"
#include "kinegrad/scene/default_scene.hpp"
#include "kinegrad/scene/draw.hpp"

using namespace kinegrad;

namespace {

/// The frame upscaled by `f` with its ground truth drawn on it.
kinegrad::RgbImage annotate(const kinegrad::Sample& s, int f) {
  kinegrad::RgbImage img = scene::upscale(s.rgb, f);
  auto px = [f](double u) { return (u + 0.5) * f - 0.5; };  // pixel coordinates in the upscaled image
  const kinegrad::GroundTruth& gt = s.ground_truth;
  scene::drawLine(img, px(gt.centre_line_uvd[0].x()), px(gt.centre_line_uvd[0].y()), px(gt.centre_line_uvd[1].x()),
                  px(gt.centre_line_uvd[1].y()), {255, 255, 255});
  for (const auto& k : gt.keypoints_uvd) scene::drawMarker(img, px(k.x()), px(k.y()), f + 1, {255, 230, 0});
  scene::drawBox(img, px(gt.ee_uvd.x()), px(gt.ee_uvd.y()), f + 2, {0, 255, 255});
  return img;
}

}  // namespace

int main(int argc, char** argv) {
  const char* usage = "usage: contact_sheet [OUT_DIR] [IMAGE_SIZE] [OBJECT]   (defaults: . 64 t; OBJECT t, mug, box or cylinder)\n";
  if (argc > 4 || (argc > 1 && argv[1][0] == '-')) {
    // "--help" used to be taken for the output folder.
    const bool help = argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h");
    std::cerr << (help ? "" : "contact_sheet: unexpected arguments\n");
    (help ? std::cout : std::cerr) << usage;
    return help ? 0 : 2;
  }
  const std::string out = argc > 1 ? argv[1] : ".";
  int size = 64;
  if (argc > 2) {
    const std::string s = argv[2];
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || v < 8 || v > 1024) {
      std::cerr << "contact_sheet: IMAGE_SIZE: expected a whole number in [8, 1024], got '" << s << "'\n" << usage;
      return 2;
    }
    size = static_cast<int>(v);
  }
  const std::string object = argc > 3 ? argv[3] : "t";
  try {
    const scene::Scene sc = scene::defaultIiwaScene(size, scene::makeObject(object));
    scene::CollectionOptions opt;
    opt.num_sequences = 6;
    opt.frames_per_sequence = 25;
    opt.render.supersample = 2;
    const kinegrad::Dataset ds = scene::collectDataset(sc, opt);
    io::writeDataset(out + "/dataset", ds);

    const int f = std::max(1, 192 / size);
    std::vector<kinegrad::RgbImage> rgb, depth, starts;
    for (const kinegrad::Sample& s : ds.samples) {
      if (s.sequence == 0 && s.frame % 3 == 0) {
        rgb.push_back(annotate(s, f));
        depth.push_back(scene::upscale(scene::depthToRgb(s.depth, 1.0, 3.5), f));
      }
      if (s.frame == 0) starts.push_back(annotate(s, f));
    }
    io::writePng(out + "/contact_sheet.png", scene::contactSheet(rgb, 3));
    io::writePng(out + "/contact_sheet_depth.png", scene::contactSheet(depth, 3));
    io::writePng(out + "/contact_sheet_starts.png", scene::contactSheet(starts, 3));
    std::cout << "wrote " << out << "/contact_sheet.png, contact_sheet_depth.png, contact_sheet_starts.png and "
              << ds.samples.size() << " frames in " << out << "/dataset\n";
    std::cout << "keypoints in the end-effector frame (the virtual links phi):\n";
    for (const auto& k : sc.object.keypointsInEe()) std::cout << "  " << k.transpose() << "\n";
  } catch (const kinegrad::Error& e) {
    std::cerr << "contact_sheet: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
