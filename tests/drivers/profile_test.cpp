// The device profiles shipped in config/devices (the INI reader itself: tests/common).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "hapticd/drivers/force_device.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "test_files.hpp"

using namespace hapticd::drivers;

namespace {

std::string dev(const char* name) {
  return std::string(HAPTICD_CONFIG_DIR) + "/devices/" + name;
}

std::string write_tmp(const std::string& name, const std::string& text) {
  return hapticd::test::write_tmp("hapticd_profile_test", name, text);
}

using hapticd::test::error_of;

const char* kGlove =
    "[device]\nkind = glove\nmodel = test\n[glove]\nsensor_count = 18\nresolution_bits = 8\n"
    "protocol = binary8\ndefault_rate_hz = 100\nmax_rate_hz = 150\nbaud = 115200\n"
    "status_byte = true\ntimestamp = false\nstall_periods = 5\n";

}  // namespace

TEST(Profiles, ShippedGloveProfilesLoad) {
  const auto g22 = load_glove_profile(dev("cyberglove2-22.ini"));
  EXPECT_EQ(g22.sensor_count, 22);
  EXPECT_EQ(g22.resolution_bits, 8);
  EXPECT_EQ(g22.protocol, GloveProtocol::kBinary8);
  const auto g18 = load_glove_profile(dev("cyberglove2-18.ini"));
  EXPECT_EQ(g18.sensor_count, 18);
  const auto g3 = load_glove_profile(dev("cyberglove3-22-16bit.ini"));
  EXPECT_EQ(g3.protocol, GloveProtocol::kCg3Binary16);
  EXPECT_EQ(g3.resolution_bits, 12);
  EXPECT_NO_THROW(load_glove_profile(dev("cyberglove3-22.ini")));
}

TEST(Profiles, ShippedForceProfilesLoad) {
  const auto w = load_force_device_profile(dev("cyberforce.ini"));
  EXPECT_EQ(w.kind, ForceDeviceKind::kWrist);
  EXPECT_GT(w.max_force_n, 0.0);
  EXPECT_LE(w.continuous_force_n, w.max_force_n);
  EXPECT_TRUE(w.actuated_axes[0] && w.actuated_axes[1] && w.actuated_axes[2]);
  EXPECT_LT(w.workspace_min_m[2], w.workspace_max_m[2]);
  const auto f = load_force_device_profile(dev("cybergrasp.ini"));
  EXPECT_EQ(f.kind, ForceDeviceKind::kFinger);
  EXPECT_EQ(f.channels, 5);
  EXPECT_TRUE(f.pull_only);
  EXPECT_THROW(load_glove_profile(dev("cyberforce.ini")), std::runtime_error);
}

TEST(Profiles, StrictLoaderRejectsBadFiles) {
  EXPECT_NO_THROW(load_glove_profile(write_tmp("ok.ini", kGlove)));
  std::string bad = kGlove;
  bad.replace(bad.find("sensor_count = 18"), 17, "sensor_count = 20");
  auto msg = error_of([&] { load_glove_profile(write_tmp("count.ini", bad)); });
  EXPECT_NE(msg.find("count.ini:5: key 'glove.sensor_count' = '20'"), std::string::npos) << msg;
  msg = error_of(
      [&] { load_glove_profile(write_tmp("extra.ini", std::string(kGlove) + "colour = red\n")); });
  EXPECT_NE(msg.find("extra.ini:14: key 'glove.colour'"), std::string::npos) << msg;
  bad = kGlove;
  bad.replace(bad.find("default_rate_hz = 100"), 21, "default_rate_hz = 200");
  msg = error_of([&] { load_glove_profile(write_tmp("rate.ini", bad)); });
  EXPECT_NE(msg.find("default_rate_hz"), std::string::npos) << msg;
  msg = error_of([&] { load_glove_profile(write_tmp("none.ini", "[device]\nkind = glove\n")); });
  EXPECT_NE(msg.find("model"), std::string::npos) << msg;
  EXPECT_THROW(load_glove_profile("/nonexistent/x.ini"), std::runtime_error);
  const std::string wrist =
      "[device]\nkind = wrist\nmodel = w\n[limits]\nchannels = 1\nmax_force_n = 5\n"
      "continuous_force_n = 6\nmax_stiffness_n_per_m = 100\nmax_damping_n_s_per_m = 1\n"
      "loop_rate_hz = 1000\nactuated_axes = x y\n[workspace]\nmin_m = 0 0 0\nmax_m = 1 1 1\n";
  msg = error_of([&] { load_force_device_profile(write_tmp("w.ini", wrist)); });
  EXPECT_NE(msg.find("w.ini:7: key 'limits.continuous_force_n'"), std::string::npos) << msg;
}

TEST(Clamp, WristForceLimitedToProfile) {
  auto p = load_force_device_profile(dev("cyberforce.ini"));
  Eigen::Vector3d f(100, 0, 0);
  EXPECT_TRUE(clamp_wrist_force(p, f));
  EXPECT_NEAR(f.norm(), p.max_force_n, 1e-12);
  f = Eigen::Vector3d(std::nan(""), 1, 1);
  EXPECT_TRUE(clamp_wrist_force(p, f));
  EXPECT_EQ(f, Eigen::Vector3d::Zero());
  p.actuated_axes[2] = false;
  f = Eigen::Vector3d(1, 1, 1);
  EXPECT_TRUE(clamp_wrist_force(p, f));
  EXPECT_EQ(f.z(), 0.0);
  f = Eigen::Vector3d(1, 1, 0);
  EXPECT_FALSE(clamp_wrist_force(p, f));
}

TEST(Clamp, FingerTensionsPullOnly) {
  const auto p = load_force_device_profile(dev("cybergrasp.ini"));
  std::array<double, 5> t{-1.0, 3.0, 100.0, 0.0, 2.0};
  EXPECT_TRUE(clamp_finger_tensions(p, t));
  EXPECT_EQ(t[0], 0.0);
  EXPECT_EQ(t[1], 3.0);
  EXPECT_EQ(t[2], p.max_force_n);
  t = {1.0, std::numeric_limits<double>::infinity(), 1.0, 1.0, 1.0};
  EXPECT_TRUE(clamp_finger_tensions(p, t));
  for (double x : t)
    EXPECT_EQ(x, 0.0);
}

TEST(Lifecycle, TransitionsAreChecked) {
  Lifecycle l;
  EXPECT_EQ(l.to_active(), Status::kNotActive);
  EXPECT_EQ(l.to_configured(), Status::kOk);
  EXPECT_EQ(l.to_active(), Status::kOk);
  EXPECT_TRUE(l.active());
  EXPECT_EQ(l.to_configured(), Status::kNotActive);
  l.fail();
  EXPECT_EQ(l.state(), DeviceState::kError);
  EXPECT_EQ(l.to_inactive(), Status::kNotActive);
  EXPECT_EQ(l.reset(), Status::kOk);
  EXPECT_EQ(l.state(), DeviceState::kUnconfigured);
  EXPECT_EQ(status_name(Status::kTimeout), "timeout");
  EXPECT_EQ(device_state_name(DeviceState::kActive), "active");
}

// The names are on the wire and in logs: each one pinned, in enumerator order, and a value cast
// from past the last enumerator named "unknown".
TEST(StatusNames, EveryEnumeratorHasItsNameAndOthersAreUnknown) {
  const std::string statuses[] = {
      "ok",         "timeout",          "disconnected", "protocol_error", "device_error",
      "not_active", "invalid_argument", "fault",        "io_error",       "unknown"};
  for (std::uint8_t i = 0; i < std::size(statuses); ++i)
    EXPECT_EQ(status_name(static_cast<Status>(i)), statuses[i]) << int{i};
  const std::string states[] = {"unconfigured", "inactive", "active", "error", "unknown"};
  for (std::uint8_t i = 0; i < std::size(states); ++i)
    EXPECT_EQ(device_state_name(static_cast<DeviceState>(i)), states[i]) << int{i};
  const std::string sessions[] = {"idle",         "connecting", "streaming",
                                  "reconnecting", "stopped",    "unknown"};
  for (std::uint8_t i = 0; i < std::size(sessions); ++i)
    EXPECT_EQ(session_state_name(static_cast<SessionState>(i)), sessions[i]) << int{i};
}
