#include "hapticd/daemon/bag/wrist_poses.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hapticd/daemon/bag/reader.hpp"

namespace hapticd::daemon::bag {
namespace {

// The array sizes of hapticd_msgs.idl's HandState (kMaxSensors, kJoints, kPhalanges, kFingers).
constexpr int kSensors = 22, kJoints = 23, kPhalanges = 15, kFingers = 5;
constexpr std::size_t kJointNameMax = 31;  // string<31>

void skip_doubles(CdrIn& c, int n) {
  for (int i = 0; i < n; ++i)
    (void)c.get<double>();
}

}  // namespace

WristPoseRecord decode_hand_state_wrist(std::span<const std::uint8_t> cdr) {
  CdrIn c(cdr);
  WristPoseRecord r;
  r.seq = c.get<std::uint64_t>();
  (void)c.get<std::uint64_t>();  // sample_time_ns
  r.tick_time_ns = c.get<std::uint64_t>();
  (void)c.get<std::uint64_t>();       // publish_time_ns
  (void)c.get<std::uint8_t>();        // stale
  (void)c.get<std::uint8_t>();        // calibrated
  (void)c.get<std::uint8_t>();        // sensor_count
  skip_doubles(c, 2 * kSensors + 1);  // sensor and projected angles, projection distance
  (void)c.get<std::uint32_t>();       // active_constraints
  for (int i = 0; i < kJoints; ++i)
    c.skip_string(kJointNameMax);
  skip_doubles(c, kJoints + 7 * kPhalanges + 3 * kFingers);  // joints, capsules, fingertips
  for (auto& x : r.position_m)
    x = c.get<double>();
  double q[4];  // x y z w on the wire
  for (double& x : q)
    x = c.get<double>();
  r.orientation_wxyz = {q[3], q[0], q[1], q[2]};
  if (c.remaining() >= 8) {
    throw std::runtime_error("cdr: " + std::to_string(c.remaining()) +
                             " bytes after the message (not a HandState message?)");
  }
  return r;
}

std::vector<WristPoseRecord> read_wrist_poses(const std::filesystem::path& dir) {
  auto out = decode_topic(
      dir, "/hapticd/hand_state", "hapticd/msg/HandState",
      "record it with hapticd-record --topics hand_state", [](const StoredMessage& m) {
        WristPoseRecord r = decode_hand_state_wrist(m.data);
        double norm2 = 0.0;
        for (double x : r.orientation_wxyz)
          norm2 += x * x;
        const bool finite = std::all_of(r.position_m.begin(), r.position_m.end(),
                                        [](double x) { return std::isfinite(x); }) &&
                            std::isfinite(norm2);
        if (!finite || std::abs(norm2 - 1.0) > 1e-6) {
          throw std::runtime_error(
              "hand state seq " + std::to_string(r.seq) + ": wrist pose (" +
              std::to_string(r.position_m[0]) + ", " + std::to_string(r.position_m[1]) + ", " +
              std::to_string(r.position_m[2]) + ") |q|^2 = " + std::to_string(norm2) +
              ": not a finite position and unit quaternion");
        }
        return r;
      });
  std::stable_sort(out.begin(), out.end(), [](const WristPoseRecord& a, const WristPoseRecord& b) {
    return a.tick_time_ns != b.tick_time_ns ? a.tick_time_ns < b.tick_time_ns : a.seq < b.seq;
  });
  return out;
}

}  // namespace hapticd::daemon::bag
