#pragma once
// ModelBuilder: collects links, joints and frames in any order, validates the
// tree and produces an immutable Model. The URDF loader is a thin layer over
// it; tests, users and the built-in robots (robots/) build robots in code with it.
//
// Models never change after build(); withFrame / withFramePlacement return a
// new Model with one more frame or one frame moved (e.g. learned virtual links).

#include <Eigen/LU>
#include <array>
#include <cmath>
#include <map>
#include <type_traits>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "kinegrad/errors.hpp"
#include "kinegrad/kinematics/model.hpp"
#include "kinegrad/scalar.hpp"

namespace kinegrad {

/// A joint as the user describes it: link names instead of indices.
template <class S = double>
struct JointSpec {
  std::string name;
  JointType type = JointType::Fixed;
  std::string parent;
  std::string child;
  RigidTransform<S> parent_T_joint;
  Vector3<S> axis = Vector3<S>::UnitX();  // URDF's default axis; need not be unit
  bool has_position_limits = false;
  double lower = 0.0, upper = 0.0;
  double velocity_limit = std::numeric_limits<double>::infinity();
  double effort_limit = std::numeric_limits<double>::infinity();
  std::string mimic_of;   // empty: not a mimic joint
  double multiplier = 1.0;
  double offset = 0.0;
};

template <class S = double>
class ModelBuilder {
 public:
  /// `context` prefixes every error message (e.g. the URDF file name).
  explicit ModelBuilder(std::string robot_name, std::string context = "")
      : name_(std::move(robot_name)), context_(std::move(context)) {}

  ModelBuilder& addLink(const std::string& name) {
    check(!name.empty(), "a link has an empty name");
    check(link_index_.count(name) == 0, "duplicate link '", name, "'");
    link_index_[name] = static_cast<int>(links_.size());
    Link l;
    l.name = name;
    links_.push_back(std::move(l));
    return *this;
  }

  ModelBuilder& addJoint(const JointSpec<S>& spec) {
    check(!spec.name.empty(), "a joint has an empty name");
    check(spec_index_.emplace(spec.name, static_cast<int>(specs_.size())).second, "duplicate joint '", spec.name,
          "'");
    specs_.push_back(spec);
    return *this;
  }

  /// Convenience for code-built robots.
  ModelBuilder& addJoint(const std::string& name, JointType type, const std::string& parent,
                         const std::string& child, const RigidTransform<S>& parent_T_joint,
                         const Vector3<S>& axis = Vector3<S>::UnitZ(), double lower = 0.0, double upper = 0.0) {
    JointSpec<S> s;
    s.name = name;
    s.type = type;
    s.parent = parent;
    s.child = child;
    s.parent_T_joint = parent_T_joint;
    s.axis = axis;
    s.has_position_limits = (type == JointType::Revolute || type == JointType::Prismatic);
    s.lower = lower;
    s.upper = upper;
    return addJoint(s);
  }

  /// An extra frame rigidly attached to link `parent_link` (validated in build()).
  ModelBuilder& addFrame(const std::string& name, const std::string& parent_link, const RigidTransform<S>& link_T_frame) {
    frame_specs_.push_back(FrameSpec{name, parent_link, link_T_frame});
    return *this;
  }

  /// `model` with one more frame `frame_name` on link `parent_link`. Frame names
  /// are unique across links and frames.
  static Model<S> withFrame(const Model<S>& model, const std::string& frame_name, int parent_link,
                            const RigidTransform<S>& link_T_frame) {
    KINEGRAD_CHECK(parent_link >= 0 && parent_link < model.numLinks(), LookupError, "addFrame('", frame_name,
                   "'): parent link index ", parent_link, " out of range [0, ", model.numLinks(), ")");
    KINEGRAD_CHECK(!frame_name.empty(), ValueError, "addFrame: empty frame name");
    KINEGRAD_CHECK(model.findFrame(frame_name) < 0 && model.findLink(frame_name) < 0, ValueError, "addFrame: name '",
                   frame_name, "' is already used by a link or frame of model '", model.name(), "'");
    Model<S> out = model;
    out.frames_.push_back(Frame<S>{frame_name, parent_link, link_T_frame});
    return out;
  }

  /// `model` with frame `frame` placed at `link_T_frame` (e.g. learned virtual-link values).
  static Model<S> withFramePlacement(const Model<S>& model, int frame, const RigidTransform<S>& link_T_frame) {
    KINEGRAD_CHECK(frame >= 0 && frame < model.numFrames(), LookupError, "setFramePlacement: frame index ", frame,
                   " out of range [0, ", model.numFrames(), ")");
    Model<S> out = model;
    out.frames_[static_cast<size_t>(frame)].link_T_frame = link_T_frame;
    return out;
  }

  Model<S> build() const {
    check(!links_.empty(), "the robot has no links");
    const int nl = static_cast<int>(links_.size());
    std::vector<int> parent_spec(nl, -1);  // spec index of the joint whose child is link i
    std::vector<std::vector<int>> child_specs(nl);
    for (int k = 0; k < static_cast<int>(specs_.size()); ++k) {
      const JointSpec<S>& s = specs_[k];
      auto p = link_index_.find(s.parent);
      auto c = link_index_.find(s.child);
      check(!s.parent.empty() && p != link_index_.end(), "joint '", s.name, "' names a missing parent link '",
            s.parent, "'");
      check(!s.child.empty() && c != link_index_.end(), "joint '", s.name, "' names a missing child link '",
            s.child, "'");
      check(p->second != c->second, "joint '", s.name, "' connects link '", s.parent, "' to itself");
      if (parent_spec[c->second] >= 0)
        check(false, "link '", s.child, "' has two parents (joints '", specs_[parent_spec[c->second]].name, "' and '",
              s.name, "')");
      parent_spec[c->second] = k;
      child_specs[p->second].push_back(k);
      checkFinite(s);
    }
    std::vector<int> roots;
    for (int i = 0; i < nl; ++i)
      if (parent_spec[i] < 0) roots.push_back(i);
    check(!roots.empty(), "the joints form a cycle: every link has a parent");
    if (roots.size() > 1) {
      std::string names;
      for (size_t i = 0; i < roots.size() && i < 5; ++i) names += (i ? ", '" : "'") + links_[roots[i]].name + "'";
      check(false, "the robot has ", roots.size(), " root links (", names, "); a URDF must form one tree");
    }

    Model<S> m;
    m.name_ = name_;
    // Depth-first pre-order from the root, children in insertion order.
    std::vector<int> new_link_of(nl, -1);
    std::vector<int> joint_spec_order;
    std::vector<int> stack{roots[0]};
    std::vector<int> link_order;
    while (!stack.empty()) {
      const int l = stack.back();
      stack.pop_back();
      new_link_of[l] = static_cast<int>(link_order.size());
      link_order.push_back(l);
      if (parent_spec[l] >= 0) joint_spec_order.push_back(parent_spec[l]);
      for (auto it = child_specs[l].rbegin(); it != child_specs[l].rend(); ++it)
        stack.push_back(link_index_.at(specs_[*it].child));
    }
    check(static_cast<int>(link_order.size()) == nl, "the joints form a cycle (", nl - static_cast<int>(link_order.size()),
          " links are not reachable from root '", links_[roots[0]].name, "')");

    for (int l : link_order) {
      Link link = links_[l];
      link.child_joints.clear();
      link.parent_joint = -1;
      m.links_.push_back(std::move(link));
    }
    std::unordered_map<std::string, int> joint_index;
    for (int k : joint_spec_order) {
      const JointSpec<S>& s = specs_[k];
      Joint<S> j;
      j.name = s.name;
      j.type = s.type;
      j.parent_link = new_link_of[link_index_.at(s.parent)];
      j.child_link = new_link_of[link_index_.at(s.child)];
      j.parent_T_joint = s.parent_T_joint;
      classifyOriginRotation(j);
      j.velocity_limit = s.velocity_limit;
      j.effort_limit = s.effort_limit;
      if (j.isMoving()) {
        // Overflow-safe: hypot scales, so an axis of 1e200 normalises to a unit axis
        // instead of squaring to infinity.
        const double n = std::hypot(value(s.axis.x()), value(s.axis.y()), value(s.axis.z()));
        check(n > 1e-12 && std::isfinite(n), "joint '", s.name, "' has a zero axis (length at most 1e-12) or a non-finite one");
        j.axis = s.axis / S(n);
        j.axis_kind = axisKind(j.axis);
      } else {
        j.axis = Vector3<S>::UnitZ();
        j.axis_kind = AxisKind::Z;
      }
      if (s.type == JointType::Revolute || s.type == JointType::Prismatic) {
        check(s.has_position_limits, toString(s.type), " joint '", s.name, "' has no <limit> (lower/upper)");
        check(s.lower <= s.upper, "joint '", s.name, "' has lower limit ", s.lower, " > upper limit ", s.upper);
        j.has_position_limits = true;
        j.lower = s.lower;
        j.upper = s.upper;
      }
      const int ji = static_cast<int>(m.joints_.size());
      joint_index[s.name] = ji;
      m.links_[j.parent_link].child_joints.push_back(ji);
      m.links_[j.child_link].parent_joint = ji;
      m.joints_.push_back(std::move(j));
    }

    // Coordinates: independent moving joints in joint order.
    for (int ji = 0; ji < static_cast<int>(m.joints_.size()); ++ji) {
      Joint<S>& j = m.joints_[ji];
      if (j.isMoving() && specs_[specIndex(j.name)].mimic_of.empty()) {
        j.q_index = static_cast<int>(m.coordinate_joint_.size());
        m.coordinate_joint_.push_back(ji);
      }
    }
    // Mimic joints: follow the chain of masters to an independent joint,
    // composing value = m·master + o along the way; a cycle is an error. Every
    // joint on a walked chain is remembered, so long chains stay linear.
    struct Resolved {
      std::string master;
      double multiplier, offset;
    };
    std::unordered_map<std::string, Resolved> resolved;
    for (int ji = 0; ji < static_cast<int>(m.joints_.size()); ++ji) {
      Joint<S>& j = m.joints_[ji];
      const JointSpec<S>& s = specs_[specIndex(j.name)];
      if (s.mimic_of.empty()) continue;
      check(j.isMoving(), "fixed joint '", j.name, "' cannot mimic another joint");
      if (!resolved.count(j.name)) {
        std::vector<const JointSpec<S>*> path{&s};
        std::unordered_set<std::string> seen{j.name};
        Resolved base;
        for (;;) {
          const std::string& master = path.back()->mimic_of;
          auto it = joint_index.find(master);
          check(it != joint_index.end(), "mimic joint '", path.back()->name, "' refers to missing joint '", master,
                "'");
          auto done = resolved.find(master);
          if (done != resolved.end()) {
            base = done->second;
            break;
          }
          check(seen.insert(master).second, "mimic joints form a cycle through '", master, "'");
          const JointSpec<S>& ms = specs_[specIndex(master)];
          check(ms.type != JointType::Fixed, "mimic joint '", path.back()->name, "' follows fixed joint '", master,
                "'");
          if (ms.mimic_of.empty()) {
            base = Resolved{master, 1.0, 0.0};
            break;
          }
          path.push_back(&ms);
        }
        for (auto p = path.rbegin(); p != path.rend(); ++p) {
          base = Resolved{base.master, (*p)->multiplier * base.multiplier,
                          (*p)->multiplier * base.offset + (*p)->offset};
          resolved[(*p)->name] = base;
        }
      }
      const Resolved& r = resolved.at(j.name);
      j.mimic_of = r.master;
      j.q_index = m.joints_[joint_index.at(r.master)].q_index;
      j.multiplier = S(r.multiplier);
      j.offset = S(r.offset);
    }
    for (const FrameSpec& f : frame_specs_) {
      auto it = link_index_.find(f.parent_link);
      check(it != link_index_.end(), "frame '", f.name, "' names a missing parent link '", f.parent_link, "'");
      m = withFrame(m, f.name, new_link_of[it->second], f.link_T_frame);
    }
    const int nq = static_cast<int>(m.coordinate_joint_.size());
    m.lower_.resize(nq);
    m.upper_.resize(nq);
    for (int i = 0; i < nq; ++i) {
      const Joint<S>& j = m.joints_[m.coordinate_joint_[i]];
      m.lower_[i] = j.lower;
      m.upper_[i] = j.upper;
    }
    m.computeSupport();
    return m;
  }

 private:
  struct FrameSpec {
    std::string name;
    std::string parent_link;
    RigidTransform<S> link_T_frame;
  };

  template <class... Args>
  void check(bool cond, const Args&... args) const {
    if (!cond) KINEGRAD_THROW(FileError, context_.empty() ? "" : context_ + ": ", "robot '", name_, "': ", args...);
  }
  // Detects an identity or signed-permutation origin rotation (plain scalars
  // only: a dual rotation may carry derivatives). A rotation within 1e-14 of a
  // signed permutation is snapped to it exactly, so rpy = (π/2, 0, π) costs no
  // multiplications in FK; the change is below 1e-14 per entry (pi/2 written to
  // 14+ digits snaps; 12-13 digits, ~1e-13 off, stay general so FK agrees with
  // references that do not snap, such as KDL, to well below 1e-12).
  static void classifyOriginRotation(Joint<S>& j) {
    j.origin_rotation_kind = RotationKind::General;
    if constexpr (std::is_arithmetic<S>::value) {
      Matrix3<S>& R = j.parent_T_joint.R;
      std::array<signed char, 3> perm{{0, 1, 2}}, sign{{1, 1, 1}};
      for (int c = 0; c < 3; ++c) {
        int hits = 0;
        for (int r = 0; r < 3; ++r) {
          const double x = static_cast<double>(R(r, c));
          if (std::abs(std::abs(x) - 1.0) <= 1e-14) {
            ++hits;
            perm[c] = static_cast<signed char>(r);
            sign[c] = x > 0 ? 1 : -1;
          } else if (std::abs(x) > 1e-14) {
            return;
          }
        }
        if (hits != 1) return;
      }
      if (perm[0] == perm[1] || perm[0] == perm[2] || perm[1] == perm[2]) return;
      Matrix3<S> P = Matrix3<S>::Zero();
      for (int c = 0; c < 3; ++c) P(perm[c], c) = S(sign[c]);
      if (P.determinant() < S(0.5)) return;  // a reflection is not a rotation
      R = P;
      j.origin_perm = perm;
      j.origin_sign = sign;
      const bool identity = perm[0] == 0 && perm[1] == 1 && perm[2] == 2 && sign[0] > 0 && sign[1] > 0 && sign[2] > 0;
      j.origin_rotation_kind = identity ? RotationKind::Identity : RotationKind::SignedPermutation;
    }
  }
  static AxisKind axisKind(const Vector3<S>& a) {
    if (value(a.x()) == 1.0 && value(a.y()) == 0.0 && value(a.z()) == 0.0) return AxisKind::X;
    if (value(a.x()) == 0.0 && value(a.y()) == 1.0 && value(a.z()) == 0.0) return AxisKind::Y;
    if (value(a.x()) == 0.0 && value(a.y()) == 0.0 && value(a.z()) == 1.0) return AxisKind::Z;
    return AxisKind::General;
  }
  int specIndex(const std::string& n) const {
    auto it = spec_index_.find(n);
    return it == spec_index_.end() ? -1 : it->second;
  }
  void checkFinite(const JointSpec<S>& s) const {
    bool ok = std::isfinite(s.multiplier) && std::isfinite(s.offset) && !std::isnan(s.lower) && !std::isnan(s.upper);
    for (int r = 0; r < 3; ++r) {
      ok = ok && std::isfinite(value(s.parent_T_joint.t[r])) && std::isfinite(value(s.axis[r]));
      for (int c = 0; c < 3; ++c) ok = ok && std::isfinite(value(s.parent_T_joint.R(r, c)));
    }
    check(ok, "joint '", s.name, "' has a NaN or infinite number (origin, axis, limits or mimic)");
  }

  std::string name_;
  std::string context_;
  std::vector<Link> links_;
  std::unordered_map<std::string, int> link_index_;
  std::vector<JointSpec<S>> specs_;
  std::unordered_map<std::string, int> spec_index_;  // joint name -> index in specs_ (linear-time build)
  std::vector<FrameSpec> frame_specs_;
};

/// `model` with one more frame on `parent_link` (index or name): a new Model.
template <class S>
Model<S> withFrame(const Model<S>& model, const std::string& frame_name, int parent_link,
                   const RigidTransform<S>& link_T_frame) {
  return ModelBuilder<S>::withFrame(model, frame_name, parent_link, link_T_frame);
}
template <class S>
Model<S> withFrame(const Model<S>& model, const std::string& frame_name, const std::string& parent_link,
                   const RigidTransform<S>& link_T_frame) {
  return ModelBuilder<S>::withFrame(model, frame_name, model.linkIndex(parent_link), link_T_frame);
}

/// `model` with frame `frame` moved to `link_T_frame`: a new Model.
template <class S>
Model<S> withFramePlacement(const Model<S>& model, int frame, const RigidTransform<S>& link_T_frame) {
  return ModelBuilder<S>::withFramePlacement(model, frame, link_T_frame);
}
template <class S>
Model<S> withFramePlacement(const Model<S>& model, const std::string& frame, const RigidTransform<S>& link_T_frame) {
  return ModelBuilder<S>::withFramePlacement(model, model.frameIndex(frame), link_T_frame);
}

}  // namespace kinegrad
