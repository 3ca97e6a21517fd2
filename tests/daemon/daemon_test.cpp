// The hapticd process: systemd notifications, signals, reload, strict start-up errors.
#include <gtest/gtest.h>
#include <sched.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "keystore.hpp"
#include "run_tool.hpp"
#include "test_domain.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;

const std::string kExe = HAPTICD_BIN_DIR "/hapticd";

// A daemon without devices: the loop, the control thread and the service behaviour only.
const std::string kBare =
    "[loop]\nrate_hz = 1000\ndiagnostics_period_ms = 100\n"
    "[realtime]\npolicy = ignore\nservo_priority = 0\nacquisition_priority = 0\n"
    "lock_memory = false\n[log]\nlevel = info\n";

/// Starts hapticd on `cfg` (environment `env`, stderr into dir/`err_name`), expects it to refuse
/// the start (exit status 1 within `timeout`) and returns what it wrote on stderr.
std::string refused_start(TempDir& dir, const std::string& cfg, std::chrono::seconds timeout,
                          const std::vector<std::string>& env = {},
                          const std::string& err_name = "err") {
  ChildProcess d(kExe, {"--config", cfg}, env, (dir.path() / err_name).string());
  EXPECT_EQ(d.wait_exit(timeout).value_or(-1), 1);
  return read_file(dir.path() / err_name);
}

TEST(Daemon, NotifiesReadyWatchdogAndStoppingAndExitsWithinOneSecond) {
  TempDir dir;
  const auto cfg = dir.write("h.ini", kBare);
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  ChildProcess d(kExe, {"--config", cfg}, {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=100000"},
                 (dir.path() / "err").string());
  ASSERT_TRUE(notify.wait_for("READY=1", 5s)) << read_file(dir.path() / "err");
  // WatchdogSec/2 = 50 ms: several pings within half a second.
  EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 2s));
  const auto t0 = std::chrono::steady_clock::now();
  d.signal(SIGTERM);
  const auto rc = d.wait_exit(3s);
  const auto took = std::chrono::steady_clock::now() - t0;
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
  EXPECT_LT(took, 1s);
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 100ms));
  const auto err = read_file(dir.path() / "err");
  EXPECT_NE(err.find("<5>hapticd: SIGTERM: stopping"), std::string::npos) << err;
  EXPECT_NE(err.find("<6>hapticd: stopped cleanly"), std::string::npos) << err;
}

TEST(Daemon, SigintStopsToo) {
  TempDir dir;
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  ChildProcess d(kExe, {"--config", dir.write("h.ini", kBare)}, {"NOTIFY_SOCKET=" + sock},
                 (dir.path() / "err").string());
  ASSERT_TRUE(notify.wait_for("READY=1", 5s));
  d.signal(SIGINT);
  const auto rc = d.wait_exit(3s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
}

TEST(Daemon, BadReloadKeepsRunningOnTheLastGoodConfig) {
  TempDir dir;
  const auto cfg = dir.write("h.ini", kBare);
  const auto status = (dir.path() / "status").string();
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  ChildProcess d(kExe, {"--config", cfg, "--status-file", status}, {"NOTIFY_SOCKET=" + sock},
                 (dir.path() / "err").string());
  ASSERT_TRUE(notify.wait_for("READY=1", 5s));
  ASSERT_TRUE(eventually([&] { return std::filesystem::exists(status); }, 3s));
  dir.write("h.ini", kBare + "[loop]\nrate_hz = fast\n");
  d.signal(SIGHUP);
  const auto err_path = dir.path() / "err";
  ASSERT_TRUE(eventually(
      [&] { return read_file(err_path).find("reload refused") != std::string::npos; }, 3s));
  EXPECT_NE(read_file(err_path).find("h.ini:"), std::string::npos);
  // Still ticking: the status file keeps advancing.
  const auto before = read_file(status);
  ASSERT_TRUE(eventually([&] { return read_file(status) != before; }, 3s));
  EXPECT_NE(read_file(status).find("rate_hz="), std::string::npos);
  // A good reload afterwards is taken; a restart-only change is reported as such.
  dir.write("h.ini",
            "[loop]\nrate_hz = 500\ndiagnostics_period_ms = 100\n[realtime]\npolicy = "
            "ignore\nservo_priority = 0\nacquisition_priority = 0\nlock_memory = false\n");
  d.signal(SIGHUP);
  ASSERT_TRUE(
      eventually([&] { return read_file(err_path).find("reload done") != std::string::npos; }, 3s));
  EXPECT_NE(read_file(err_path).find("loop.rate_hz changed: takes effect on restart"),
            std::string::npos);
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(3s).value_or(-1), 0);
}

TEST(Daemon, BadConfigAtStartIsAnErrorNamingFileLineAndKey) {
  TempDir dir;
  const auto cfg = dir.write("h.ini", "[loop]\nrate_hz = 1000\nstale_timeout = 5\n");
  const auto err = refused_start(dir, cfg, 5s);
  EXPECT_NE(err.find("<3>hapticd: " + cfg + ":3: key 'loop.stale_timeout' = '5': unknown key"),
            std::string::npos)
      << err;
}

TEST(Daemon, EnforcedRealtimeRequestThatIsRefusedStopsTheStart) {
  TempDir dir;
  // CPU 1000 does not exist on this machine: the affinity request is refused.
  const auto cfg =
      dir.write("h.ini",
                "[realtime]\npolicy = enforce\nservo_priority = 0\nlock_memory = false\n"
                "servo_cpus = 1000\n");
  const auto err = refused_start(dir, cfg, 5s);
  EXPECT_NE(err.find("realtime.policy = enforce"), std::string::npos) << err;
}

TEST(Daemon, IgnoredRealtimeRequestIsLoggedAndTheDaemonRuns) {
  TempDir dir;
  const auto cfg =
      dir.write("h.ini",
                "[realtime]\npolicy = ignore\nservo_priority = 0\nlock_memory = false\n"
                "servo_cpus = 1000\n");
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  ChildProcess d(kExe, {"--config", cfg}, {"NOTIFY_SOCKET=" + sock}, (dir.path() / "err").string());
  ASSERT_TRUE(notify.wait_for("READY=1", 5s));
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(3s).value_or(-1), 0);
  const auto err = read_file(dir.path() / "err");
  EXPECT_NE(err.find("<4>hapticd: real-time request refused (policy ignore): CPU affinity 1000"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("normal scheduling, memory not locked, any CPU"), std::string::npos) << err;
}

// The scheduling policy and priority of each of a process's threads, by thread name.
std::map<std::string, std::pair<int, int>> thread_policies(pid_t pid) {
  std::map<std::string, std::pair<int, int>> out;
  const auto tasks = std::filesystem::path("/proc") / std::to_string(pid) / "task";
  for (const auto& t : std::filesystem::directory_iterator(tasks)) {
    std::ifstream comm(t.path() / "comm");
    std::string name;
    std::getline(comm, name);
    const auto tid = static_cast<pid_t>(std::stol(t.path().filename().string()));
    sched_param sp{};
    const int policy = ::sched_getscheduler(tid);
    if (policy < 0 || ::sched_getparam(tid, &sp) != 0) continue;  // the thread just ended
    out[name] = {policy, sp.sched_priority};
  }
  return out;
}

TEST(Daemon, ServoAndPublisherThreadsRunAtTheirConfiguredPriorities) {
  TempDir dir;
  const auto cfg =
      dir.write("h.ini",
                "[loop]\nrate_hz = 1000\n[realtime]\npolicy = ignore\nservo_priority = 41\n"
                "acquisition_priority = 0\npublisher_priority = 13\nlock_memory = false\n"
                "[dds]\ndomain_id = " +
                    std::to_string(daemon::dds::test::test_domain_id()) +
                    "\nconfig_file = " + daemon::dds::test::loopback_config() + "\n");
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  ChildProcess d(kExe, {"--config", cfg}, {"NOTIFY_SOCKET=" + sock}, (dir.path() / "err").string());
  ASSERT_TRUE(notify.wait_for("READY=1", 5s)) << read_file(dir.path() / "err");
  const auto err = read_file(dir.path() / "err");
  if (err.find("refused") != std::string::npos || err.find("not granted") != std::string::npos) {
    d.signal(SIGTERM);
    (void)d.wait_exit(3s);
    GTEST_SKIP() << "this machine does not grant SCHED_FIFO: " << err;
  }
  const auto threads = thread_policies(d.pid());
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(3s).value_or(-1), 0);
  ASSERT_TRUE(threads.count("hapticd-servo")) << "no servo thread";
  ASSERT_TRUE(threads.count("hapticd-pub")) << "no DDS publisher thread";
  EXPECT_EQ(threads.at("hapticd-servo"), std::make_pair(SCHED_FIFO, 41));
  EXPECT_EQ(threads.at("hapticd-pub"), std::make_pair(SCHED_FIFO, 13));
  // Everything else (Cyclone's own threads, the control thread) stays at normal priority.
  for (const auto& [name, pol] : threads) {
    if (name == "hapticd-servo" || name == "hapticd-pub") continue;
    EXPECT_EQ(pol.first, SCHED_OTHER) << name;
  }
}

// The [dds] section of a bare daemon on this test's domain, with `extra` lines.
std::string with_dds(const std::string& extra) {
  return kBare +
         "[dds]\ndomain_id = " + std::to_string(hapticd::daemon::dds::test::test_domain_id()) +
         "\n" + extra;
}

TEST(Daemon, SecurityOffOnANonLoopbackInterfaceIsRefusedAtStart) {
  TempDir dir;
  // The shipped workstation config binds Cyclone to eth0: refused before DDS is touched.
  const auto cfg = dir.write(
      "h.ini", with_dds("config_file = " HAPTICD_CONFIG_DIR "/dds/cyclonedds-workstation.xml\n"));
  const auto err = refused_start(dir, cfg, 10s);
  EXPECT_NE(err.find("refusing to start with dds.security = off on a network beyond this host"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("interface 'eth0' is not a loopback interface"), std::string::npos) << err;
  EXPECT_NE(err.find("dds.allow_insecure_network = true"), std::string::npos) << err;
}

TEST(Daemon, SecurityOffWithNoCycloneConfigIsRefusedAtStart) {
  TempDir dir;
  const auto cfg = dir.write("h.ini", with_dds(""));
  // No dds.config_file and an empty CYCLONEDDS_URI: Cyclone would pick an interface itself.
  const auto err = refused_start(dir, cfg, 10s, {"CYCLONEDDS_URI="});
  EXPECT_NE(err.find("Cyclone picks a network interface itself"), std::string::npos) << err;
}

TEST(Daemon, SecurityEnforceNeedsTheEnclavesFiles) {
  TempDir dir;
  const auto cfg = dir.write(
      "h.ini", with_dds("security = enforce\nkeystore = " + (dir.path() / "none").string() +
                        "\nconfig_file = " HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml\n"));
  const auto err = refused_start(dir, cfg, 10s);
  EXPECT_NE(err.find((dir.path() / "none/enclaves/hapticd/daemon/identity_ca.cert.pem").string() +
                     ": missing or not readable"),
            std::string::npos)
      << err;
  const auto no_keystore = dir.write("k.ini", with_dds("security = enforce\n"));
  const auto err2 = refused_start(dir, no_keystore, 10s, {}, "err2");
  EXPECT_NE(err2.find("key 'dds.keystore' is required"), std::string::npos) << err2;
}

TEST(Daemon, WithSecurityTheOperatorCommandsAndTheViewerIsRefused) {
  namespace ks = hapticd::tools::keystore;
  TempDir dir;
  const auto keystore = dir.path() / "ks";
  ks::create(keystore);
  ks::add_enclave(keystore, "/hapticd/daemon", {ks::Role::daemon});
  ks::add_enclave(keystore, "/hapticd/operator", {ks::Role::op});
  ks::add_enclave(keystore, "/hapticd/viewer", {ks::Role::viewer});
  const std::string loopback = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
  const auto cfg =
      dir.write("h.ini", with_dds("security = enforce\nkeystore = " + keystore.string() +
                                  "\nconfig_file = " + loopback + "\n"));
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  ChildProcess d(kExe, {"--config", cfg}, {"NOTIFY_SOCKET=" + sock}, (dir.path() / "err").string());
  ASSERT_TRUE(notify.wait_for("READY=1", 10s)) << read_file(dir.path() / "err");
  const std::vector<std::string> common{
      "--domain",     std::to_string(hapticd::daemon::dds::test::test_domain_id()),
      "--dds-config", loopback,
      "--keystore",   keystore.string(),
      "-t",           "30"};
  auto args = [&](const std::string& command, const std::string& enclave) {
    std::vector<std::string> a{command, "--enclave", enclave, "--json"};
    a.insert(a.end(), common.begin(), common.end());
    return a;
  };
  const auto viewer = hapticd::daemon::dds::test::run_tool(
      "hapticd-ctl", args("status", "/hapticd/viewer"), scaled(60s));
  EXPECT_EQ(viewer.exit_code, 2) << viewer.out << viewer.err;
  // The viewer's permissions do not grant the command topics: refused by its own participant.
  EXPECT_NE(viewer.err.find("'hapticd/command/request'"), std::string::npos) << viewer.err;
  EXPECT_NE(viewer.err.find("Not Allowed By Security"), std::string::npos) << viewer.err;
  const auto op = hapticd::daemon::dds::test::run_tool(
      "hapticd-ctl", args("status", "/hapticd/operator"), scaled(60s));
  EXPECT_EQ(op.exit_code, 0) << op.out << op.err;
  EXPECT_NE(op.out.find("\"ok\":true"), std::string::npos) << op.out;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(5s).value_or(-1), 0);
}

}  // namespace
}  // namespace hapticd::test
