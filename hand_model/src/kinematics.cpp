#include "hapticd/hand_model/kinematics.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "palm_arch.hpp"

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
using detail::kArchShare;

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

Mat3 rot_x(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix();
}
Mat3 rot_y(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix();
}
Mat3 rot_z(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
}

}  // namespace

HandGeometry HandGeometry::from_hand_size(double hand_length_m, double hand_breadth_m,
                                          Handedness handedness) {
  if (!std::isfinite(hand_length_m) || hand_length_m < 0.10 || hand_length_m > 0.30)
    throw std::invalid_argument("hand_length_m = " + std::to_string(hand_length_m) +
                                ": expected 0.10..0.30 m");
  if (!std::isfinite(hand_breadth_m) || hand_breadth_m < 0.05 || hand_breadth_m > 0.15)
    throw std::invalid_argument("hand_breadth_m = " + std::to_string(hand_breadth_m) +
                                ": expected 0.05..0.15 m");
  HandGeometry g;
  g.hand_length_m = hand_length_m;
  g.hand_breadth_m = hand_breadth_m;
  g.handedness = handedness;
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      g.length_m[f][s] = kLengthPerHandLength[f][s + 1] * hand_length_m;
      g.radius_m[f][s] = kRadiusPerBreadth[f][s] * hand_breadth_m;
    }
    g.base_m[f] =
        Vec3(kBaseXPerBreadth[f] * hand_breadth_m, kLengthPerHandLength[f][0] * hand_length_m, 0.0);
  }
  g.palm_arch_pivot_x_m = 0.5 * (g.base_m[2].x() + g.base_m[3].x());
  g.thumb_pronation_rad = kThumbPronationRad;
  return g;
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
  const double mirror = g.handedness == Handedness::kLeft ? -1.0 : 1.0;

  // The distal segment's frame: local -z is the back of the finger (flexion turns +y toward +z).
  auto dorsal = [&](std::size_t finger, const Mat3& distal) {
    const Vec3 d = distal * Vec3(0.0, 0.0, -1.0);
    pose.fingertip_dorsal_wrist[finger] = Vec3(mirror * d.x(), d.y(), d.z());
  };
  auto emit = [&](std::size_t finger, std::size_t seg, const Vec3& a, const Vec3& b) {
    Capsule& c = pose.phalanges_wrist[finger * kSegmentsPerFinger + seg];
    c.a_m = Vec3(mirror * a.x(), a.y(), a.z());
    c.b_m = Vec3(mirror * b.x(), b.y(), b.z());
    c.radius_m = g.radius_m[finger][seg];
  };

  // Thumb: abduction about -z at the TM joint, then the column's roll (pronation + TM rotation)
  // about its long axis, then MP and IP flexion about the local x axis.
  {
    Mat3 r = rot_z(-q(Joint::kThumbIndexAbduction)) *
             rot_y(g.thumb_pronation_rad + q(Joint::kThumbTmRotation));
    Vec3 p = g.base_m[0];
    const double flex[3] = {0.0, q(Joint::kThumbMpFlexion), q(Joint::kThumbIpFlexion)};
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      r = r * rot_x(flex[s]);
      const Vec3 next = p + r * Vec3(0.0, g.length_m[0][s], 0.0);
      emit(0, s, p, next);
      p = next;
    }
    dorsal(0, r);
  }
  // Fingers: palm arch roll about the pivot line, abduction about z at the MP joint (outward from
  // the middle finger), then MP, PIP and DIP flexion about the local x axis.
  constexpr std::array<Joint, 4> kFirst = {Joint::kIndexMpAbduction, Joint::kMiddleMpAbduction,
                                           Joint::kRingMpAbduction, Joint::kLittleMpAbduction};
  for (std::size_t f = 1; f < kFingerCount; ++f) {
    const auto first = static_cast<std::size_t>(kFirst[f - 1]);
    const double abduction = q(static_cast<Joint>(first));
    const double outward_sign = f == 1 ? -1.0 : 1.0;  // index: radial (+x); ring, little: -x
    const Mat3 arch_r = rot_y(kArchShare[f] * arch);
    const Vec3 pivot(g.palm_arch_pivot_x_m, 0.0, 0.0);
    Vec3 p = pivot + arch_r * (g.base_m[f] - pivot);
    Mat3 r = arch_r * rot_z(outward_sign * abduction);
    for (std::size_t s = 0; s < kSegmentsPerFinger; ++s) {
      r = r * rot_x(q(static_cast<Joint>(first + 1 + s)));
      const Vec3 next = p + r * Vec3(0.0, g.length_m[f][s], 0.0);
      emit(f, s, p, next);
      p = next;
    }
    dorsal(f, r);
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
