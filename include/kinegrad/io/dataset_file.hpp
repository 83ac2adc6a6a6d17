#pragma once
// Data-set folders (target kinegrad::io) for the in-memory Dataset of data/dataset.hpp: RGB PNGs, depth images and one JSON
// index holding joint angles, timestamps, the camera and, where known, ground
// truth. docs/dataset_format.md describes the format so that data recorded on a
// real robot can be written the same way.
//
//   folder/index.json
//   folder/rgb/s0000_f0000.<hash>.png       8-bit RGB (files named by content, see writeDataset)
//   folder/depth/s0000_f0000.<hash>.png     16-bit greyscale, millimetres (or .pfm: float32 metres)
//   folder/labels/s0000_f0000.<hash>.png    16-bit instance labels (optional)
//
// Reading gives back exactly what was written: RGB and labels bit-exact, depth
// exact to the millimetre for PNG (round(d · 1000) / 1000) and bit-exact float
// for PFM. Writes are all-or-nothing (docs/dataset_format.md): content-named images,
// the index renamed into place last, writers of one folder serialised by a lock. Any
// problem on reading (missing file, wrong image size, corrupt JSON, a missing
// or non-numeric field, NaN joint values) is a FileError naming the file and
// the JSON entry (e.g. "frames[12].q[3]") or the line; a missing or unreadable
// file is an IoError.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinegrad/data/dataset.hpp"
#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/io/image.hpp"

namespace kinegrad {
namespace io {

enum class DepthFormat {
  Png16Millimetres,  // "png16_mm": 16-bit PNG, round(depth · 1000), 0 = no measurement
  Float32Pfm         // "pfm_f32": float32 PFM, metres, exact
};

struct DatasetWriteOptions {
  DepthFormat depth_format = DepthFormat::Png16Millimetres;
  /// Write labels/ images for samples that have them.
  bool write_labels = true;
};

struct DatasetReadOptions {
  /// Load the RGB, depth and label images (false: the index only; file names are still checked to exist).
  bool load_images = true;
};

constexpr const char* kDatasetFormatName = "kinegrad-rgbd-dataset";
constexpr int kDatasetFormatVersion = 1;

namespace detail {
/// nlohmann's message without its "[json.exception.parse_error.101] parse error at line 1, column 2: "
/// prefix (the caller names the file, line and column itself).
inline std::string jsonReason(const std::exception& e) {
  std::string w = e.what();
  if (w.rfind("[json.exception.", 0) == 0) {
    const size_t close = w.find("] ");
    if (close != std::string::npos) w = w.substr(close + 2);
    const size_t at = w.find(" at line ");
    const size_t colon = w.find(": ", at == std::string::npos ? 0 : at);
    if (at != std::string::npos && colon != std::string::npos) w = w.substr(colon + 2);
  }
  return w;
}

using nlohmann::json;

inline json toJson(const Eigen::Vector3d& v) {
  // NaN (a point behind the camera) is written as null.
  json a = json::array();
  for (int i = 0; i < 3; ++i) a.push_back(std::isfinite(v[i]) ? json(v[i]) : json(nullptr));
  return a;
}
inline json toJson(const RigidTransform<double>& T) {
  json R = json::array();
  for (int r = 0; r < 3; ++r) R.push_back(json::array({T.R(r, 0), T.R(r, 1), T.R(r, 2)}));
  return json{{"rotation", R}, {"translation", toJson(T.t)}};
}

/// Reads JSON values with errors that name the file and the entry.
struct Reader {
  std::string file;

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    KINEGRAD_THROW(FileError, file, ": ", where, ": ", what);
  }
  static std::string typeName(const json& j) { return j.is_null() ? "null" : j.type_name(); }

  const json& member(const json& obj, const std::string& where, const char* key) const {
    if (!obj.is_object()) fail(where, std::string("expected an object, got ") + typeName(obj));
    auto it = obj.find(key);
    if (it == obj.end()) fail(where, std::string("missing entry '") + key + "'");
    return *it;
  }
  bool has(const json& obj, const char* key) const { return obj.is_object() && obj.contains(key); }

  double number(const json& j, const std::string& where, bool allow_null = false) const {
    if (allow_null && j.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!j.is_number())
      fail(where, "expected a number, got " + typeName(j) + (j.is_null() ? " (NaN or missing value)" : ""));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "value is not finite");
    return v;
  }
  double number(const json& obj, const std::string& where, const char* key) const {
    return number(member(obj, where, key), where + "." + key);
  }
  /// An integer that fits in an int: no wrap-around (4294967297 is an error, not 1).
  int integer(const json& obj, const std::string& where, const char* key) const {
    const json& j = member(obj, where, key);
    if (!j.is_number_integer()) fail(where + "." + key, "expected an integer, got " + typeName(j));
    const bool fits = j.is_number_unsigned()
                          ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<int>::max())
                          : (j.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
                             j.get<std::int64_t>() <= std::numeric_limits<int>::max());
    if (!fits) fail(where + "." + key, "integer " + j.dump() + " is out of range");
    return static_cast<int>(j.get<std::int64_t>());
  }
  std::string string(const json& obj, const std::string& where, const char* key) const {
    const json& j = member(obj, where, key);
    if (!j.is_string()) fail(where + "." + key, "expected a string, got " + typeName(j));
    return j.get<std::string>();
  }
  const json& array(const json& j, const std::string& where, long expected_size = -1) const {
    if (!j.is_array()) fail(where, "expected an array, got " + typeName(j));
    if (expected_size >= 0 && static_cast<long>(j.size()) != expected_size)
      fail(where, "expected " + std::to_string(expected_size) + " values, got " + std::to_string(j.size()));
    return j;
  }
  Eigen::Vector3d vec3(const json& j, const std::string& where, bool allow_null = false) const {
    array(j, where, 3);
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number(j[static_cast<size_t>(i)], where + "[" + std::to_string(i) + "]", allow_null);
    return v;
  }
  std::vector<Eigen::Vector3d> vec3List(const json& j, const std::string& where, bool allow_null = false) const {
    array(j, where);
    std::vector<Eigen::Vector3d> out;
    for (size_t i = 0; i < j.size(); ++i) out.push_back(vec3(j[i], where + "[" + std::to_string(i) + "]", allow_null));
    return out;
  }
  RigidTransform<double> transform(const json& j, const std::string& where) const {
    const json& R = array(member(j, where, "rotation"), where + ".rotation", 3);
    RigidTransform<double> T;
    for (int r = 0; r < 3; ++r) T.R.row(r) = vec3(R[static_cast<size_t>(r)], where + ".rotation[" + std::to_string(r) + "]").transpose();
    T.t = vec3(member(j, where, "translation"), where + ".translation");
    const double orth = (T.R.transpose() * T.R - Eigen::Matrix3d::Identity()).norm();
    if (!(orth < 1e-6) || T.R.determinant() <= 0) fail(where + ".rotation", "not a proper rotation matrix");
    return T;
  }
};

inline std::string frameStem(const kinegrad::Sample& s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "s%04d_f%04d", s.sequence, s.frame);
  return buf;
}

/// FNV-1a 64 of `bytes`, as 16 hex digits: image files are named by their content, so one
/// write never overwrites a file another index names (see writeDataset).
inline std::string contentTag(const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

/// Writes `bytes` as `folder/sub/<stem>.<tag><ext>` (atomically, unless an identical file is
/// already there) and returns the relative name.
inline std::string writeImageFile(const std::string& folder, const char* sub, const std::string& stem,
                                  const char* ext, const void* bytes, size_t n) {
  namespace fs = std::filesystem;
  const std::string rel = std::string(sub) + "/" + stem + "." + contentTag(bytes, n) + ext;
  kinegrad::detail::writeFileAtomic((fs::path(folder) / rel).string(), bytes, n);
  return rel;
}

/// A file writeDataset made (an image named s<seq>_f<frame>...., or a temporary of one); only
/// these are ever removed from rgb/, depth/ and labels/.
inline bool isWriterFile(const std::string& rel) {
  const size_t slash = rel.find('/');
  const std::string name = rel.substr(slash + 1);
  return name.size() > 6 && name[0] == 's' && name.find("_f") != std::string::npos;
}

inline void checkImageSize(const std::string& file, int w, int h, const Intrinsics& k) {
  KINEGRAD_CHECK(w == k.width && h == k.height, FileError, file, ": image is ", w, "x", h,
                 ", expected ", k.width, "x", k.height, " (the camera size in index.json)");
}

}  // namespace detail

/// Writes `ds` into `folder` (created if needed). Samples without images get no image files.
inline void writeDataset(const std::string& folder, const kinegrad::Dataset& ds, const DatasetWriteOptions& opt = {}) {
  namespace fs = std::filesystem;
  using nlohmann::json;
  ds.camera();  // validates the intrinsics and extrinsics
  const int nq = static_cast<int>(ds.joint_names.size());
  std::error_code ec;
  for (const char* sub : {"rgb", "depth", "labels"}) {
    fs::create_directories(fs::path(folder) / sub, ec);
    KINEGRAD_CHECK(!ec, IoError, folder, "/", sub, ": cannot create folder: ", ec.message());
  }
  // One writer at a time per folder (a killed writer's lock is released by the OS).
  const kinegrad::detail::FileLock lock((fs::path(folder) / ".kinegrad-write.lock").string());
  const bool pfm = opt.depth_format == DepthFormat::Float32Pfm;
  json frames = json::array();
  for (size_t i = 0; i < ds.samples.size(); ++i) {
    const kinegrad::Sample& s = ds.samples[i];
    KINEGRAD_CHECK(s.q.size() == nq, SizeError, "writeDataset: samples[", i, "].q: expected ", nq, " joint values, got ",
                   s.q.size());
    KINEGRAD_CHECK(s.q.allFinite() && std::isfinite(s.time), ValueError, "writeDataset: samples[", i,
                   "]: joint values and time must be finite");
    json f;
    f["sequence"] = s.sequence;
    f["frame"] = s.frame;
    f["time"] = s.time;
    f["q"] = std::vector<double>(s.q.data(), s.q.data() + s.q.size());
    const std::string stem = detail::frameStem(s);
    if (!s.rgb.empty()) {
      KINEGRAD_CHECK(s.rgb.width == ds.intrinsics.width && s.rgb.height == ds.intrinsics.height && s.rgb.channels == 3,
                     SizeError, "writeDataset: samples[", i, "].rgb: expected ", ds.intrinsics.width, "x",
                     ds.intrinsics.height, "x3, got ", s.rgb.width, "x", s.rgb.height, "x", s.rgb.channels);
      const std::vector<std::uint8_t> png = detail::encodePng(s.rgb);
      f["rgb"] = detail::writeImageFile(folder, "rgb", stem, ".png", png.data(), png.size());
    }
    if (!s.depth.empty()) {
      KINEGRAD_CHECK(s.depth.width == ds.intrinsics.width && s.depth.height == ds.intrinsics.height, SizeError,
                     "writeDataset: samples[", i, "].depth: expected ", ds.intrinsics.width, "x", ds.intrinsics.height,
                     ", got ", s.depth.width, "x", s.depth.height);
      if (pfm) {
        const std::string bytes = detail::encodeDepthPfm(s.depth);
        f["depth"] = detail::writeImageFile(folder, "depth", stem, ".pfm", bytes.data(), bytes.size());
      } else {
        const kinegrad::Image<std::uint16_t> mm = detail::depthToMillimetreImage(s.depth);
        const std::vector<std::uint8_t> png = detail::encodePng16(mm.pixels.data(), mm.width, mm.height);
        f["depth"] = detail::writeImageFile(folder, "depth", stem, ".png", png.data(), png.size());
      }
    }
    if (opt.write_labels && !s.labels.empty()) {
      KINEGRAD_CHECK(s.labels.width == ds.intrinsics.width && s.labels.height == ds.intrinsics.height, SizeError,
                     "writeDataset: samples[", i, "].labels: wrong size");
      const std::vector<std::uint8_t> png = detail::encodePng16(s.labels.pixels.data(), s.labels.width, s.labels.height);
      f["labels"] = detail::writeImageFile(folder, "labels", stem, ".png", png.data(), png.size());
    }
    if (s.has_ground_truth) {
      const kinegrad::GroundTruth& g = s.ground_truth;
      json gt;
      gt["world_T_ee"] = detail::toJson(g.world_T_ee);
      gt["ee_uvd"] = detail::toJson(g.ee_uvd);
      json kw = json::array(), ku = json::array();
      for (const auto& k : g.keypoints_world) kw.push_back(detail::toJson(k));
      for (const auto& k : g.keypoints_uvd) ku.push_back(detail::toJson(k));
      gt["keypoints_world"] = kw;
      gt["keypoints_uvd"] = ku;
      gt["centre_line_world"] = json::array({detail::toJson(g.centre_line_world[0]), detail::toJson(g.centre_line_world[1])});
      gt["centre_line_uvd"] = json::array({detail::toJson(g.centre_line_uvd[0]), detail::toJson(g.centre_line_uvd[1])});
      f["ground_truth"] = gt;
    }
    frames.push_back(std::move(f));
  }
  json index;
  index["format"] = kDatasetFormatName;
  index["version"] = kDatasetFormatVersion;
  index["robot"] = ds.robot_name;
  index["ee_link"] = ds.ee_link;
  index["joint_names"] = ds.joint_names;
  index["rate_hz"] = ds.rate_hz;
  const Intrinsics& k = ds.intrinsics;
  index["camera"] = json{{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy},
                         {"cx", k.cx},       {"cy", k.cy},         {"world_T_camera", detail::toJson(ds.world_T_camera)}};
  index["depth"] = json{{"format", pfm ? "pfm_f32" : "png16_mm"}, {"far_plane", ds.far_plane}};
  if (ds.has_object) {
    json kp = json::array();
    for (const auto& p : ds.keypoints_in_ee) kp.push_back(detail::toJson(p));
    index["object"] = json{{"name", ds.object_name}, {"ee_T_object", detail::toJson(ds.ee_T_object)}, {"keypoints_in_ee", kp}};
  }
  // The commit point: until the index is renamed into place, readers see the previous index,
  // whose images are untouched (new images have new, content-derived names).
  std::vector<std::string> referenced;
  for (const json& f : frames)
    for (const char* key : {"rgb", "depth", "labels"})
      if (f.contains(key)) referenced.push_back(f[key].get<std::string>());
  index["frames"] = std::move(frames);
  kinegrad::detail::writeFileAtomic((fs::path(folder) / "index.json").string(), index.dump(1) + "\n");
  // Under the lock, remove what no index names any more: images of the previous version and
  // temporaries and images of writers that were killed. Readers hold a shared lock on the
  // same file (readDataset), so none is reading the old index now.
  std::sort(referenced.begin(), referenced.end());
  for (const char* sub : {"rgb", "depth", "labels"}) {
    std::vector<fs::path> unused;
    for (fs::directory_iterator it(fs::path(folder) / sub, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string rel = std::string(sub) + "/" + it->path().filename().string();
      if (!std::binary_search(referenced.begin(), referenced.end(), rel) && detail::isWriterFile(rel))
        unused.push_back(it->path());
    }
    for (const fs::path& u : unused) fs::remove(u, ec);
  }
  std::vector<fs::path> temporaries;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string().rfind("index.json.tmp.", 0) == 0) temporaries.push_back(it->path());
  for (const fs::path& t : temporaries) fs::remove(t, ec);
}

namespace detail {

/// readDataset for one version of index.json (`bytes`).
inline kinegrad::Dataset readDatasetIndex(const std::string& folder, const std::string& index_path,
                                          const std::vector<std::uint8_t>& bytes, const DatasetReadOptions& opt) {
  namespace fs = std::filesystem;
  using nlohmann::json;
  json index;
  try {
    index = json::parse(bytes.begin(), bytes.end());
  } catch (const json::parse_error& e) {
    // Line and column of the byte the parser stopped at.
    size_t line = 1, col = 1;
    for (size_t i = 0; i + 1 < e.byte && i < bytes.size(); ++i) {
      if (bytes[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    KINEGRAD_THROW(FileError, index_path, ":", line, ":", col, ": corrupt JSON: ", detail::jsonReason(e));
  } catch (const json::exception& e) {  // e.g. out_of_range for 1e400
    KINEGRAD_THROW(FileError, index_path, ": corrupt JSON: ", detail::jsonReason(e));
  }
  try {
  const detail::Reader rd{index_path};
  const std::string format = rd.string(index, "index", "format");
  if (format != kDatasetFormatName) rd.fail("format", "expected '" + std::string(kDatasetFormatName) + "', got '" + format + "'");
  const int version = rd.integer(index, "index", "version");
  if (version != kDatasetFormatVersion)
    rd.fail("version", "unsupported version " + std::to_string(version) + " (this reader knows " +
                           std::to_string(kDatasetFormatVersion) + ")");

  kinegrad::Dataset ds;
  ds.robot_name = rd.string(index, "index", "robot");
  ds.ee_link = rd.string(index, "index", "ee_link");
  const json& names = rd.array(rd.member(index, "index", "joint_names"), "joint_names");
  for (size_t i = 0; i < names.size(); ++i) {
    if (!names[i].is_string()) rd.fail("joint_names[" + std::to_string(i) + "]", "expected a string");
    ds.joint_names.push_back(names[i].get<std::string>());
  }
  ds.rate_hz = rd.number(index, "index", "rate_hz");
  const json& cam = rd.member(index, "index", "camera");
  ds.intrinsics.width = rd.integer(cam, "camera", "width");
  ds.intrinsics.height = rd.integer(cam, "camera", "height");
  ds.intrinsics.fx = rd.number(cam, "camera", "fx");
  ds.intrinsics.fy = rd.number(cam, "camera", "fy");
  ds.intrinsics.cx = rd.number(cam, "camera", "cx");
  ds.intrinsics.cy = rd.number(cam, "camera", "cy");
  ds.world_T_camera = rd.transform(rd.member(cam, "camera", "world_T_camera"), "camera.world_T_camera");
  try {
    ds.camera();
  } catch (const Error& e) {
    rd.fail("camera", e.what());
  }
  const json& depth = rd.member(index, "index", "depth");
  const std::string depth_format = rd.string(depth, "depth", "format");
  if (depth_format != "png16_mm" && depth_format != "pfm_f32")
    rd.fail("depth.format", "expected 'png16_mm' or 'pfm_f32', got '" + depth_format + "'");
  const bool pfm = depth_format == "pfm_f32";
  ds.far_plane = rd.number(depth, "depth", "far_plane");
  if (rd.has(index, "object")) {
    const json& obj = index["object"];
    ds.has_object = true;
    ds.object_name = rd.string(obj, "object", "name");
    ds.ee_T_object = rd.transform(rd.member(obj, "object", "ee_T_object"), "object.ee_T_object");
    ds.keypoints_in_ee = rd.vec3List(rd.member(obj, "object", "keypoints_in_ee"), "object.keypoints_in_ee");
  }

  const json& frames = rd.array(rd.member(index, "index", "frames"), "frames");
  const long nq = static_cast<long>(ds.joint_names.size());
  ds.samples.reserve(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string where = "frames[" + std::to_string(i) + "]";
    const json& f = frames[i];
    kinegrad::Sample s;
    s.sequence = rd.integer(f, where, "sequence");
    s.frame = rd.integer(f, where, "frame");
    s.time = rd.number(f, where, "time");
    const json& q = rd.array(rd.member(f, where, "q"), where + ".q", nq);
    s.q.resize(nq);
    for (long j = 0; j < nq; ++j) s.q[j] = rd.number(q[static_cast<size_t>(j)], where + ".q[" + std::to_string(j) + "]");
    auto imagePath = [&](const char* key, const char* ext_png, const char* ext_alt) {
      const std::string rel = rd.string(f, where, key);
      bool control = false;
      for (char ch : rel) control = control || static_cast<unsigned char>(ch) < 0x20;
      if (rel.empty() || control || rel.find("..") != std::string::npos || rel[0] == '/' || rel[0] == '\\')
        rd.fail(where + "." + key, "bad relative file name '" + rel + "'");
      const std::string ext = fs::path(rel).extension().string();
      if (ext != ext_png && (!ext_alt || ext != ext_alt))
        rd.fail(where + "." + key, "unexpected file type '" + rel + "'");
      const std::string full = (fs::path(folder) / rel).string();
      std::error_code ec;
      const fs::file_status st = fs::status(full, ec);
      if (ec || !fs::exists(st)) rd.fail(where + "." + key, "file '" + full + "' is missing");
      if (!fs::is_regular_file(st)) rd.fail(where + "." + key, "'" + full + "' is not a regular file");
      return full;
    };
    if (rd.has(f, "rgb")) {
      const std::string p = imagePath("rgb", ".png", nullptr);
      if (opt.load_images) {
        s.rgb = readPng(p, 3);
        detail::checkImageSize(p, s.rgb.width, s.rgb.height, ds.intrinsics);
      }
    }
    if (rd.has(f, "depth")) {
      const std::string p = imagePath("depth", pfm ? ".pfm" : ".png", nullptr);
      if (opt.load_images) {
        s.depth = pfm ? readDepthPfm(p) : readDepthPng16(p);
        detail::checkImageSize(p, s.depth.width, s.depth.height, ds.intrinsics);
      }
    }
    if (rd.has(f, "labels")) {
      const std::string p = imagePath("labels", ".png", nullptr);
      if (opt.load_images) {
        s.labels = readPng16(p);
        detail::checkImageSize(p, s.labels.width, s.labels.height, ds.intrinsics);
      }
    }
    if (rd.has(f, "ground_truth")) {
      const json& g = f["ground_truth"];
      const std::string gw = where + ".ground_truth";
      s.has_ground_truth = true;
      kinegrad::GroundTruth& gt = s.ground_truth;
      gt.world_T_ee = rd.transform(rd.member(g, gw, "world_T_ee"), gw + ".world_T_ee");
      gt.ee_uvd = rd.vec3(rd.member(g, gw, "ee_uvd"), gw + ".ee_uvd", true);
      gt.ee_in_front = std::isfinite(gt.ee_uvd.x()) && gt.ee_uvd.z() > PinholeCamera::kMinDepth;
      gt.keypoints_world = rd.vec3List(rd.member(g, gw, "keypoints_world"), gw + ".keypoints_world");
      gt.keypoints_uvd = rd.vec3List(rd.member(g, gw, "keypoints_uvd"), gw + ".keypoints_uvd", true);
      if (gt.keypoints_uvd.size() != gt.keypoints_world.size())
        rd.fail(gw + ".keypoints_uvd", "expected " + std::to_string(gt.keypoints_world.size()) + " keypoints, got " +
                                           std::to_string(gt.keypoints_uvd.size()));
      const json& cw = rd.array(rd.member(g, gw, "centre_line_world"), gw + ".centre_line_world", 2);
      const json& cu = rd.array(rd.member(g, gw, "centre_line_uvd"), gw + ".centre_line_uvd", 2);
      for (size_t e = 0; e < 2; ++e) {
        gt.centre_line_world[e] = rd.vec3(cw[e], gw + ".centre_line_world[" + std::to_string(e) + "]");
        gt.centre_line_uvd[e] = rd.vec3(cu[e], gw + ".centre_line_uvd[" + std::to_string(e) + "]", true);
      }
    }
    ds.samples.push_back(std::move(s));
  }
  return ds;
  } catch (const json::exception& e) {  // a type nlohmann refuses that the checks above let through
    KINEGRAD_THROW(FileError, index_path, ": bad entry: ", e.what());
  }
}

}  // namespace detail

/// Reads a data-set folder written by writeDataset (or by hand, following docs/dataset_format.md).
/// Where a writer has run (the folder has writeDataset's lock file) the read holds a shared lock
/// on it, so a concurrent writeDataset waits and the index and its images are read as one
/// version. Without the lock file (a folder written by hand or by an older kinegrad) a
/// concurrent writer may replace the index mid-read: when an error appears, the read starts
/// again, and the error is reported only once it repeats with the same index (a few times at
/// most), because two writers of the same content give the same index bytes.
inline kinegrad::Dataset readDataset(const std::string& folder, const DatasetReadOptions& opt = {}) {
  namespace fs = std::filesystem;
  const std::string index_path = (fs::path(folder) / "index.json").string();
  const kinegrad::detail::FileLock lock((fs::path(folder) / ".kinegrad-write.lock").string(),
                                        kinegrad::detail::FileLock::Mode::SharedIfPresent);
  std::vector<std::uint8_t> failed;  // the index of the last failed attempt
  for (int attempt = 0;; ++attempt) {
    const std::vector<std::uint8_t> bytes = readFileBytes(index_path);
    try {
      return detail::readDatasetIndex(folder, index_path, bytes, opt);
    } catch (const Error&) {
      if (lock.held() || attempt >= 8) throw;  // under the lock nothing changed meanwhile
      const bool unchanged = readFileBytes(index_path) == bytes;
      if (unchanged && failed == bytes) throw;  // twice the same error with the same index: real
      failed = unchanged ? bytes : std::vector<std::uint8_t>{};
    }
  }
}

}  // namespace io
}  // namespace kinegrad
