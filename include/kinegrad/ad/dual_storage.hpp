#pragma once
// The lane storage of kinegrad::Dual (ad/dual.hpp, the one header to include):
// the scalar-type traits, the padded SIMD lane store and DualLanes, the
// derivative part of a Dual. Moved verbatim out of dual.hpp; see its comment
// for the layout and why it is fast.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <ostream>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "kinegrad/scalar.hpp"

#include "kinegrad/errors.hpp"

#if defined(__GNUC__) || defined(__clang__)
#define KINEGRAD_AD_INLINE inline __attribute__((always_inline))
#define KINEGRAD_AD_NOINLINE __attribute__((noinline))
#define KINEGRAD_AD_LIKELY(x) __builtin_expect(!!(x), 1)
#else
#define KINEGRAD_AD_INLINE inline
#define KINEGRAD_AD_NOINLINE
#define KINEGRAD_AD_LIKELY(x) (x)
#endif

namespace kinegrad {

template <typename T, int N>
struct Dual;

namespace detail {

template <typename T>
struct IsDual : std::false_type {};
template <typename T, int N>
struct IsDual<Dual<T, N>> : std::true_type {};

// The innermost floating-point type of a (possibly nested) scalar.
template <typename T>
struct RealScalarOf {
  using type = T;
};
template <typename T, int N>
struct RealScalarOf<Dual<T, N>> {
  using type = typename RealScalarOf<T>::type;
};

template <typename T>
struct Identity {
  using type = T;
};
template <typename T>
using NonDeduced = typename Identity<T>::type;

// Storage lanes for N fixed lanes of T. Arithmetic T: padded so a lane loop is
// whole SIMD registers (16-byte units at -O2, 32/64 bytes with AVX).
template <typename T, int N>
constexpr int paddedLaneCount() {
  if constexpr (!std::is_arithmetic<T>::value) {
    return N;
  } else {
    constexpr int per32 = static_cast<int>(32 / sizeof(T)) > 0 ? static_cast<int>(32 / sizeof(T)) : 1;
    if (N <= 2) return N;
    if (N <= per32) {
      int p = 1;
      while (p < N) p *= 2;
      return p;
    }
    return ((N + per32 - 1) / per32) * per32;
  }
}

struct UninitializedTag {};

}  // namespace detail

// -----------------------------------------------------------------------------
// Derivative lanes
// -----------------------------------------------------------------------------

/// The derivative part of a Dual. Indexable like a vector (`v[i]`, `v(i)`,
/// `v.size()`); `v.matrix()` views the N real lanes as an Eigen vector.
template <typename T, int N, bool IsDynamic = (N == Eigen::Dynamic)>
class DualLanes;

namespace detail {

// Arithmetic lanes whose padded size is a multiple of 16 bytes are stored as
// GCC/Clang vector-extension chunks of the target's native vector width: 64
// bytes with AVX-512, 32 with AVX, 16 otherwise (SSE2, NEON). Every lane kernel
// is then a fold of whole-register operations over the chunks: one zmm op with
// AVX-512, two ymm with AVX2, four xmm with SSE2. (A chunk wider than the target's
// registers — the earlier single 64-byte chunk everywhere — is split by the
// compiler through stack slots: on plain scalar user code at -O3 without -march
// that was 3–5x slower; docs/benchmarks.md, "The dual number where users build".)
// The chunk type keeps the alignment of T, so Dual<double, 7> is 72 bytes
// whatever the chunk width (the layout does not depend on the target).
// KINEGRAD_AD_LANE_BYTES (16, 32, 64, or 0 for plain arrays) overrides the
// choice, for measurements.
#ifndef KINEGRAD_AD_LANE_BYTES
#if defined(__AVX512F__)
#define KINEGRAD_AD_LANE_BYTES 64
#elif defined(__AVX__)
#define KINEGRAD_AD_LANE_BYTES 32
#else
#define KINEGRAD_AD_LANE_BYTES 16
#endif
#endif
template <typename T, int Storage>
constexpr int laneChunkBytes() {
  if constexpr (!std::is_arithmetic<T>::value) {
    return 0;
  } else {
    constexpr int widest = KINEGRAD_AD_LANE_BYTES;
    if (widest == 0) return 0;
    constexpr int bytes = Storage * static_cast<int>(sizeof(T));
    if (widest >= 64 && bytes % 64 == 0) return 64;
    if (widest >= 32 && bytes % 32 == 0) return 32;
    if (bytes % 16 == 0) return 16;
    return 0;
  }
}

#if defined(__GNUC__) || defined(__clang__)
template <typename T, int Bytes>
struct LaneChunk {
  typedef T type __attribute__((vector_size(Bytes), aligned(alignof(T))));
};
#define KINEGRAD_AD_HAVE_VECTOR_LANES 1
#else
#define KINEGRAD_AD_HAVE_VECTOR_LANES 0
#endif

template <typename T, int Storage, int ChunkBytes = laneChunkBytes<T, Storage>(),
          bool Vector = (KINEGRAD_AD_HAVE_VECTOR_LANES && ChunkBytes > 0)>
struct LaneStore;

// Plain array (nested duals, odd byte sizes).
template <typename T, int Storage, int ChunkBytes>
struct LaneStore<T, Storage, ChunkBytes, false> {
  T lane[Storage];
  KINEGRAD_AD_INLINE T* data() { return lane; }
  KINEGRAD_AD_INLINE const T* data() const { return lane; }
  KINEGRAD_AD_INLINE void zero() {
    for (int i = 0; i < Storage; ++i) lane[i] = T(0);
  }
  KINEGRAD_AD_INLINE void unit(int k) {
    for (int i = 0; i < Storage; ++i) lane[i] = T(i == k ? 1 : 0);
  }
  static KINEGRAD_AD_INLINE void scale(LaneStore& r, const LaneStore& x, const T& c) {
    for (int i = 0; i < Storage; ++i) r.lane[i] = c * x.lane[i];
  }
  static KINEGRAD_AD_INLINE void combine(LaneStore& r, const LaneStore& x, const T& cx, const LaneStore& y,
                                         const T& cy) {
    for (int i = 0; i < Storage; ++i) r.lane[i] = cx * x.lane[i] + cy * y.lane[i];
  }
  static KINEGRAD_AD_INLINE void add(LaneStore& r, const LaneStore& x, const LaneStore& y) {
    for (int i = 0; i < Storage; ++i) r.lane[i] = x.lane[i] + y.lane[i];
  }
  static KINEGRAD_AD_INLINE void sub(LaneStore& r, const LaneStore& x, const LaneStore& y) {
    for (int i = 0; i < Storage; ++i) r.lane[i] = x.lane[i] - y.lane[i];
  }
  static KINEGRAD_AD_INLINE void negate(LaneStore& r, const LaneStore& x) {
    for (int i = 0; i < Storage; ++i) r.lane[i] = -x.lane[i];
  }
};

#if KINEGRAD_AD_HAVE_VECTOR_LANES
template <typename T, int Storage, int ChunkBytes>
struct LaneStore<T, Storage, ChunkBytes, true> {
  static constexpr int kPerChunk = ChunkBytes / static_cast<int>(sizeof(T));
  static constexpr int kChunks = Storage / kPerChunk;
  using Chunk = typename LaneChunk<T, ChunkBytes>::type;
  Chunk chunk[kChunks];
  // Vector types may alias their element type (GCC and Clang).
  KINEGRAD_AD_INLINE T* data() { return reinterpret_cast<T*>(chunk); }
  KINEGRAD_AD_INLINE const T* data() const { return reinterpret_cast<const T*>(chunk); }
  template <int... K>
  KINEGRAD_AD_INLINE void zero(std::integer_sequence<int, K...>) {
    ((chunk[K] = Chunk{}), ...);
  }
  KINEGRAD_AD_INLINE void zero() { zero(std::make_integer_sequence<int, kChunks>()); }
  // Lane `lane` one, all others zero: one load of a window onto the constant
  // {0, ..., 0, 1, 0, ..., 0}. Writing the one through data() and reading the
  // lanes back as a vector stalls on store-to-load forwarding (measured: ~9% of
  // a 7-lane Jacobian at -O2); element-wise vector constructors and vector
  // compares are assembled through memory at -O2 and stall the same way.
  static constexpr std::array<T, 2 * Storage - 1> unitWindow() {
    std::array<T, 2 * Storage - 1> w{};
    w[Storage - 1] = T(1);
    return w;
  }
  static constexpr std::array<T, 2 * Storage - 1> kUnitWindow = unitWindow();
  KINEGRAD_AD_INLINE void unit(int lane) {
    std::memcpy(static_cast<void*>(chunk), kUnitWindow.data() + (Storage - 1 - lane), sizeof(chunk));
  }
  // Explicit broadcast: lets GCC build the splat in registers at -O2.
  // (Through an out-parameter: vectors passed by value trip -Wpsabi.)
  template <int... I>
  static KINEGRAD_AD_INLINE void splat(Chunk& out, T c, std::integer_sequence<int, I...>) {
    out = Chunk{((void)I, c)...};
  }
  static KINEGRAD_AD_INLINE void splat(Chunk& out, T c) {
    splat(out, c, std::make_integer_sequence<int, kPerChunk>());
  }
  // Every kernel is a fold over the chunks: unrolled by construction, so the chunks stay in
  // registers at -O2 too (where GCC does not unroll a loop over them).
  using Chunks = std::make_integer_sequence<int, kChunks>;
  template <int... K>
  static KINEGRAD_AD_INLINE void scale(LaneStore& r, const LaneStore& x, const Chunk& b, std::integer_sequence<int, K...>) {
    ((r.chunk[K] = x.chunk[K] * b), ...);
  }
  static KINEGRAD_AD_INLINE void scale(LaneStore& r, const LaneStore& x, const T& c) {
    Chunk b;
    splat(b, c);
    scale(r, x, b, Chunks());
  }
  template <int... K>
  static KINEGRAD_AD_INLINE void combine(LaneStore& r, const LaneStore& x, const Chunk& bx, const LaneStore& y,
                                         const Chunk& by, std::integer_sequence<int, K...>) {
    ((r.chunk[K] = x.chunk[K] * bx + y.chunk[K] * by), ...);
  }
  static KINEGRAD_AD_INLINE void combine(LaneStore& r, const LaneStore& x, const T& cx, const LaneStore& y,
                                         const T& cy) {
    Chunk bx, by;
    splat(bx, cx);
    splat(by, cy);
    combine(r, x, bx, y, by, Chunks());
  }
  template <int... K>
  static KINEGRAD_AD_INLINE void add(LaneStore& r, const LaneStore& x, const LaneStore& y, std::integer_sequence<int, K...>) {
    ((r.chunk[K] = x.chunk[K] + y.chunk[K]), ...);
  }
  static KINEGRAD_AD_INLINE void add(LaneStore& r, const LaneStore& x, const LaneStore& y) { add(r, x, y, Chunks()); }
  template <int... K>
  static KINEGRAD_AD_INLINE void sub(LaneStore& r, const LaneStore& x, const LaneStore& y, std::integer_sequence<int, K...>) {
    ((r.chunk[K] = x.chunk[K] - y.chunk[K]), ...);
  }
  static KINEGRAD_AD_INLINE void sub(LaneStore& r, const LaneStore& x, const LaneStore& y) { sub(r, x, y, Chunks()); }
  template <int... K>
  static KINEGRAD_AD_INLINE void negate(LaneStore& r, const LaneStore& x, std::integer_sequence<int, K...>) {
    ((r.chunk[K] = -x.chunk[K]), ...);
  }
  static KINEGRAD_AD_INLINE void negate(LaneStore& r, const LaneStore& x) { negate(r, x, Chunks()); }
};
#endif

}  // namespace detail

template <typename T, int N>
class DualLanes<T, N, false> {
  static_assert(N > 0, "kinegrad::Dual: the lane count must be positive or Eigen::Dynamic");
  using Store = detail::LaneStore<T, detail::paddedLaneCount<T, N>()>;

 public:
  static constexpr int kSize = N;
  static constexpr int kStorage = detail::paddedLaneCount<T, N>();
  using VectorType = Eigen::Matrix<T, N, 1>;

  /// All lanes zero.
  KINEGRAD_AD_INLINE DualLanes() { store_.zero(); }
  /// Lanes left unset: every producer writes all kStorage lanes.
  KINEGRAD_AD_INLINE explicit DualLanes(detail::UninitializedTag) {}
  template <typename Derived>
  DualLanes(const Eigen::MatrixBase<Derived>& v) {  // NOLINT: implicit on purpose
    store_.zero();
    *this = v;
  }
  template <typename Derived>
  DualLanes& operator=(const Eigen::MatrixBase<Derived>& v) {
    KINEGRAD_CHECK(v.size() == N, SizeError, "Dual::v: expected ", N, " lanes, got ", v.size());
    for (int i = 0; i < N; ++i) store_.data()[i] = v(i);
    for (int i = N; i < kStorage; ++i) store_.data()[i] = T(0);
    return *this;
  }

  static constexpr int size() { return N; }
  KINEGRAD_AD_INLINE T& operator[](int i) { return store_.data()[i]; }
  KINEGRAD_AD_INLINE const T& operator[](int i) const { return store_.data()[i]; }
  KINEGRAD_AD_INLINE T& operator()(int i) { return store_.data()[i]; }
  KINEGRAD_AD_INLINE const T& operator()(int i) const { return store_.data()[i]; }
  /// Lane i by value (zero beyond the end, like the Dynamic case).
  KINEGRAD_AD_INLINE T lane(int i) const { return i < N ? store_.data()[i] : T(0); }
  T* data() { return store_.data(); }
  const T* data() const { return store_.data(); }
  void setZero() { store_.zero(); }
  /// Lane `lane` one, all others (padding included) zero.
  KINEGRAD_AD_INLINE void setUnit(int lane) { store_.unit(lane); }
  void resize(int n) {
    KINEGRAD_CHECK(n == N, SizeError, "Dual::v.resize: expected ", N, " lanes, got ", n);
  }
  Eigen::Map<VectorType> matrix() { return Eigen::Map<VectorType>(data()); }
  Eigen::Map<const VectorType> matrix() const { return Eigen::Map<const VectorType>(data()); }

  // Fused lane kernels: r = c x, r = cx x + cy y, r = x + y, r = x - y, r = -x.
  // They run over all kStorage lanes (padding included).
  static KINEGRAD_AD_INLINE void scale(DualLanes& r, const DualLanes& x, const T& c) {
    Store::scale(r.store_, x.store_, c);
  }
  static KINEGRAD_AD_INLINE void combine(DualLanes& r, const DualLanes& x, const T& cx,
                                         const DualLanes& y, const T& cy) {
    Store::combine(r.store_, x.store_, cx, y.store_, cy);
  }
  static KINEGRAD_AD_INLINE void add(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    Store::add(r.store_, x.store_, y.store_);
  }
  static KINEGRAD_AD_INLINE void sub(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    Store::sub(r.store_, x.store_, y.store_);
  }
  static KINEGRAD_AD_INLINE void negate(DualLanes& r, const DualLanes& x) { Store::negate(r.store_, x.store_); }
  static KINEGRAD_AD_INLINE void copy(DualLanes& r, const DualLanes& x) { r = x; }
  static KINEGRAD_AD_INLINE void zero(DualLanes& r, const DualLanes&) { r.setZero(); }
  static KINEGRAD_AD_INLINE void zero(DualLanes& r, const DualLanes&, const DualLanes&) { r.setZero(); }

 private:
  Store store_;
};

template <typename T, int N>
class DualLanes<T, N, true> {
 public:
  static constexpr int kSize = Eigen::Dynamic;
  using VectorType = Eigen::Matrix<T, Eigen::Dynamic, 1>;

  /// No lanes: all derivatives zero (adapts to the other operand's count).
  DualLanes() = default;
  explicit DualLanes(detail::UninitializedTag) {}
  template <typename Derived>
  DualLanes(const Eigen::MatrixBase<Derived>& v) : lane_(v) {}  // NOLINT: implicit on purpose
  template <typename Derived>
  DualLanes& operator=(const Eigen::MatrixBase<Derived>& v) {
    lane_ = v;
    return *this;
  }

  int size() const { return static_cast<int>(lane_.size()); }
  T& operator[](int i) { return lane_[i]; }
  const T& operator[](int i) const { return lane_[i]; }
  T& operator()(int i) { return lane_[i]; }
  const T& operator()(int i) const { return lane_[i]; }
  /// Lane i by value; zero beyond the stored lanes (a constant has none).
  T lane(int i) const { return i < size() ? lane_[i] : T(0); }
  T* data() { return lane_.data(); }
  const T* data() const { return lane_.data(); }
  void setZero() { lane_.setZero(); }
  void resize(int n) { lane_.setZero(n); }
  VectorType& matrix() { return lane_; }
  const VectorType& matrix() const { return lane_; }

  // The lane operations are out of line (noinline): they allocate anyway, and inlined into
  // every Dual<T, Dynamic> operation (each with its size check) they made e.g. forward
  // kinematics over Dynamic duals ~200 KB of code and ~28 s of CPU to compile at -O2
  // (docs/benchmarks.md, "Compile time").
  KINEGRAD_AD_NOINLINE static void scale(DualLanes& r, const DualLanes& x, const T& c) {
    r.lane_.resize(x.lane_.size());
    for (Eigen::Index i = 0; i < x.lane_.size(); ++i) r.lane_[i] = c * x.lane_[i];
  }
  KINEGRAD_AD_NOINLINE static void combine(DualLanes& r, const DualLanes& x, const T& cx, const DualLanes& y,
                      const T& cy) {
    if (y.lane_.size() == 0) return scale(r, x, cx);
    if (x.lane_.size() == 0) return scale(r, y, cy);
    checkSizes(x, y);
    VectorType out(x.lane_.size());
    for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = cx * x.lane_[i] + cy * y.lane_[i];
    r.lane_.swap(out);
  }
  KINEGRAD_AD_NOINLINE static void add(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    if (y.lane_.size() == 0) return copy(r, x);
    if (x.lane_.size() == 0) return copy(r, y);
    checkSizes(x, y);
    VectorType out(x.lane_.size());
    for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = x.lane_[i] + y.lane_[i];
    r.lane_.swap(out);
  }
  KINEGRAD_AD_NOINLINE static void sub(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    if (y.lane_.size() == 0) return copy(r, x);
    if (x.lane_.size() == 0) return negate(r, y);
    checkSizes(x, y);
    VectorType out(x.lane_.size());
    for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = x.lane_[i] - y.lane_[i];
    r.lane_.swap(out);
  }
  KINEGRAD_AD_NOINLINE static void negate(DualLanes& r, const DualLanes& x) {
    r.lane_.resize(x.lane_.size());
    for (Eigen::Index i = 0; i < x.lane_.size(); ++i) r.lane_[i] = -x.lane_[i];
  }
  KINEGRAD_AD_NOINLINE static void copy(DualLanes& r, const DualLanes& x) {
    if (&r != &x) r.lane_ = x.lane_;
  }
  KINEGRAD_AD_NOINLINE static void zero(DualLanes& r, const DualLanes& x) { r.lane_.setZero(x.lane_.size()); }
  KINEGRAD_AD_NOINLINE static void zero(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    r.lane_.setZero(std::max(x.lane_.size(), y.lane_.size()));
  }

 private:
  KINEGRAD_AD_NOINLINE static void checkSizes(const DualLanes& x, const DualLanes& y) {
    KINEGRAD_CHECK(x.lane_.size() == y.lane_.size(), SizeError,
                   "kinegrad::Dual<T, Dynamic>: operands have different lane counts: expected ",
                   x.lane_.size(), ", got ", y.lane_.size());
  }
  VectorType lane_;
};

}  // namespace kinegrad
