// hapticd-record --out DIR [--topics T,...] [--duration S] [--domain N]: records hapticd's DDS
// topics into a rosbag2 bag (sqlite3 storage), each message as the CDR bytes that were on the
// wire (docs/RECORDING.md). SIGINT/SIGTERM (or --duration) close the bag cleanly; a kill -9
// loses at most the open batch (100 ms).
// Exit status: 0 after a clean close, 1 on a storage or DDS failure, 2 on usage errors.
#include <dds/ddsi/ddsi_serdata.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bag_topics.hpp"
#include "bag_writer.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"
#include "hapticd/tools/stop_signal.hpp"

namespace hapticd::tools {
namespace {

using namespace daemon::dds;

std::int64_t wall_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// The reader's QoS: the writer's reliability and durability, with a deep history of its own so
/// a burst (the recorder busy committing) is queued rather than overwritten.
Qos reader_qos(bag::QosKind kind) {
  switch (kind) {
    case bag::QosKind::kState:
      return Qos().best_effort().keep_last(4096).volatile_durability();
    case bag::QosKind::kLatched:
      return Qos().reliable().keep_last(64).transient_local();
    case bag::QosKind::kCommand:
      return Qos().reliable().keep_last(256).volatile_durability();
  }
  return Qos();
}

/// $CYCLONEDDS_URI with a larger socket receive buffer on top: at full rate (about 6 MB/s on
/// loopback) Cyclone's default 1 MiB overflows, and samples are lost, whenever the machine
/// deschedules the recorder for a few tens of milliseconds. 16 MiB is asked for and whatever the
/// kernel grants (net.core.rmem_max) accepted.
std::string dds_config() {
  std::string cfg;
  if (const char* uri = std::getenv("CYCLONEDDS_URI"); uri != nullptr && *uri != '\0') {
    const std::string u = uri;
    cfg = (u.starts_with("<") || u.find("://") != std::string::npos) ? u : "file://" + u;
    cfg += ",";
  }
  return cfg +
         "<CycloneDDS><Domain Id=\"any\"><Internal><SocketReceiveBufferSize min=\"default\" "
         "max=\"16MiB\"/></Internal></Domain></CycloneDDS>";
}

struct Subscription {
  const bag::BagTopic* topic;
  std::unique_ptr<Topic> dds_topic;
  Entity reader;
  Entity condition;
};

int run(const std::string& out, const std::vector<std::string>& names, double duration_s,
        std::optional<std::uint32_t> domain, const hapticd::tools::DdsSecurityOptions& security) {
  std::vector<const bag::BagTopic*> topics;
  if (names.empty()) {
    for (const auto& t : bag::all_topics())
      topics.push_back(&t);
  } else {
    for (const auto& n : names) {
      const auto* t = bag::find_topic(n);
      if (t == nullptr) {
        std::fprintf(stderr, "hapticd-record: --topics: unknown topic '%s' (see --help)\n",
                     n.c_str());
        return kExitUsage;
      }
      bool dup = false;
      for (const auto* have : topics)
        dup = dup || have == t;
      if (!dup) topics.push_back(t);
    }
  }

  ParticipantConfig pc;
  pc.name = "hapticd-record";
  if (domain) pc.domain_id = *domain;
  pc.config = dds_config();
  pc.security = security_for_tool(security.keystore, security.enclave, security.default_enclave);
  Participant participant(pc);
  Entity waitset(check(dds_create_waitset(participant.handle()), "create waitset"));
  std::vector<Subscription> subs;
  subs.reserve(topics.size());
  for (std::size_t i = 0; i < topics.size(); ++i) {
    const auto& t = *topics[i];
    Subscription s{&t, nullptr, {}, {}};
    s.dds_topic = std::make_unique<Topic>(participant, std::string(t.dds_name), t.descriptor,
                                          qos_for_topic(t.dds_name));
    s.reader = Entity(check(dds_create_reader(participant.handle(), s.dds_topic->handle(),
                                              reader_qos(t.qos).get(), nullptr),
                            "create reader on topic '" + std::string(t.dds_name) + "'"));
    s.condition = Entity(check(dds_create_readcondition(s.reader.handle(), DDS_ANY_STATE),
                               "create read condition on '" + std::string(t.dds_name) + "'"));
    check(dds_waitset_attach(waitset.handle(), s.condition.handle(), static_cast<dds_attach_t>(i)),
          "attach read condition on '" + std::string(t.dds_name) + "'");
    subs.push_back(std::move(s));
  }

  bag::BagWriter writer(out, topics, {});
  std::fprintf(stderr, "hapticd-record: recording %zu topics on domain %u into %s\n", topics.size(),
               participant.domain_id(), writer.db_path().c_str());

  const auto start = std::chrono::steady_clock::now();
  const auto end = duration_s > 0
                       ? start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(duration_s))
                       : std::chrono::steady_clock::time_point::max();
  constexpr std::uint32_t kBatch = 64;
  ddsi_serdata* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  std::vector<std::uint8_t> buffer;
  buffer.reserve(64 * 1024);
  int status = 0;
  // Woken by the waitset when idle; while data flows, one pass over every reader each 10 ms (the
  // readers' deep histories hold what arrives meanwhile): a wake-up per pass, not per sample.
  bool busy = false;
  while (!stop_requested() && std::chrono::steady_clock::now() < end && status == 0) {
    if (busy) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    } else {
      dds_attach_t triggered[16];
      const dds_return_t n = dds_waitset_wait(waitset.handle(), triggered, 16, DDS_MSECS(20));
      if (n < 0) {
        std::fprintf(stderr, "hapticd-record: waitset: %s\n", dds_strretcode(n));
        status = 1;
        break;
      }
    }
    busy = false;
    // Drain every reader (not only the triggered ones: one pass keeps all topics moving).
    for (std::size_t i = 0; i < subs.size() && status == 0; ++i) {
      for (;;) {
        const dds_return_t got =
            dds_takecdr(subs[i].reader.handle(), samples, kBatch, infos, DDS_ANY_STATE);
        if (got <= 0) break;
        busy = true;
        const std::int64_t now = wall_ns();
        for (dds_return_t k = 0; k < got; ++k) {
          if (infos[k].valid_data && status == 0) {
            const std::uint32_t size = ddsi_serdata_size(samples[k]);
            buffer.resize(size);
            ddsi_serdata_to_ser(samples[k], 0, size, buffer.data());
            // The writer's source timestamp (its wall clock at dds_write, this host): the
            // session's own timing, not the moment of this pass.
            const std::int64_t ts = infos[k].source_timestamp > 0 ? infos[k].source_timestamp : now;
            if (!writer.write(i, ts, buffer)) {
              std::fprintf(stderr, "hapticd-record: %s\n", writer.error().c_str());
              status = 1;
            }
          }
          ddsi_serdata_unref(samples[k]);
        }
        if (static_cast<std::uint32_t>(got) < kBatch) break;
      }
    }
    if (status == 0 && !writer.flush_if_due()) {
      std::fprintf(stderr, "hapticd-record: %s\n", writer.error().c_str());
      status = 1;
    }
  }
  writer.close();
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "hapticd-record: %llu messages in %.1f s into %s\n",
               static_cast<unsigned long long>(writer.message_count()), secs, out.c_str());
  for (std::size_t i = 0; i < topics.size(); ++i) {
    std::fprintf(stderr, "  %-26s %llu\n", std::string(topics[i]->bag_name).c_str(),
                 static_cast<unsigned long long>(writer.message_count(i)));
  }
  return status;
}

}  // namespace
}  // namespace hapticd::tools

int main(int argc, char** argv) {
  using namespace hapticd::tools;
  CLI::App app{
      "hapticd-record: records hapticd's DDS topics into a rosbag2 bag (metadata.yaml + sqlite3), "
      "each message as its CDR bytes, until SIGINT/SIGTERM or --duration.\nTopics (default all): "
      "glove_raw hand_state force_command contacts diagnostics status command/request "
      "command/reply joint_states wrist_pose wrist_wrench (or their DDS or ROS names)"};
  std::string out;
  std::vector<std::string> topics;
  double duration = 0;
  std::optional<std::uint32_t> domain;
  app.add_option("-o,--out", out, "bag folder to create (must not exist, or be empty)")->required();
  app.add_option("--topics", topics, "topics to record, comma-separated")->delimiter(',');
  app.add_option("-d,--duration", duration, "stop after S seconds (default: until a signal)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--domain", domain, "DDS domain id (default 0; $CYCLONEDDS_URI is the config)")
      ->check(CLI::Range(0, 232));
  hapticd::tools::DdsSecurityOptions security{"", "", "/hapticd/recorder"};
  hapticd::tools::add_dds_security_options(app, security);
  if (auto rc = parse_args(app, argc, argv)) return *rc;
  install_stop_signals();
  try {
    return run(out, topics, duration, domain, security);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-record: %s\n", e.what());
    return 1;
  }
}
