// DDS Security over a network this machine builds for itself (tests/support/netns.hpp): hapticd on
// simulated devices in one network namespace, its Cyclone config the shipped workstation one
// bound to that namespace's veth end with the other end as its unicast peer; the clients
// (hapticd-echo, hapticd-ctl, an in-process scene reader) in the other namespace. A viewer reads
// hand state and the scene but cannot command; an operator enables forces; a participant without a
// certificate, one from another CA, one with tampered and one with expired permissions receive
// nothing and change nothing. With security off, the veth is refused by --check and at start.
// Skipped, with the reason, where network namespaces cannot be made.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "keystore.hpp"
#include "keystore_edit.hpp"
#include "netns.hpp"
#include "netns_dds.hpp"
#include "test_domain.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;
namespace ks = hapticd::tools::keystore;

const std::string kExe = HAPTICD_BIN_DIR "/hapticd";
constexpr const char* kDaemonAddress = "10.200.20.1";
constexpr const char* kClientAddress = "10.200.20.2";

// A small closed tetrahedron scene, so the scene topic has an object without the demo's 100k
// triangles.
std::string write_scene(const TempDir& dir) {
  dir.write("tetra.obj",
            "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\n"
            "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  return dir.write("tetra.ini",
                   "[scene]\nname = tetra\n[object.tetra]\nmesh = tetra.obj\nunits = m\n"
                   "position_m = 0.0 0.6 0.3\nstiffness_n_per_m = 500\n");
}

// An outsider's tools against the secured daemon across the veth.
struct Outsider {
  const char* what;
  bool other_ca;  ///< else: this keystore, or no security when `enclave` is empty
  const char* enclave;
  int echo_exit;
  int ctl_exit;
};

class SecureNetwork : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    keys_ = new TempDir();
    make_test_keystores(keys_->path());  // ks (with "tampered") and other-ca
    const auto a = keys_->path() / "ks";
    ks::add_enclave(a, "/hapticd/expired", {ks::Role::op});
    // Expired: an operator's permissions whose validity ended in 2020, properly signed by the CA.
    const auto dir = a / "enclaves/hapticd/expired";
    std::string xml = read_file(dir / "permissions.xml");
    xml = std::regex_replace(xml, std::regex("<not_before>[^<]*</not_before>"),
                             "<not_before>2019-01-01T00:00:00</not_before>");
    xml = std::regex_replace(xml, std::regex("<not_after>[^<]*</not_after>"),
                             "<not_after>2020-01-01T00:00:00</not_after>");
    resign_permissions(a, dir, xml);
  }
  static void TearDownTestSuite() {
    delete keys_;
    keys_ = nullptr;
  }
  static std::string keystore() { return (keys_->path() / "ks").string(); }
  static std::string other_keystore() { return (keys_->path() / "other-ca").string(); }

  void SetUp() override {
    std::string why;
    if (impairment_) {
      std::string why_relay;
      net_ = NetnsPair::create_impaired({kDaemonAddress, kClientAddress}, *impairment_, why,
                                        why_relay);
      if (net_ && !why_relay.empty()) {
        std::printf("impairment applied by the relay link, not tc netem: %s\n", why_relay.c_str());
      }
    } else {
      net_ = NetnsPair::create({kDaemonAddress, kClientAddress}, why);
    }
    if (!net_) GTEST_SKIP() << why;
    daemon_xml_ = dir_.write("daemon.xml", workstation_config_for(net_->a(), kClientAddress));
    client_xml_ = dir_.write("client.xml", workstation_config_for(net_->b(), kDaemonAddress));
    sim::GloveSimConfig gc;
    gc.realtime_priority = 60;
    gc.seed = 21;
    hand::SensorAngles still{};
    glove_ =
        std::make_unique<sim::SimGloveServer>(gc, std::make_shared<sim::ConstantMotion>(still));
    link_ = (dir_.path() / "glove").string();
    glove_->serve_pty(link_);
    cal_ = (dir_.path() / "calibration.ini").string();
    calib::save_calibration(cal_,
                            sim::truth_calibration(sim::GloveSensorModel::random_glove(21, 22, 8)));
  }

  void TearDown() override {
    if (daemon_) {
      daemon_->signal(SIGTERM);
      (void)daemon_->wait_exit(10s);
    }
  }

  /// hapticd-sim.ini on this test's glove, domain and scene, in the daemon's namespace.
  std::vector<std::string> daemon_args(const std::vector<std::string>& dds_sets) const {
    std::vector<std::string> a{
        "--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
        "--set",    "glove.device=" + link_,
        "--set",    "glove.calibration_file=" + cal_,
        "--set",    "glove.calibration_dir=" + (dir_.path() / "state").string(),
        "--set",    "touch.scene=" + write_scene(dir_),
        "--set",    "dds.domain_id=" + std::to_string(dds::test::test_domain_id()),
        "--set",    "dds.config_file=" + daemon_xml_};
    for (const auto& s : dds_sets)
      a.insert(a.end(), {"--set", s});
    return a;
  }

  void start_secure_daemon() {
    const auto sock = (dir_.path() / "notify").string();
    notify_ = std::make_unique<NotifySocket>(sock);
    daemon_ = spawn_in(*net_, net_->a(), kExe,
                       daemon_args({"dds.security=enforce", "dds.keystore=" + keystore(),
                                    "dds.enclave=/hapticd/daemon"}),
                       {"NOTIFY_SOCKET=" + sock}, err_path());
    ASSERT_TRUE(notify_->wait_for("READY=1", 30s)) << read_file(err_path());
  }

  std::string err_path() const { return (dir_.path() / "hapticd.err").string(); }

  /// A hapticd tool in the clients' namespace; `keystore` empty: without security.
  dds::test::ToolResult client(const std::string& tool, std::vector<std::string> args,
                               const std::string& keystore, const std::string& enclave,
                               std::chrono::seconds timeout) const {
    args.insert(args.end(), {"--domain", std::to_string(dds::test::test_domain_id()),
                             "--dds-config", client_xml_});
    if (!keystore.empty()) args.insert(args.end(), {"--keystore", keystore, "--enclave", enclave});
    return net_->run(net_->b(), HAPTICD_BIN_DIR "/" + tool, args, scaled(timeout) + 30s);
  }

  /// An in-process participant in the clients' namespace, secured with this keystore's `enclave`.
  std::unique_ptr<dds::Participant> client_participant(const std::string& name,
                                                       const std::string& enclave) const {
    const NetnsPair::Enter in_b(*net_, net_->b());
    dds::ParticipantConfig pc;
    pc.domain_id = dds::test::test_domain_id();
    pc.config = client_xml_;
    pc.name = name;
    pc.security = {dds::SecurityMode::enforce, keystore(), enclave};
    return std::make_unique<dds::Participant>(pc);
  }

  /// The daemon's status JSON as the operator reads it over the veth (hapticd-ctl status), waiting
  /// up to `wait` for the reply (discovery and the secure handshake of a new participant first).
  std::string operator_status(std::chrono::seconds wait = 30s) const {
    const auto r = client("hapticd-ctl", {"status", "-t", std::to_string(wait.count())}, keystore(),
                          "/hapticd/operator", wait);
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    return r.out;
  }

  /// How many commands of `what` the daemon's log says it ran.
  int daemon_logged(const std::string& what) const { return count_of(read_file(err_path()), what); }

  void expect_nothing_received_nothing_changed(const std::vector<Outsider>& outsiders);

  static inline TempDir* keys_ = nullptr;
  /// Set by a derived fixture: both ends impaired so (tc netem, or the relay link without it).
  std::optional<Netem> impairment_;
  TempDir dir_;
  std::unique_ptr<NetnsPair> net_;
  std::string daemon_xml_, client_xml_, link_, cal_;
  std::unique_ptr<sim::SimGloveServer> glove_;
  std::unique_ptr<NotifySocket> notify_;
  std::unique_ptr<ChildProcess> daemon_;
};

TEST_F(SecureNetwork, ViewerReadsHandStateAndSceneButItsCommandIsRefused) {
  start_secure_daemon();
  const auto echo = client("hapticd-echo", {"hand_state", "-n", "3", "-t", "30"}, keystore(),
                           "/hapticd/viewer", 30s);
  ASSERT_EQ(echo.exit_code, 0) << echo.err << read_file(err_path());
  EXPECT_NE(echo.out.find("sensor_count: 22"), std::string::npos) << echo.out;

  {
    // The scene, read in-process by a viewer participant made inside the clients' namespace.
    const auto viewer = client_participant("scene-viewer", "/hapticd/viewer");
    const auto topic = dds::make_topic<dds::SceneMsg>(*viewer, dds::kSceneTopic);
    dds::Reader<dds::SceneMsg> reader(*viewer, topic, dds::qos_for_topic(dds::kSceneTopic));
    std::vector<std::string> names;
    EXPECT_TRUE(eventually(
        [&] {
          reader.take([&](const dds::SceneMsg& m, const dds_sample_info_t&) {
            names.clear();
            for (std::uint32_t i = 0; i < m.objects._length; ++i)
              names.emplace_back(m.objects._buffer[i].name);
          });
          return !names.empty();
        },
        30s))
        << "no scene over the veth";
    EXPECT_EQ(names, std::vector<std::string>{"tetra"});
  }

  const auto ctl =
      client("hapticd-ctl", {"enable-forces", "-t", "5"}, keystore(), "/hapticd/viewer", 5s);
  EXPECT_EQ(ctl.exit_code, 2) << ctl.out << ctl.err;
  EXPECT_NE(ctl.err.find("hapticd/command/request"), std::string::npos) << ctl.err;
  EXPECT_NE(ctl.err.find("Not Allowed By Security"), std::string::npos) << ctl.err;
  // No effect on the daemon.
  const std::string status = operator_status();
  EXPECT_NE(status.find("\"forces_enabled\":false"), std::string::npos) << status;
  EXPECT_EQ(daemon_logged("forces enabled by command"), 0) << read_file(err_path());
}

TEST_F(SecureNetwork, OperatorEnablesForcesOverTheVeth) {
  start_secure_daemon();
  const auto ctl =
      client("hapticd-ctl", {"enable-forces", "-t", "30"}, keystore(), "/hapticd/operator", 30s);
  ASSERT_EQ(ctl.exit_code, 0) << ctl.out << ctl.err << read_file(err_path());
  const std::string status = operator_status();
  EXPECT_NE(status.find("\"forces_enabled\":true"), std::string::npos) << status;
  EXPECT_EQ(daemon_logged("forces enabled by command"), 1) << read_file(err_path());
}

void SecureNetwork::expect_nothing_received_nothing_changed(
    const std::vector<Outsider>& outsiders) {
  for (const Outsider& o : outsiders) {
    SCOPED_TRACE(o.what);
    const std::string ks = o.other_ca ? other_keystore() : (*o.enclave ? keystore() : "");
    // The reader and the commander at once (each waits its 4 s out when refused).
    auto reading = std::async(std::launch::async, [&] {
      return client("hapticd-echo", {"hand_state", "-n", "1", "-t", "4"}, ks, o.enclave, 4s);
    });
    const auto ctl = client("hapticd-ctl", {"enable-forces", "-t", "4"}, ks, o.enclave, 4s);
    const auto echo = reading.get();
    EXPECT_EQ(echo.exit_code, o.echo_exit) << echo.out << echo.err;
    EXPECT_EQ(echo.out, "");
    EXPECT_EQ(ctl.exit_code, o.ctl_exit) << ctl.out << ctl.err;
    EXPECT_EQ(ctl.out, "");
    if (o.ctl_exit == 2) {
      EXPECT_NE(ctl.err.find("create participant"), std::string::npos) << ctl.err;
      EXPECT_NE(ctl.err.find(o.enclave), std::string::npos) << ctl.err;
    }
  }
  const std::string status = operator_status();
  EXPECT_NE(status.find("\"forces_enabled\":false"), std::string::npos) << status;
  EXPECT_EQ(daemon_logged("by command"), 0) << read_file(err_path());
}

// Joined but not trusted: nothing arrives (hapticd-echo exits 1), no reply (hapticd-ctl 3).
TEST_F(SecureNetwork, UntrustedParticipantsReceiveNothingAndChangeNothing) {
  start_secure_daemon();
  expect_nothing_received_nothing_changed(
      {{"no certificate", false, "", 1, 3}, {"another CA", true, "/hapticd/operator", 1, 3}});
}

// Bad permissions: their own participant is not created (2), and the tool says which enclave.
TEST_F(SecureNetwork, TamperedOrExpiredPermissionsReceiveNothingAndChangeNothing) {
  start_secure_daemon();
  expect_nothing_received_nothing_changed(
      {{"tampered permissions", false, "/hapticd/tampered", 2, 2},
       {"expired permissions", false, "/hapticd/expired", 2, 2}});
}

TEST_F(SecureNetwork, SecurityOffOnTheVethIsRefusedByCheckAndAtStart) {
  const std::vector<std::string> off{"dds.security=off"};
  const auto check = net_->run(
      net_->a(), kExe,
      [&] {
        auto a = daemon_args(off);
        a.push_back("--check");
        return a;
      }(),
      scaled(30s));
  EXPECT_EQ(check.exit_code, 1) << check.out << check.err;
  const std::string iface = "interface '" + net_->a().ifname + "' is not a loopback interface";
  EXPECT_NE(check.err.find(iface), std::string::npos) << check.err;
  EXPECT_NE(check.err.find("dds.allow_insecure_network = true"), std::string::npos) << check.err;
  EXPECT_NE(check.err.find("hapticd-sim.ini"), std::string::npos) << check.err;

  const auto start = net_->run(net_->a(), kExe, daemon_args(off), scaled(30s));
  EXPECT_EQ(start.exit_code, 1) << start.out << start.err;
  EXPECT_NE(start.err.find("refusing to start with dds.security = off"), std::string::npos)
      << start.err;
  EXPECT_NE(start.err.find(iface), std::string::npos) << start.err;

  // The key named lets it through --check (the site's choice, said out loud).
  const auto allowed = net_->run(
      net_->a(), kExe,
      [&] {
        auto a = daemon_args({"dds.security=off", "dds.allow_insecure_network=true"});
        a.push_back("--check");
        return a;
      }(),
      scaled(30s));
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
}

// The network: 5 % loss, 20 +/- 5 ms delay, a quarter of the packets reordered, on what
// each end sends; security on.
class SecureImpairedNetwork : public SecureNetwork {
 protected:
  SecureImpairedNetwork() { impairment_ = Netem{5, 20, 5, 25}; }
};

// "window: 1000.0 Hz over 1.00 s, 1000 samples, ..." lines of hapticd-echo --rate: their counts.
std::vector<long> window_samples(const std::string& out) {
  std::vector<long> n;
  const std::regex line("window: [0-9.]+ Hz over [0-9.]+ s, ([0-9]+) samples");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), line); it != std::sregex_iterator();
       ++it)
    n.push_back(std::stol((*it)[1]));
  return n;
}

TEST_F(SecureImpairedNetwork, HandStateKeepsArrivingAndCommandsRunExactlyOnce) {
  // Each step's start, on stderr as it happens: a run that ctest kills at its timeout shows
  // where it was (stdout into a pipe is block-buffered and lost with the process). Once, under
  // ASan on a loaded machine, a run was killed at 120 s without a line.
  const auto t0 = std::chrono::steady_clock::now();
  const auto step = [&](const std::string& what) {
    const std::chrono::duration<double> t = std::chrono::steady_clock::now() - t0;
    std::fprintf(stderr, "secure_network: %.1f s: %s\n", t.count(), what.c_str());
  };
  step("starting the daemon");
  start_secure_daemon();
  step("the daemon is ready; hapticd-echo --rate for 12 s");
  // Hand state keeps arriving: once the first samples are in (the secure handshake over the
  // impaired link takes a few round trips), every later one-second window of the watch has some.
  // (Best-effort hand state: a sample overtaken by a newer one is dropped by the reader, so
  // reordering costs more samples than the loss does.)
  const auto rate = client("hapticd-echo", {"hand_state", "--rate", "-t", "12"}, keystore(),
                           "/hapticd/viewer", 12s);
  EXPECT_EQ(rate.exit_code, 0) << rate.err;
  std::printf("hapticd-echo over the impaired link:\n%s", rate.out.c_str());
  std::fflush(stdout);
  const auto windows = window_samples(rate.out);
  const auto first = std::find_if(windows.begin(), windows.end(), [](long n) { return n > 0; });
  ASSERT_NE(first, windows.end()) << "no hand state over the impaired link\n" << rate.out;
  EXPECT_GE(windows.end() - first, 3) << "hand state only at the end\n" << rate.out;
  for (auto it = first; it != windows.end(); ++it)
    EXPECT_GT(*it, 0) << "an empty window after samples arrived:\n" << rate.out;

  // Commands exactly once: an operator client re-sending every 5 ms, far below the round trip
  // (2 x 20 ms), so each request goes out many times; the daemon runs each once (request ids).
  const auto op = client_participant("impaired-operator", "/hapticd/operator");
  const auto request_topic =
      dds::make_topic<dds::CommandRequestMsg>(*op, dds::kCommandRequestTopic);
  dds::Reader<dds::CommandRequestMsg> sent(*op, request_topic,
                                           dds::qos_for_topic(dds::kCommandRequestTopic));
  dds::CommandClient client(*op, "impaired-operator");
  constexpr int kRounds = 3;
  for (int i = 0; i < kRounds; ++i) {
    for (const auto cmd : {dds::kCmdEnableForces, dds::kCmdDisableForces}) {
      step(std::string(cmd) + ", round " + std::to_string(i + 1));
      const auto reply = client.call(cmd, "", scaled(60s), 5ms);
      ASSERT_TRUE(reply) << cmd << ": no reply\n" << read_file(err_path());
      EXPECT_TRUE(reply->ok) << cmd << ": " << reply->message;
    }
  }
  std::size_t copies = 0;
  sent.take([&](const dds::CommandRequestMsg&, const dds_sample_info_t&) { ++copies; }, 4096);
  EXPECT_GT(copies, static_cast<std::size_t>(2 * kRounds)) << "no request was re-sent";
  EXPECT_EQ(daemon_logged("forces enabled by command"), kRounds) << read_file(err_path());
  EXPECT_EQ(daemon_logged("forces disabled by command"), kRounds) << read_file(err_path());

  // The servo's figures (overruns, wake-up p99) are load-dependent, not asserted here: the
  // same-run comparison with the network clean is in docs/BENCHMARKS.md. Printed for the log.
  // A new participant over the impaired link: its discovery and secure handshake lose packets
  // too (Cyclone repeats discovery every 30 s, SPDPInterval's default), so it gets the commands'
  // budget, not the clean network's 30 s (the release suite here, under load: no reply in 30 s).
  step("hapticd-ctl status");
  std::printf(
      "status over the impaired link: %s",
      operator_status(std::chrono::duration_cast<std::chrono::seconds>(scaled(60s))).c_str());
  if (net_->link() == NetnsLink::relay) {
    for (const NetnsSide* side : {&net_->a(), &net_->b()}) {
      const RelayCounts c = net_->relay_counts(*side);
      std::printf("relay, from %s: %llu carried, %llu dropped, %llu reordered\n", side->ns.c_str(),
                  static_cast<unsigned long long>(c.carried),
                  static_cast<unsigned long long>(c.dropped),
                  static_cast<unsigned long long>(c.reordered));
      EXPECT_GT(c.dropped, 0U);  // the impairment was there
    }
  }
}

}  // namespace
}  // namespace hapticd::test
