#include "hapticd/hand_model/links.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

namespace hapticd::hand {
namespace {

using Vec3 = Eigen::Vector3d;
using Iso = Eigen::Isometry3d;

constexpr std::array<std::string_view, kFingerCount> kFingerNames = {"thumb", "index", "middle",
                                                                     "ring", "little"};
// The link of each segment (thumb: metacarpal, proximal, distal) and the fingertip.
constexpr std::array<std::string_view, kSegmentsPerFinger> kFingerSegments = {"proximal", "middle",
                                                                              "distal"};
constexpr std::array<std::string_view, kSegmentsPerFinger> kThumbSegments = {"metacarpal",
                                                                             "proximal", "distal"};

Iso translation(const Vec3& t) {
  Iso i = Iso::Identity();
  i.translation() = t;
  return i;
}

std::string fmt(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string xyz(const Vec3& v) {
  return fmt(v.x()) + " " + fmt(v.y()) + " " + fmt(v.z());
}

// URDF rpy (fixed axes X, Y, Z: R = Rz(yaw) * Ry(pitch) * Rx(roll)) of a rotation.
std::string rpy(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  double roll = 0.0;
  double yaw = 0.0;
  if (std::abs(std::cos(pitch)) > 1e-9) {
    roll = std::atan2(r(2, 1), r(2, 2));
    yaw = std::atan2(r(1, 0), r(0, 0));
  } else {
    yaw = std::atan2(-r(0, 1), r(1, 1));
  }
  return fmt(roll) + " " + fmt(pitch) + " " + fmt(yaw);
}

}  // namespace

std::string ros_name(std::string_view model_name, Side /*side*/) {
  // The model's names, unprefixed (a one-hand daemon's); with two hands ros_name_of_side and
  // side_prefixed give each name its side's prefix ("rh_", "lh_").
  return std::string(model_name);
}

std::string ros_name_of_side(std::string_view model_name, Side side) {
  return (side == Side::kLeft ? "lh_" : "rh_") + ros_name(model_name, side);
}

HandLinks hand_links(const HandGeometry& geometry) {
  HandLinks out;
  out.side = geometry.side;
  const Side h = geometry.side;
  // The chain is written for the right hand's geometry (a left geometry is mirrored back).
  const HandGeometry g = h == Side::kLeft ? geometry.mirrored() : geometry;
  // Built for the right hand, then mirrored (x -> -x) for the left: a translation's x negated, a
  // rotation R -> M R M and an axis a -> -M a (M = diag(-1, 1, 1)), which is the mirror image of
  // the right hand's chain, as forward_kinematics() mirrors its points.
  const bool left = h == Side::kLeft;
  const Eigen::Matrix3d m = Eigen::Vector3d(left ? -1.0 : 1.0, 1.0, 1.0).asDiagonal();
  auto add = [&](std::string_view name, int parent, std::string_view joint_name, LinkJointType type,
                 int joint, const Iso& origin, const Vec3& axis, double multiplier = 1.0) {
    HandLink l;
    l.name = ros_name(name, h);
    l.parent = parent;
    l.joint_name = joint_name.empty() ? std::string() : ros_name(joint_name, h);
    l.type = type;
    l.joint = joint;
    l.multiplier = multiplier;
    l.origin.linear() = m * origin.linear() * m;
    l.origin.translation() = m * origin.translation();
    l.axis = left ? Vec3(-(m * axis)) : axis;
    out.links.push_back(std::move(l));
    return static_cast<int>(out.links.size() - 1);
  };
  auto joint_id = [](Joint j) { return static_cast<int>(j); };
  const auto revolute = LinkJointType::kRevolute;

  const int wrist = add("wrist", -1, "", LinkJointType::kFixed, -1, Iso::Identity(), Vec3::UnitX());
  auto chain = [&](std::size_t f, int parent, Joint first_flexion, bool thumb) {
    const auto& seg = thumb ? kThumbSegments : kFingerSegments;
    const std::string finger(kFingerNames[f]);
    int link = parent;
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      const Iso origin =
          s == 0 ? Iso::Identity() : translation(Vec3(0.0, g.length_m[f][s - 1], 0.0));
      if (thumb && s == 0) {
        // The thumb's metacarpal: rolled about its long axis by the pronation + TM rotation.
        Iso o = Iso::Identity();
        o.linear() = Eigen::AngleAxisd(g.thumb_pronation_rad, Vec3::UnitY()).toRotationMatrix();
        link = add(finger + "_" + std::string(seg[s]), link, joint_name(Joint::kThumbTmRotation),
                   revolute, joint_id(Joint::kThumbTmRotation), o, Vec3::UnitY());
        out.joint_link[static_cast<std::size_t>(Joint::kThumbTmRotation)] =
            static_cast<std::size_t>(link);
      } else {
        const auto j = static_cast<Joint>(static_cast<int>(first_flexion) + static_cast<int>(s) -
                                          (thumb ? 1 : 0));
        link = add(finger + "_" + std::string(seg[s]), link, joint_name(j), revolute, joint_id(j),
                   origin, Vec3::UnitX());
        out.joint_link[static_cast<std::size_t>(j)] = static_cast<std::size_t>(link);
      }
      out.phalanx_link[phalanx_index(static_cast<Finger>(f), s)] = static_cast<std::size_t>(link);
    }
    const int tip = add(finger + "_tip", link, finger + "_tip_fixed", LinkJointType::kFixed, -1,
                        translation(Vec3(0.0, g.length_m[f][2], 0.0)), Vec3::UnitX());
    out.tip_link[f] = static_cast<std::size_t>(tip);
  };

  // Thumb: abduction about -z at the TM joint, then the column's roll, then MP and IP flexion.
  const int thumb_base =
      add("thumb_base", wrist, joint_name(Joint::kThumbIndexAbduction), revolute,
          joint_id(Joint::kThumbIndexAbduction), translation(g.base_m[0]), -Vec3::UnitZ());
  out.joint_link[static_cast<std::size_t>(Joint::kThumbIndexAbduction)] =
      static_cast<std::size_t>(thumb_base);
  chain(0, thumb_base, Joint::kThumbMpFlexion, true);

  // Fingers: the palm arch (ring and little: about the pivot line along y), abduction about z at
  // the MP joint outward from the middle finger, then MP, PIP and DIP flexion.
  constexpr std::array<Joint, 4> kAbduction = {Joint::kIndexMpAbduction, Joint::kMiddleMpAbduction,
                                               Joint::kRingMpAbduction, Joint::kLittleMpAbduction};
  const Vec3 pivot(g.palm_arch_pivot_m.x(), 0.0, 0.0);
  for (std::size_t f = 1; f < kFingerCount; ++f) {
    const std::string finger(kFingerNames[f]);
    int parent = wrist;
    Vec3 base = g.base_m[f];
    if (g.palm_arch_share[f] > 0.0) {
      const bool full = g.palm_arch_share[f] == 1.0;
      parent = add(finger + "_metacarpal", wrist,
                   full ? std::string(joint_name(Joint::kPalmArch)) : finger + "_palm_arch",
                   full ? revolute : LinkJointType::kMimic, joint_id(Joint::kPalmArch),
                   translation(pivot), Vec3::UnitY(), g.palm_arch_share[f]);
      if (full)
        out.joint_link[static_cast<std::size_t>(Joint::kPalmArch)] =
            static_cast<std::size_t>(parent);
      base -= pivot;
    }
    const Joint abd = kAbduction[f - 1];
    const double outward = f == 1 ? -1.0 : 1.0;
    const int knuckle = add(finger + "_knuckle", parent, joint_name(abd), revolute, joint_id(abd),
                            translation(base), Vec3(0.0, 0.0, outward));
    out.joint_link[static_cast<std::size_t>(abd)] = static_cast<std::size_t>(knuckle);
    chain(f, knuckle, static_cast<Joint>(static_cast<int>(abd) + 1), false);
  }

  // The glove's wrist pitch and yaw do not pose the hand (the CyberForce does): they pose the
  // forearm relative to it (hand = forearm * yaw * pitch, so forearm = hand * pitch^-1 * yaw^-1).
  const int pitch = add("forearm_pitch", wrist, joint_name(Joint::kWristPitch), revolute,
                        joint_id(Joint::kWristPitch), Iso::Identity(), -Vec3::UnitX());
  out.joint_link[static_cast<std::size_t>(Joint::kWristPitch)] = static_cast<std::size_t>(pitch);
  const int yaw = add("forearm", pitch, joint_name(Joint::kWristYaw), revolute,
                      joint_id(Joint::kWristYaw), Iso::Identity(), -Vec3::UnitZ());
  out.joint_link[static_cast<std::size_t>(Joint::kWristYaw)] = static_cast<std::size_t>(yaw);
  return out;
}

Eigen::Isometry3d link_local(const HandLink& link, const JointAngles& joints) noexcept {
  if (link.type == LinkJointType::kFixed || link.joint < 0 ||
      static_cast<std::size_t>(link.joint) >= kJointCount)
    return link.origin;
  double q = joints[static_cast<std::size_t>(link.joint)];
  if (!std::isfinite(q)) q = 0.0;
  Iso t = link.origin;
  t.rotate(Eigen::AngleAxisd(link.multiplier * q, link.axis));
  return t;
}

bool link_poses(const HandLinks& links, const JointAngles& joints,
                std::span<Eigen::Isometry3d> out) noexcept {
  if (out.size() != links.links.size()) return false;
  for (std::size_t i = 0; i < links.links.size(); ++i) {
    const HandLink& l = links.links[i];
    const Iso local = link_local(l, joints);
    if (l.parent < 0 || static_cast<std::size_t>(l.parent) >= i) {
      out[i] = local;
    } else {
      out[i] = out[static_cast<std::size_t>(l.parent)] * local;
    }
  }
  return true;
}

namespace {

constexpr std::string_view kUrdfSkin =
    "  <material name=\"skin\"><color rgba=\"0.87 0.72 0.6 1\"/></material>\n";

std::string urdf_head(std::string_view robot_name) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"" + std::string(robot_name) + "\">\n" +
         std::string(kUrdfSkin);
}

// One hand's <link> and <joint> elements, appended to x.
void append_urdf_hand(std::string& x, const HandLinks& links, const HandGeometry& g,
                      const JointLimits& limits) {
  // Which phalanx (if any) each link carries.
  std::vector<int> phalanx(links.links.size(), -1);
  for (std::size_t p = 0; p < kPhalanxCount; ++p)
    phalanx[links.phalanx_link[p]] = static_cast<int>(p);
  for (std::size_t i = 0; i < links.links.size(); ++i) {
    const HandLink& l = links.links[i];
    x += "  <link name=\"" + l.name + "\">";
    if (phalanx[i] >= 0) {
      const auto p = static_cast<std::size_t>(phalanx[i]);
      const double len = g.length_m[p / kSegmentsPerFinger][p % kSegmentsPerFinger];
      const double r = g.radius_m[p / kSegmentsPerFinger][p % kSegmentsPerFinger];
      // The capsule: a cylinder along the link's +y (a URDF cylinder runs along its z) and a
      // sphere at each end.
      x += "\n    <visual><origin xyz=\"0 " + fmt(len / 2) + " 0\" rpy=\"" +
           fmt(-std::numbers::pi / 2) + " 0 0\"/><geometry><cylinder radius=\"" + fmt(r) +
           "\" length=\"" + fmt(len) + "\"/></geometry><material name=\"skin\"/></visual>";
      x += "\n    <visual><geometry><sphere radius=\"" + fmt(r) +
           "\"/></geometry><material name=\"skin\"/></visual>";
      x += "\n    <visual><origin xyz=\"0 " + fmt(len) + " 0\"/><geometry><sphere radius=\"" +
           fmt(r) + "\"/></geometry><material name=\"skin\"/></visual>\n  ";
    } else if (i == 0) {
      // The palm: a slab from the wrist to the knuckles, as wide as the hand.
      const double knuckles = g.base_m[2].y();
      x += "\n    <visual><origin xyz=\"0 " + fmt(knuckles / 2) + " 0\"/><geometry><box size=\"" +
           fmt(g.hand_breadth_m) + " " + fmt(knuckles) + " " + fmt(0.3 * g.hand_breadth_m) +
           "\"/></geometry><material name=\"skin\"/></visual>\n  ";
    }
    x += "</link>\n";
  }
  for (std::size_t i = 1; i < links.links.size(); ++i) {
    const HandLink& l = links.links[i];
    const HandLink& parent = links.links[static_cast<std::size_t>(l.parent)];
    std::string type = "fixed";
    std::string limit;
    std::string mimic;
    if (l.type != LinkJointType::kFixed) {
      auto [lo, hi] = limits[static_cast<std::size_t>(l.joint)];
      if (std::isnan(lo) || std::isnan(hi) || lo > hi)
        throw std::invalid_argument("urdf: joint '" + l.joint_name + "': limits " + fmt(lo) + ".." +
                                    fmt(hi) + " rad are not a range");
      lo *= l.multiplier;
      hi *= l.multiplier;
      if (std::isinf(lo) || std::isinf(hi)) {
        type = "continuous";
      } else {
        type = "revolute";
        // effort and velocity are required by the format; the glove measures, it does not drive.
        limit = "<limit lower=\"" + fmt(lo) + "\" upper=\"" + fmt(hi) +
                "\" effort=\"0\" velocity=\"20\"/>";
      }
      if (l.type == LinkJointType::kMimic) {
        mimic = "<mimic joint=\"" +
                links.links[links.joint_link[static_cast<std::size_t>(l.joint)]].joint_name +
                "\" multiplier=\"" + fmt(l.multiplier) + "\" offset=\"0\"/>";
      }
    }
    x += "  <joint name=\"" + l.joint_name + "\" type=\"" + type + "\"><parent link=\"" +
         parent.name + "\"/><child link=\"" + l.name + "\"/><origin xyz=\"" +
         xyz(l.origin.translation()) + "\" rpy=\"" + rpy(l.origin.linear()) + "\"/>";
    if (type != "fixed") x += "<axis xyz=\"" + xyz(l.axis) + "\"/>" + limit + mimic;
    x += "</joint>\n";
  }
}

}  // namespace

std::string urdf(const HandLinks& links, const HandGeometry& g, const JointLimits& limits,
                 std::string_view robot_name) {
  std::string x = urdf_head(robot_name);
  append_urdf_hand(x, links, g, limits);
  x += "</robot>\n";
  return x;
}

HandLinks side_prefixed(HandLinks links) {
  for (HandLink& l : links.links) {
    l.name = ros_name_of_side(l.name, links.side);
    if (!l.joint_name.empty()) l.joint_name = ros_name_of_side(l.joint_name, links.side);
  }
  return links;
}

std::string urdf_two_hands(std::span<const UrdfHand, 2> hands, std::string_view root_link,
                           std::string_view robot_name) {
  if (hands[0].links->links.empty() || hands[1].links->links.empty())
    throw std::invalid_argument("urdf: a hand of the two has no links");
  if (hands[0].links->links[0].name == hands[1].links->links[0].name)
    throw std::invalid_argument("urdf: both hands' wrists are named '" +
                                hands[0].links->links[0].name + "' (side_prefixed names them)");
  std::string x = urdf_head(robot_name);
  x += "  <link name=\"" + std::string(root_link) + "\"/>\n";
  for (const UrdfHand& h : hands) {
    append_urdf_hand(x, *h.links, *h.geometry, *h.limits);
    // The wrist moves freely in the root frame: its pose is the CyberForce's (rt/tf).
    const std::string& wrist = h.links->links[0].name;
    x += "  <joint name=\"" + wrist + "_floating\" type=\"floating\"><parent link=\"" +
         std::string(root_link) + "\"/><child link=\"" + wrist + "\"/></joint>\n";
  }
  x += "</robot>\n";
  return x;
}

}  // namespace hapticd::hand
