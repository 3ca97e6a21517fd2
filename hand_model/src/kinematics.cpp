#include "hapticd/hand_model/kinematics.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hapticd::hand {
namespace {

// Segment lengths as fractions of hand length: Buchholz, Armstrong & Goldstein (1992),
// "Anthropometric data for describing the kinematics of the human hand", Ergonomics 35(3),
// 261-273, table of segment-length coefficients. Fingers: metacarpal (to the MP joint),
// proximal, middle, distal; thumb: wrist to TM, metacarpal, proximal, distal.
constexpr double kThumbWristToTm = 0.118;
constexpr std::array<std::array<double, 4>, kFingerCount> kLengthPerHandLength = {{
    {kThumbWristToTm, 0.251, 0.196, 0.158},  // thumb
    {0.463, 0.245, 0.143, 0.097},            // index
    {0.446, 0.266, 0.170, 0.108},            // middle
    {0.421, 0.244, 0.165, 0.107},            // ring
    {0.414, 0.204, 0.117, 0.093},            // little
}};

// This project's assumptions (not from the paper or Buchholz): radio-ulnar position of the base
// joints and segment radii as fractions of hand breadth.
constexpr std::array<double, kFingerCount> kBaseXPerBreadth = {0.45, 0.25, 0.0, -0.22, -0.42};
constexpr std::array<std::array<double, kSegmentsPerFinger>, kFingerCount> kRadiusPerBreadth = {{
    {0.120, 0.115, 0.105},  // thumb: metacarpal, proximal, distal
    {0.105, 0.095, 0.085},
    {0.105, 0.095, 0.085},
    {0.100, 0.090, 0.080},
    {0.090, 0.080, 0.072},
}};
constexpr double kThumbPronationRad = -std::numbers::pi / 2.0;

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

Mat3 rot(const Vec3& axis, double a) {
  return Eigen::AngleAxisd(a, axis).toRotationMatrix();
}

/// Reflection across the sagittal plane x = 0: a position or direction.
Vec3 mirror_vector(const Vec3& v) {
  return {-v.x(), v.y(), v.z()};
}
/// The same reflection of an axis of rotation (a pseudovector: -M a).
Vec3 mirror_axis(const Vec3& a) {
  return {a.x(), -a.y(), -a.z()};
}

}  // namespace

HandGeometry HandGeometry::from_hand_size(double hand_length_m, double hand_breadth_m, Side side) {
  if (!std::isfinite(hand_length_m) || hand_length_m < 0.10 || hand_length_m > 0.30)
    throw std::invalid_argument("hand_length_m = " + std::to_string(hand_length_m) +
                                ": expected 0.10..0.30 m");
  if (!std::isfinite(hand_breadth_m) || hand_breadth_m < 0.05 || hand_breadth_m > 0.15)
    throw std::invalid_argument("hand_breadth_m = " + std::to_string(hand_breadth_m) +
                                ": expected 0.05..0.15 m");
  HandGeometry g;
  g.hand_length_m = hand_length_m;
  g.hand_breadth_m = hand_breadth_m;
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      g.length_m[f][s] = kLengthPerHandLength[f][s + 1] * hand_length_m;
      g.radius_m[f][s] = kRadiusPerBreadth[f][s] * hand_breadth_m;
    }
    g.base_m[f] =
        Vec3(kBaseXPerBreadth[f] * hand_breadth_m, kLengthPerHandLength[f][0] * hand_length_m, 0.0);
  }
  g.palm_arch_pivot_m = Vec3(0.5 * (g.base_m[2].x() + g.base_m[3].x()), 0.0, 0.0);
  g.thumb_pronation_rad = kThumbPronationRad;
  // The defaults of JointAxes, segment_direction, dorsal_direction and palm_arch_share are the
  // right hand's.
  return side == Side::kLeft ? g.mirrored() : g;
}

HandGeometry HandGeometry::mirrored() const {
  HandGeometry m = *this;
  m.side = other_side(side);
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    m.base_m[f] = mirror_vector(base_m[f]);
    m.axes.finger_abduction[f] = mirror_axis(axes.finger_abduction[f]);
  }
  m.segment_direction = mirror_vector(segment_direction);
  m.dorsal_direction = mirror_vector(dorsal_direction);
  m.palm_arch_pivot_m = mirror_vector(palm_arch_pivot_m);
  m.axes.flexion = mirror_axis(axes.flexion);
  m.axes.thumb_abduction = mirror_axis(axes.thumb_abduction);
  m.axes.thumb_roll = mirror_axis(axes.thumb_roll);
  m.axes.palm_arch = mirror_axis(axes.palm_arch);
  return m;
}

bool forward_kinematics(const HandGeometry& g, const JointAngles& joints,
                        const Eigen::Isometry3d& wrist_in_world, HandPose& pose) noexcept {
  bool finite = true;
  auto q = [&](Joint j) {
    const double v = joints[static_cast<std::size_t>(j)];
    if (std::isfinite(v)) return v;
    finite = false;
    return 0.0;
  };
  const double arch = q(Joint::kPalmArch);
  const JointAxes& ax = g.axes;

  auto emit = [&](std::size_t finger, std::size_t seg, const Vec3& a, const Vec3& b) {
    Capsule& c = pose.phalanges_wrist[finger * kSegmentsPerFinger + seg];
    c.a_m = a;
    c.b_m = b;
    c.radius_m = g.radius_m[finger][seg];
  };

  // Thumb: abduction at the TM joint, then the column's roll (pronation + TM rotation) about its
  // long axis, then MP and IP flexion.
  {
    Mat3 r = rot(ax.thumb_abduction, q(Joint::kThumbIndexAbduction)) *
             rot(ax.thumb_roll, g.thumb_pronation_rad + q(Joint::kThumbTmRotation));
    Vec3 p = g.base_m[0];
    const double flex[3] = {0.0, q(Joint::kThumbMpFlexion), q(Joint::kThumbIpFlexion)};
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      r = r * rot(ax.flexion, flex[s]);
      const Vec3 next = p + r * (g.length_m[0][s] * g.segment_direction);
      emit(0, s, p, next);
      p = next;
    }
    pose.fingertip_dorsal_wrist[0] = r * g.dorsal_direction;
  }
  // Fingers: palm arch roll about the pivot line, abduction at the MP joint (outward from the
  // middle finger), then MP, PIP and DIP flexion.
  constexpr std::array<Joint, 4> kFirst = {Joint::kIndexMpAbduction, Joint::kMiddleMpAbduction,
                                           Joint::kRingMpAbduction, Joint::kLittleMpAbduction};
  for (std::size_t f = 1; f < kFingerCount; ++f) {
    const auto first = static_cast<std::size_t>(kFirst[f - 1]);
    const Mat3 arch_r = rot(ax.palm_arch, g.palm_arch_share[f] * arch);
    const Vec3& pivot = g.palm_arch_pivot_m;
    Vec3 p = pivot + arch_r * (g.base_m[f] - pivot);
    Mat3 r = arch_r * rot(ax.finger_abduction[f], q(static_cast<Joint>(first)));
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      r = r * rot(ax.flexion, q(static_cast<Joint>(first + 1 + s)));
      const Vec3 next = p + r * (g.length_m[f][s] * g.segment_direction);
      emit(f, s, p, next);
      p = next;
    }
    pose.fingertip_dorsal_wrist[f] = r * g.dorsal_direction;
  }
  for (std::size_t i = 0; i < kPhalanxCount; ++i) {
    const Capsule& w = pose.phalanges_wrist[i];
    Capsule& o = pose.phalanges_world[i];
    o.a_m = wrist_in_world * w.a_m;
    o.b_m = wrist_in_world * w.b_m;
    o.radius_m = w.radius_m;
  }
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    pose.fingertips_wrist_m[f] = pose.phalanges_wrist[f * kSegmentsPerFinger + 2].b_m;
    pose.fingertips_world_m[f] = pose.phalanges_world[f * kSegmentsPerFinger + 2].b_m;
    pose.fingertip_dorsal_world[f] = wrist_in_world.linear() * pose.fingertip_dorsal_wrist[f];
  }
  return finite;
}

}  // namespace hapticd::hand
