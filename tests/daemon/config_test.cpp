#include "hapticd/daemon/config.hpp"

#include <gtest/gtest.h>

#include <string>

namespace hapticd::daemon {
namespace {

std::string error_of(const std::string& text) {
  try {
    (void)parse_config(text, "test.ini", "/etc/hapticd");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Config, ShippedFilesLoad) {
  const auto cfg = load_config(HAPTICD_CONFIG_DIR "/hapticd.ini");
  EXPECT_DOUBLE_EQ(cfg.loop.rate_hz, 1000.0);
  EXPECT_EQ(cfg.realtime.policy, RtPolicy::kEnforce);
  EXPECT_EQ(cfg.realtime.publisher_priority, 10);
  EXPECT_LT(cfg.realtime.publisher_priority, cfg.realtime.acquisition_priority);
  EXPECT_EQ(cfg.glove.transport, GloveTransport::kSerial);
  // Glove only: this build has no force-device driver (issue 15: kind = hardware restart-looped).
  EXPECT_EQ(cfg.wrist.kind, ForceDeviceSource::kNone);
  EXPECT_EQ(cfg.fingers.kind, ForceDeviceSource::kNone);
  EXPECT_EQ(cfg.hand.constraints_file, std::string(HAPTICD_CONFIG_DIR) + "/hand/constraints.ini");

  const auto sim = load_config(HAPTICD_CONFIG_DIR "/hapticd-sim.ini");
  EXPECT_EQ(sim.realtime.policy, RtPolicy::kIgnore);
  // The simulated force devices are the `sim` plug-in, loaded as a hardware plug-in would be.
  EXPECT_EQ(sim.wrist.kind, ForceDeviceSource::kPlugin);
  EXPECT_EQ(sim.fingers.kind, ForceDeviceSource::kPlugin);
  EXPECT_EQ(sim.wrist.plugin, "sim");
  EXPECT_EQ(sim.fingers.plugin, "sim");
  EXPECT_EQ(sim.wrist.plugin_config, "motion=motions/wrist-explore-demo.ini");
  EXPECT_EQ(sim.wrist.config_dir, std::string(HAPTICD_CONFIG_DIR));
  EXPECT_EQ(cfg.wrist.sim_motion, "");
  EXPECT_EQ(sim.dds.config_file, std::string(HAPTICD_CONFIG_DIR) + "/dds/cyclonedds-loopback.xml");
}

TEST(Config, DefaultsWhenEmpty) {
  const auto cfg = parse_config("", "empty.ini", "/x");
  EXPECT_DOUBLE_EQ(cfg.loop.rate_hz, 1000.0);
  EXPECT_EQ(cfg.loop.stale_timeout_ms, 100u);
  EXPECT_EQ(cfg.glove.transport, GloveTransport::kNone);
  EXPECT_TRUE(cfg.realtime.servo_cpus.empty());
}

TEST(Config, ParsesValuesAndResolvesPaths) {
  const auto cfg = parse_config(
      "[loop]\nrate_hz = 500 ; half rate\nstale_timeout_ms=40\n"
      "[realtime]\nservo_cpus = 3, 0-1\npolicy=ignore\n"
      "[glove]\ntransport = tcp\nport = 7000\ncalibration_file = cal/a.ini\nprofile = p.ini\n"
      "[dds]\nconfig_file = /abs/c.xml\n",
      "t.ini", "/etc/hapticd");
  EXPECT_DOUBLE_EQ(cfg.loop.rate_hz, 500.0);
  EXPECT_EQ(cfg.loop.stale_timeout_ms, 40u);
  EXPECT_EQ(cfg.realtime.servo_cpus, (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(cfg.glove.transport, GloveTransport::kTcp);
  EXPECT_EQ(cfg.glove.port, 7000);
  EXPECT_EQ(cfg.glove.profile, "/etc/hapticd/p.ini");
  EXPECT_EQ(cfg.glove.calibration_file, "/etc/hapticd/cal/a.ini");
  EXPECT_EQ(cfg.dds.config_file, "/abs/c.xml");
}

TEST(Config, BadValueNamesFileLineKeyAndValue) {
  EXPECT_EQ(error_of("[loop]\n\n; comment\nrate_hz = fast\n"),
            "test.ini:4: key 'loop.rate_hz' = 'fast': not a number");
  EXPECT_EQ(error_of("[loop]\nrate_hz = 1e9\n"),
            "test.ini:2: key 'loop.rate_hz' = '1e9': out of range [100, 10000]");
  EXPECT_EQ(error_of("[loop]\nrate_hz = nan\n"),
            "test.ini:2: key 'loop.rate_hz' = 'nan': not a number");
  EXPECT_EQ(error_of("[glove]\nport = 0\n"),
            "test.ini:2: key 'glove.port' = '0': out of range [1, 65535]");
  EXPECT_EQ(error_of("[realtime]\npolicy = maybe\n"),
            "test.ini:2: key 'realtime.policy' = 'maybe': not one of enforce|ignore");
  EXPECT_EQ(error_of("[realtime]\nlock_memory = sure\n"),
            "test.ini:2: key 'realtime.lock_memory' = 'sure': not a boolean (true/false)");
  EXPECT_EQ(error_of("[loop]\nstale_timeout_ms = -3\n"),
            "test.ini:2: key 'loop.stale_timeout_ms' = '-3': out of range [1, 10000]");
  EXPECT_EQ(error_of("[realtime]\npublisher_priority = 100\n"),
            "test.ini:2: key 'realtime.publisher_priority' = '100': out of range [0, 99]");
  EXPECT_EQ(error_of("[realtime]\nservo_cpus = 3-1\n"),
            "test.ini:2: key 'realtime.servo_cpus' = '3-1': bad CPU range '3-1'");
}

TEST(Config, UnknownAndDuplicateKeysAreErrors) {
  EXPECT_EQ(error_of("[loop]\nrate = 5\n"), "test.ini:2: key 'loop.rate' = '5': unknown key");
  EXPECT_EQ(error_of("[loops]\nrate_hz = 5\n"), "test.ini:1: unknown section [loops]");
  EXPECT_EQ(error_of("[loop]\nrate_hz = 500\nrate_hz = 600\n"),
            "test.ini:3: key 'loop.rate_hz' = '600': duplicate key in [loop] (first on line 2)");
}

TEST(Config, SyntaxErrorNamesTheLine) {
  EXPECT_EQ(error_of("[loop]\nrate_hz = 500\nthis line has no equals sign\n"),
            "test.ini:3: expected 'key = value', got 'this line has no equals sign'");
  // The file's syntax is checked whole before any value is read: a broken line anywhere rejects
  // the file, even after a bad value.
  EXPECT_EQ(error_of("[loop]\nrate_hz = x\nno equals\n"),
            "test.ini:3: expected 'key = value', got 'no equals'");
}

// libinih cut a value at about 200 bytes and the loader rejected lines of 1000 bytes or more: a
// 5000-byte line is read whole, and the line after it keeps its number.
TEST(Config, AFiveThousandByteLineIsReadWhole) {
  const std::string device = "/dev/" + std::string(5000 - 9 - 5, 'x');
  const std::string line = "device = " + device;
  ASSERT_EQ(line.size(), 5000u);
  EXPECT_EQ(error_of("[glove]\n" + line + "\nport = 0\n"),
            "test.ini:3: key 'glove.port' = '0': out of range [1, 65535]");
  const auto cfg = parse_config(
      "[glove]\ntransport = serial\n" + line + "\nprofile = p.ini\ncalibration_file = c.ini\n",
      "test.ini", "/etc/hapticd");
  EXPECT_EQ(cfg.glove.device, device);
}

TEST(Config, CrossKeyRequirements) {
  EXPECT_EQ(error_of("[glove]\ntransport = serial\ncalibration_file = c.ini\nprofile = p\n"),
            "test.ini: key 'glove.device' is required with transport serial");
  EXPECT_EQ(error_of("[glove]\ntransport = tcp\nport = 1\nprofile = p\n"),
            "test.ini: key 'glove.calibration_file' is required when a glove is configured");
  EXPECT_EQ(error_of("[wrist]\nkind = sim\n"),
            "test.ini: key 'wrist.profile' is required when wrist.kind is not none");
  EXPECT_EQ(error_of("[glove]\ntransport = tcp\nport = 1\n"),
            "test.ini: key 'glove.profile' is required when a glove is configured");
  EXPECT_EQ(error_of("[wrist]\nkind = sim\nprofile = w.ini\n"),
            "test.ini: key 'force.settings_file' is required when a force device is configured");
  EXPECT_EQ(error_of("[wrist]\nkind = hardware\nprofile = w.ini\ndevice = /dev/x\n"
                     "sim_motion = m.ini\n[force]\nsettings_file = f.ini\n"),
            "test.ini: key 'wrist.sim_motion' = '/etc/hapticd/m.ini': only with wrist.kind = sim");
  EXPECT_EQ(error_of("[loop]\nrate_hz = 100\nstale_timeout_ms = 15\n"),
            "test.ini: key 'loop.stale_timeout_ms' must be at least two servo periods");
}

TEST(Config, UsbGloveIsBoundBySerialNumberOrTakesTheFirstBridge) {
  const std::string usb = "[glove]\ntransport = usb\ncalibration_file = c.ini\nprofile = p\n";
  EXPECT_EQ(error_of(usb + "device = /dev/ttyUSB0\n"),
            "test.ini: key 'glove.device' = '/dev/ttyUSB0': with transport usb, serial:SERIAL "
            "(the FTDI chip's serial number) or empty");
  EXPECT_EQ(error_of(usb + "device = serial:\n"),
            "test.ini: key 'glove.device' = 'serial:': with transport usb, serial:SERIAL (the "
            "FTDI chip's serial number) or empty");
  EXPECT_EQ(error_of(usb + "device = serial:FT1234AB\n"), "no error");
  EXPECT_EQ(error_of(usb), "no error");
}

// glove.side: the hand the glove is bound to, right unless set; where it was set travels with it
// for the messages that refuse a glove or a calibration of the other hand.
TEST(Config, GloveSideDefaultsToRightAndSaysWhereItWasSet) {
  const auto def = parse_config("[glove]\ntransport = none\n", "t.ini", "/etc/hapticd");
  EXPECT_EQ(def.glove.side, hand::Side::kRight);
  EXPECT_EQ(def.glove.side_source, "t.ini: key 'glove.side' = 'right' (not set: the default)");
  EXPECT_EQ(load_config(HAPTICD_CONFIG_DIR "/hapticd.ini").glove.side, hand::Side::kRight);
  EXPECT_EQ(load_config(HAPTICD_CONFIG_DIR "/hapticd-sim.ini").glove.side, hand::Side::kRight);
  const auto left = parse_config("[glove]\ntransport = none\nside = left\n", "t.ini", "/x");
  EXPECT_EQ(left.glove.side, hand::Side::kLeft);
  EXPECT_EQ(left.glove.side_source, "t.ini:3: key 'glove.side' = 'left'");
  const auto set = parse_config("[glove]\nside = left\n", "t.ini", "/x", {"glove.side=right"});
  EXPECT_EQ(set.glove.side, hand::Side::kRight);
  EXPECT_EQ(set.glove.side_source, "--set glove.side: key 'glove.side' = 'right'");
  EXPECT_EQ(error_of("[glove]\nside = Left\n"),
            "test.ini:2: key 'glove.side' = 'Left': not one of right|left");
}

TEST(Config, MeshImportKeys) {
  const auto def = parse_config("", "t.ini", "/etc/hapticd");
  EXPECT_EQ(def.touch.mesh.importer_path, "");  // the hapticd-mesh-import next to hapticd
  EXPECT_DOUBLE_EQ(def.touch.mesh.import_timeout_s, 20.0);
  EXPECT_EQ(def.touch.mesh.import_memory_bytes, std::uintmax_t{4096} << 20);
  const auto cfg = parse_config(
      "[touch]\nmesh_importer = /bin/true\nmesh_import_timeout_s = 2.5\n"
      "mesh_import_memory_mib = 512\n",
      "t.ini", "/etc/hapticd");
  EXPECT_EQ(cfg.touch.mesh.importer_path, "/bin/true");
  EXPECT_DOUBLE_EQ(cfg.touch.mesh.import_timeout_s, 2.5);
  EXPECT_EQ(cfg.touch.mesh.import_memory_bytes, std::uintmax_t{512} << 20);

  EXPECT_EQ(error_of("[touch]\nmesh_importer = bin/none\n"),
            "test.ini:2: key 'touch.mesh_importer' = 'bin/none': not an executable file");
  EXPECT_EQ(error_of("[touch]\nmesh_importer = /etc/passwd\n"),
            "test.ini:2: key 'touch.mesh_importer' = '/etc/passwd': not an executable file");
  EXPECT_EQ(error_of("[touch]\nmesh_import_timeout_s = 0\n"),
            "test.ini:2: key 'touch.mesh_import_timeout_s' = '0': out of range [0.1, 3600]");
  EXPECT_EQ(error_of("[touch]\nmesh_import_timeout_s = forever\n"),
            "test.ini:2: key 'touch.mesh_import_timeout_s' = 'forever': not a number");
  EXPECT_EQ(error_of("[touch]\nmesh_import_timeout_s = inf\n"),
            "test.ini:2: key 'touch.mesh_import_timeout_s' = 'inf': not a number");
  EXPECT_EQ(error_of("[touch]\nmesh_import_memory_mib = 8\n"),
            "test.ini:2: key 'touch.mesh_import_memory_mib' = '8': out of range [64, 1048576]");
}

TEST(Config, RecordKeys) {
  const auto def = parse_config("", "t.ini", "/etc/hapticd");
  EXPECT_FALSE(def.record.enabled);  // off by default
  EXPECT_EQ(def.record.folder, "/var/lib/hapticd/sessions");
  EXPECT_TRUE(def.record.topics.empty());  // every topic
  const auto cfg = parse_config(
      "[record]\nenabled = true\nfolder = sessions\ntopics = hand_state, rt/hapticd/joint_states,"
      "/hapticd/contacts\nbag_size_mib = 0.5\ntotal_size_mib = 2\n",
      "t.ini", "/etc/hapticd");
  EXPECT_TRUE(cfg.record.enabled);
  EXPECT_EQ(cfg.record.folder, "/etc/hapticd/sessions");
  EXPECT_EQ(cfg.record.topics, (std::vector<std::string>{"hand_state", "rt/hapticd/joint_states",
                                                         "/hapticd/contacts"}));
  EXPECT_DOUBLE_EQ(cfg.record.bag_size_mib, 0.5);
  EXPECT_DOUBLE_EQ(cfg.record.total_size_mib, 2.0);

  EXPECT_EQ(error_of("[record]\ntopics = hand_state,forces\n"),
            "test.ini:2: key 'record.topics' = 'hand_state,forces': unknown topic 'forces' "
            "(topics: glove_raw hand_state force_command contacts diagnostics status "
            "command/request command/reply joint_states wrist_pose wrist_wrench)");
  EXPECT_EQ(error_of("[record]\nfolder =\n"), "test.ini:2: key 'record.folder' = '': empty folder");
  EXPECT_EQ(error_of("[record]\nbag_size_mib = 0\n"),
            "test.ini:2: key 'record.bag_size_mib' = '0': out of range [0.0625, 1.04858e+06]");
  EXPECT_EQ(error_of("[record]\nenabled = maybe\n"),
            "test.ini:2: key 'record.enabled' = 'maybe': not a boolean (true/false)");
  EXPECT_EQ(error_of("[record]\nbag_size_mib = 100\ntotal_size_mib = 10\n"),
            "test.ini: key 'record.total_size_mib' must be at least record.bag_size_mib");
}

TEST(Config, MissingFileIsAnError) {
  try {
    (void)load_config("/nonexistent/hapticd.ini");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/hapticd.ini: cannot open"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace hapticd::daemon

namespace hapticd::daemon {
namespace {

TEST(Config, CommandLineOverridesApplyAfterTheFile) {
  const auto cfg =
      parse_config("[loop]\nrate_hz = 500\n", "t.ini", "/etc/hapticd",
                   {"loop.rate_hz=250", "glove.device = /dev/ttyUSB3", "dds.config_file=/x/y.xml"});
  EXPECT_DOUBLE_EQ(cfg.loop.rate_hz, 250.0);
  EXPECT_EQ(cfg.glove.device, "/dev/ttyUSB3");
  EXPECT_EQ(cfg.dds.config_file, "/x/y.xml");
  try {
    (void)parse_config("", "t.ini", "/", {"loop.rate_hz=fast"});
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "--set loop.rate_hz: key 'loop.rate_hz' = 'fast': not a number");
  }
  EXPECT_THROW((void)parse_config("", "t.ini", "/", {"loop.nope=1"}), ConfigError);
  EXPECT_THROW((void)parse_config("", "t.ini", "/", {"loop.rate_hz"}), ConfigError);
}

}  // namespace
}  // namespace hapticd::daemon

namespace hapticd::daemon {
namespace {

// A two-hand configuration: each hand's glove, model and devices in its own section, keyed as the
// one-hand sections' keys (hand.SIDE.glove.*, hand.SIDE.wrist.*, hand.SIDE.fingers.*, and the
// [hand] keys directly). Lines: [hand.right] 3, right_extra 15, [hand.left] 15 (+ the extra's
// lines), left_extra 25 (with no right_extra).
std::string two_hands(const std::string& right_extra = "", const std::string& left_extra = "") {
  return "[force]\nsettings_file = f.ini\n"
         "[hand.right]\n"
         "glove.transport = serial\nglove.device = /dev/serial/by-id/usb-FTDI_A1-if00-port0\n"
         "glove.profile = p.ini\nglove.calibration_file = r.ini\n"
         "length_m = 0.2\nwrist.kind = plugin\nwrist.plugin = sim\nwrist.profile = w.ini\n"
         "fingers.kind = plugin\nfingers.plugin = sim\nfingers.profile = g.ini\n" +
         right_extra +
         "[hand.left]\n"
         "glove.transport = serial\nglove.device = /dev/serial/by-id/usb-FTDI_B2-if00-port0\n"
         "glove.profile = p.ini\nglove.calibration_file = l.ini\n"
         "breadth_m = 0.08\nwrist.kind = plugin\nwrist.plugin = sim\nwrist.profile = w.ini\n"
         "wrist.plugin_config = motion=m.ini\n" +
         left_extra;
}

/// `text` with its first `from` replaced by `to`.
std::string with(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

const std::string kBesideTwoHands =
    ": a one-hand section beside [hand.right] and [hand.left]: in a two-hand configuration each "
    "hand's glove, model and force devices are keys of its own section (hand.right.glove.device, "
    "hand.left.wrist.kind, ...)";

TEST(ConfigTwoHands, EachHandIsReadIntoItsUnitBoundToItsSide) {
  const auto cfg = parse_config(two_hands(), "t.ini", "/etc/hapticd");
  ASSERT_EQ(cfg.hands.size(), 2u);
  const auto& r = cfg.hands[0];
  const auto& l = cfg.hands[1];
  EXPECT_EQ(r.side, hand::Side::kRight);
  EXPECT_EQ(l.side, hand::Side::kLeft);
  EXPECT_EQ(r.glove.side, hand::Side::kRight);
  EXPECT_EQ(l.glove.side, hand::Side::kLeft);
  EXPECT_EQ(r.glove.side_source, "t.ini:3: [hand.right]");
  EXPECT_EQ(l.glove.side_source, "t.ini:15: [hand.left]");
  EXPECT_EQ(r.glove.device, "/dev/serial/by-id/usb-FTDI_A1-if00-port0");
  EXPECT_EQ(l.glove.device, "/dev/serial/by-id/usb-FTDI_B2-if00-port0");
  EXPECT_EQ(r.glove.calibration_file, "/etc/hapticd/r.ini");
  EXPECT_EQ(l.glove.calibration_file, "/etc/hapticd/l.ini");
  EXPECT_DOUBLE_EQ(r.hand.length_m, 0.2);
  EXPECT_DOUBLE_EQ(l.hand.length_m, HandConfig{}.length_m);
  EXPECT_DOUBLE_EQ(l.hand.breadth_m, 0.08);
  EXPECT_EQ(r.wrist.kind, ForceDeviceSource::kPlugin);
  EXPECT_EQ(r.fingers.kind, ForceDeviceSource::kPlugin);
  EXPECT_EQ(l.fingers.kind, ForceDeviceSource::kNone);
  EXPECT_EQ(l.wrist.plugin_config, "motion=m.ini");
  EXPECT_EQ(l.wrist.config_dir, "/etc/hapticd");
  // The one-hand fields stay at their defaults: no glove, no device outside the hands.
  EXPECT_EQ(cfg.glove.transport, GloveTransport::kNone);
  EXPECT_EQ(cfg.wrist.kind, ForceDeviceSource::kNone);
  // The default: a fault in one hand zeroes both.
  EXPECT_EQ(cfg.force.fault_zeroes, FaultScope::kBoth);
  const auto own = parse_config(with(two_hands(), "[force]\n", "[force]\nfault_zeroes = own\n"),
                                "t.ini", "/etc/hapticd");
  EXPECT_EQ(own.force.fault_zeroes, FaultScope::kOwn);
  EXPECT_EQ(error_of("[force]\nfault_zeroes = left\n"),
            "test.ini:2: key 'force.fault_zeroes' = 'left': not one of both|own");
  // A --set reaches a hand's key by its full name.
  const auto set =
      parse_config(two_hands(), "t.ini", "/etc/hapticd", {"hand.left.glove.read_timeout_ms=20"});
  EXPECT_EQ(set.hands[1].glove.read_timeout_ms, 20u);
  EXPECT_EQ(set.hands[0].glove.read_timeout_ms, GloveConfig{}.read_timeout_ms);
}

TEST(ConfigTwoHands, AOneHandConfigurationStaysOneHand) {
  for (const char* file : {"/hapticd.ini", "/hapticd-sim.ini"}) {
    const auto cfg = load_config(std::string(HAPTICD_CONFIG_DIR) + file);
    EXPECT_TRUE(cfg.hands.empty()) << file;
  }
  const auto left = parse_config("[glove]\ntransport = none\nside = left\n", "t.ini", "/x");
  EXPECT_TRUE(left.hands.empty());
  EXPECT_EQ(left.glove.side, hand::Side::kLeft);
}

TEST(ConfigTwoHands, BadValuesNameTheHandsKey) {
  EXPECT_EQ(error_of(two_hands("breadth_m = 2\n")),
            "test.ini:15: key 'hand.right.breadth_m' = '2': out of range [0.05, 0.15]");
  EXPECT_EQ(error_of(two_hands("", "glove.port = 0\n")),
            "test.ini:25: key 'hand.left.glove.port' = '0': out of range [1, 65535]");
  EXPECT_EQ(error_of(two_hands("glove.side = right\n")),
            "test.ini:15: key 'hand.right.glove.side' = 'right': a hand's side is its section's: "
            "[hand.right] binds its glove to that hand (drop this key)");
  EXPECT_EQ(error_of(two_hands("colour = red\n")),
            "test.ini:15: key 'hand.right.colour' = 'red': unknown key");
  // [hand] right.length_m is not a key of [hand.right].
  EXPECT_EQ(error_of("[hand]\nright.length_m = 0.2\n"),
            "test.ini:2: key 'hand.right.length_m' = '0.2': unknown key");
  EXPECT_EQ(error_of("[hand.middle]\nlength_m = 0.2\n"),
            "test.ini:1: unknown section [hand.middle]");
  // The one-hand cross-key checks, by the hand's key names.
  EXPECT_EQ(error_of(two_hands("", "fingers.kind = plugin\nfingers.profile = g.ini\n")),
            "test.ini: key 'hand.left.fingers.plugin' is required when hand.left.fingers.kind is "
            "plugin");
  EXPECT_EQ(error_of("[hand.right]\nglove.transport = tcp\nglove.port = 1\n"
                     "glove.calibration_file = c.ini\n[hand.left]\n"),
            "test.ini: key 'hand.right.glove.profile' is required when a glove is configured");
}

TEST(ConfigTwoHands, BothHandsOrOneInTheOneHandSections) {
  EXPECT_EQ(error_of("[hand.left]\nlength_m = 0.2\n"),
            "test.ini:1: [hand.left] without [hand.right]: a two-hand configuration names both "
            "hands; one hand is configured in [glove] (glove.side = left for a left one), [hand], "
            "[wrist] and [fingers]");
  try {
    (void)parse_config("", "t.ini", "/etc/hapticd", {"hand.left.length_m=0.2"});
    ADD_FAILURE() << "half a two-hand configuration from --set was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--set hand.left.length_m: key 'hand.left.length_m' = "
                                          "'0.2': [hand.left] without [hand.right]: ",
                                          0),
              0u)
        << e.what();
  }
  EXPECT_EQ(error_of(two_hands() + "[glove]\ndeadband = false\n"),
            "test.ini:25: [glove]" + kBesideTwoHands);
  EXPECT_EQ(error_of("[wrist]\nkind = none\n" + two_hands()),
            "test.ini:1: [wrist]" + kBesideTwoHands);
  try {
    (void)parse_config(two_hands(), "t.ini", "/etc/hapticd", {"glove.deadband=false"});
    ADD_FAILURE() << "a one-hand --set beside two hands was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--set glove.deadband: key 'glove.deadband' = 'false'" + kBesideTwoHands);
  }
  // Each hand has its glove.
  EXPECT_EQ(error_of(with(two_hands(), "serial\nglove.device = /dev/serial/by-id/usb-FTDI_B2",
                          "none\nglove.device = /dev/serial/by-id/usb-FTDI_B2")),
            "test.ini: key 'hand.left.glove.transport' = 'none': each hand of a two-hand "
            "configuration has its glove (serial, tcp or usb)");
}

// Devices are bound to their hand by identity, never by the order they were found in, and no
// device serves both hands.
TEST(ConfigTwoHands, DevicesAreBoundByIdentityAndNeverShared) {
  const std::string left_tty = "/dev/serial/by-id/usb-FTDI_B2-if00-port0";
  EXPECT_EQ(
      error_of(with(two_hands(), left_tty, "/dev/ttyUSB1")),
      "test.ini: key 'hand.left.glove.device' = '/dev/ttyUSB1': names the port by discovery order "
      "(the kernel numbers ttyUSB/ttyACM as they appear), so the gloves could swap hands: bind it "
      "by identity, /dev/serial/by-id/... (or /dev/serial/by-path/...)");
  EXPECT_NE(error_of(with(two_hands(), left_tty, "/dev/ttyACM0")), "no error");
  EXPECT_EQ(error_of(with(two_hands(), left_tty, "/dev/ttyUSB1-left")), "no error");
  EXPECT_EQ(
      error_of(with(two_hands(), left_tty, "/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0")),
      "no error");
  // A one-hand configuration may still name /dev/ttyUSB0 (one glove cannot swap).
  EXPECT_EQ(error_of("[glove]\ntransport = serial\ndevice = /dev/ttyUSB0\nprofile = p\n"
                     "calibration_file = c\n"),
            "no error");
  // The same tty, USB bridge, TCP port or calibration file for both hands.
  EXPECT_EQ(error_of(with(two_hands(), "FTDI_B2", "FTDI_A1")),
            "test.ini: key 'hand.right.glove.device' and key 'hand.left.glove.device' = "
            "'/dev/serial/by-id/usb-FTDI_A1-if00-port0': one glove cannot be both hands");
  const std::string usb = "glove.transport = usb\nglove.profile = p\n";
  EXPECT_EQ(
      error_of("[hand.right]\n" + usb + "glove.device = serial:A\nglove.calibration_file = r\n" +
               "[hand.left]\n" + usb + "glove.calibration_file = l\n"),
      "test.ini: key 'hand.left.glove.device' = '': with two hands each USB glove is bound "
      "by its FTDI serial number (serial:SERIAL), never the first bridge found");
  EXPECT_EQ(
      error_of("[hand.right]\n" + usb + "glove.device = serial:A\nglove.calibration_file = r\n" +
               "[hand.left]\n" + usb + "glove.device = serial:A\nglove.calibration_file = l\n"),
      "test.ini: key 'hand.right.glove.device' and key 'hand.left.glove.device' = "
      "'serial:A': one glove cannot be both hands");
  EXPECT_EQ(
      error_of("[hand.right]\n" + usb + "glove.device = serial:A\nglove.calibration_file = r\n" +
               "[hand.left]\n" + usb + "glove.device = serial:B\nglove.calibration_file = l\n"),
      "no error");
  const std::string tcp = "glove.transport = tcp\nglove.profile = p\n";
  EXPECT_EQ(error_of("[hand.right]\n" + tcp + "glove.port = 7000\nglove.calibration_file = r\n" +
                     "[hand.left]\n" + tcp + "glove.port = 7000\nglove.calibration_file = l\n"),
            "test.ini: key 'hand.right.glove.port' and key 'hand.left.glove.port' = '7000': both "
            "hands' gloves on one address: each glove has its own port");
  EXPECT_EQ(error_of("[hand.right]\n" + tcp + "glove.port = 7000\nglove.calibration_file = r\n" +
                     "[hand.left]\n" + tcp + "glove.port = 7001\nglove.calibration_file = l\n"),
            "no error");
  EXPECT_EQ(error_of(with(two_hands(), "calibration_file = l.ini", "calibration_file = r.ini")),
            "test.ini: key 'hand.right.glove.calibration_file' and key "
            "'hand.left.glove.calibration_file' = '/etc/hapticd/r.ini': a calibration is of one "
            "hand (its `hand`): each hand has its own file");
  // Two sims are two devices; any other plug-in with one configuration twice is one device.
  const std::string sim = "wrist.plugin = sim\n";
  const std::string both_udp =
      with(with(with(two_hands(), sim, "wrist.plugin = udp\nwrist.plugin_config = host=h1\n"), sim,
                "wrist.plugin = udp\n"),
           "motion=m.ini", "host=h1");
  EXPECT_EQ(error_of(both_udp),
            "test.ini: key 'hand.right.wrist.plugin_config' and key "
            "'hand.left.wrist.plugin_config' = 'host=h1': the same plug-in (udp) with the same "
            "configuration would drive one device from both hands");
  EXPECT_EQ(error_of(with(both_udp, "host=h1", "host=h2")), "no error");
}

}  // namespace
}  // namespace hapticd::daemon
