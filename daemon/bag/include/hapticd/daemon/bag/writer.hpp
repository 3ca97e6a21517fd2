// Writes a rosbag2 bag (sqlite3 storage, schema version 3 as ROS 2 Humble writes it, metadata
// version 5): a folder with metadata.yaml and DIR_0.db3. Messages go in batched transactions
// (WAL, synchronous=NORMAL): a killed process loses at most the open batch (docs/RECORDING.md).
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "hapticd/daemon/bag/topics.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace hapticd::daemon::bag {

/// A set-up or storage error; the message names the file and sqlite's reason.
class BagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class BagWriter {
 public:
  struct Options {
    /// Commit the open transaction when it is this old or holds this many messages.
    std::chrono::milliseconds batch_age{100};
    std::size_t batch_messages = 1000;
    /// sqlite page size (bytes, a power of two 512..65536). 64 KiB: a 2.1 kB hand state takes a
    /// 4 KiB page of its own, and each page is a write(2) into the WAL and another at the
    /// checkpoint; at 64 KiB about thirty share one (docs/BENCHMARKS.md, "Recording").
    int page_size = 65536;
  };

  /// Creates the bag folder `dir` (it must not exist, or be an empty folder), the database with
  /// the rosbag2 schema, one topics row per entry of `topics` (ids 1..n in that order) and a
  /// first metadata.yaml. Throws BagError.
  BagWriter(const std::filesystem::path& dir, std::vector<const BagTopic*> topics, Options options);
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;
  /// close() if not closed yet (errors swallowed).
  ~BagWriter();

  /// Appends one message of topics[index] received at `timestamp_ns` (ns since the epoch);
  /// `cdr` is the serialized sample with its 4-byte encapsulation header. Commits when the batch
  /// is full. Returns false (and keeps the reason in error()) when sqlite refused.
  bool write(std::size_t index, std::int64_t timestamp_ns, std::span<const std::uint8_t> cdr);

  /// Commits the open batch if it is older than Options::batch_age.
  bool flush_if_due();

  /// Commits, writes the metadata (table and metadata.yaml) and closes the database. Throws
  /// BagError.
  void close();

  /// The database's size once its write-ahead log is checkpointed (pages in use, the open
  /// transaction's included: what the bag file will hold), bytes; 0 when closed or on error. The
  /// WAL itself takes up to about 4 MiB more while the bag is open.
  [[nodiscard]] std::uint64_t database_bytes() const noexcept;

  [[nodiscard]] std::uint64_t message_count() const noexcept { return total_; }
  [[nodiscard]] std::uint64_t message_count(std::size_t index) const { return counts_.at(index); }
  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] const std::filesystem::path& db_path() const noexcept { return db_path_; }

 private:
  void exec(const char* sql);
  bool commit();
  bool begin();
  std::string metadata_yaml() const;
  void write_metadata_file() const;

  std::filesystem::path dir_, db_path_;
  std::vector<const BagTopic*> topics_;
  Options options_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  sqlite3_stmt* page_count_ = nullptr;
  std::uint64_t page_size_ = 0;
  bool in_transaction_ = false;
  std::size_t batch_count_ = 0;
  std::chrono::steady_clock::time_point batch_start_{};
  std::vector<std::uint64_t> counts_;
  std::uint64_t total_ = 0;
  std::int64_t first_ns_ = 0, last_ns_ = 0;
  std::string error_;
};

}  // namespace hapticd::daemon::bag
