#include "recording.hpp"

#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "hapticd/common/text.hpp"
#include "hapticd/daemon/bag/recorder.hpp"
#include "hapticd/daemon/bag/writer.hpp"
#include "log.hpp"

namespace hapticd::daemon::detail {
namespace {

namespace fs = std::filesystem;

/// Bytes of the regular files under `dir` (what a folder of bags occupies).
std::uintmax_t folder_bytes(const fs::path& dir) {
  std::uintmax_t total = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code fec;
    if (it->is_regular_file(fec)) {
      const auto n = it->file_size(fec);
      if (!fec) total += n;
    }
  }
  return total;
}

std::uintmax_t file_bytes(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

/// UTC now as 2026-12-23T23-10-05Z (no colons: a folder name every tool takes).
std::string utc_stamp() {
  return common::utc_text(std::time(nullptr), common::UtcStyle::kFolderName);
}

std::uintmax_t mib(double m) {
  return static_cast<std::uintmax_t>(std::llround(m * 1048576.0));
}

}  // namespace

struct SelfRecorder::Impl {
  RecordConfig config;
  std::vector<const bag::BagTopic*> topics;
  std::unique_ptr<bag::TopicTap> tap;
  std::unique_ptr<bag::BagWriter> writer;
  std::string session;          ///< FOLDER/hapticd-STAMP: bags are SESSION_0, SESSION_1, ...
  unsigned part = 0;            ///< of the open bag
  std::uintmax_t closed_bytes;  ///< the folder's bytes outside the open bag (earlier ones too)
  std::uintmax_t bag_limit, total_limit;
  std::uintmax_t measured = 0;  ///< open_bytes() when last asked
  std::uintmax_t pending = 0;   ///< sample bytes inserted since

  void open_bag() {
    const fs::path dir = session + "_" + std::to_string(part);
    writer = std::make_unique<bag::BagWriter>(dir, topics, bag::BagWriter::Options{});
    measured = open_bytes();
    pending = 0;
  }
  /// The open bag as it will be on disk: its database (the open transaction's pages included;
  /// the WAL is transient) and metadata.yaml.
  [[nodiscard]] std::uintmax_t open_bytes() const {
    return writer->database_bytes() + file_bytes(writer->db_path().parent_path() / "metadata.yaml");
  }
  /// Whether the open bag holds `room` bytes or more, checked before each sample. The database is
  /// asked (PRAGMA page_count) only when an upper bound of its growth since it was last asked
  /// could reach `room`: the inserts of N sample bytes add at most 2 N bytes of pages (table
  /// leaves fill to ~97 % when appended, the timestamp index's entries are 20 bytes) plus the
  /// pages that one insert's b-tree splits can take (a leaf of the table, one of the index, an
  /// interior page: 3 pages). So far from a limit it costs an addition; within about 200 kB of
  /// it, a page_count per sample.
  [[nodiscard]] bool holds(std::uintmax_t room) {
    if (measured + 2 * pending + 3 * bag::BagWriter::Options{}.page_size < room) return false;
    measured = open_bytes();
    pending = 0;
    return measured >= room;
  }
};

SelfRecorder::SelfRecorder(const RecordConfig& config, const dds::Participant& participant)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = config;
  const fs::path folder = config.folder;
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder)) {
    throw std::runtime_error("record.folder = '" + config.folder + "': cannot create the folder: " +
                             (ec ? ec.message() : std::string("not a folder")));
  }
  if (::access(folder.c_str(), W_OK | X_OK) != 0) {
    throw std::runtime_error("record.folder = '" + config.folder +
                             "': cannot write into it: " + std::strerror(errno));
  }
  if (config.topics.empty()) {
    for (const auto& t : bag::all_topics())
      m.topics.push_back(&t);
  } else {
    for (const auto& n : config.topics) {
      const auto* t = bag::find_topic(n);
      bool dup = false;
      for (const auto* have : m.topics)
        dup = dup || have == t;
      if (t != nullptr && !dup) m.topics.push_back(t);
    }
  }
  m.bag_limit = mib(config.bag_size_mib);
  m.total_limit = mib(config.total_size_mib);
  m.closed_bytes = folder_bytes(folder);
  std::string session = (folder / ("hapticd-" + utc_stamp())).string();
  for (int k = 2; fs::exists(session + "_0"); ++k)
    session = (folder / ("hapticd-" + utc_stamp() + "-" + std::to_string(k))).string();
  m.session = session;
  if (m.closed_bytes >= m.total_limit) {
    state_ = "stopped: the folder holds " + std::to_string(m.closed_bytes >> 20) +
             " MiB, record.total_size_mib is " + std::to_string(m.total_limit >> 20) +
             " MiB: not recording";
    log_line(LogLevel::kWarning, "record: %s (%s)", state_.c_str(), config.folder.c_str());
    return;
  }
  try {
    m.open_bag();
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("record.folder = '") + config.folder + "': " + e.what());
  }
  m.tap = std::make_unique<bag::TopicTap>(participant, m.topics);
  current_bag_ = m.writer->db_path().parent_path().string();
  bags_.store(1, std::memory_order_relaxed);
  log_line(LogLevel::kInfo,
           "record: %zu topics into %s (a new bag each %.1f MiB, stop at %.1f MiB)",
           m.topics.size(), current_bag_.c_str(), config.bag_size_mib, config.total_size_mib);
}

SelfRecorder::~SelfRecorder() {
  stop();
}

void SelfRecorder::start() {
  if (!impl_->writer || thread_.joinable()) return;
  thread_ = std::thread([this] { run(); });
  pthread_setname_np(thread_.native_handle(), "hapticd-record");
}

void SelfRecorder::stop() noexcept {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  Impl& m = *impl_;
  if (m.writer) {
    try {
      m.writer->close();
      log_line(LogLevel::kInfo, "record: %llu messages in %u bags, the last %s",
               static_cast<unsigned long long>(messages()), bags(), current_bag().c_str());
    } catch (const std::exception& e) {
      log_line(LogLevel::kError, "record: %s", e.what());
    }
    m.writer.reset();
  }
  m.tap.reset();
}

std::string SelfRecorder::state() const {
  const std::lock_guard<std::mutex> lock(state_mutex_);
  return state_;
}

std::string SelfRecorder::current_bag() const {
  const std::lock_guard<std::mutex> lock(state_mutex_);
  return current_bag_;
}

void SelfRecorder::set_state(std::string s) {
  const std::lock_guard<std::mutex> lock(state_mutex_);
  state_ = std::move(s);
}

void SelfRecorder::close_bag() {
  Impl& m = *impl_;
  m.writer->close();
  m.closed_bytes = folder_bytes(m.config.folder);
}

void SelfRecorder::rotate() {
  Impl& m = *impl_;
  close_bag();
  ++m.part;
  m.open_bag();
  {
    const std::lock_guard<std::mutex> lock(state_mutex_);
    current_bag_ = m.writer->db_path().parent_path().string();
  }
  bags_.fetch_add(1, std::memory_order_relaxed);
  log_line(LogLevel::kInfo, "record: bag %u: %s", bags(), current_bag().c_str());
}

void SelfRecorder::run() noexcept {
  Impl& m = *impl_;
  std::uint64_t count = 0;
  // The limits are checked before each sample, not once per pass: a pass may take thousands of
  // queued samples (a recorder thread the machine starved; TSan), megabytes that would all go
  // past a limit checked after it. So the folder passes record.total_size_mib by at most what
  // the last sample's insert added, and a bag record.bag_size_mib likewise.
  bool limit_reached = false;
  const bag::MessageSink sink = [&](std::size_t i, std::int64_t ts,
                                    std::span<const std::uint8_t> cdr) {
    const auto total_room = [&] {
      return m.total_limit > m.closed_bytes ? m.total_limit - m.closed_bytes : 0;
    };
    if (m.holds(total_room())) {
      limit_reached = true;
      return false;
    }
    // A new bag before this sample (an empty bag is never rotated: it takes any one sample).
    if (m.writer->message_count() > 0 && m.holds(m.bag_limit)) {
      rotate();
      if (m.holds(total_room())) {
        limit_reached = true;
        return false;
      }
    }
    if (!m.writer->write(i, ts, cdr)) return false;
    m.pending += cdr.size();
    ++count;
    return true;
  };
  auto fail = [&](const std::string& why) {
    set_state("stopped: " + why);
    log_line(LogLevel::kError, "record: stopped: %s (the daemon goes on without recording)",
             why.c_str());
  };
  try {
    // After stop is asked for, one more pass takes what is still queued.
    for (bool last = false; !last;) {
      last = stop_.load(std::memory_order_acquire);
      const long taken = m.tap->pass(sink);
      messages_.store(count, std::memory_order_relaxed);
      if (limit_reached) {
        close_bag();
        const std::string bag = m.writer->db_path().parent_path().string();
        m.writer.reset();
        set_state("stopped: the folder holds " + std::to_string(m.closed_bytes >> 20) +
                  " MiB, record.total_size_mib reached");
        log_line(LogLevel::kWarning,
                 "record: stopped: %s holds %.1f MiB, record.total_size_mib = %.1f reached (the "
                 "last bag %s is complete; the daemon goes on without recording)",
                 m.config.folder.c_str(), static_cast<double>(m.closed_bytes) / 1048576.0,
                 m.config.total_size_mib, bag.c_str());
        break;
      }
      if (taken < 0) {
        fail(m.tap->error().empty() ? m.writer->error() : m.tap->error());
        break;
      }
      if (!m.writer->flush_if_due()) {
        fail(m.writer->error());
        break;
      }
    }
  } catch (const std::exception& e) {
    fail(e.what());
  }
  messages_.store(count, std::memory_order_relaxed);
  // Readers no one drains would hold up to their history: gone with the recording.
  m.tap.reset();
}

}  // namespace hapticd::daemon::detail
