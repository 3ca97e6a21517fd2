// What RViz2 reads, read the way RViz2 reads it: hapticd on simulated devices with the demo scene
// (its own DDS domain, loopback), and a subscriber whose types are written from the standard ROS 2
// message definitions only (ros_msgs/ros_standard.idl; this binary links none of daemon/dds) and
// whose QoS are the ROS tools' (robot_state_publisher / RViz RobotModel, tf2 listener, RViz
// Marker display). It checks that rt/robot_description is a URDF a real XML parser (libxml2)
// reads, whose joints are the names in rt/hapticd/joint_states; that rt/tf and rt/tf_static carry
// every link of it, consistent with its joint origins, connected from the world frame; and that
// rt/hapticd/scene_markers carries the scene's meshes (the demo scene's triangle counts) and
// rt/hapticd/markers the fingertips, proxies and arrows.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <libxml/parser.h>
#include <libxml/tree.h>
#include <ros_standard.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "hapticd/collision/scene.hpp"
#include "sim_glove_fixture.hpp"
#include "test_domain.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;

constexpr std::uint64_t kSeed = 1818;
const std::string kBuildScene = HAPTICD_BIN_DIR "/../config/scenes/demo.ini";

// ---- a raw Cyclone reader of one standard type ------------------------------------------------
struct QosSpec {
  bool reliable = true;
  bool transient_local = false;
  int depth = 1;
};

template <class T>
class StdReader {
 public:
  StdReader(dds_entity_t participant, const char* topic, const dds_topic_descriptor_t* desc,
            QosSpec q) {
    topic_ = dds_create_topic(participant, desc, topic, nullptr, nullptr);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         DDS_MSECS(100));
    dds_qset_durability(
        qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.depth);
    reader_ = dds_create_reader(participant, topic_, qos, nullptr);
    dds_delete_qos(qos);
  }
  [[nodiscard]] bool ok() const { return topic_ > 0 && reader_ > 0; }
  /// Calls f on every valid sample waiting; returns how many.
  int take(const std::function<void(const T&)>& f) {
    void* buf[32] = {};
    dds_sample_info_t info[32];
    const dds_return_t n = dds_take(reader_, buf, info, 32, 32);
    if (n <= 0) return 0;
    int valid = 0;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      f(*static_cast<const T*>(buf[i]));
      ++valid;
    }
    dds_return_loan(reader_, buf, n);
    return valid;
  }

 private:
  dds_entity_t topic_ = 0, reader_ = 0;
};

// ---- the URDF, as parsed by libxml2 -----------------------------------------------------------
struct UrdfJoint {
  std::string name, type, parent, child, mimic;
  std::array<double, 3> xyz{};
};
struct Urdf {
  std::string robot;
  std::vector<std::string> links;
  std::vector<UrdfJoint> joints;
};

std::string attr(xmlNode* n, const char* name) {
  xmlChar* v = xmlGetProp(n, reinterpret_cast<const xmlChar*>(name));
  if (v == nullptr) return {};
  std::string s(reinterpret_cast<const char*>(v));
  xmlFree(v);
  return s;
}
bool is(xmlNode* n, const char* name) {
  return n->type == XML_ELEMENT_NODE && xmlStrcmp(n->name, BAD_CAST name) == 0;
}
xmlNode* child(xmlNode* n, const char* name) {
  for (xmlNode* c = n->children; c != nullptr; c = c->next) {
    if (is(c, name)) return c;
  }
  return nullptr;
}

/// Parses the URDF; "" and fills `out`, or what is wrong.
std::string parse_urdf(const std::string& text, Urdf& out) {
  std::unique_ptr<xmlDoc, void (*)(xmlDoc*)> doc(
      xmlReadMemory(text.data(), static_cast<int>(text.size()), "robot_description.urdf", nullptr,
                    XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING),
      xmlFreeDoc);
  if (!doc) return "not well-formed XML";
  xmlNode* root = xmlDocGetRootElement(doc.get());
  if (root == nullptr || !is(root, "robot")) return "the root element is not <robot>";
  out.robot = attr(root, "name");
  for (xmlNode* n = root->children; n != nullptr; n = n->next) {
    if (is(n, "link")) out.links.push_back(attr(n, "name"));
    if (!is(n, "joint")) continue;
    UrdfJoint j;
    j.name = attr(n, "name");
    j.type = attr(n, "type");
    xmlNode* p = child(n, "parent");
    xmlNode* c = child(n, "child");
    if (p == nullptr || c == nullptr) return "joint '" + j.name + "' lacks <parent> or <child>";
    j.parent = attr(p, "link");
    j.child = attr(c, "link");
    if (xmlNode* m = child(n, "mimic")) j.mimic = attr(m, "joint");
    if (xmlNode* o = child(n, "origin")) {
      std::istringstream in(attr(o, "xyz"));
      in >> j.xyz[0] >> j.xyz[1] >> j.xyz[2];
    }
    if ((j.type == "revolute" || j.type == "continuous") && child(n, "axis") == nullptr)
      return "joint '" + j.name + "' has no <axis>";
    if (j.type == "revolute" && child(n, "limit") == nullptr)
      return "revolute joint '" + j.name + "' has no <limit>";
    out.joints.push_back(std::move(j));
  }
  return {};
}

class Rviz : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(kBuildScene)) << "no demo scene (target demo-scene)";
    glove_ = std::make_unique<SimGloveForDaemon>(dir_.path(), kSeed);
    participant_ = dds_create_participant(domain_, nullptr, nullptr);
    ASSERT_GT(participant_, 0) << dds_strretcode(participant_);
  }
  void TearDown() override {
    if (participant_ > 0) dds_delete(participant_);
  }

  void start_daemon() {
    daemon_ = std::make_unique<ChildProcess>(
        HAPTICD_BIN_DIR "/hapticd", glove_->daemon_args(kBuildScene, domain_),
        std::vector<std::string>{}, (dir_.path() / "hapticd.err").string());
  }
  std::string daemon_err() const { return read_file((dir_.path() / "hapticd.err").string()); }

  const std::uint32_t domain_ = daemon::dds::test::test_domain_id();
  TempDir dir_;
  std::unique_ptr<SimGloveForDaemon> glove_;
  dds_entity_t participant_ = 0;
  std::unique_ptr<ChildProcess> daemon_;
};

using JointStateMsg = sensor_msgs_msg_dds__JointState_;
using StringMsg = std_msgs_msg_dds__String_;
using TfMsg = tf2_msgs_msg_dds__TFMessage_;
using MarkerArrayMsg = visualization_msgs_msg_dds__MarkerArray_;

struct Tf {
  std::string parent;
  std::array<double, 3> t{};
  std::array<double, 4> q{};
};

void collect(const TfMsg& m, std::map<std::string, Tf>& frames) {
  for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
    const auto& ts = m.transforms._buffer[i];
    const auto& tr = ts.transform;
    frames[ts.child_frame_id] = {ts.header.frame_id,
                                 {tr.translation.x, tr.translation.y, tr.translation.z},
                                 {tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w}};
  }
}

/// What RViz reads of the robot: robot_description (RobotModel display: reliable,
/// transient-local, depth 1), tf_static (tf2 listener: transient-local, depth 100), tf.
struct RobotReaders {
  explicit RobotReaders(dds_entity_t p)
      : description(p, "rt/robot_description", &std_msgs_msg_dds__String__desc, {true, true, 1}),
        tf_static(p, "rt/tf_static", &tf2_msgs_msg_dds__TFMessage__desc, {true, true, 100}),
        tf(p, "rt/tf", &tf2_msgs_msg_dds__TFMessage__desc, {true, false, 100}) {}
  StdReader<StringMsg> description;
  StdReader<TfMsg> tf_static;
  StdReader<TfMsg> tf;
};

/// The names of the first sample on a joint_states topic, read as robot_state_publisher reads
/// it (best-effort); none when none came within `timeout` (scaled).
std::vector<std::string> joint_state_names(dds_entity_t participant, const std::string& topic,
                                           std::chrono::milliseconds timeout) {
  StdReader<JointStateMsg> joints(participant, topic.c_str(),
                                  &sensor_msgs_msg_dds__JointState__desc, {false, false, 1});
  EXPECT_TRUE(joints.ok()) << topic;
  std::vector<std::string> names;
  (void)eventually(
      [&] {
        joints.take([&](const JointStateMsg& m) {
          names.clear();
          for (std::uint32_t i = 0; i < m.name._length; ++i)
            names.emplace_back(m.name._buffer[i]);
        });
        return !names.empty();
      },
      timeout);
  return names;
}

/// The checks RViz's RobotModel display needs: the URDF parses, is one tree, and its driven
/// joints are exactly joint_states' names (a two-hand robot's floating joints to its wrists
/// aside); every link but a root named "world" (the frame itself) has a transform, fixed joints
/// on tf_static, the others on tf, each transform's parent its URDF parent and its translation
/// the joint's origin (a floating joint's is the wrist pose); following parents from any link
/// reaches the world frame. Returns the parsed URDF.
Urdf expect_robot_and_tf(const std::string& urdf_text, const std::vector<std::string>& joint_names,
                         const std::map<std::string, Tf>& fixed,
                         const std::map<std::string, Tf>& moving) {
  Urdf urdf;
  const std::string err = parse_urdf(urdf_text, urdf);
  EXPECT_EQ(err, "") << urdf_text.substr(0, 400);
  if (!err.empty()) return urdf;
  EXPECT_FALSE(urdf.robot.empty());
  const std::set<std::string> links(urdf.links.begin(), urdf.links.end());
  EXPECT_EQ(links.size(), urdf.links.size()) << "duplicate link names";
  std::set<std::string> driven, children;
  std::map<std::string, const UrdfJoint*> joint_of_child;
  for (const UrdfJoint& j : urdf.joints) {
    EXPECT_TRUE(links.count(j.parent)) << j.name << ": parent " << j.parent;
    EXPECT_TRUE(links.count(j.child)) << j.name << ": child " << j.child;
    EXPECT_TRUE(children.insert(j.child).second) << j.child << " has two parents";
    joint_of_child[j.child] = &j;
    if (j.type != "fixed" && j.type != "floating" && j.mimic.empty()) driven.insert(j.name);
    if (!j.mimic.empty()) {
      EXPECT_TRUE(std::count(joint_names.begin(), joint_names.end(), j.mimic) == 1)
          << j.name << " mimics " << j.mimic << ", not a joint_states joint";
    }
  }
  EXPECT_EQ(links.size() - children.size(), 1U) << "not one root link";
  EXPECT_EQ(driven, std::set<std::string>(joint_names.begin(), joint_names.end()));

  std::map<std::string, Tf> all = moving;
  all.insert(fixed.begin(), fixed.end());
  for (const std::string& l : urdf.links) {
    if (l == "world") {  // the root of both hands: the frame itself
      EXPECT_FALSE(joint_of_child.count(l)) << "world has a parent";
      continue;
    }
    EXPECT_TRUE(all.count(l)) << "no transform for link " << l;
    if (!all.count(l)) continue;
    const auto jc = joint_of_child.find(l);
    if (jc == joint_of_child.end() || jc->second->type == "floating") {
      // A wrist: posed in the world by its CyberForce.
      EXPECT_EQ(all[l].parent, "world") << l;
      EXPECT_TRUE(moving.count(l)) << l << " (the wrist) is not on rt/tf";
      continue;
    }
    const UrdfJoint& j = *jc->second;
    EXPECT_EQ(all[l].parent, j.parent) << l;
    EXPECT_EQ(j.type == "fixed" ? fixed.count(l) : moving.count(l), 1U)
        << l << " (" << j.type << ") on the wrong tf topic";
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(all[l].t[k], j.xyz[k], 1e-6) << l << " axis " << k;
    const auto& q = all[l].q;
    EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-6) << l;
  }
  for (const std::string& l : urdf.links) {
    std::string f = l;
    int steps = 0;
    while (f != "world" && all.count(f) && steps++ < 64)
      f = all[f].parent;
    EXPECT_EQ(f, "world") << l << ": the chain from the world frame is broken at " << f;
  }
  return urdf;
}

TEST_F(Rviz, RobotModelTfAndMarkersFromTheStandardDefinitions) {
  start_daemon();
  // joint_states as robot_state_publisher reads it (best-effort): the daemon runs.
  const std::vector<std::string> joint_names =
      joint_state_names(participant_, "rt/hapticd/joint_states", 30s);
  ASSERT_EQ(joint_names.size(), 23U) << daemon_err();

  // Late joiners, as RViz started after the daemon: robot_description (RobotModel display:
  // reliable, transient-local, depth 1), tf_static (tf2 listener: transient-local, depth 100),
  // the scene's meshes (transient-local).
  RobotReaders robot(participant_);
  auto& description = robot.description;
  auto& tf_static = robot.tf_static;
  auto& tf = robot.tf;
  StdReader<MarkerArrayMsg> scene_markers(participant_, "rt/hapticd/scene_markers",
                                          &visualization_msgs_msg_dds__MarkerArray__desc,
                                          {true, true, 1});
  StdReader<MarkerArrayMsg> markers(participant_, "rt/hapticd/markers",
                                    &visualization_msgs_msg_dds__MarkerArray__desc,
                                    {true, false, 5});
  ASSERT_TRUE(description.ok() && tf_static.ok() && tf.ok() && scene_markers.ok() && markers.ok());

  std::string urdf_text;
  std::map<std::string, Tf> fixed, moving;
  std::map<std::int32_t, std::size_t> mesh_triangles;   // id -> triangles
  std::map<std::string, std::uint32_t> dynamic_points;  // ns -> points
  std::size_t scene_marker_arrays = 0;
  std::vector<std::string> bad;
  ASSERT_TRUE(eventually(
      [&] {
        description.take([&](const StringMsg& m) { urdf_text = m.data; });
        tf_static.take([&](const TfMsg& m) { collect(m, fixed); });
        tf.take([&](const TfMsg& m) { collect(m, moving); });
        scene_markers.take([&](const MarkerArrayMsg& m) {
          ++scene_marker_arrays;
          for (std::uint32_t i = 0; i < m.markers._length; ++i) {
            const auto& mk = m.markers._buffer[i];
            if (mk.type != 11) continue;  // TRIANGLE_LIST
            if (mk.points._length % 3 != 0) bad.push_back("mesh points not a multiple of 3");
            mesh_triangles[mk.id] = mk.points._length / 3;
            if (std::string(mk.header.frame_id) != "world") bad.push_back("mesh frame");
          }
        });
        markers.take([&](const MarkerArrayMsg& m) {
          for (std::uint32_t i = 0; i < m.markers._length; ++i) {
            const auto& mk = m.markers._buffer[i];
            dynamic_points[mk.ns] = mk.points._length;
            for (std::uint32_t k = 0; k < mk.points._length; ++k) {
              const auto& p = mk.points._buffer[k];
              if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) ||
                  std::abs(p.x) > 10 || std::abs(p.y) > 10 || std::abs(p.z) > 10)
                bad.push_back(std::string(mk.ns) + ": point out of the workspace");
            }
          }
        });
        return !urdf_text.empty() && !fixed.empty() && moving.size() > 10 &&
               !mesh_triangles.empty() && dynamic_points.count("fingertips") > 0;
      },
      30s))
      << "robot_description " << urdf_text.size() << " B, tf_static " << fixed.size() << ", tf "
      << moving.size() << ", meshes " << mesh_triangles.size() << ", markers "
      << dynamic_points.size() << "\n"
      << daemon_err();
  EXPECT_TRUE(bad.empty()) << bad.front();

  expect_robot_and_tf(urdf_text, joint_names, fixed, moving);

  // The scene's meshes: one TRIANGLE_LIST per object, with the scene's triangle counts (the demo
  // sculpture goes out whole: it is under the display budget).
  collision::MeshLimits limits;
  limits.importer_path = HAPTICD_BIN_DIR "/hapticd-mesh-import";
  const collision::Scene scene = collision::load_scene(kBuildScene, limits);
  ASSERT_EQ(mesh_triangles.size(), scene.objects.size());
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    EXPECT_EQ(mesh_triangles[static_cast<std::int32_t>(i)], scene.objects[i].mesh.triangles.size())
        << "object " << i;
  }
  EXPECT_EQ(scene_marker_arrays, 1U);
  // The live markers: the five tracked fingertips and proxies, the arrows (two points each).
  EXPECT_EQ(dynamic_points["fingertips"], 5U);
  EXPECT_EQ(dynamic_points["proxies"], 5U);
  EXPECT_EQ(dynamic_points["wrist_force"], 2U);
  EXPECT_EQ(dynamic_points["finger_tension"], 2U);

  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait_exit(20s), 0) << daemon_err();
}

// A two-hand daemon (config/hapticd-sim-2hands.ini: a right and a left simulated glove, each
// hand's simulated force devices): ONE rt/robot_description of both hands (a root link "world"
// both wrists hang from, every link and joint named rh_/lh_), whose driven joints are both hands'
// joint_states names; each hand's frames on rt/tf and rt/tf_static.
TEST_F(Rviz, TwoHandsOneRobotDescriptionAndTfOfBothHandsByPrefix) {
  const std::array<const char*, 2> sides{"right", "left"};
  std::array<std::unique_ptr<sim::SimGloveServer>, 2> gloves;
  std::vector<std::string> args{"--config", HAPTICD_CONFIG_DIR "/hapticd-sim-2hands.ini"};
  for (std::size_t i = 0; i < gloves.size(); ++i) {
    sim::GloveSimConfig gc;
    gc.realtime_priority = 60;
    gc.sensor_count = 22;
    gc.seed = kSeed + i;
    gc.right_hand = i == 0;
    gloves[i] =
        std::make_unique<sim::SimGloveServer>(gc, std::make_shared<sim::RandomMotion>(gc.seed));
    const std::string link = (dir_.path() / (std::string("glove-") + sides[i])).string();
    gloves[i]->serve_pty(link);
    const std::string cal = (dir_.path() / (std::string("cal-") + sides[i] + ".ini")).string();
    calib::save_calibration(
        cal, sim::truth_calibration(sim::GloveSensorModel::random_glove(gc.seed, 22, 8), 1.0,
                                    gc.right_hand));
    const std::string hand = std::string("hand.") + sides[i] + ".glove.";
    args.insert(args.end(),
                {"--set", hand + "device=" + link, "--set", hand + "calibration_file=" + cal});
  }
  args.insert(args.end(), {"--set", "touch.scene=" + kBuildScene, "--set",
                           "dds.domain_id=" + std::to_string(domain_), "--set",
                           "touch.mesh_import_timeout_s=60"});
  daemon_ =
      std::make_unique<ChildProcess>(HAPTICD_BIN_DIR "/hapticd", args, std::vector<std::string>{},
                                     (dir_.path() / "hapticd.err").string());

  // Both hands' joint_states names (23 each, rh_ and lh_).
  std::vector<std::string> joint_names;
  for (const char* side : sides) {
    const std::string topic = std::string("rt/hapticd/") + side + "/joint_states";
    const std::vector<std::string> names = joint_state_names(participant_, topic, 60s);
    ASSERT_EQ(names.size(), 23U) << topic << "\n" << daemon_err();
    const std::string prefix = side == sides[0] ? "rh_" : "lh_";
    for (const std::string& n : names)
      EXPECT_EQ(n.rfind(prefix, 0), 0U) << topic << ": " << n;
    joint_names.insert(joint_names.end(), names.begin(), names.end());
  }

  RobotReaders robot(participant_);
  auto& description = robot.description;
  auto& tf_static = robot.tf_static;
  auto& tf = robot.tf;
  ASSERT_TRUE(description.ok() && tf_static.ok() && tf.ok());
  std::string urdf_text;
  std::map<std::string, Tf> fixed, moving;
  const auto count_prefix = [](const std::map<std::string, Tf>& m, const char* prefix) {
    return std::count_if(m.begin(), m.end(),
                         [&](const auto& kv) { return kv.first.rfind(prefix, 0) == 0; });
  };
  ASSERT_TRUE(eventually(
      [&] {
        description.take([&](const StringMsg& m) { urdf_text = m.data; });
        tf_static.take([&](const TfMsg& m) { collect(m, fixed); });
        tf.take([&](const TfMsg& m) { collect(m, moving); });
        return !urdf_text.empty() && count_prefix(fixed, "rh_") > 0 &&
               count_prefix(fixed, "lh_") > 0 && count_prefix(moving, "rh_") > 10 &&
               count_prefix(moving, "lh_") > 10;
      },
      30s))
      << "robot_description " << urdf_text.size() << " B, tf_static " << fixed.size() << ", tf "
      << moving.size() << "\n"
      << daemon_err();
  // A short while more: each hand's every moving frame has had its first rt/tf.
  (void)eventually(
      [&] {
        tf.take([&](const TfMsg& m) { collect(m, moving); });
        return false;
      },
      500ms);
  for (const auto& [child, t] : fixed)
    EXPECT_EQ(moving.count(child), 0U) << child << " on both rt/tf and rt/tf_static";

  const Urdf urdf = expect_robot_and_tf(urdf_text, joint_names, fixed, moving);
  // One root "world"; every other link one hand's, as many of each as a one-hand robot has.
  std::size_t right = 0, left = 0;
  for (const std::string& l : urdf.links) {
    if (l == "world") continue;
    if (l.rfind("rh_", 0) == 0) {
      ++right;
    } else if (l.rfind("lh_", 0) == 0) {
      ++left;
    } else {
      ADD_FAILURE() << "link " << l << " names no hand";
    }
  }
  EXPECT_EQ(std::count(urdf.links.begin(), urdf.links.end(), "world"), 1);
  EXPECT_GT(right, 23U);
  EXPECT_EQ(right, left);
  EXPECT_EQ(moving.at("rh_wrist").parent, "world");
  EXPECT_EQ(moving.at("lh_wrist").parent, "world");

  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait_exit(20s), 0) << daemon_err();
}

}  // namespace
}  // namespace hapticd::test
