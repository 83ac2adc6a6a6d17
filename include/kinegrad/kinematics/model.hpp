#pragma once
// The kinematic model: an immutable description of a robot's kinematic tree.
//
// A Model is built once (by ModelBuilder, usually through the URDF loader, in
// double) and never changes: a model with other frames is a new Model
// (withFrame / withFramePlacement in model_builder.hpp). Algorithms only read it
// and keep their results in a separate per-thread Data workspace.
// `model.cast<NewScalar>()` moves it to a dual scalar so that its parameters
// (e.g. frame translations) can carry derivatives. What the robot looks like
// is not here: see GeometryModel (kinematics/geometry_model.hpp).
//
// Conventions
// - Links are stored parent-before-child; links[0] is the root (world frame).
// - joints[j] connects links[joints[j].parent_link] to links[joints[j].child_link];
//   joints are stored in depth-first pre-order from the root, siblings in the
//   order they were added (for URDF: the order they appear in the file).
// - The child link frame is parent_T_joint · motion(value), where motion is a
//   rotation about `axis` (revolute, continuous) or a translation along it
//   (prismatic) and value = multiplier · q[q_index] + offset.
// - The configuration vector q holds one coordinate per independent joint
//   (revolute, continuous, prismatic, not mimic), in joint order. Mimic joints
//   reuse their master's coordinate; fixed joints have q_index = -1.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/spatial/rigid_transform.hpp"

namespace kinegrad {
namespace detail {

/// Levenshtein distance (insert, delete, substitute: cost 1 each).
inline std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// "; did you mean 'x'?" (or "'x' or 'y'") for the names within edit distance
/// max(2, |name| / 3) of `name`, closest first (at most 3; at equal distance a name
/// that `name` is a prefix of, or that is a prefix of `name`, first); otherwise the list of
/// names when there are at most 12 ("; the model has: a, b"), or "" when none.
inline std::string didYouMean(const std::string& name, const std::vector<std::string>& names) {
  const std::size_t limit = std::max<std::size_t>(2, name.size() / 3);
  // Rank: distance, then names that extend or shorten the typed one (a missing last letter).
  std::vector<std::pair<std::size_t, std::string>> close;
  for (const auto& n : names) {
    const std::size_t d = editDistance(name, n);
    const bool prefix = n.compare(0, name.size(), name) == 0 || name.compare(0, n.size(), n) == 0;
    if (d <= limit) close.emplace_back(2 * d + (prefix ? 0 : 1), n);
  }
  std::stable_sort(close.begin(), close.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::string out;
  if (!close.empty()) {
    out = "; did you mean ";
    for (std::size_t i = 0; i < close.size() && i < 3; ++i)
      out += (i == 0 ? "'" : " or '") + close[i].second + "'";
    return out + "?";
  }
  if (names.empty() || names.size() > 12) return out;
  out = "; the model has: ";
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

}  // namespace detail

enum class JointType { Fixed, Revolute, Continuous, Prismatic };

inline const char* toString(JointType type) {
  switch (type) {
    case JointType::Fixed: return "fixed";
    case JointType::Revolute: return "revolute";
    case JointType::Continuous: return "continuous";
    case JointType::Prismatic: return "prismatic";
  }
  return "unknown";
}

/// Which coordinate axis a joint axis is (lets FK use the 4-multiply rotation).
enum class AxisKind { X, Y, Z, General };

/// Structure of a joint's origin rotation parent_T_joint.R that FK exploits:
/// URDF origins with rpy in multiples of 90° are signed permutations, and
/// composing with them only moves columns (no multiplications).
enum class RotationKind { Identity, SignedPermutation, General };

struct Link {
  std::string name;
  int parent_joint = -1;            // -1 for the root
  std::vector<int> child_joints;    // in joint order
};

template <class S>
struct Joint {
  std::string name;
  JointType type = JointType::Fixed;
  int parent_link = -1;
  int child_link = -1;
  RigidTransform<S> parent_T_joint;            // URDF <origin>
  Vector3<S> axis = Vector3<S>::UnitZ();       // unit, in the joint frame
  AxisKind axis_kind = AxisKind::Z;            // X/Y/Z when axis is exactly +unit
  /// Set by ModelBuilder. For SignedPermutation, column k of parent_T_joint.R is
  /// origin_sign[k] · e_{origin_perm[k]}.
  RotationKind origin_rotation_kind = RotationKind::General;
  std::array<signed char, 3> origin_perm{{0, 1, 2}};
  std::array<signed char, 3> origin_sign{{1, 1, 1}};
  int q_index = -1;                            // driving coordinate, -1 if fixed
  S multiplier = S(1);                         // value = multiplier·q[q_index] + offset
  S offset = S(0);
  std::string mimic_of;                        // master joint name when mimic
  bool has_position_limits = false;
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  double velocity_limit = std::numeric_limits<double>::infinity();
  double effort_limit = std::numeric_limits<double>::infinity();

  bool isMimic() const { return !mimic_of.empty(); }
  bool isMoving() const { return type != JointType::Fixed; }

  template <class NS>
  Joint<NS> cast() const {
    Joint<NS> j;
    j.name = name;
    j.type = type;
    j.parent_link = parent_link;
    j.child_link = child_link;
    j.parent_T_joint = parent_T_joint.template cast<NS>();
    j.axis = axis.template cast<NS>();
    j.axis_kind = axis_kind;
    j.origin_rotation_kind = origin_rotation_kind;
    j.origin_perm = origin_perm;
    j.origin_sign = origin_sign;
    j.q_index = q_index;
    j.multiplier = NS(multiplier);
    j.offset = NS(offset);
    j.mimic_of = mimic_of;
    j.has_position_limits = has_position_limits;
    j.lower = lower;
    j.upper = upper;
    j.velocity_limit = velocity_limit;
    j.effort_limit = effort_limit;
    return j;
  }
};

/// An extra frame rigidly attached to a link: a tool point, a camera mount, or
/// one of the paper's virtual links. Its translation (and rotation) are model
/// parameters: with a dual scalar they carry derivatives like everything else.
template <class S>
struct Frame {
  std::string name;
  int parent_link = -1;
  RigidTransform<S> link_T_frame;

  template <class NS>
  Frame<NS> cast() const {
    return Frame<NS>{name, parent_link, link_T_frame.template cast<NS>()};
  }
};

template <class S>
class ModelBuilder;

/// A read-only range of indices: a link's support joints, stored in the Model, or computed on
/// demand (and owned by the range) for a model too deep to store every path.
struct IndexRange {
  const int* first = nullptr;
  const int* last = nullptr;
  std::shared_ptr<const std::vector<int>> owned;  // null when the Model stores the indices
  const int* begin() const { return first; }
  const int* end() const { return last; }
  int size() const { return static_cast<int>(last - first); }
  bool empty() const { return first == last; }
  int operator[](int i) const { return first[i]; }
};

template <class S = double>
class Model {
 public:
  using Scalar = S;

  const std::string& name() const { return name_; }
  int nq() const { return static_cast<int>(coordinate_joint_.size()); }
  int numLinks() const { return static_cast<int>(links_.size()); }
  int numJoints() const { return static_cast<int>(joints_.size()); }
  int numFrames() const { return static_cast<int>(frames_.size()); }

  const std::vector<Link>& links() const { return links_; }
  const std::vector<Joint<S>>& joints() const { return joints_; }
  const std::vector<Frame<S>>& frames() const { return frames_; }
  const Link& link(int i) const { return links_.at(static_cast<size_t>(i)); }
  const Joint<S>& joint(int i) const { return joints_.at(static_cast<size_t>(i)); }
  const Frame<S>& frame(int i) const { return frames_.at(static_cast<size_t>(i)); }

  /// Joint index of configuration coordinate i.
  int coordinateJoint(int i) const { return coordinate_joint_.at(static_cast<size_t>(i)); }
  /// Name of configuration coordinate i (its joint's name).
  const std::string& coordinateName(int i) const { return joints_[coordinateJoint(i)].name; }
  /// Lower/upper position limits per coordinate (±inf for continuous joints).
  const Eigen::VectorXd& lowerLimits() const { return lower_; }
  const Eigen::VectorXd& upperLimits() const { return upper_; }

  /// Index lookups; the find* versions return -1, the others throw LookupError.
  int findLink(const std::string& n) const { return findByName(links_, n); }
  int findJoint(const std::string& n) const { return findByName(joints_, n); }
  int findFrame(const std::string& n) const { return findByName(frames_, n); }
  int linkIndex(const std::string& n) const { return require(findLink(n), "link", n); }
  int jointIndex(const std::string& n) const { return require(findJoint(n), "joint", n); }
  int frameIndex(const std::string& n) const { return require(findFrame(n), "frame", n); }
  /// The support of link `link` (Pinocchio's term): every joint between the root and the
  /// link, root first, fixed joints included. Stored when the model is built, so FK to one
  /// link and its Jacobians touch only their own chain (a model of thousands of links in a
  /// chain, whose paths would not fit in 16 MB, computes each range on demand instead).
  IndexRange supportJoints(int link) const { return range(support_offset_, support_joints_, link, "supportJoints"); }
  /// The moving joints (q_index >= 0: independent and mimic) of supportJoints(link), root first:
  /// the joints that give the link's Jacobian its columns.
  IndexRange movingSupportJoints(int link) const {
    return range(moving_offset_, moving_joints_, link, "movingSupportJoints");
  }

  /// Links without child joints (the tips of the tree), in link order; a chain has one.
  std::vector<int> leafLinks() const {
    std::vector<int> out;
    for (size_t i = 0; i < links_.size(); ++i)
      if (links_[i].child_joints.empty()) out.push_back(static_cast<int>(i));
    return out;
  }

  /// Link / frame indices of several names at once, e.g. for pointSetPositions and framePositions.
  std::vector<int> linkIndices(const std::vector<std::string>& names) const {
    std::vector<int> out;
    for (const auto& n : names) out.push_back(linkIndex(n));
    return out;
  }
  std::vector<int> frameIndices(const std::vector<std::string>& names) const {
    std::vector<int> out;
    for (const auto& n : names) out.push_back(frameIndex(n));
    return out;
  }
  /// Configuration index of an independent joint (LookupError for fixed or mimic joints).
  int coordinateIndex(const std::string& joint_name) const {
    const Joint<S>& j = joints_[jointIndex(joint_name)];
    KINEGRAD_CHECK(j.isMoving() && !j.isMimic(), LookupError, "model '", name_, "': joint '", joint_name,
                   "' is ", j.isMimic() ? "a mimic joint" : "fixed", " and has no coordinate of its own");
    return j.q_index;
  }

  /// The same model with every parameter converted to NewScalar.
  template <class NewScalar>
  Model<NewScalar> cast() const {
    Model<NewScalar> m;
    m.name_ = name_;
    m.links_ = links_;
    m.joints_.reserve(joints_.size());
    for (const auto& j : joints_) m.joints_.push_back(j.template cast<NewScalar>());
    m.frames_.reserve(frames_.size());
    for (const auto& f : frames_) m.frames_.push_back(f.template cast<NewScalar>());
    m.coordinate_joint_ = coordinate_joint_;
    m.lower_ = lower_;
    m.upper_ = upper_;
    m.support_offset_ = support_offset_;
    m.support_joints_ = support_joints_;
    m.moving_offset_ = moving_offset_;
    m.moving_joints_ = moving_joints_;
    return m;
  }

 private:
  template <class T>
  friend class Model;
  friend class ModelBuilder<S>;

  IndexRange range(const std::vector<int>& offset, const std::vector<int>& items, int link, const char* fn) const {
    KINEGRAD_CHECK(link >= 0 && link < numLinks(), LookupError, fn, ": link index: expected 0..", numLinks() - 1,
                   ", got ", link);
    if (offset.size() == links_.size() + 1) {
      const int* base = items.data();
      return IndexRange{base + offset[static_cast<size_t>(link)], base + offset[static_cast<size_t>(link) + 1], {}};
    }
    // Not stored (a model whose paths would not fit kMaxStoredSupport): walk the parent chain.
    const bool moving_only = &offset == &moving_offset_;
    auto path = std::make_shared<std::vector<int>>();
    for (int ji = links_[static_cast<size_t>(link)].parent_joint; ji >= 0;
         ji = links_[static_cast<size_t>(joints_[static_cast<size_t>(ji)].parent_link)].parent_joint)
      if (!moving_only || joints_[static_cast<size_t>(ji)].q_index >= 0) path->push_back(ji);
    std::reverse(path->begin(), path->end());
    const int* base = path->data();
    const size_t n = path->size();
    return IndexRange{base, base + n, std::move(path)};
  }
  /// At most this many stored path entries (Σ over links of the depth, 16 MB of int): every
  /// robot arm, hand and humanoid fits many times over; a chain of thousands of links (depth²/2
  /// entries) keeps no paths and its ranges are computed on demand, in O(depth) each.
  static constexpr size_t kMaxStoredSupport = size_t(1) << 22;

  /// Fills the support ranges from links_ / joints_ (links are stored parent before child).
  void computeSupport() {
    const size_t nl = links_.size();
    std::vector<int> depth(nl, 0);
    size_t total = 0;
    for (size_t l = 1; l < nl; ++l) {
      const int ji = links_[l].parent_joint;
      if (ji >= 0) depth[l] = depth[static_cast<size_t>(joints_[static_cast<size_t>(ji)].parent_link)] + 1;
      total += static_cast<size_t>(depth[l]);
    }
    support_offset_.clear();
    moving_offset_.clear();
    support_joints_.clear();
    moving_joints_.clear();
    if (total > kMaxStoredSupport) return;
    support_offset_.assign(1, 0);
    moving_offset_.assign(1, 0);
    support_joints_.reserve(total);
    std::vector<int> path;
    for (size_t l = 0; l < nl; ++l) {
      path.clear();
      for (int ji = links_[l].parent_joint; ji >= 0;
           ji = links_[static_cast<size_t>(joints_[static_cast<size_t>(ji)].parent_link)].parent_joint)
        path.push_back(ji);
      for (auto it = path.rbegin(); it != path.rend(); ++it) {
        support_joints_.push_back(*it);
        if (joints_[static_cast<size_t>(*it)].q_index >= 0) moving_joints_.push_back(*it);
      }
      support_offset_.push_back(static_cast<int>(support_joints_.size()));
      moving_offset_.push_back(static_cast<int>(moving_joints_.size()));
    }
  }

  template <class V>
  static int findByName(const V& v, const std::string& n) {
    for (size_t i = 0; i < v.size(); ++i)
      if (v[i].name == n) return static_cast<int>(i);
    return -1;
  }
  int require(int index, const char* what, const std::string& n) const {
    if (KINEGRAD_UNLIKELY(index < 0)) {
      std::vector<std::string> names;
      if (what[0] == 'l') {
        for (const auto& x : links_) names.push_back(x.name);
      } else if (what[0] == 'j') {
        for (const auto& x : joints_) names.push_back(x.name);
      } else {
        for (const auto& x : frames_) names.push_back(x.name);
      }
      KINEGRAD_THROW(LookupError, "model '", name_, "' has no ", what, " named '", n, "'",
                     detail::didYouMean(n, names));
    }
    return index;
  }

  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint<S>> joints_;
  std::vector<Frame<S>> frames_;
  std::vector<int> coordinate_joint_;
  Eigen::VectorXd lower_, upper_;
  // supportJoints(l) = support_joints_[support_offset_[l] .. support_offset_[l + 1]); the same for
  // the moving joints. Empty offsets: not stored (see kMaxStoredSupport).
  std::vector<int> support_offset_, support_joints_;
  std::vector<int> moving_offset_, moving_joints_;
};

}  // namespace kinegrad
