#include "hapticd/daemon/bag/reader.hpp"

#include <sqlite3.h>

#include <memory>

namespace hapticd::daemon::bag {
namespace {

struct DbClose {
  void operator()(sqlite3* d) const noexcept { sqlite3_close(d); }
};
struct StmtFinalize {
  void operator()(sqlite3_stmt* s) const noexcept { sqlite3_finalize(s); }
};

}  // namespace

CdrIn::CdrIn(std::span<const std::uint8_t> b) : b_(b) {
  if (b_.size() < 4) throw std::runtime_error("cdr: shorter than its encapsulation header");
  if (b_[0] != 0 || (b_[1] != 0x01 && b_[1] != 0x07)) {
    throw std::runtime_error("cdr: encapsulation " + std::to_string(b_[0]) + "," +
                             std::to_string(b_[1]) +
                             ": not little-endian plain CDR (XCDR1 0,1 or XCDR2 0,7)");
  }
  max_align_ = b_[1] == 0x01 ? 8 : 4;
  pos_ = 4;
}

std::filesystem::path bag_database(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    throw std::runtime_error(
        dir.string() + ": not a bag folder (" +
        (std::filesystem::exists(dir, ec) ? "not a folder" : "does not exist") + ")");
  }
  std::filesystem::path file;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".db3") file = e.path();
  }
  if (ec) throw std::runtime_error(dir.string() + ": " + ec.message());
  if (file.empty()) throw std::runtime_error(dir.string() + ": no .db3 file (sqlite3 storage)");
  return file;
}

std::vector<StoredMessage> read_topic(const std::filesystem::path& dir, std::string_view bag_name,
                                      std::string_view type, std::string_view hint) {
  std::vector<StoredMessage> out;
  for_each_message(dir, bag_name, type, hint, [&out](const StoredMessage& m) { out.push_back(m); });
  return out;
}

void for_each_message(const std::filesystem::path& dir, std::string_view bag_name,
                      std::string_view type, std::string_view hint,
                      const std::function<void(const StoredMessage&)>& fn) {
  const std::filesystem::path file = bag_database(dir);
  sqlite3* raw_db = nullptr;
  // Read-write, so that sqlite can replay a write-ahead log a killed recorder left.
  const int rc = sqlite3_open_v2(file.c_str(), &raw_db, SQLITE_OPEN_READWRITE, nullptr);
  std::unique_ptr<sqlite3, DbClose> db(raw_db);
  if (rc != SQLITE_OK) {
    throw std::runtime_error(file.string() + ": " +
                             (raw_db ? sqlite3_errmsg(raw_db) : "out of memory"));
  }
  sqlite3_busy_timeout(db.get(), 2000);
  auto prepare = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db.get(), sql, -1, &st, nullptr) != SQLITE_OK) {
      throw std::runtime_error(file.string() + ": " + sql + ": " + sqlite3_errmsg(db.get()));
    }
    return std::unique_ptr<sqlite3_stmt, StmtFinalize>(st);
  };
  auto topic = prepare("SELECT id, type, serialization_format FROM topics WHERE name = ?");
  sqlite3_bind_text(topic.get(), 1, bag_name.data(), static_cast<int>(bag_name.size()),
                    SQLITE_TRANSIENT);
  if (const int step = sqlite3_step(topic.get()); step != SQLITE_ROW) {
    if (step != SQLITE_DONE) {
      throw std::runtime_error(file.string() + ": read topics: " + sqlite3_errmsg(db.get()));
    }
    std::string why = file.string() + ": no " + std::string(bag_name) + " topic";
    if (!hint.empty()) why += " (" + std::string(hint) + ")";
    throw std::runtime_error(why);
  }
  const std::int64_t id = sqlite3_column_int64(topic.get(), 0);
  const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(topic.get(), 1));
  const auto* f = reinterpret_cast<const char*>(sqlite3_column_text(topic.get(), 2));
  const std::string got_type = t ? t : "", got_format = f ? f : "";
  if (got_type != type || got_format != "cdr") {
    throw std::runtime_error(file.string() + ": " + std::string(bag_name) + " is of type '" +
                             got_type + "' (" + got_format + "): expected " + std::string(type) +
                             " (cdr)");
  }
  auto msgs =
      prepare("SELECT id, timestamp, data FROM messages WHERE topic_id = ? ORDER BY timestamp, id");
  sqlite3_bind_int64(msgs.get(), 1, id);
  StoredMessage m;  // its buffer reused from message to message
  for (int step = sqlite3_step(msgs.get()); step != SQLITE_DONE; step = sqlite3_step(msgs.get())) {
    if (step != SQLITE_ROW) {
      throw std::runtime_error(file.string() + ": read messages: " + sqlite3_errmsg(db.get()));
    }
    m.id = sqlite3_column_int64(msgs.get(), 0);
    m.timestamp_ns = sqlite3_column_int64(msgs.get(), 1);
    const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(msgs.get(), 2));
    const auto n = static_cast<std::size_t>(sqlite3_column_bytes(msgs.get(), 2));
    if (data != nullptr) {
      m.data.assign(data, data + n);
    } else {
      m.data.clear();
    }
    fn(m);
  }
}

}  // namespace hapticd::daemon::bag
