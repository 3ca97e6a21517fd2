#include "hapticd/daemon/bag/writer.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <fstream>
#include <system_error>

namespace hapticd::daemon::bag {
namespace {

std::string yaml_quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '\n') {
      out += "\\n";
    } else if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

BagWriter::BagWriter(const std::filesystem::path& dir, std::vector<const BagTopic*> topics,
                     Options options)
    : dir_(dir), topics_(std::move(topics)), options_(options), counts_(topics_.size(), 0) {
  std::error_code ec;
  if (std::filesystem::exists(dir_, ec)) {
    if (!std::filesystem::is_directory(dir_, ec) || !std::filesystem::is_empty(dir_, ec)) {
      throw BagError(dir_.string() + ": exists and is not an empty folder (a bag needs a new one)");
    }
  } else if (!std::filesystem::create_directories(dir_, ec) || ec) {
    throw BagError(dir_.string() + ": cannot create the bag folder: " + ec.message());
  }
  std::string stem = std::filesystem::absolute(dir_).lexically_normal().filename().string();
  if (stem.empty()) stem = std::filesystem::absolute(dir_).parent_path().filename().string();
  db_path_ = dir_ / (stem + "_0.db3");
  if (sqlite3_open_v2(db_path_.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                      nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw BagError(db_path_.string() + ": cannot create the database: " + why);
  }
  // Another process reading the bag while it is written (a reader opening it) may hold a lock for
  // a moment: wait for it rather than fail.
  sqlite3_busy_timeout(db_, 2000);
  try {
    // The page size before anything is written (it cannot change in WAL mode afterwards); a
    // cache that holds a whole batch (100 ms at full rate is about 600 kB) so that a transaction
    // never spills pages to the WAL before its commit.
    const int ps = options_.page_size;
    if (ps < 512 || ps > 65536 || (ps & (ps - 1)) != 0) {
      throw BagError(db_path_.string() + ": page size " + std::to_string(ps) +
                     ": not a power of two in 512..65536");
    }
    exec(("PRAGMA page_size=" + std::to_string(ps)).c_str());
    exec("PRAGMA cache_size=-16384");
    exec("PRAGMA journal_mode=WAL");
    // Checkpoint every 4 MiB of WAL whatever the page size (sqlite's default is 1000 pages).
    exec(("PRAGMA wal_autocheckpoint=" + std::to_string(std::max(1, (4 << 20) / ps))).c_str());
    exec("PRAGMA synchronous=NORMAL");
    exec("CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL)");
    exec("INSERT INTO schema VALUES(3,'humble')");
    exec(
        "CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,"
        "metadata TEXT NOT NULL)");
    exec(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
        "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL)");
    exec(
        "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
        "timestamp INTEGER NOT NULL,data BLOB NOT NULL)");
    exec("CREATE INDEX timestamp_idx ON messages (timestamp ASC)");
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, "INSERT INTO topics VALUES(?,?,?,'cdr',?)", -1, &st, nullptr) !=
        SQLITE_OK) {
      throw BagError(db_path_.string() + ": prepare topics insert: " + sqlite3_errmsg(db_));
    }
    for (std::size_t i = 0; i < topics_.size(); ++i) {
      const auto& t = *topics_[i];
      const std::string qos = offered_qos_yaml(t);
      sqlite3_bind_int64(st, 1, static_cast<sqlite3_int64>(i + 1));
      sqlite3_bind_text(st, 2, t.bag_name.data(), static_cast<int>(t.bag_name.size()),
                        SQLITE_TRANSIENT);
      sqlite3_bind_text(st, 3, t.ros_type.data(), static_cast<int>(t.ros_type.size()),
                        SQLITE_TRANSIENT);
      sqlite3_bind_text(st, 4, qos.c_str(), static_cast<int>(qos.size()), SQLITE_TRANSIENT);
      const int rc = sqlite3_step(st);
      sqlite3_reset(st);
      if (rc != SQLITE_DONE) {
        sqlite3_finalize(st);
        throw BagError(db_path_.string() + ": insert topic '" + std::string(t.bag_name) +
                       "': " + sqlite3_errmsg(db_));
      }
    }
    sqlite3_finalize(st);
    if (sqlite3_prepare_v2(db_, "INSERT INTO messages(topic_id,timestamp,data) VALUES(?,?,?)", -1,
                           &insert_, nullptr) != SQLITE_OK) {
      throw BagError(db_path_.string() + ": prepare messages insert: " + sqlite3_errmsg(db_));
    }
    if (sqlite3_prepare_v2(db_, "PRAGMA page_count", -1, &page_count_, nullptr) != SQLITE_OK) {
      throw BagError(db_path_.string() + ": prepare page_count: " + sqlite3_errmsg(db_));
    }
    page_size_ = static_cast<std::uint64_t>(ps);
    write_metadata_file();
  } catch (...) {
    sqlite3_finalize(insert_);
    sqlite3_finalize(page_count_);
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

BagWriter::~BagWriter() {
  try {
    close();
  } catch (const std::exception&) {  // NOLINT(bugprone-empty-catch): a destructor cannot report
  }
}

void BagWriter::exec(const char* sql) {
  char* msg = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &msg) != SQLITE_OK) {
    const std::string why = msg ? msg : sqlite3_errmsg(db_);
    sqlite3_free(msg);
    throw BagError(db_path_.string() + ": " + sql + ": " + why);
  }
}

bool BagWriter::begin() {
  if (sqlite3_exec(db_, "BEGIN", nullptr, nullptr, nullptr) != SQLITE_OK) {
    error_ = db_path_.string() + ": BEGIN: " + sqlite3_errmsg(db_);
    return false;
  }
  in_transaction_ = true;
  batch_count_ = 0;
  batch_start_ = std::chrono::steady_clock::now();
  return true;
}

bool BagWriter::commit() {
  if (!in_transaction_) return true;
  in_transaction_ = false;
  if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    error_ = db_path_.string() + ": COMMIT: " + sqlite3_errmsg(db_);
    return false;
  }
  return true;
}

bool BagWriter::write(std::size_t index, std::int64_t timestamp_ns,
                      std::span<const std::uint8_t> cdr) {
  if (db_ == nullptr || index >= topics_.size()) return false;
  if (!in_transaction_ && !begin()) return false;
  sqlite3_bind_int64(insert_, 1, static_cast<sqlite3_int64>(index + 1));
  sqlite3_bind_int64(insert_, 2, timestamp_ns);
  sqlite3_bind_blob(insert_, 3, cdr.data(), static_cast<int>(cdr.size()), SQLITE_STATIC);
  const int rc = sqlite3_step(insert_);
  sqlite3_reset(insert_);
  sqlite3_clear_bindings(insert_);
  if (rc != SQLITE_DONE) {
    error_ = db_path_.string() + ": insert message: " + sqlite3_errmsg(db_);
    return false;
  }
  if (total_ == 0) first_ns_ = timestamp_ns;
  if (timestamp_ns < first_ns_) first_ns_ = timestamp_ns;
  if (timestamp_ns > last_ns_) last_ns_ = timestamp_ns;
  ++counts_[index];
  ++total_;
  if (++batch_count_ >= options_.batch_messages) return commit();
  return flush_if_due();
}

std::uint64_t BagWriter::database_bytes() const noexcept {
  if (page_count_ == nullptr) return 0;
  std::uint64_t pages = 0;
  if (sqlite3_step(page_count_) == SQLITE_ROW) {
    pages = static_cast<std::uint64_t>(sqlite3_column_int64(page_count_, 0));
  }
  sqlite3_reset(page_count_);
  return pages * page_size_;
}

bool BagWriter::flush_if_due() {
  if (!in_transaction_) return true;
  if (std::chrono::steady_clock::now() - batch_start_ < options_.batch_age) return true;
  return commit();
}

std::string BagWriter::metadata_yaml() const {
  const std::int64_t duration = total_ > 0 ? last_ns_ - first_ns_ : 0;
  const std::string file = db_path_.filename().string();
  std::string y;
  y += "rosbag2_bagfile_information:\n";
  y += "  version: 5\n";
  y += "  storage_identifier: sqlite3\n";
  y += "  duration:\n    nanoseconds: " + std::to_string(duration) + "\n";
  y += "  starting_time:\n    nanoseconds_since_epoch: " + std::to_string(first_ns_) + "\n";
  y += "  message_count: " + std::to_string(total_) + "\n";
  y += "  topics_with_message_count:\n";
  for (std::size_t i = 0; i < topics_.size(); ++i) {
    const auto& t = *topics_[i];
    y += "    - topic_metadata:\n";
    y += "        name: " + std::string(t.bag_name) + "\n";
    y += "        type: " + std::string(t.ros_type) + "\n";
    y += "        serialization_format: cdr\n";
    y += "        offered_qos_profiles: " + yaml_quoted(offered_qos_yaml(t)) + "\n";
    y += "      message_count: " + std::to_string(counts_[i]) + "\n";
  }
  y += "  compression_format: \"\"\n";
  y += "  compression_mode: \"\"\n";
  y += "  relative_file_paths:\n    - " + file + "\n";
  y += "  files:\n";
  y += "    - path: " + file + "\n";
  y += "      starting_time:\n        nanoseconds_since_epoch: " + std::to_string(first_ns_) + "\n";
  y += "      duration:\n        nanoseconds: " + std::to_string(duration) + "\n";
  y += "      message_count: " + std::to_string(total_) + "\n";
  return y;
}

void BagWriter::write_metadata_file() const {
  const auto path = dir_ / "metadata.yaml";
  const auto tmp = dir_ / "metadata.yaml.tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << metadata_yaml();
    out.flush();
    if (!out) throw BagError(tmp.string() + ": cannot write");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw BagError(path.string() + ": cannot replace: " + ec.message());
}

void BagWriter::close() {
  if (db_ == nullptr) return;
  const bool committed = commit();
  sqlite3_finalize(insert_);
  insert_ = nullptr;
  sqlite3_finalize(page_count_);
  page_count_ = nullptr;
  std::string failure = committed ? "" : error_;
  if (committed) {
    const std::string meta = metadata_yaml();
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, "INSERT OR REPLACE INTO metadata VALUES(1,5,?)", -1, &st,
                           nullptr) == SQLITE_OK) {
      sqlite3_bind_text(st, 1, meta.c_str(), static_cast<int>(meta.size()), SQLITE_TRANSIENT);
      if (sqlite3_step(st) != SQLITE_DONE) {
        failure = db_path_.string() + ": write metadata table: " + sqlite3_errmsg(db_);
      }
    } else {
      failure = db_path_.string() + ": prepare metadata: " + sqlite3_errmsg(db_);
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db_);  // checkpoints the WAL into the database and removes it
  db_ = nullptr;
  write_metadata_file();
  if (!failure.empty()) throw BagError(failure);
}

}  // namespace hapticd::daemon::bag
