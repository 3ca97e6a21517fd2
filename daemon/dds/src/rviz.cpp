#include "rviz.hpp"

#include <cmath>

#include "convert.hpp"

namespace hapticd::daemon::dds {
namespace {

// visualization_msgs/Marker constants.
constexpr std::int32_t kArrow = 0;
constexpr std::int32_t kLineList = 5;
constexpr std::int32_t kSphereList = 7;
constexpr std::int32_t kTriangleList = 11;
constexpr std::int32_t kAdd = 0;
constexpr std::int32_t kDelete = 2;
constexpr std::int32_t kDeleteAll = 3;

char* chars(const std::string& s) {
  return const_cast<char*>(s.c_str());
}

void set_transform(const Eigen::Isometry3d& t, geometry_msgs_msg_dds__Transform_& out) noexcept {
  const Eigen::Quaterniond q(t.linear());
  out.translation = {t.translation().x(), t.translation().y(), t.translation().z()};
  out.rotation = {q.x(), q.y(), q.z(), q.w()};
}

geometry_msgs_msg_dds__Point_ point(const Vec3& v) noexcept {
  return {v[0], v[1], v[2]};
}

}  // namespace

TfViews::TfViews(const hand::HandLinks& links, const std::array<std::string, kJoints>& joint_names,
                 const std::string& world)
    : links_(links), world_frame_(world) {
  static_assert(kJoints == hand::kJointCount);
  if (links.links.empty()) throw DdsError("dds tf: the hand has no links");
  for (std::size_t j = 0; j < kJoints; ++j) {
    const hand::HandLink& l = links.links[links.joint_link[j]];
    if (l.joint_name != joint_names[j]) {
      throw DdsError("dds tf: joint " + std::to_string(j) + " is '" + joint_names[j] +
                     "' in joint_states but '" + l.joint_name + "' in the link tree");
    }
  }
  for (std::size_t i = 1; i < links.links.size(); ++i) {
    (links.links[i].type == hand::LinkJointType::kFixed ? fixed_links_ : moving_links_)
        .push_back(i);
  }
  const auto layout = [&](const std::vector<std::size_t>& which,
                          std::vector<RosTransformStampedMsg>& tf, std::size_t first) {
    tf.assign(which.size() + first, RosTransformStampedMsg{});
    for (std::size_t k = 0; k < which.size(); ++k) {
      const hand::HandLink& l = links.links[which[k]];
      RosTransformStampedMsg& t = tf[k + first];
      t.header.frame_id = chars(links.links[static_cast<std::size_t>(l.parent)].name);
      t.child_frame_id = chars(l.name);
      set_transform(l.origin, t.transform);
    }
  };
  layout(fixed_links_, fixed_tf_, 0);
  layout(moving_links_, moving_tf_, 1);
  moving_tf_[0].header.frame_id = chars(world_frame_);
  moving_tf_[0].child_frame_id = chars(links.links[0].name);
  moving_tf_[0].transform.rotation.w = 1.0;
  fixed_msg_.transforms = {static_cast<std::uint32_t>(fixed_tf_.size()),
                           static_cast<std::uint32_t>(fixed_tf_.size()), fixed_tf_.data(), false};
  moving_msg_.transforms = {static_cast<std::uint32_t>(moving_tf_.size()),
                            static_cast<std::uint32_t>(moving_tf_.size()), moving_tf_.data(),
                            false};
  wrist_.assign(links.links.size(), Eigen::Isometry3d::Identity());
  world_.assign(links.links.size(), Eigen::Isometry3d::Identity());
}

RosTfMsg& TfViews::fixed(builtin_interfaces_msg_dds__Time_ stamp) noexcept {
  for (auto& t : fixed_tf_)
    t.header.stamp = stamp;
  return fixed_msg_;
}

RosTfMsg& TfViews::moving(const HandStateSample& hand,
                          builtin_interfaces_msg_dds__Time_ stamp) noexcept {
  std::copy(hand.joint_angles_rad.begin(), hand.joint_angles_rad.end(), joints_.begin());
  Eigen::Isometry3d wrist = Eigen::Isometry3d::Identity();
  const auto& q = hand.wrist_orientation_xyzw;
  Eigen::Quaterniond rot(q[3], q[0], q[1], q[2]);
  if (!(std::isfinite(rot.norm()) && rot.norm() > 1e-9)) rot = Eigen::Quaterniond::Identity();
  wrist.linear() = rot.normalized().toRotationMatrix();
  const Eigen::Vector3d p(hand.wrist_position_m[0], hand.wrist_position_m[1],
                          hand.wrist_position_m[2]);
  wrist.translation() = p.allFinite() ? p : Eigen::Vector3d::Zero();
  for (auto& t : moving_tf_)
    t.header.stamp = stamp;
  set_transform(wrist, moving_tf_[0].transform);
  for (std::size_t k = 0; k < moving_links_.size(); ++k) {
    set_transform(hand::link_local(links_.links[moving_links_[k]], joints_),
                  moving_tf_[k + 1].transform);
  }
  (void)hand::link_poses(links_, joints_, wrist_);
  for (std::size_t i = 0; i < wrist_.size(); ++i)
    world_[i] = wrist * wrist_[i];
  return moving_msg_;
}

MarkerViews::MarkerViews(const std::string& world) {
  static const std::array<const char*, 4> kNs = {"fingertips", "proxies", "contacts", "normals"};
  for (std::size_t i = 0; i < kMarkers; ++i) {
    RosMarkerMsg& m = markers_[i];
    m.header.frame_id = chars(world);
    m.ns = const_cast<char*>(i < 4 ? kNs[i] : i == 4 ? "wrist_force" : "finger_tension");
    m.id = static_cast<std::int32_t>(i);
    m.action = kAdd;
    m.pose.orientation.w = 1.0;
    m.texture_resource = empty_;
    m.texture.header.frame_id = empty_;
    m.texture.format = empty_;
    m.text = empty_;
    m.mesh_resource = empty_;
    m.mesh_file.filename = empty_;
    m.points = {0, static_cast<std::uint32_t>(points_[i].size()), points_[i].data(), false};
  }
  const auto colour = [](RosMarkerMsg& m, float r, float g, float b) { m.color = {r, g, b, 1.0F}; };
  markers_[0].type = kSphereList;  // the tracked fingertips
  markers_[0].scale = {0.012, 0.012, 0.012};
  colour(markers_[0], 0.2F, 0.5F, 1.0F);
  markers_[1].type = kSphereList;  // the god-object proxies
  markers_[1].scale = {0.012, 0.012, 0.012};
  colour(markers_[1], 1.0F, 0.6F, 0.1F);
  markers_[2].type = kSphereList;  // contact points
  markers_[2].scale = {0.008, 0.008, 0.008};
  colour(markers_[2], 1.0F, 0.1F, 0.1F);
  markers_[3].type = kLineList;  // contact normals, 3 cm
  markers_[3].scale = {0.002, 0.0, 0.0};
  colour(markers_[3], 1.0F, 1.0F, 0.2F);
  for (std::size_t i = 4; i < kMarkers; ++i) {
    markers_[i].type = kArrow;  // start and end points: shaft, head diameters
    markers_[i].scale = {0.004, 0.008, 0.0};
    colour(markers_[i], i == 4 ? 0.9F : 0.1F, i == 4 ? 0.2F : 0.9F, i == 4 ? 0.9F : 0.3F);
  }
  msg_.markers = {kMarkers, kMarkers, markers_.data(), false};
}

RosMarkerArrayMsg& MarkerViews::fill(const ContactsSample& contacts, const HandStateSample& hand,
                                     const ForceCommandSample& force,
                                     const std::array<Vec3, kFingers>& dorsal,
                                     builtin_interfaces_msg_dds__Time_ stamp) noexcept {
  std::uint32_t in_contact = 0;
  for (std::size_t f = 0; f < kFingers; ++f) {
    points_[0][f] = point(hand.fingertips_m[f]);
    points_[1][f] = point(contacts.fingers[f].proxy_m);
    const FingerContactSample& c = contacts.fingers[f];
    if (!c.in_contact) continue;
    points_[2][in_contact] = point(c.point_m);
    points_[3][2 * in_contact] = point(c.point_m);
    points_[3][2 * in_contact + 1] = {c.point_m[0] + 0.03 * c.normal[0],
                                      c.point_m[1] + 0.03 * c.normal[1],
                                      c.point_m[2] + 0.03 * c.normal[2]};
    ++in_contact;
  }
  markers_[0].points._length = kFingers;
  markers_[1].points._length = kFingers;
  markers_[2].points._length = in_contact;
  markers_[3].points._length = 2 * in_contact;
  // An empty list is drawn as nothing; an arrow of no force is deleted (RViz warns on a
  // zero-length one) and comes back with the force.
  const auto arrow = [&](std::size_t i, const Vec3& from, const Vec3& dir, double n) {
    RosMarkerMsg& m = markers_[i];
    const double len = n * kArrowMPerN;
    const bool shown = std::isfinite(len) && len > 1e-4;
    m.action = shown ? kAdd : kDelete;
    points_[i][0] = point(from);
    points_[i][1] =
        shown ? geometry_msgs_msg_dds__Point_{from[0] + len * dir[0], from[1] + len * dir[1],
                                              from[2] + len * dir[2]}
              : point(from);
    m.points._length = 2;
  };
  const double fn = std::sqrt(force.wrist_force_n[0] * force.wrist_force_n[0] +
                              force.wrist_force_n[1] * force.wrist_force_n[1] +
                              force.wrist_force_n[2] * force.wrist_force_n[2]);
  const Vec3 fdir = fn > 0.0 ? Vec3{force.wrist_force_n[0] / fn, force.wrist_force_n[1] / fn,
                                    force.wrist_force_n[2] / fn}
                             : Vec3{0.0, 0.0, 0.0};
  arrow(4, hand.wrist_position_m, fdir, fn);
  for (std::size_t f = 0; f < kFingers; ++f) {
    arrow(5 + f, hand.fingertips_m[f], dorsal[f], force.finger_tension_n[f]);
  }
  for (auto& m : markers_)
    m.header.stamp = stamp;
  return msg_;
}

void scene_markers(const SceneDescription& scene, const std::string& world,
                   builtin_interfaces_msg_dds__Time_ stamp, SceneMarkers& out) {
  out.world = world;
  out.markers.assign(scene.objects.size() + 1, RosMarkerMsg{});
  out.points.assign(scene.objects.size(), {});
  for (std::size_t i = 0; i < out.markers.size(); ++i) {
    RosMarkerMsg& m = out.markers[i];
    m.header.stamp = stamp;
    m.header.frame_id = chars(out.world);
    m.ns = chars(out.ns);
    m.pose.orientation.w = 1.0;
    m.scale = {1.0, 1.0, 1.0};
    m.texture_resource = chars(out.empty);
    m.texture.header.frame_id = chars(out.empty);
    m.texture.format = chars(out.empty);
    m.text = chars(out.empty);
    m.mesh_resource = chars(out.empty);
    m.mesh_file.filename = chars(out.empty);
  }
  out.markers[0].action = kDeleteAll;  // the previous scene's meshes go
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObjectView& o = scene.objects[k];
    RosMarkerMsg& m = out.markers[k + 1];
    m.id = o.id;
    m.type = kTriangleList;
    m.action = kAdd;
    m.pose.position = {o.position_m[0], o.position_m[1], o.position_m[2]};
    m.pose.orientation = {o.orientation_xyzw[0], o.orientation_xyzw[1], o.orientation_xyzw[2],
                          o.orientation_xyzw[3]};
    m.color = {o.colour_rgba[0], o.colour_rgba[1], o.colour_rgba[2], o.colour_rgba[3]};
    auto& pts = out.points[k];
    const std::size_t vertices = o.vertices_m.size() / 3;
    pts.reserve(o.triangles.size());
    for (std::size_t t = 0; t + 2 < o.triangles.size(); t += 3) {
      const std::uint32_t a = o.triangles[t], b = o.triangles[t + 1], c = o.triangles[t + 2];
      if (a >= vertices || b >= vertices || c >= vertices) continue;  // not a triangle: skipped
      for (const std::uint32_t v : {a, b, c}) {
        pts.push_back({o.vertices_m[3 * v], o.vertices_m[3 * v + 1], o.vertices_m[3 * v + 2]});
      }
    }
    m.points = {static_cast<std::uint32_t>(pts.size()), static_cast<std::uint32_t>(pts.size()),
                pts.data(), false};
  }
  out.msg.markers = {static_cast<std::uint32_t>(out.markers.size()),
                     static_cast<std::uint32_t>(out.markers.size()), out.markers.data(), false};
}

}  // namespace hapticd::daemon::dds
