// What RViz2 reads with nothing else running: the hand's TF (rt/tf, rt/tf_static) from the link
// tree, and the markers (rt/hapticd/markers: fingertips, proxies, contacts and normals, force and
// tension arrows; rt/hapticd/scene_markers: the scene's meshes). Publisher-thread code: the TF
// and marker samples are preallocated at construction and filled in place (no allocation per
// write); the scene markers are built on the control thread with the scene.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "hapticd/daemon/dds/publisher.hpp"
#include "hapticd/daemon/dds/samples.hpp"
#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::daemon::dds {

/// rt/tf and rt/tf_static of one hand.
class TfViews {
 public:
  /// Checks that the links' joints are `joint_names` (DdsError naming the first that is not)
  /// and lays out the messages. `links` and `world` must outlive this.
  TfViews(const hand::HandLinks& links, const std::array<std::string, kJoints>& joint_names,
          const std::string& world);
  TfViews(const TfViews&) = delete;
  TfViews& operator=(const TfViews&) = delete;

  /// The fixed links (one message, as tf2's static broadcaster sends them).
  RosTfMsg& fixed(builtin_interfaces_msg_dds__Time_ stamp) noexcept;
  /// world -> wrist from the wrist pose, then every moving link from the joint angles.
  RosTfMsg& moving(const HandStateSample& hand, builtin_interfaces_msg_dds__Time_ stamp) noexcept;
  /// Each link's frame in the world for `hand` (after moving()).
  [[nodiscard]] const std::vector<Eigen::Isometry3d>& world_poses() const noexcept {
    return world_;
  }

 private:
  const hand::HandLinks& links_;
  const std::string& world_frame_;
  std::vector<std::size_t> fixed_links_, moving_links_;
  std::vector<RosTransformStampedMsg> fixed_tf_, moving_tf_;
  RosTfMsg fixed_msg_{}, moving_msg_{};
  hand::JointAngles joints_{};
  std::vector<Eigen::Isometry3d> wrist_, world_;
};

/// rt/hapticd/markers: a fixed set of markers in the world frame.
class MarkerViews {
 public:
  static constexpr std::size_t kMarkers = 5 + kFingers;
  explicit MarkerViews(const std::string& world);
  MarkerViews(const MarkerViews&) = delete;
  MarkerViews& operator=(const MarkerViews&) = delete;

  /// The latest contacts, hand and force; `dorsal_world` the back of each distal phalanx (the
  /// direction the CyberGrasp's tendon pulls), unit, world frame.
  RosMarkerArrayMsg& fill(const ContactsSample& contacts, const HandStateSample& hand,
                          const ForceCommandSample& force, const std::array<Vec3, kFingers>& dorsal,
                          builtin_interfaces_msg_dds__Time_ stamp) noexcept;

  /// Metres of arrow per newton.
  static constexpr double kArrowMPerN = 0.02;

 private:
  std::array<RosMarkerMsg, kMarkers> markers_{};
  // Points of each marker (fingertips, proxies, contacts: 5; normals: 10; arrows: 2 each).
  std::array<std::array<geometry_msgs_msg_dds__Point_, 2 * kFingers>, kMarkers> points_{};
  RosMarkerArrayMsg msg_{};
  char empty_[1] = {0};
};

/// The scene's meshes as TRIANGLE_LIST markers (ns "scene", id = object id, pose = the object's,
/// one point per triangle corner, the object's display colour), plus a DELETEALL first so a new
/// scene replaces the old one in RViz. `storage` keeps what the message points into.
struct SceneMarkers {
  std::vector<RosMarkerMsg> markers;
  std::vector<std::vector<geometry_msgs_msg_dds__Point_>> points;
  RosMarkerArrayMsg msg{};
  std::string world, ns = "scene", empty;
};
/// Fills `out` from the scene (control thread; allocates).
void scene_markers(const SceneDescription& scene, const std::string& world,
                   builtin_interfaces_msg_dds__Time_ stamp, SceneMarkers& out);

}  // namespace hapticd::daemon::dds
