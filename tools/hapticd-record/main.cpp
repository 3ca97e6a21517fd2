// hapticd-record --out DIR [--topics T,...] [--duration S] [--domain N]: records hapticd's DDS
// topics into a rosbag2 bag (sqlite3 storage), each message as the CDR bytes that were on the
// wire (docs/RECORDING.md). SIGINT/SIGTERM (or --duration) close the bag cleanly; a kill -9
// loses at most the open batch (100 ms).
// Exit status: 0 after a clean close, 1 on a storage or DDS failure, 2 on usage errors.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "hapticd/daemon/bag/recorder.hpp"
#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/bag/writer.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"
#include "hapticd/tools/stop_signal.hpp"

namespace hapticd::tools {
namespace {

using namespace daemon::dds;
namespace bag = hapticd::daemon::bag;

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

int run(const std::string& out, const std::vector<std::string>& names, double duration_s,
        const DdsToolOptions& dds) {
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

  Participant participant(tool_participant(dds, dds_config(), "hapticd-record"));
  bag::TopicTap tap(participant, topics);
  bag::BagWriter writer(out, topics, {});
  std::fprintf(stderr, "hapticd-record: recording %zu topics on domain %u into %s\n", topics.size(),
               participant.domain_id(), writer.db_path().c_str());

  const auto start = std::chrono::steady_clock::now();
  const auto end = duration_s > 0
                       ? start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(duration_s))
                       : std::chrono::steady_clock::time_point::max();
  const bag::MessageSink sink = [&writer](std::size_t i, std::int64_t ts,
                                          std::span<const std::uint8_t> cdr) {
    return writer.write(i, ts, cdr);
  };
  int status = 0;
  while (!stop_requested() && std::chrono::steady_clock::now() < end) {
    if (tap.pass(sink) < 0) {
      std::fprintf(stderr, "hapticd-record: %s\n",
                   tap.error().empty() ? writer.error().c_str() : tap.error().c_str());
      status = 1;
      break;
    }
    if (!writer.flush_if_due()) {
      std::fprintf(stderr, "hapticd-record: %s\n", writer.error().c_str());
      status = 1;
      break;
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

/// --help's text, its topic list read from the bag's table (each by its name below /hapticd/),
/// so a topic added there is listed here too.
std::string about() {
  std::string text =
      "hapticd-record: records hapticd's DDS topics into a rosbag2 bag (metadata.yaml + sqlite3), "
      "each message as its CDR bytes, until SIGINT/SIGTERM or --duration.\nTopics (default all):";
  constexpr std::string_view kPrefix = "/hapticd/";
  for (const auto& t : bag::all_topics()) {
    std::string_view name = t.bag_name;
    if (name.starts_with(kPrefix)) name.remove_prefix(kPrefix.size());
    text += ' ';
    text += name;
  }
  return text + " (or their DDS or ROS names)";
}

}  // namespace
}  // namespace hapticd::tools

int main(int argc, char** argv) {
  using namespace hapticd::tools;
  CLI::App app{about()};
  std::string out;
  std::vector<std::string> topics;
  double duration = 0;
  app.add_option("-o,--out", out, "bag folder to create (must not exist, or be empty)")->required();
  app.add_option("--topics", topics, "topics to record, comma-separated")->delimiter(',');
  app.add_option("-d,--duration", duration, "stop after S seconds (default: until a signal)")
      ->check(CLI::NonNegativeNumber);
  DdsToolOptions dds("/hapticd/recorder");
  add_dds_tool_options(app, dds);
  return parse_and_run_until_stopped(app, argc, argv, "hapticd-record",
                                     [&] { return run(out, topics, duration, dds); });
}
