#pragma once
// Forward-mode dual numbers: kinegrad::Dual<T, N>.
//
// A Dual holds a value `a` and N derivative lanes `v`: x = a + sum_i v_i e_i
// with e_i e_j = 0. N is a compile-time lane count or Eigen::Dynamic. T is a
// floating-point type or itself a Dual, so Dual<Dual<double, M>, N> carries
// second derivatives.
//
// Layout and speed: for arithmetic T and fixed N the lanes are padded to the
// SIMD width (N = 7 doubles are stored as 8, N = 3 as 4; see
// detail::paddedLaneCount) and held as one GCC/Clang vector-extension value
// (detail::LaneStore), so each lane kernel is whole-register code at -O2 as
// well as at -march=native; every scalar operation is force-inlined. The
// lanes are declared before the value (see Dual::v) and seeds are loaded, not
// poked lane by lane, so no lane load waits on a failed store forwarding. Nested
// duals and other sizes use plain arrays with loops. Padding lanes are never read
// back: they may hold any value (including NaN after a singular operation)
// without affecting the N real lanes. Dynamic N stores the lanes in an
// Eigen::VectorX; a Dynamic dual with zero lanes (a constant such as
// `Dual(2.0)` or Eigen's `Scalar(0)`) counts as having all derivatives zero
// and adapts to the lane count of the other operand.
//
// Conventions at awkward points (documented in docs and tested in test_ad):
//  * Singular derivative factors (sqrt(0), cbrt(0), log(0), asin(+-1),
//    acos(+-1), pow(0, y<1)): the factor is +-inf, and a lane that is exactly
//    zero stays exactly zero (0 * inf := 0) while the other lanes become
//    +-inf (the one-sided limit). So sqrt(x^T x) at x = 0 has value 0 and
//    derivative 0 (not NaN), and norm() of a zero dual vector is NaN-free.
//  * abs(0) and sign: derivative sign(a) v with sign(0) = 0, i.e. zero.
//  * atan2(0, 0) and hypot(0, 0): value as std (0), derivative zero.
//  * pow(x, 0) = 1 with zero derivative (also at x = 0); pow(0, y) for y > 1
//    has zero derivative, y == 1 derivative v, 0 < y < 1 +-inf (rule above).
//    pow(b, y) with constant b = 0 has zero derivative w.r.t. y; b < 0 gives a
//    NaN derivative in lanes where y varies.
//  * fmin/fmax: ties pick the first argument; a NaN argument is ignored (as
//    std::fmin/fmax).
//  * floor/ceil: zero derivative everywhere.
//  * isfinite: value and all N derivative lanes finite; isnan / isinf: the
//    value or any lane NaN / infinite.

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
#define KINEGRAD_AD_LIKELY(x) __builtin_expect(!!(x), 1)
#else
#define KINEGRAD_AD_INLINE inline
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
// GCC/Clang vector-extension chunks (up to 64 bytes each), so every lane
// kernel is a handful of whole-register operations at any -O level and any
// target: one zmm op with AVX-512, two ymm with AVX2, four xmm with SSE2.
// The chunk type keeps the alignment of T, so Dual<double, 7> is 72 bytes
// whatever the chunk width (the layout does not depend on the target).
template <typename T, int Storage>
constexpr int laneChunkBytes() {
  if constexpr (!std::is_arithmetic<T>::value) {
    return 0;
  } else {
    // One chunk when possible: a single vector value is kept in registers
    // even at -O2, where loops over several chunks are not unrolled.
    constexpr int widest = 64;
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
  KINEGRAD_AD_INLINE void zero() {
    for (int k = 0; k < kChunks; ++k) chunk[k] = Chunk{};
  }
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
  static KINEGRAD_AD_INLINE void scale(LaneStore& r, const LaneStore& x, const T& c) {
    Chunk b;
    splat(b, c);
    for (int k = 0; k < kChunks; ++k) r.chunk[k] = x.chunk[k] * b;
  }
  static KINEGRAD_AD_INLINE void combine(LaneStore& r, const LaneStore& x, const T& cx, const LaneStore& y,
                                         const T& cy) {
    Chunk bx, by;
    splat(bx, cx);
    splat(by, cy);
    for (int k = 0; k < kChunks; ++k) r.chunk[k] = x.chunk[k] * bx + y.chunk[k] * by;
  }
  static KINEGRAD_AD_INLINE void add(LaneStore& r, const LaneStore& x, const LaneStore& y) {
    for (int k = 0; k < kChunks; ++k) r.chunk[k] = x.chunk[k] + y.chunk[k];
  }
  static KINEGRAD_AD_INLINE void sub(LaneStore& r, const LaneStore& x, const LaneStore& y) {
    for (int k = 0; k < kChunks; ++k) r.chunk[k] = x.chunk[k] - y.chunk[k];
  }
  static KINEGRAD_AD_INLINE void negate(LaneStore& r, const LaneStore& x) {
    for (int k = 0; k < kChunks; ++k) r.chunk[k] = -x.chunk[k];
  }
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

  static void scale(DualLanes& r, const DualLanes& x, const T& c) {
    r.lane_.resize(x.lane_.size());
    for (Eigen::Index i = 0; i < x.lane_.size(); ++i) r.lane_[i] = c * x.lane_[i];
  }
  static void combine(DualLanes& r, const DualLanes& x, const T& cx, const DualLanes& y,
                      const T& cy) {
    if (y.lane_.size() == 0) return scale(r, x, cx);
    if (x.lane_.size() == 0) return scale(r, y, cy);
    checkSizes(x, y);
    VectorType out(x.lane_.size());
    for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = cx * x.lane_[i] + cy * y.lane_[i];
    r.lane_.swap(out);
  }
  static void add(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    if (y.lane_.size() == 0) return copy(r, x);
    if (x.lane_.size() == 0) return copy(r, y);
    checkSizes(x, y);
    VectorType out(x.lane_.size());
    for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = x.lane_[i] + y.lane_[i];
    r.lane_.swap(out);
  }
  static void sub(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    if (y.lane_.size() == 0) return copy(r, x);
    if (x.lane_.size() == 0) return negate(r, y);
    checkSizes(x, y);
    VectorType out(x.lane_.size());
    for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = x.lane_[i] - y.lane_[i];
    r.lane_.swap(out);
  }
  static void negate(DualLanes& r, const DualLanes& x) {
    r.lane_.resize(x.lane_.size());
    for (Eigen::Index i = 0; i < x.lane_.size(); ++i) r.lane_[i] = -x.lane_[i];
  }
  static void copy(DualLanes& r, const DualLanes& x) {
    if (&r != &x) r.lane_ = x.lane_;
  }
  static void zero(DualLanes& r, const DualLanes& x) { r.lane_.setZero(x.lane_.size()); }
  static void zero(DualLanes& r, const DualLanes& x, const DualLanes& y) {
    r.lane_.setZero(std::max(x.lane_.size(), y.lane_.size()));
  }

 private:
  static void checkSizes(const DualLanes& x, const DualLanes& y) {
    KINEGRAD_CHECK(x.lane_.size() == y.lane_.size(), SizeError,
                   "kinegrad::Dual<T, Dynamic>: operands have different lane counts: expected ",
                   x.lane_.size(), ", got ", y.lane_.size());
  }
  VectorType lane_;
};

// -----------------------------------------------------------------------------
// Dual
// -----------------------------------------------------------------------------

template <typename T, int N>
struct Dual {
  static_assert(std::is_floating_point<T>::value || detail::IsDual<T>::value,
                "kinegrad::Dual<T, N>: T must be a floating-point type or a Dual");

  using Scalar = T;                                             ///< type of `a` and of each lane
  using Real = typename detail::RealScalarOf<T>::type;          ///< innermost floating type
  using Lanes = DualLanes<T, N>;
  static constexpr int kLanes = N;                              ///< N (may be Eigen::Dynamic)

  // The lanes come first: a copy of a Dual is then split by the compiler into
  // whole lane vectors plus the value, so later vector loads of the lanes are
  // forwarded from the copy's stores. With the value first, a 72-byte copy was
  // moved as bytes [0, 64) + [64, 72) and every lane load straddled the two
  // stores (store-to-load forwarding failure; measured at -O3 and at -O2).
  Lanes v;  ///< derivatives (N lanes)
  T a;      ///< value

  /// Zero value, zero derivatives.
  KINEGRAD_AD_INLINE Dual() : v(), a(0) {}
  /// A constant: value `value`, zero derivatives. Implicit, so plain scalars
  /// mix with duals and Eigen's Scalar(0), Scalar(1) work.
  KINEGRAD_AD_INLINE Dual(const T& value) : v(), a(value) {}  // NOLINT: implicit on purpose
  /// An independent variable: value `value`, derivative 1 in lane `lane`
  /// (fixed N only; Dynamic needs the lane count, see the 3-argument form).
  KINEGRAD_AD_INLINE Dual(const T& value, int lane) : v(detail::UninitializedTag{}), a(value) {
    static_assert(N != Eigen::Dynamic,
                  "Dual<T, Eigen::Dynamic>(value, lane) needs the lane count: Dual(value, lane, lanes)");
    KINEGRAD_ASSERT(lane >= 0 && lane < N, "Dual(value, lane): lane out of range");
    v.setUnit(lane);
  }
  /// An independent variable with `lanes` derivative lanes, 1 in lane `lane`.
  /// For fixed N, `lanes` must equal N.
  Dual(const T& value, int lane, int lanes) : v(), a(value) {
    KINEGRAD_CHECK(lanes >= 0 && (N == Eigen::Dynamic || lanes == N), SizeError,
                   "Dual(value, lane, lanes): lanes: expected ", N == Eigen::Dynamic ? lanes : N,
                   ", got ", lanes);
    KINEGRAD_CHECK(lane >= 0 && lane < lanes, SizeError, "Dual(value, lane, lanes): lane: expected 0..",
                   lanes - 1, ", got ", lane);
    v.resize(lanes);
    v[lane] = T(1);
  }
  /// Value and derivative lanes.
  KINEGRAD_AD_INLINE Dual(const T& value, const Lanes& lanes) : v(lanes), a(value) {}
  template <typename Derived>
  Dual(const T& value, const Eigen::MatrixBase<Derived>& lanes) : v(lanes), a(value) {}
  /// Constant from a plain number for nested duals (e.g. 2.0 or 0 into
  /// Dual<Dual<double, 3>, 3>), which would otherwise need two conversions.
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual(const R& value) : v(), a(Real(value)) {}  // NOLINT: implicit on purpose
  /// Internal: value set, lanes to be written by the caller.
  KINEGRAD_AD_INLINE Dual(detail::UninitializedTag tag) : v(tag), a() {}

  KINEGRAD_AD_INLINE Dual& operator+=(const Dual& y) {
    a += y.a;
    Lanes::add(v, v, y.v);
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator-=(const Dual& y) {
    a -= y.a;
    Lanes::sub(v, v, y.v);
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator*=(const Dual& y) { return *this = *this * y; }
  KINEGRAD_AD_INLINE Dual& operator/=(const Dual& y) { return *this = *this / y; }
  KINEGRAD_AD_INLINE Dual& operator+=(const T& s) {
    a += s;
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator-=(const T& s) {
    a -= s;
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator*=(const T& s) {
    a *= s;
    Lanes::scale(v, v, s);
    return *this;
  }
  KINEGRAD_AD_INLINE Dual& operator/=(const T& s) { return *this *= T(1) / s; }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator+=(const R& s) {
    a += Real(s);
    return *this;
  }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator-=(const R& s) {
    a -= Real(s);
    return *this;
  }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator*=(const R& s) {
    return *this *= T(Real(s));
  }
  template <typename R, typename = std::enable_if_t<std::is_arithmetic<R>::value && detail::IsDual<T>::value>>
  KINEGRAD_AD_INLINE Dual& operator/=(const R& s) {
    return *this *= T(Real(1) / Real(s));
  }

};

// value(x), the innermost plain value of any scalar (`value(2.0) == 2.0`, and for a
// (nested) dual the value of its value), is in kinegrad/scalar.hpp.

namespace detail {

// A lane (or a coefficient) that is exactly zero, nested duals included.
template <typename T>
KINEGRAD_AD_INLINE bool isExactZero(const T& x) {
  if constexpr (std::is_arithmetic<T>::value) {
    return x == T(0);
  } else {
    if (!isExactZero(x.a)) return false;
    for (int i = 0; i < x.v.size(); ++i)
      if (!isExactZero(x.v[i])) return false;
    return true;
  }
}

// a * b with 0 * (anything) := 0, recursively through nested duals (so the
// value part of a nested lane follows the same rule as a plain lane).
template <typename T>
T singularProduct(const T& a, const T& b) {
  if constexpr (std::is_arithmetic<T>::value) {
    return (a == T(0) || b == T(0)) ? T(0) : T(a * b);
  } else {
    T r;
    r.a = singularProduct(a.a, b.a);
    const int n = std::max(a.v.size(), b.v.size());
    r.v.resize(n);
    for (int i = 0; i < n; ++i)
      r.v[i] = singularProduct(a.a, b.v.lane(i)) + singularProduct(b.a, a.v.lane(i));
    return r;
  }
}

// r = c * x where c is a derivative factor that is infinite at a singular
// point: lanes that are exactly zero stay zero instead of turning into NaN.
template <typename T, int N>
KINEGRAD_AD_INLINE void scaleSingular(DualLanes<T, N>& r, const DualLanes<T, N>& x, const T& c) {
  if (KINEGRAD_AD_LIKELY(std::isfinite(value(c)))) {
    DualLanes<T, N>::scale(r, x, c);
  } else {
    DualLanes<T, N> out;  // zeroed, padding included
    out.resize(x.size());
    for (int i = 0; i < x.size(); ++i) out[i] = singularProduct(c, x[i]);
    r = out;
  }
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> chain(const T& value, const Dual<T, N>& x, const T& slope) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  DualLanes<T, N>::scale(r.v, x.v, slope);
  return r;
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> chainSingular(const T& value, const Dual<T, N>& x, const T& slope) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  scaleSingular(r.v, x.v, slope);
  return r;
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> chain2(const T& value, const Dual<T, N>& x, const T& cx,
                                     const Dual<T, N>& y, const T& cy) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  DualLanes<T, N>::combine(r.v, x.v, cx, y.v, cy);
  return r;
}

template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> constantLike(const T& value, const Dual<T, N>& x) {
  Dual<T, N> r(UninitializedTag{});
  r.a = value;
  DualLanes<T, N>::zero(r.v, x.v);
  return r;
}

}  // namespace detail

// -----------------------------------------------------------------------------
// Arithmetic. Scalar operands may be T (the lane type) or, for nested duals,
// the innermost real type; both convert implicitly from int/float literals.
// -----------------------------------------------------------------------------

template <typename T, int N>
KINEGRAD_AD_INLINE const Dual<T, N>& operator+(const Dual<T, N>& x) {
  return x;
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator-(const Dual<T, N>& x) {
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = -x.a;
  DualLanes<T, N>::negate(r.v, x.v);
  return r;
}

// (x + y)' = x' + y'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator+(const Dual<T, N>& x, const Dual<T, N>& y) {
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = x.a + y.a;
  DualLanes<T, N>::add(r.v, x.v, y.v);
  return r;
}
// (x - y)' = x' - y'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator-(const Dual<T, N>& x, const Dual<T, N>& y) {
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = x.a - y.a;
  DualLanes<T, N>::sub(r.v, x.v, y.v);
  return r;
}
// (x y)' = x' y + x y'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator*(const Dual<T, N>& x, const Dual<T, N>& y) {
  return detail::chain2(T(x.a * y.a), x, y.a, y, x.a);
}
// (x / y)' = (x' - (x / y) y') / y
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> operator/(const Dual<T, N>& x, const Dual<T, N>& y) {
  const T inv = T(1) / y.a;
  const T q = x.a * inv;
  return detail::chain2(q, x, inv, y, T(-q * inv));
}

#define KINEGRAD_AD_SCALAR_OPS(ScalarT, Enable)                                                    \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator+(const Dual<T, N>& x, const ScalarT& s) {                \
    Dual<T, N> r(x);                                                                              \
    r.a += s;                                                                                     \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator+(const ScalarT& s, const Dual<T, N>& x) {                \
    Dual<T, N> r(x);                                                                              \
    r.a += s;                                                                                     \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator-(const Dual<T, N>& x, const ScalarT& s) {                \
    Dual<T, N> r(x);                                                                              \
    r.a -= s;                                                                                     \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator-(const ScalarT& s, const Dual<T, N>& x) {                \
    Dual<T, N> r(detail::UninitializedTag{});                                                     \
    r.a = s - x.a;                                                                                \
    DualLanes<T, N>::negate(r.v, x.v);                                                            \
    return r;                                                                                     \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator*(const Dual<T, N>& x, const ScalarT& s) {                \
    return detail::chain(T(x.a * s), x, T(s));                                                    \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator*(const ScalarT& s, const Dual<T, N>& x) {                \
    return detail::chain(T(x.a * s), x, T(s));                                                    \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator/(const Dual<T, N>& x, const ScalarT& s) {                \
    const T inv = T(1) / T(s);                                                                    \
    return detail::chain(T(x.a * inv), x, inv);                                                   \
  }                                                                                               \
  /* (s / x)' = -s x' / x^2 */                                                                    \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE Dual<T, N> operator/(const ScalarT& s, const Dual<T, N>& x) {                \
    const T inv = T(1) / x.a;                                                                     \
    const T q = s * inv;                                                                          \
    return detail::chain(q, x, T(-q * inv));                                                      \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator==(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a == s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator==(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s == x.a;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator!=(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a != s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator!=(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s != x.a;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<(const Dual<T, N>& x, const ScalarT& s) {                      \
    return x.a < s;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<(const ScalarT& s, const Dual<T, N>& x) {                      \
    return s < x.a;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<=(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a <= s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator<=(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s <= x.a;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>(const Dual<T, N>& x, const ScalarT& s) {                      \
    return x.a > s;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>(const ScalarT& s, const Dual<T, N>& x) {                      \
    return s > x.a;                                                                               \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>=(const Dual<T, N>& x, const ScalarT& s) {                     \
    return x.a >= s;                                                                              \
  }                                                                                               \
  template <typename T, int N Enable>                                                             \
  KINEGRAD_AD_INLINE bool operator>=(const ScalarT& s, const Dual<T, N>& x) {                     \
    return s >= x.a;                                                                              \
  }

#define KINEGRAD_AD_COMMA ,
// Dual op T (T non-deduced, so literals and implicit conversions work).
KINEGRAD_AD_SCALAR_OPS(detail::NonDeduced<T>, )
// Dual<Dual<R>> op R: the innermost real type, for nested duals only.
KINEGRAD_AD_SCALAR_OPS(
    typename Dual<T KINEGRAD_AD_COMMA N>::Real,
    KINEGRAD_AD_COMMA typename = std::enable_if_t<detail::IsDual<T>::value>)
#undef KINEGRAD_AD_COMMA
#undef KINEGRAD_AD_SCALAR_OPS

// Comparisons look at the value only.
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator==(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a == y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator!=(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a != y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator<(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a < y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator<=(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a <= y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator>(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a > y.a;
}
template <typename T, int N>
KINEGRAD_AD_INLINE bool operator>=(const Dual<T, N>& x, const Dual<T, N>& y) {
  return x.a >= y.a;
}

/// Prints "a[v0, v1, ...]".
template <typename T, int N>
std::ostream& operator<<(std::ostream& os, const Dual<T, N>& x) {
  os << x.a << "[";
  for (int i = 0; i < x.v.size(); ++i) os << (i ? ", " : "") << x.v[i];
  return os << "]";
}

// -----------------------------------------------------------------------------
// Math functions. Each has its derivative rule in the comment above it.
// -----------------------------------------------------------------------------

// sin(x)' = cos(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> sin(const Dual<T, N>& x) {
  using std::cos;
  using std::sin;
  return detail::chain(T(sin(x.a)), x, T(cos(x.a)));
}

// cos(x)' = -sin(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> cos(const Dual<T, N>& x) {
  using std::cos;
  using std::sin;
  return detail::chain(T(cos(x.a)), x, T(-sin(x.a)));
}

// tan(x)' = (1 + tan(x)^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> tan(const Dual<T, N>& x) {
  using std::tan;
  const T t = tan(x.a);
  return detail::chain(t, x, T(T(1) + t * t));
}

// asin(x)' = x' / sqrt(1 - x^2)   (|x| = 1: +inf slope, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> asin(const Dual<T, N>& x) {
  using std::asin;
  using std::sqrt;
  return detail::chainSingular(T(asin(x.a)), x, T(T(1) / sqrt(T(1) - x.a * x.a)));
}

// acos(x)' = -x' / sqrt(1 - x^2)  (|x| = 1: -inf slope, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> acos(const Dual<T, N>& x) {
  using std::acos;
  using std::sqrt;
  return detail::chainSingular(T(acos(x.a)), x, T(T(-1) / sqrt(T(1) - x.a * x.a)));
}

// atan(x)' = x' / (1 + x^2)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan(const Dual<T, N>& x) {
  using std::atan;
  return detail::chain(T(atan(x.a)), x, T(T(1) / (T(1) + x.a * x.a)));
}

// atan2(y, x)' = (x y' - y x') / (x^2 + y^2)   (at (0, 0): zero derivative)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan2(const Dual<T, N>& y, const Dual<T, N>& x) {
  using std::atan2;
  const T r2 = x.a * x.a + y.a * y.a;
  if (r2 == T(0)) return detail::chain2(T(atan2(y.a, x.a)), y, T(0), x, T(0));
  const T inv = T(1) / r2;
  return detail::chain2(T(atan2(y.a, x.a)), y, T(x.a * inv), x, T(-y.a * inv));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan2(const Dual<T, N>& y, const detail::NonDeduced<T>& x) {
  return atan2(y, Dual<T, N>(x));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> atan2(const detail::NonDeduced<T>& y, const Dual<T, N>& x) {
  return atan2(Dual<T, N>(y), x);
}

// sinh(x)' = cosh(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> sinh(const Dual<T, N>& x) {
  using std::cosh;
  using std::sinh;
  return detail::chain(T(sinh(x.a)), x, T(cosh(x.a)));
}

// cosh(x)' = sinh(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> cosh(const Dual<T, N>& x) {
  using std::cosh;
  using std::sinh;
  return detail::chain(T(cosh(x.a)), x, T(sinh(x.a)));
}

// tanh(x)' = (1 - tanh(x)^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> tanh(const Dual<T, N>& x) {
  using std::tanh;
  const T t = tanh(x.a);
  return detail::chain(t, x, T(T(1) - t * t));
}

// exp(x)' = exp(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> exp(const Dual<T, N>& x) {
  using std::exp;
  const T e = exp(x.a);
  return detail::chain(e, x, e);
}

// expm1(x)' = exp(x) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> expm1(const Dual<T, N>& x) {
  using std::exp;
  using std::expm1;
  return detail::chain(T(expm1(x.a)), x, T(exp(x.a)));
}

// log(x)' = x' / x   (x = 0: value -inf, slope +inf, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> log(const Dual<T, N>& x) {
  using std::log;
  return detail::chainSingular(T(log(x.a)), x, T(T(1) / (x.a + T(0))));
}

// log1p(x)' = x' / (1 + x)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> log1p(const Dual<T, N>& x) {
  using std::log1p;
  return detail::chainSingular(T(log1p(x.a)), x, T(T(1) / (T(1) + x.a)));
}

// log10(x)' = x' / (x ln 10)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> log10(const Dual<T, N>& x) {
  using std::log;
  using std::log10;
  return detail::chainSingular(T(log10(x.a)), x, T(T(1) / (x.a * T(log(T(10))))));
}

// sqrt(x)' = x' / (2 sqrt(x))   (x = 0: value 0, slope +inf, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> sqrt(const Dual<T, N>& x) {
  using std::sqrt;
  const T s = sqrt(x.a);
  // s + 0 turns sqrt(-0) = -0 into +0, so the slope at 0 is +inf for either zero.
  return detail::chainSingular(s, x, T(T(0.5) / (s + T(0))));
}

// cbrt(x)' = x' / (3 cbrt(x)^2)   (x = 0: slope +inf, zero lanes stay zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> cbrt(const Dual<T, N>& x) {
  using std::cbrt;
  const T c = cbrt(x.a);
  return detail::chainSingular(c, x, T(T(1) / (T(3) * c * c)));
}

// pow(x, y)' = y x^(y-1) x'   (y = 0: zero derivative; x = 0: 0 for y > 1,
// x' for y = 1, +-inf for y < 1 with zero lanes staying zero)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> pow(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  using std::pow;
  if (y == T(0)) return detail::constantLike(T(1), x);
  return detail::chainSingular(T(pow(x.a, y)), x, T(y * pow(x.a, T(y - T(1)))));
}

// pow(b, y)' = b^y log(b) y'   (b = 0: zero derivative; b < 0: NaN derivative)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> pow(const detail::NonDeduced<T>& b, const Dual<T, N>& y) {
  using std::log;
  using std::pow;
  const T p = pow(b, y.a);
  if (b == T(0)) return detail::constantLike(p, y);
  return detail::chainSingular(p, y, T(p * log(b)));
}

// pow(x, y)' = y x^(y-1) x' + x^y log(x) y'   (the two rules above, per term)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> pow(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::log;
  using std::pow;
  const T p = pow(x.a, y.a);
  Dual<T, N> dx(detail::UninitializedTag{});
  if (y.a == T(0)) {
    DualLanes<T, N>::zero(dx.v, x.v);
  } else {
    detail::scaleSingular(dx.v, x.v, T(y.a * pow(x.a, T(y.a - T(1)))));
  }
  Dual<T, N> dy(detail::UninitializedTag{});
  if (x.a == T(0)) {
    DualLanes<T, N>::zero(dy.v, y.v);
  } else {
    detail::scaleSingular(dy.v, y.v, T(p * log(x.a)));
  }
  Dual<T, N> r(detail::UninitializedTag{});
  r.a = p;
  DualLanes<T, N>::add(r.v, dx.v, dy.v);
  return r;
}

// hypot(x, y)' = (x x' + y y') / hypot(x, y)   (at (0, 0): zero derivative)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> hypot(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::hypot;
  const T h = hypot(x.a, y.a);
  if (h == T(0)) return detail::chain2(h, x, T(0), y, T(0));
  const T inv = T(1) / h;
  return detail::chain2(h, x, T(x.a * inv), y, T(y.a * inv));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> hypot(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  return hypot(x, Dual<T, N>(y));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> hypot(const detail::NonDeduced<T>& x, const Dual<T, N>& y) {
  return hypot(Dual<T, N>(x), y);
}

// abs(x)' = sign(x) x'   (sign(0) = 0: zero derivative at 0)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> abs(const Dual<T, N>& x) {
  using std::abs;
  const T s = x.a > T(0) ? T(1) : (x.a < T(0) ? T(-1) : T(0));
  return detail::chain(T(abs(x.a)), x, s);
}

// fabs(x)' = sign(x) x'   (same as abs)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fabs(const Dual<T, N>& x) {
  return abs(x);
}

// fmax(x, y)' = x' if x >= y else y'   (ties: x; NaN operands ignored)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmax(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::isnan;
  if (isnan(value(x.a))) return y;
  if (isnan(value(y.a))) return x;
  return x.a < y.a ? y : x;
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmax(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  return fmax(x, Dual<T, N>(y));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmax(const detail::NonDeduced<T>& x, const Dual<T, N>& y) {
  return fmax(Dual<T, N>(x), y);
}

// fmin(x, y)' = x' if x <= y else y'   (ties: x; NaN operands ignored)
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmin(const Dual<T, N>& x, const Dual<T, N>& y) {
  using std::isnan;
  if (isnan(value(x.a))) return y;
  if (isnan(value(y.a))) return x;
  return y.a < x.a ? y : x;
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmin(const Dual<T, N>& x, const detail::NonDeduced<T>& y) {
  return fmin(x, Dual<T, N>(y));
}
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> fmin(const detail::NonDeduced<T>& x, const Dual<T, N>& y) {
  return fmin(Dual<T, N>(x), y);
}

// floor(x)' = 0
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> floor(const Dual<T, N>& x) {
  using std::floor;
  return detail::constantLike(T(floor(x.a)), x);
}

// ceil(x)' = 0
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> ceil(const Dual<T, N>& x) {
  using std::ceil;
  return detail::constantLike(T(ceil(x.a)), x);
}

// erf(x)' = 2 / sqrt(pi) exp(-x^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> erf(const Dual<T, N>& x) {
  using std::erf;
  using std::exp;
  const T k = T(typename Dual<T, N>::Real(1.1283791670955125738961589031215452));  // 2/sqrt(pi)
  return detail::chain(T(erf(x.a)), x, T(k * exp(-x.a * x.a)));
}

// erfc(x)' = -2 / sqrt(pi) exp(-x^2) x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> erfc(const Dual<T, N>& x) {
  using std::erfc;
  using std::exp;
  const T k = T(typename Dual<T, N>::Real(-1.1283791670955125738961589031215452));
  return detail::chain(T(erfc(x.a)), x, T(k * exp(-x.a * x.a)));
}

/// Value and all N derivative lanes finite.
template <typename T, int N>
KINEGRAD_AD_INLINE bool isfinite(const Dual<T, N>& x) {
  using std::isfinite;
  if (!isfinite(x.a)) return false;
  for (int i = 0; i < x.v.size(); ++i)
    if (!isfinite(x.v[i])) return false;
  return true;
}

/// Value or any derivative lane NaN.
template <typename T, int N>
KINEGRAD_AD_INLINE bool isnan(const Dual<T, N>& x) {
  using std::isnan;
  if (isnan(x.a)) return true;
  for (int i = 0; i < x.v.size(); ++i)
    if (isnan(x.v[i])) return true;
  return false;
}

/// Value or any derivative lane infinite.
template <typename T, int N>
KINEGRAD_AD_INLINE bool isinf(const Dual<T, N>& x) {
  using std::isinf;
  if (isinf(x.a)) return true;
  for (int i = 0; i < x.v.size(); ++i)
    if (isinf(x.v[i])) return true;
  return false;
}

// square(x)' = 2 x x'
template <typename T, int N>
KINEGRAD_AD_INLINE Dual<T, N> square(const Dual<T, N>& x) {
  return detail::chain(T(x.a * x.a), x, T(T(2) * x.a));
}

}  // namespace kinegrad

// -----------------------------------------------------------------------------
// Eigen and std integration: Dual is a first-class Eigen scalar.
// -----------------------------------------------------------------------------

namespace Eigen {

template <typename T, int N>
struct NumTraits<kinegrad::Dual<T, N>> {
  using Real = kinegrad::Dual<T, N>;
  using NonInteger = kinegrad::Dual<T, N>;
  using Nested = kinegrad::Dual<T, N>;
  using Literal = kinegrad::Dual<T, N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    // Costs as for a plain scalar (as ceres::Jet does): Eigen then fully
    // unrolls small fixed-size products of duals, which is what makes them
    // fast. Dynamic lanes allocate, so there the true cost is reported.
    ReadCost = N == Eigen::Dynamic ? Eigen::HugeCost : 1,
    AddCost = N == Eigen::Dynamic ? Eigen::HugeCost : 1,
    MulCost = N == Eigen::Dynamic ? Eigen::HugeCost : 3
  };
  static inline Real epsilon() { return Real(NumTraits<T>::epsilon()); }
  static inline Real dummy_precision() { return Real(NumTraits<T>::dummy_precision()); }
  static inline Real highest() { return Real(NumTraits<T>::highest()); }
  static inline Real lowest() { return Real(NumTraits<T>::lowest()); }
  static inline Real infinity() { return Real(NumTraits<T>::infinity()); }
  static inline Real quiet_NaN() { return Real(NumTraits<T>::quiet_NaN()); }
  static inline int digits10() { return NumTraits<T>::digits10(); }
  static inline int digits() { return NumTraits<T>::digits(); }
  static inline int min_exponent() { return NumTraits<T>::min_exponent(); }
  static inline int max_exponent() { return NumTraits<T>::max_exponent(); }
};

// Dual (op) T and T (op) Dual give Dual, for T the lane type and, for nested
// duals, the innermost real type as well.
template <typename T, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<kinegrad::Dual<T, N>, T, BinaryOp> {
  using ReturnType = kinegrad::Dual<T, N>;
};
template <typename T, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<T, kinegrad::Dual<T, N>, BinaryOp> {
  using ReturnType = kinegrad::Dual<T, N>;
};
template <typename T, int M, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<kinegrad::Dual<kinegrad::Dual<T, M>, N>, T, BinaryOp> {
  using ReturnType = kinegrad::Dual<kinegrad::Dual<T, M>, N>;
};
template <typename T, int M, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<T, kinegrad::Dual<kinegrad::Dual<T, M>, N>, BinaryOp> {
  using ReturnType = kinegrad::Dual<kinegrad::Dual<T, M>, N>;
};

}  // namespace Eigen

namespace std {

template <typename T, int N>
struct numeric_limits<kinegrad::Dual<T, N>> : numeric_limits<T> {
  using D = kinegrad::Dual<T, N>;
  static constexpr bool is_specialized = true;
  static D min() noexcept { return D(numeric_limits<T>::min()); }
  static D max() noexcept { return D(numeric_limits<T>::max()); }
  static D lowest() noexcept { return D(numeric_limits<T>::lowest()); }
  static D epsilon() noexcept { return D(numeric_limits<T>::epsilon()); }
  static D round_error() noexcept { return D(numeric_limits<T>::round_error()); }
  static D infinity() noexcept { return D(numeric_limits<T>::infinity()); }
  static D quiet_NaN() noexcept { return D(numeric_limits<T>::quiet_NaN()); }
  static D signaling_NaN() noexcept { return D(numeric_limits<T>::signaling_NaN()); }
  static D denorm_min() noexcept { return D(numeric_limits<T>::denorm_min()); }
};

}  // namespace std
