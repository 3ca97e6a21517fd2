// hapticd-replay DIR [--rate R] [--start S] [--loop] [--domain N] [--wait S]: publishes a bag that
// hapticd-record wrote (rosbag2, sqlite3 storage) back on DDS, each message's CDR bytes as
// recorded, on its original topic with the daemon's QoS and its original timing (scaled by
// --rate), so hapticd-echo and ROS tools see a past session as live (docs/RECORDING.md).
// Exit status: 0 when the bag was played, 1 on a bag or DDS error, 2 on usage errors.
#include <dds/ddsi/ddsi_serdata.h>
#include <sqlite3.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"
#include "hapticd/tools/stop_signal.hpp"

namespace hapticd::tools {
namespace {

using namespace daemon::dds;
namespace bag = hapticd::daemon::bag;

/// The Cyclone type (sertype) of `topic` in this participant's domain. The C API of Cyclone 0.10
/// has no call that returns it, but every sample carries it: a writer and a reader of the topic in
/// a partition of their own (no one else's reader matches it) exchange one zero sample locally,
/// and the serdata taken from the reader points at the domain's sertype for that type.
const ddsi_sertype* probe_sertype(const Participant& participant, const Topic& topic,
                                  const bag::BagTopic& t) {
  Qos qos = Qos().reliable().keep_last(1).volatile_durability();
  dds_qset_partition1(const_cast<dds_qos_t*>(qos.get()), "hapticd-replay-type-probe");
  Entity publisher(check(dds_create_publisher(participant.handle(), qos.get(), nullptr),
                         "create probe publisher"));
  Entity subscriber(check(dds_create_subscriber(participant.handle(), qos.get(), nullptr),
                          "create probe subscriber"));
  const std::string what = "probe the type of '" + std::string(t.dds_name) + "'";
  Entity reader(check(dds_create_reader(subscriber.handle(), topic.handle(), qos.get(), nullptr),
                      what + ": reader"));
  Entity writer(check(dds_create_writer(publisher.handle(), topic.handle(), qos.get(), nullptr),
                      what + ": writer"));
  std::vector<unsigned char> zero(t.descriptor->m_size, 0);
  // Unbounded strings and sequences are null pointers of length 0 in a zero sample: valid.
  check(dds_write(writer.handle(), zero.data()), what + ": write");
  for (int i = 0; i < 200; ++i) {
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t info;
    if (dds_takecdr(reader.handle(), &sd, 1, &info, DDS_ANY_STATE) == 1) {
      const ddsi_sertype* type = sd->type;
      ddsi_serdata_unref(sd);
      return type;  // owned by the topic, which outlives the replay
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  throw DdsError(what + ": no local sample arrived");
}

struct Output {
  const bag::BagTopic* topic;
  std::unique_ptr<Topic> dds_topic;
  Entity writer;
  const ddsi_sertype* type = nullptr;
};

std::int64_t mono_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until_mono(std::int64_t t) {
  timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR &&
         !stop_requested()) {
  }
}

class Db {
 public:
  explicit Db(const std::filesystem::path& dir) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
      throw std::runtime_error(dir.string() + ": not a bag folder");
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() == ".db3") path_ = e.path();
    }
    if (path_.empty()) throw std::runtime_error(dir.string() + ": no .db3 file (sqlite3 storage)");
    // Read-write, so that sqlite can replay a write-ahead log a killed recorder left.
    if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
      throw std::runtime_error(path_.string() + ": " + sqlite3_errmsg(db_));
    }
    sqlite3_busy_timeout(db_, 2000);
  }
  ~Db() { sqlite3_close(db_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  sqlite3_stmt* prepare(const char* sql) const {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &st, nullptr) != SQLITE_OK) {
      throw std::runtime_error(path_.string() + ": " + sql + ": " + sqlite3_errmsg(db_));
    }
    return st;
  }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  sqlite3* db_ = nullptr;
};

std::string column_text(sqlite3_stmt* st, int c) {
  const auto* t = sqlite3_column_text(st, c);
  return t ? reinterpret_cast<const char*>(t) : "";
}

int run(const std::string& dir, double rate, double start_s, bool loop, double wait_s,
        const DdsToolOptions& dds) {
  Db db(dir);
  Participant participant(tool_participant(dds, "", "hapticd-replay"));

  std::map<std::int64_t, Output> outputs;
  {
    sqlite3_stmt* st = db.prepare("SELECT id, name, type, serialization_format FROM topics");
    while (sqlite3_step(st) == SQLITE_ROW) {
      const std::int64_t id = sqlite3_column_int64(st, 0);
      const std::string name = column_text(st, 1), type = column_text(st, 2),
                        format = column_text(st, 3);
      const auto* t = bag::find_bag_topic(name);
      if (t == nullptr || t->ros_type != type || format != "cdr") {
        std::fprintf(
            stderr,
            "hapticd-replay: %s: topic '%s' of type '%s' (%s): not a hapticd topic, skipped\n",
            db.path().c_str(), name.c_str(), type.c_str(), format.c_str());
        continue;
      }
      Output o{t, nullptr, {}, nullptr};
      o.dds_topic = std::make_unique<Topic>(participant, std::string(t->dds_name), t->descriptor,
                                            qos_for_topic(t->dds_name));
      o.type = probe_sertype(participant, *o.dds_topic, *t);
      o.writer = Entity(check(dds_create_writer(participant.handle(), o.dds_topic->handle(),
                                                qos_for_topic(t->dds_name).get(), nullptr),
                              "create writer on topic '" + std::string(t->dds_name) + "'"));
      outputs.emplace(id, std::move(o));
    }
    sqlite3_finalize(st);
  }
  if (outputs.empty()) {
    std::fprintf(stderr, "hapticd-replay: %s: no hapticd topic to play\n", db.path().c_str());
    return 1;
  }
  if (wait_s > 0) {  // until some reader matched one of the writers (discovery takes a moment)
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(wait_s));
    bool matched = false;
    while (!matched && !stop_requested() && std::chrono::steady_clock::now() < end) {
      for (const auto& [id, o] : outputs)
        matched = matched || matched_readers(o.writer.handle()) > 0;
      if (!matched) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // The writer sees the reader before the reader has finished matching the writer: give the
    // subscriber's side a moment, or its first samples are lost.
    if (matched) std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }

  sqlite3_stmt* first = db.prepare("SELECT MIN(timestamp) FROM messages");
  std::int64_t t0 = 0;
  if (sqlite3_step(first) == SQLITE_ROW) t0 = sqlite3_column_int64(first, 0);
  sqlite3_finalize(first);
  t0 += static_cast<std::int64_t>(start_s * 1e9);

  sqlite3_stmt* st = db.prepare(
      "SELECT topic_id, timestamp, data FROM messages WHERE timestamp >= ? ORDER BY timestamp, id");
  std::uint64_t played = 0;
  int status = 0;
  do {
    sqlite3_reset(st);
    sqlite3_bind_int64(st, 1, t0);
    const std::int64_t wall0 = mono_ns();
    while (!stop_requested() && status == 0) {
      const int rc = sqlite3_step(st);
      if (rc == SQLITE_DONE) break;
      if (rc != SQLITE_ROW) {
        std::fprintf(stderr, "hapticd-replay: %s: read messages: %s\n", db.path().c_str(),
                     sqlite3_errstr(rc));
        status = 1;
        break;
      }
      const auto it = outputs.find(sqlite3_column_int64(st, 0));
      if (it == outputs.end()) continue;
      const std::int64_t offset = sqlite3_column_int64(st, 1) - t0;
      sleep_until_mono(wall0 + static_cast<std::int64_t>(static_cast<double>(offset) / rate));
      const auto* data = sqlite3_column_blob(st, 2);
      const int size = sqlite3_column_bytes(st, 2);
      if (size < 4) continue;  // not even an encapsulation header
      ddsrt_iovec_t iov;
      iov.iov_base = const_cast<void*>(data);
      iov.iov_len = static_cast<ddsrt_iov_len_t>(size);
      ddsi_serdata* sd = ddsi_serdata_from_ser_iov(it->second.type, SDK_DATA, 1, &iov,
                                                   static_cast<std::size_t>(size));
      if (sd == nullptr) {
        std::fprintf(stderr, "hapticd-replay: %s: a message of '%s' is not valid CDR, skipped\n",
                     db.path().c_str(), std::string(it->second.topic->bag_name).c_str());
        continue;
      }
      const dds_return_t w = dds_writecdr(it->second.writer.handle(), sd);  // takes the reference
      if (w < 0) {
        std::fprintf(stderr, "hapticd-replay: write '%s': %s\n",
                     std::string(it->second.topic->dds_name).c_str(), dds_strretcode(w));
        status = 1;
      }
      ++played;
    }
  } while (loop && !stop_requested() && status == 0);
  sqlite3_finalize(st);
  std::fprintf(stderr, "hapticd-replay: %llu messages played from %s\n",
               static_cast<unsigned long long>(played), db.path().c_str());
  return status;
}

}  // namespace
}  // namespace hapticd::tools

int main(int argc, char** argv) {
  using namespace hapticd::tools;
  CLI::App app{
      "hapticd-replay: publishes a bag hapticd-record wrote back on DDS, each message's "
      "CDR as recorded, with its original timing."};
  std::string dir;
  double rate = 1.0, start = 0.0, wait = 0.0;
  bool loop = false;
  app.add_option("bag", dir, "bag folder (metadata.yaml + *.db3)")->required();
  app.add_option("-r,--rate", rate, "playback speed factor (default 1)")
      ->check(CLI::Range(0.01, 100.0));
  app.add_option("-s,--start", start, "skip the first S seconds of the bag")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("-l,--loop", loop, "play the bag again and again until a signal");
  app.add_option("--wait", wait, "first wait up to S seconds for a subscriber to match")
      ->check(CLI::NonNegativeNumber);
  // A replay publishes what the daemon published: it needs an enclave with the daemon role.
  DdsToolOptions dds("/hapticd/daemon");
  add_dds_tool_options(app, dds);
  return parse_and_run_until_stopped(app, argc, argv, "hapticd-replay",
                                     [&] { return run(dir, rate, start, loop, wait, dds); });
}
