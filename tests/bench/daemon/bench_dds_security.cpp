// What DDS Security costs on the hand-state hop (docs/SECURITY.md, docs/BENCHMARKS.md "DDS
// Security"): hapticd/hand_state written by a participant authenticated as /hapticd/daemon, read
// by another process authenticated as /hapticd/viewer, one way, from the writer's
// CLOCK_MONOTONIC stamp to the reader's take (same host). Three set-ups in the same run:
//   BM_HandStateHop/0  security off (the baseline)
//   BM_HandStateHop/1  governance with topic data and metadata SIGNed (discovery encrypted, RTPS
//                      messages signed)
//   BM_HandStateHop/2  the same with topic data and metadata ENCRYPTed (SROS2's default)
// Each repetition starts a reader process (this binary, re-executed with --reader), waits for it to
// match (the handshake, untimed), then writes 2000 samples 1 ms apart. Keystores are made fresh in
// a temporary folder. On loopback (config/dds/cyclonedds-loopback.xml), and across a veth pair
// between two network namespaces (tests/support/netns.hpp; needs root or CAP_NET_ADMIN, else those
// are skipped with the reason), the writer in one, the reader in the other, each on the shipped
// workstation config bound to its veth end:
//   BM_HandStateHopVeth/0..2   the same three set-ups across the veth
//   BM_DdsperfVeth/0..2        Cyclone's ddsperf (cyclonedds-tools) across the same veth with the
//                              same governance: `ping 1000Hz size 2k` in one namespace, `pong` in
//                              the other, its per-second round-trip percentiles (medians of them)
//   BM_ServoWakeupVeth/0, /2   hapticd itself on simulated devices in the first namespace,
//                              security off (allow_insecure_network) or ENCRYPT, a viewer
//                              (hapticd-echo) reading hand state from the other for 12 s: the
//                              servo's wake-up p50/p99 and overruns from its --status-file
//   build/ci/bin/bench_dds_security --benchmark_repetitions=5
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/publisher.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "hapticd/tools/domain_claim.hpp"
#include "keystore.hpp"
#include "keystore_edit.hpp"
#include "loopback_dds.hpp"
#include "netns.hpp"
#include "netns_dds.hpp"

namespace {

using namespace hapticd::daemon::dds;
using namespace std::chrono_literals;
namespace ks = hapticd::tools::keystore;
namespace fs = std::filesystem;

constexpr int kSamples = 2000;
std::uint32_t g_domain = 0;
fs::path g_dir;
std::string g_self;
// The veth pair and each end's Cyclone config (null: namespaces unavailable, g_no_net says why).
std::unique_ptr<hapticd::test::NetnsPair> g_net;
std::string g_no_net;
std::string g_xml[2];       // the files
std::string g_xml_text[2];  // their text

const char* keystore_of(int mode) {
  return mode == 1 ? "sign" : "encrypt";
}

// A participant of this run's domain in set-up `mode` as `enclave` (no security for mode 0), on
// Cyclone config `config` (empty: CYCLONEDDS_URI, loopback).
ParticipantConfig participant(int mode, const char* name, const char* enclave,
                              const std::string& config = {}) {
  ParticipantConfig pc;
  pc.domain_id = g_domain;
  pc.name = name;
  pc.config = config;
  if (mode != 0) {
    pc.security = {SecurityMode::enforce, (g_dir / keystore_of(mode)).string(), enclave};
  }
  return pc;
}

// The reader process: takes hand states until kSamples arrived or 60 s passed, prints
// "p50_us p99_us received".
int run_reader(int mode, const std::string& config) {
  const Participant p(participant(mode, "bench-reader", "/hapticd/viewer", config));
  const Topic t = make_topic<HandStateMsg>(p, kHandStateTopic);
  Reader<HandStateMsg> r(p, t, qos::state().keep_last(64));
  std::vector<double> us;
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (us.size() < static_cast<std::size_t>(kSamples) && std::chrono::steady_clock::now() < end) {
    if (!r.wait(100ms)) continue;
    r.take([&](const HandStateMsg& m, const dds_sample_info_t&) {
      us.push_back(static_cast<double>(monotonic_now_ns() - m.tick_time_ns) / 1e3);
    });
  }
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) {
    return us.empty() ? 0.0 : us[std::min(us.size() - 1, static_cast<std::size_t>(q * us.size()))];
  };
  std::printf("%.3f %.3f %zu\n", at(0.5), at(0.99), us.size());
  return 0;
}

const char* label_of(int mode) {
  return mode == 0 ? "security off" : mode == 1 ? "data SIGN" : "data ENCRYPT";
}

// One repetition's hop: the reader re-executed (inside the veth's other namespace when `veth`),
// the writer here (its participant made inside the first namespace when `veth`).
void hand_state_hop(benchmark::State& state, int mode, bool veth) {
  state.SetLabel(std::string(label_of(mode)) + (veth ? ", across a veth pair" : ", loopback"));
  if (veth && !g_net) {
    state.SkipWithError(g_no_net.c_str());
    return;
  }
  for (auto _ : state) {
    state.PauseTiming();
    int out[2];
    if (::pipe(out) != 0) {
      state.SkipWithError("pipe");
      return;
    }
    std::vector<std::string> args{g_self,
                                  "--reader",
                                  std::to_string(mode),
                                  g_dir.string(),
                                  std::to_string(g_domain),
                                  veth ? g_xml[1] : std::string()};
    if (veth) args = g_net->command_in(g_net->b(), g_self, {args.begin() + 1, args.end()});
    std::vector<char*> argv;
    for (auto& a : args)
      argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t child = ::fork();
    if (child == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    {
      std::unique_ptr<Participant> owned;
      if (veth) {
        const hapticd::test::NetnsPair::Enter in_a(*g_net, g_net->a());
        owned = std::make_unique<Participant>(
            participant(mode, "bench-writer", "/hapticd/daemon", g_xml[0]));
      } else {
        owned = std::make_unique<Participant>(participant(mode, "bench-writer", "/hapticd/daemon"));
      }
      const Participant& p = *owned;
      const Topic t = make_topic<HandStateMsg>(p, kHandStateTopic);
      Writer<HandStateMsg> w(p, t, qos::state());
      const auto end = std::chrono::steady_clock::now() + 30s;
      while (w.matched() == 0 && std::chrono::steady_clock::now() < end)
        std::this_thread::sleep_for(10ms);
      if (w.matched() == 0) {
        ::kill(child, SIGKILL);
        ::waitpid(child, nullptr, 0);
        state.SkipWithError("reader not matched within 30 s");
        return;
      }
      std::this_thread::sleep_for(300ms);
      state.ResumeTiming();
      HandStateMsg msg{};
      for (int i = 0; i < 23; ++i)
        std::snprintf(msg.joint_names[i], 32, "joint_%d", i);
      auto next = std::chrono::steady_clock::now();
      for (int i = 0; i < kSamples + 200; ++i) {
        msg.seq = static_cast<std::uint64_t>(i + 1);
        msg.tick_time_ns = monotonic_now_ns();
        w.write(msg);
        next += 1ms;
        std::this_thread::sleep_until(next);
      }
      state.PauseTiming();
    }
    char buf[128] = {};
    std::FILE* f = ::fdopen(out[0], "r");
    const bool got = f != nullptr && std::fgets(buf, sizeof buf, f) != nullptr;
    if (f != nullptr) std::fclose(f);
    ::waitpid(child, nullptr, 0);
    double p50 = 0, p99 = 0;
    std::size_t received = 0;
    if (!got || std::sscanf(buf, "%lf %lf %zu", &p50, &p99, &received) != 3) {
      state.SkipWithError("no result from the reader");
      return;
    }
    state.counters["one_way_p50_us"] = p50;
    state.counters["one_way_p99_us"] = p99;
    state.counters["received"] = static_cast<double>(received);
    state.ResumeTiming();
  }
}
void BM_HandStateHop(benchmark::State& state) {
  hand_state_hop(state, static_cast<int>(state.range(0)), false);
}
void BM_HandStateHopVeth(benchmark::State& state) {
  hand_state_hop(state, static_cast<int>(state.range(0)), true);
}
// Security off, SIGN, ENCRYPT; one iteration per repetition, in real time.
void three_setups(benchmark::internal::Benchmark* b) {
  b->Arg(0)->Arg(1)->Arg(2)->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_HandStateHop)->Apply(three_setups);
BENCHMARK(BM_HandStateHopVeth)->Apply(three_setups);

// Labels a veth benchmark; false (skipped with the reason) when the pair could not be made.
bool veth_ready(benchmark::State& state, int mode, const char* what) {
  state.SetLabel(std::string(label_of(mode)) + what);
  if (g_net) return true;
  state.SkipWithError(g_no_net.c_str());
  return false;
}

// ddsperf's Cyclone config for one end in set-up `mode`: the end's hapticd config plus a
// Security element naming the "/bench/ddsperf" enclave (whose permissions allow every topic:
// ddsperf's are not hapticd's) and the keystore's governance.
std::string ddsperf_config(int mode, int end) {
  std::string xml = g_xml_text[end];
  if (mode == 0) return xml;
  const fs::path ks = g_dir / keystore_of(mode);
  const fs::path e = ks / "enclaves/bench/ddsperf";
  const auto uri = [](const fs::path& p) { return "file:" + p.string(); };
  const std::string security =
      "<Security><Authentication><Library path=\"dds_security_auth\" "
      "initFunction=\"init_authentication\" finalizeFunction=\"finalize_authentication\"/>"
      "<IdentityCA>" +
      uri(e / "identity_ca.cert.pem") +
      "</IdentityCA>"
      "<IdentityCertificate>" +
      uri(e / "cert.pem") +
      "</IdentityCertificate>"
      "<PrivateKey>" +
      uri(e / "key.pem") +
      "</PrivateKey></Authentication>"
      "<AccessControl><Library path=\"dds_security_ac\" initFunction=\"init_access_control\" "
      "finalizeFunction=\"finalize_access_control\"/>"
      "<PermissionsCA>" +
      uri(e / "permissions_ca.cert.pem") +
      "</PermissionsCA>"
      "<Governance>" +
      uri(ks / "enclaves/governance.p7s") +
      "</Governance>"
      "<Permissions>" +
      uri(e / "permissions.p7s") +
      "</Permissions></AccessControl>"
      "<Cryptographic><Library path=\"dds_security_crypto\" initFunction=\"init_crypto\" "
      "finalizeFunction=\"finalize_crypto\"/></Cryptographic></Security>";
  const auto at = xml.find("</Domain>");
  xml.insert(at, security);
  return xml;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// ddsperf ping (1 kHz, 2 KiB) in the second namespace against ddsperf pong in the first, 12 s;
// the per-second lines after the first two (the handshake) give the round-trip figures.
void BM_DdsperfVeth(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  if (!veth_ready(state, mode, ", ddsperf across a veth pair")) return;
  const std::string ddsperf = "/usr/bin/ddsperf";
  if (::access(ddsperf.c_str(), X_OK) != 0) {
    state.SkipWithError("no /usr/bin/ddsperf (Debian's cyclonedds-tools)");
    return;
  }
  for (auto _ : state) {
    state.PauseTiming();
    const fs::path pong_xml = g_dir / ("ddsperf-pong-" + std::to_string(mode) + ".xml");
    const fs::path ping_xml = g_dir / ("ddsperf-ping-" + std::to_string(mode) + ".xml");
    std::ofstream(pong_xml) << ddsperf_config(mode, 0);
    std::ofstream(ping_xml) << ddsperf_config(mode, 1);
    const std::string domain = std::to_string(g_domain);
    auto pong = hapticd::test::spawn_in(
        *g_net, g_net->a(), ddsperf, {"-i", domain, "-D", "20", "pong"},
        {"CYCLONEDDS_URI=file://" + pong_xml.string()}, (g_dir / "ddsperf-pong.out").string());
    state.ResumeTiming();
    const auto r = g_net->run(g_net->b(), "/usr/bin/env",
                              {"CYCLONEDDS_URI=file://" + ping_xml.string(), ddsperf, "-i", domain,
                               "-D", "12", "ping", "1000Hz", "size", "2k"},
                              60s);
    state.PauseTiming();
    pong->signal(SIGTERM);
    (void)pong->wait_exit(10s);
    const std::regex line(
        "size [0-9]+ mean [0-9.]+us min [0-9.]+us 50% ([0-9.]+)us 90% "
        "[0-9.]+us 99% ([0-9.]+)us max [0-9.]+us cnt ([0-9]+)");
    std::vector<double> p50, p99;
    double count = 0;
    int n = 0;
    for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), line);
         it != std::sregex_iterator(); ++it, ++n) {
      if (n < 2) continue;
      p50.push_back(std::stod((*it)[1]));
      p99.push_back(std::stod((*it)[2]));
      count += std::stod((*it)[3]);
    }
    if (p50.empty()) {
      state.SkipWithError(("no ddsperf figures: " + r.out.substr(0, 400) + r.err).c_str());
      return;
    }
    state.counters["rtt_p50_us"] = median(p50);
    state.counters["rtt_p99_us"] = median(p99);
    state.counters["one_way_p50_us"] = median(p50) / 2;
    state.counters["roundtrips"] = count;
    state.ResumeTiming();
  }
}
BENCHMARK(BM_DdsperfVeth)->Apply(three_setups);

// The servo's wake-up figures while its hand state crosses the veth to a viewer, security off
// (mode 0, allow_insecure_network) or ENCRYPT (mode 2): hapticd-sim.ini on this run's glove.
void BM_ServoWakeupVeth(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  if (!veth_ready(state, mode, ", hapticd servo, viewer across a veth pair")) return;
  for (auto _ : state) {
    state.PauseTiming();
    hapticd::sim::GloveSimConfig gc;
    gc.realtime_priority = 60;
    gc.seed = 5;
    hapticd::sim::SimGloveServer glove(
        gc, std::make_shared<hapticd::sim::ConstantMotion>(hapticd::hand::SensorAngles{}));
    const fs::path run = g_dir / ("servo-" + std::to_string(mode));
    fs::create_directories(run);
    glove.serve_pty((run / "glove").string());
    hapticd::calib::save_calibration(
        (run / "calibration.ini").string(),
        hapticd::sim::truth_calibration(hapticd::sim::GloveSensorModel::random_glove(5, 22, 8)));
    std::vector<std::string> args{
        "--config",      HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
        "--status-file", (run / "status").string(),
        "--set",         "glove.device=" + (run / "glove").string(),
        "--set",         "glove.calibration_file=" + (run / "calibration.ini").string(),
        "--set",         "glove.calibration_dir=" + (run / "state").string(),
        "--set",         "loop.diagnostics_period_ms=500",
        "--set",         "dds.domain_id=" + std::to_string(g_domain),
        "--set",         "dds.config_file=" + g_xml[0]};
    const std::string ks = (g_dir / keystore_of(mode)).string();
    if (mode == 0) {
      args.insert(args.end(), {"--set", "dds.allow_insecure_network=true"});
    } else {
      args.insert(args.end(), {"--set", "dds.security=enforce", "--set", "dds.keystore=" + ks,
                               "--set", "dds.enclave=/hapticd/daemon"});
    }
    auto daemon = hapticd::test::spawn_in(*g_net, g_net->a(), HAPTICD_BIN_DIR "/hapticd", args, {},
                                          (run / "hapticd.err").string());
    std::vector<std::string> echo{"hand_state",   "--rate",   "-t",
                                  "12",           "--domain", std::to_string(g_domain),
                                  "--dds-config", g_xml[1]};
    if (mode != 0) echo.insert(echo.end(), {"--keystore", ks, "--enclave", "/hapticd/viewer"});
    state.ResumeTiming();
    const auto r = g_net->run(g_net->b(), HAPTICD_BIN_DIR "/hapticd-echo", echo, 60s);
    state.PauseTiming();
    std::ifstream in(run / "status");
    std::string status;
    std::getline(in, status);
    daemon->signal(SIGTERM);
    (void)daemon->wait_exit(10s);
    const auto field = [&](const std::string& key) {
      const std::regex re(key + "=([0-9.]+)");
      std::smatch m;
      return std::regex_search(status, m, re) ? std::stod(m[1]) : -1.0;
    };
    const std::regex total("total: ([0-9.]+) Hz");
    std::smatch hz;
    if (field("ticks") <= 0 || !std::regex_search(r.out, hz, total)) {
      state.SkipWithError(("no status or no hand state: " + status + " / " + r.out).c_str());
      return;
    }
    state.counters["wakeup_p50_us"] = field("wakeup_p50_us");
    state.counters["wakeup_p99_us"] = field("wakeup_p99_us");
    state.counters["overruns_per_1k_ticks"] = 1000.0 * field("overruns") / field("ticks");
    state.counters["viewer_hz"] = std::stod(hz[1]);
    state.ResumeTiming();
  }
}
BENCHMARK(BM_ServoWakeupVeth)
    ->Arg(0)
    ->Arg(2)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  hapticd::daemon::dds::test::use_loopback_config();
  g_self = fs::read_symlink("/proc/self/exe").string();
  if (argc == 6 && std::string(argv[1]) == "--reader") {
    g_dir = argv[3];
    g_domain = static_cast<std::uint32_t>(std::stoul(argv[4]));
    return run_reader(std::atoi(argv[2]), argv[5]);
  }
  const auto claim = hapticd::tools::claim_domain(20, 200, static_cast<std::uint32_t>(getpid()));
  g_domain = claim.id();
  std::string tmpl = (fs::temp_directory_path() / "hapticd-bench-sec-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) return 1;
  g_dir = tmpl;
  for (const auto& [name, protection] :
       {std::pair{"sign", ks::Protection::sign}, std::pair{"encrypt", ks::Protection::encrypt}}) {
    ks::create(g_dir / name, {protection});
    ks::add_enclave(g_dir / name, "/hapticd/daemon", {ks::Role::daemon});
    ks::add_enclave(g_dir / name, "/hapticd/viewer", {ks::Role::viewer});
    ks::add_enclave(g_dir / name, "/bench/ddsperf", {ks::Role::daemon});
    // ddsperf's topics are not hapticd's: its enclave may publish and subscribe every topic in
    // every partition (ddsperf's ping and pong use partitions),
    // re-signed by the keystore's CA with the openssl tool.
    const fs::path e = g_dir / name / "enclaves/bench/ddsperf";
    const std::string all = std::regex_replace(
        hapticd::test::read_file(e / "permissions.xml"),
        std::regex("<topics>(\\s*<topic>[^<]*</topic>)*\\s*</topics>"),
        "<topics><topic>*</topic></topics><partitions><partition>*</partition></partitions>");
    hapticd::test::resign_permissions(g_dir / name, e, all);
  }
  std::string why;
  g_net = hapticd::test::NetnsPair::create({"10.200.30.1", "10.200.30.2"}, why);
  if (g_net) {
    g_xml[0] = hapticd::test::workstation_config_for(g_net->a(), g_net->b().address);
    g_xml[1] = hapticd::test::workstation_config_for(g_net->b(), g_net->a().address);
    for (int end = 0; end < 2; ++end) {
      const fs::path p = g_dir / ("veth-" + std::to_string(end) + ".xml");
      g_xml_text[end] = g_xml[end];
      std::ofstream(p) << g_xml_text[end];
      g_xml[end] = p.string();
    }
  } else {
    g_no_net = why;
    std::fprintf(stderr, "bench_dds_security: the veth benchmarks are skipped: %s\n", why.c_str());
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  g_net.reset();
  std::error_code ec;
  fs::remove_all(g_dir, ec);
  return 0;
}
