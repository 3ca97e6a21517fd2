// Switching the level of detail or the scale while touching, through the servo tick as the daemon
// builds it: the real touch stage (build_touch_stage of a scene with levels) and the real force
// stage (build_modules on the simulated devices' profiles), on a fake glove, hand and clock. After
// every switch the proxy is outside the new surface at every tick, the force changes by no more
// than the force stage's rate limit per tick, no fault is raised and the forces stay on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "ball_scene.hpp"
#include "hapticd/collision/scene.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/profiles.hpp"
#include "hapticd/force_control/settings.hpp"
#include "modules.hpp"
#include "servo.hpp"
#include "servo_fakes.hpp"

namespace hapticd::daemon {
namespace {

constexpr std::uint64_t kMs = 1'000'000;
constexpr double kTipRadius = 0.008;
const Eigen::Vector3d kCentre(0.0, 0.3, 0.1);  // the ball's centre
constexpr double kBall = 0.05;

SharedScene scene_with_levels() {
  return std::make_shared<const collision::Scene>(
      test::ball_scene(kCentre, kBall, 48, 96, {1000, 150}));
}

struct OkSensor final : SensorStage {
  bool apply(const GloveInput& /*in*/, hand::SensorAngles& out) noexcept override {
    out.fill(0.0);
    return true;
  }
};

// The index fingertip only, on the wrist, its back facing up.
struct IndexOnWrist final : HandStage {
  void update(const hand::SensorAngles& /*m*/, const Eigen::Isometry3d& wrist,
              HandOutput& out) noexcept override {
    out = HandOutput{};
    const Eigen::Vector3d tip = wrist.translation();
    out.pose.fingertips_world_m[1] = tip;
    out.pose.phalanges_world[5] = {tip + Eigen::Vector3d(0.0, 0.0, 0.02), tip, kTipRadius};
    for (auto& d : out.pose.fingertip_dorsal_world)
      d = Eigen::Vector3d::UnitZ();
  }
};

struct Wrist final : test::RecordingWrist {
  DeviceStatus read_pose(WristSample& w) noexcept override {
    w.pose = Eigen::Isometry3d::Identity();
    w.pose.translation() = position_m;
    w.time_ns = *now;
    return DeviceStatus::kOk;
  }
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  const std::uint64_t* now = nullptr;
};

struct Sink final : StateSink {
  void push(const HandStateRecord& s) noexcept override { last = s; }
  HandStateRecord last{};
};

struct Rig {
  Rig() {
    const auto cfg = parse_config(
        "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
        "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
        "[force]\nsettings_file = force_control.ini\n",
        "view_switch_test.ini", HAPTICD_CONFIG_DIR);
    const auto settings = force::load_settings(cfg.force.settings_file);
    const auto wp = drivers::load_force_device_profile(cfg.wrist.profile);
    const auto fp = drivers::load_force_device_profile(cfg.fingers.profile);
    const auto limits = force::limits_from_profiles(wp, fp, settings);
    wrist_step_n = std::min(limits.wrist_max_force_rate_n_per_s,
                            settings.adaptation.wrist_rate_limit_n_per_s) *
                   1e-3;
    finger_step_n = std::min(limits.finger_max_tension_rate_n_per_s,
                             settings.adaptation.finger_rate_limit_n_per_s) *
                    1e-3;
    ModuleSet m = build_modules(cfg);
    ServoStages st;
    st.sensor = std::make_unique<OkSensor>();
    st.hand = std::make_unique<IndexOnWrist>();
    st.touch = build_touch_stage(scene, view);
    st.force = std::move(m.force);
    st.wrist = &wrist;
    st.fingers = &fingers;
    st.sink = &sink;
    wrist.now = &t;
    servo = std::make_unique<Servo>(std::move(st), glove, ServoParams{}, kMs);
  }
  void tick() {
    if (t - last_record_ns >= 10 * kMs) {
      GloveInput in;
      in.host_time_ns = t;
      in.seq = ++seq;
      in.sensor_count = 22;
      in.health = DeviceHealth::kOk;
      in.records = seq;
      glove.write(in);
      last_record_ns = t;
    }
    servo->tick(t);
    t += kMs;
  }
  /// The newest status (the last one again when nothing is new).
  [[nodiscard]] ServoStatus status() {
    ServoStatus s;
    while (servo->status(s))
      last_status = s;
    return last_status;
  }
  /// Offers `next` and ticks `ticks` times, checking every tick: the index proxy outside the
  /// ball as `next` shows it, the force steps within the rate limits, no fault.
  void switch_to(const collision::SceneView& next, int ticks, const char* what) {
    std::unique_ptr<TouchStage> stage = build_touch_stage(scene, next);
    ASSERT_TRUE(servo->offer_touch_stage(stage)) << what;
    const collision::Scene shown = collision::scene_at(*scene, next);
    const collision::Mesh& mesh = shown.objects[0].mesh;
    const Eigen::Isometry3d& pose = shown.objects[0].spec.pose_in_world;
    // Inscribed ball of the level: the smallest distance of a face plane from the centre.
    double inscribed = 1e9;
    for (const auto& tri : mesh.triangles) {
      const Eigen::Vector3d a = pose * mesh.vertices_m[tri[0]];
      const Eigen::Vector3d n = (mesh.vertices_m[tri[1]] - mesh.vertices_m[tri[0]])
                                    .cross(mesh.vertices_m[tri[2]] - mesh.vertices_m[tri[0]])
                                    .normalized();
      inscribed = std::min(inscribed, std::abs(n.dot(a - shown.objects[0].spec.pose_in_world *
                                                             Eigen::Vector3d::Zero())));
    }
    const Eigen::Vector3d centre = pose.translation();
    Eigen::Vector3d last_wrist = wrist.force_n;
    double last_tension = fingers.tension_n[1];
    for (int i = 0; i < ticks; ++i) {
      tick();
      const collision::ProxyState& p = sink.last.touch.fingers[1];
      // Outside every face plane's inscribed ball by the fingertip radius (skin 10 um).
      ASSERT_GE((p.proxy_m - centre).norm(), inscribed + kTipRadius - 2e-5)
          << what << ", tick " << i << ": the proxy is inside the new surface";
      max_wrist_step = std::max(max_wrist_step, (wrist.force_n - last_wrist).norm());
      max_finger_step = std::max(max_finger_step, std::abs(fingers.tension_n[1] - last_tension));
      ASSERT_LE((wrist.force_n - last_wrist).norm(), wrist_step_n * (1 + 1e-9) + 1e-12)
          << what << ", tick " << i;
      ASSERT_LE(std::abs(fingers.tension_n[1] - last_tension), finger_step_n * (1 + 1e-9) + 1e-12)
          << what << ", tick " << i;
      last_wrist = wrist.force_n;
      last_tension = fingers.tension_n[1];
      ASSERT_EQ(status().force_fault, std::string("none")) << what << ", tick " << i;
    }
    view = next;
  }

  SharedScene scene = scene_with_levels();
  collision::SceneView view;
  TripleBuffer<GloveInput> glove;
  Wrist wrist;
  test::RecordingFingers fingers;
  Sink sink;
  std::unique_ptr<Servo> servo;
  ServoStatus last_status{};
  std::uint64_t t = 1'000 * kMs;
  std::uint64_t seq = 0;
  std::uint64_t last_record_ns = 0;
  double wrist_step_n = 0.0, finger_step_n = 0.0;
  double max_wrist_step = 0.0, max_finger_step = 0.0;
};

TEST(ViewSwitch, LevelAndScaleSwitchesWhileTouchingKeepTheProxyOutAndTheForceRateLimited) {
  Rig r;
  // Above the ball, forces on and in force, then pressing 4 mm into its top.
  r.wrist.position_m = kCentre + Eigen::Vector3d(0.0, 0.0, kBall + kTipRadius + 0.02);
  r.servo->request_forces(true);
  for (int i = 0; i < 700; ++i)
    r.tick();
  for (int i = 0; i < 240; ++i) {
    r.wrist.position_m.z() -= 0.0001;  // 10 cm/s down
    r.tick();
  }
  for (int i = 0; i < 300; ++i)
    r.tick();
  ASSERT_TRUE(r.sink.last.touch.fingers[1].in_contact);
  const double pressed_n = r.wrist.force_n.norm();
  ASSERT_GT(pressed_n, 1.0);  // 500 N/m x 4 mm
  ASSERT_EQ(r.status().force_fault, std::string("none"));

  // Coarsest level, back to full, half the size, three times the size, each about the contact.
  collision::SceneView v = r.view;
  v.levels = {2};
  r.switch_to(v, 300, "level 2");
  v.levels = {0};
  r.switch_to(v, 300, "level 0");
  const auto explore = [&r] {
    const auto s = r.status();
    EXPECT_TRUE(s.exploring);
    return Eigen::Vector3d(s.explore_point_m[0], s.explore_point_m[1], s.explore_point_m[2]);
  };
  r.switch_to(collision::rescaled(r.view, 0.5, explore()), 300, "scale 0.5");
  r.switch_to(collision::rescaled(r.view, 3.0, explore()), 600, "scale 3");
  // The forces stayed on through every switch (no re-arm): still pressing at the end.
  EXPECT_TRUE(r.sink.last.touch.fingers[1].in_contact);
  EXPECT_GT(r.wrist.force_n.norm(), 0.5 * pressed_n);
  // The switches moved the force (else the check of its steps would be idle).
  EXPECT_GT(r.max_wrist_step, 0.0);
  std::printf(
      "largest force step per tick: wrist %.4f N (limit %.4f), finger %.4f N (limit %.4f)\n",
      r.max_wrist_step, r.wrist_step_n, r.max_finger_step, r.finger_step_n);
}

}  // namespace
}  // namespace hapticd::daemon
