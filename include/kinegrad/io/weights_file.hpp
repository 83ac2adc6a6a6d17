#pragma once
// Weight files: a model's parameters (nn::ParameterList) in a small binary
// format. Core only (no third-party library).
//
// Format, version 1 (all integers little-endian; see docs/nn_weights.md):
//
//   offset  size   field
//   0       8      magic "KGWEIGHT"
//   8       4      u32 version = 1
//   12      4      u32 tensor count N
//   then N records:
//           4      u32 name length L (1..4096)
//           L      name, UTF-8, no terminator (e.g. "keypoint_encoder/conv0/kernel")
//           4      u32 rank R (0..8)
//           4R     u32 dimensions, row-major (a conv kernel is [kh, kw, cin, cout])
//           4P     float32 values, P = product of the dimensions (IEEE 754, little-endian)
//   end-8   8      u64 FNV-1a 64 checksum of every byte before it
//
// saveWeights writes atomically (kinegrad/detail/atomic_file.hpp: a unique
// temporary renamed over <path>), so a crash leaves either the old file or the
// new one, never half of one. loadWeights
// parses and validates the whole file (magic, version, bounds, checksum, the
// set of names and every shape) before it assigns anything: on any FileError
// the parameters are unchanged.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "kinegrad/detail/atomic_file.hpp"
#include "kinegrad/detail/read_file.hpp"
#include "kinegrad/errors.hpp"
#include "kinegrad/nn/parameter.hpp"

namespace kinegrad {
namespace io {

constexpr char kWeightsMagic[8] = {'K', 'G', 'W', 'E', 'I', 'G', 'H', 'T'};
constexpr std::uint32_t kWeightsVersion = 1;

/// FNV-1a 64-bit hash.
inline std::uint64_t fnv1a64(const unsigned char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

namespace detail {

inline void putU32(std::vector<unsigned char>& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back((unsigned char)(v >> (8 * i)));
}
inline void putU64(std::vector<unsigned char>& b, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b.push_back((unsigned char)(v >> (8 * i)));
}

class ByteReader {
 public:
  ByteReader(const std::string& path, const unsigned char* p, std::size_t end)
      : path_(path), p_(p), end_(end) {}
  std::uint32_t u32(const char* what) {
    need(4, what);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(p_[pos_ + std::size_t(i)]) << (8 * i);
    pos_ += 4;
    return v;
  }
  const unsigned char* bytes(std::size_t n, const char* what) {
    need(n, what);
    const unsigned char* r = p_ + pos_;
    pos_ += n;
    return r;
  }
  std::size_t pos() const { return pos_; }
  std::string context;  // "tensor 3 ('name')" for messages

 private:
  void need(std::size_t n, const char* what) {
    KINEGRAD_CHECK(n <= end_ - pos_, FileError, "loadWeights(", path_, "): file truncated while reading ", what,
                   context.empty() ? "" : " of ", context, " at byte ", pos_, " (needs ", n, " bytes, ",
                   end_ - pos_, " left)");
  }
  const std::string& path_;
  const unsigned char* p_;
  std::size_t end_;
  std::size_t pos_ = 0;
};

inline std::string shapeString(const std::vector<int>& s) {
  std::string r = "[";
  for (std::size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + "]";
}

}  // namespace detail

/// Serialises the parameters (as float32) into the version-1 byte layout.
template <class T>
std::vector<unsigned char> encodeWeights(const nn::ParameterList<T>& params) {
  std::vector<unsigned char> b(kWeightsMagic, kWeightsMagic + 8);
  detail::putU32(b, kWeightsVersion);
  detail::putU32(b, std::uint32_t(params.size()));
  for (const auto* p : params) {
    KINEGRAD_CHECK(!p->name.empty() && p->name.size() <= 4096, ValueError,
                   "saveWeights: parameter names must have 1..4096 bytes, got ", p->name.size());
    detail::putU32(b, std::uint32_t(p->name.size()));
    b.insert(b.end(), p->name.begin(), p->name.end());
    detail::putU32(b, std::uint32_t(p->shape.size()));
    for (int d : p->shape) detail::putU32(b, std::uint32_t(d));
    for (Eigen::Index i = 0; i < p->value.size(); ++i) {
      const float f = static_cast<float>(p->value[i]);
      std::uint32_t u;
      std::memcpy(&u, &f, 4);
      detail::putU32(b, u);
    }
  }
  detail::putU64(b, fnv1a64(b.data(), b.size()));
  return b;
}

/// Writes the parameters to `path` atomically (temporary file + rename).
template <class T>
void saveWeights(const std::string& path, const nn::ParameterList<T>& params) {
  const std::vector<unsigned char> bytes = encodeWeights(params);
  kinegrad::detail::removeStaleTemporaries(path);  // left by a killed earlier save
  kinegrad::detail::writeFileAtomic(path, bytes.data(), bytes.size(), "saveWeights(" + path + ")");
}

/// Validates `bytes` against the parameters and only then assigns them.
/// `path` is used in messages.
template <class T>
void decodeWeights(const std::string& path, const std::vector<unsigned char>& bytes, const nn::ParameterList<T>& params) {
  const std::size_t minSize = 8 + 4 + 4 + 8;
  KINEGRAD_CHECK(bytes.size() >= 8 && std::memcmp(bytes.data(), kWeightsMagic, 8) == 0, FileError,
                 "loadWeights(", path, "): not a kinegrad weight file (bad magic; expected \"KGWEIGHT\")");
  KINEGRAD_CHECK(bytes.size() >= minSize, FileError, "loadWeights(", path, "): file truncated: ", bytes.size(),
                 " bytes, a weight file has at least ", minSize);
  detail::ByteReader r(path, bytes.data(), bytes.size() - 8);
  r.bytes(8, "magic");
  const std::uint32_t version = r.u32("version");
  KINEGRAD_CHECK(version == kWeightsVersion, FileError, "loadWeights(", path, "): unsupported version ", version,
                 " (expected ", kWeightsVersion, ")");
  const std::uint32_t count = r.u32("tensor count");
  struct Entry {
    std::vector<int> shape;
    const unsigned char* data;
  };
  std::map<std::string, Entry> entries;
  for (std::uint32_t k = 0; k < count; ++k) {
    r.context = "tensor " + std::to_string(k);
    const std::uint32_t len = r.u32("name length");
    KINEGRAD_CHECK(len >= 1 && len <= 4096, FileError, "loadWeights(", path, "): tensor ", k,
                   ": name length ", len, " outside 1..4096 (file corrupt)");
    const unsigned char* nm = r.bytes(len, "name");
    const std::string name(reinterpret_cast<const char*>(nm), len);
    r.context = "tensor " + std::to_string(k) + " ('" + name + "')";
    const std::uint32_t rank = r.u32("rank");
    KINEGRAD_CHECK(rank <= 8, FileError, "loadWeights(", path, "): ", r.context, ": rank ", rank,
                   " outside 0..8 (file corrupt)");
    Entry e;
    std::uint64_t elements = 1;
    for (std::uint32_t d = 0; d < rank; ++d) {
      const std::uint32_t dim = r.u32("dimension");
      KINEGRAD_CHECK(dim <= (1u << 30), FileError, "loadWeights(", path, "): ", r.context, ": dimension ", dim,
                     " too large (file corrupt)");
      elements *= dim;
      KINEGRAD_CHECK(elements <= (std::uint64_t(1) << 32), FileError, "loadWeights(", path, "): ", r.context,
                     ": more than 2^32 values (file corrupt)");
      e.shape.push_back(int(dim));
    }
    e.data = r.bytes(std::size_t(elements) * 4, "values");
    KINEGRAD_CHECK(entries.emplace(name, e).second, FileError, "loadWeights(", path, "): tensor '", name,
                   "' appears twice");
  }
  KINEGRAD_CHECK(r.pos() == bytes.size() - 8, FileError, "loadWeights(", path, "): ",
                 bytes.size() - 8 - r.pos(), " unexpected bytes after the last tensor (file corrupt)");
  std::uint64_t stored = 0;
  for (int i = 0; i < 8; ++i) stored |= std::uint64_t(bytes[bytes.size() - 8 + std::size_t(i)]) << (8 * i);
  KINEGRAD_CHECK(stored == fnv1a64(bytes.data(), bytes.size() - 8), FileError, "loadWeights(", path,
                 "): checksum mismatch (file corrupt)");
  for (const auto* p : params) {
    const auto it = entries.find(p->name);
    KINEGRAD_CHECK(it != entries.end(), FileError, "loadWeights(", path, "): tensor '", p->name,
                   "' missing from the file");
    KINEGRAD_CHECK(it->second.shape == p->shape, FileError, "loadWeights(", path, "): tensor '", p->name,
                   "': shape in file ", detail::shapeString(it->second.shape), ", model expects ",
                   detail::shapeString(p->shape));
  }
  if (entries.size() != params.size()) {
    for (const auto& kv : entries) {
      bool known = false;
      for (const auto* p : params) known = known || p->name == kv.first;
      KINEGRAD_CHECK(known, FileError, "loadWeights(", path, "): tensor '", kv.first,
                     "' in the file is not a parameter of the model");
    }
  }
  for (auto* p : params) {
    const unsigned char* src = entries.at(p->name).data;
    for (Eigen::Index i = 0; i < p->value.size(); ++i) {
      std::uint32_t u = 0;
      for (int b = 0; b < 4; ++b) u |= std::uint32_t(src[std::size_t(i) * 4 + std::size_t(b)]) << (8 * b);
      float f;
      std::memcpy(&f, &u, 4);
      p->value[i] = T(f);
    }
  }
}

/// The bytes of a weight file (IoError "<who>(<path>): ..."). Only regular files of at most
/// 1 GiB are read: a device (/dev/zero), a FIFO or a folder is an IoError naming it, not an
/// allocation without end or a read that never returns.
inline std::vector<unsigned char> readWeightFileBytes(const std::string& path, const char* who) {
  return kinegrad::detail::readRegularFile<std::vector<unsigned char>>(path, std::string(who) + "(" + path + ")");
}

/// Loads `path` into the parameters (matched by name); throws FileError and
/// leaves them unchanged if the file is unreadable, truncated, corrupt, of
/// another version, or does not match the parameters' names and shapes.
template <class T>
void loadWeights(const std::string& path, const nn::ParameterList<T>& params) {
  decodeWeights(path, readWeightFileBytes(path, "loadWeights"), params);
}

}  // namespace io
}  // namespace kinegrad
