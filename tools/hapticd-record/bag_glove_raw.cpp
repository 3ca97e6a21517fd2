#include "bag_glove_raw.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

namespace hapticd::tools::bag {
namespace {

/// A little-endian CDR reader: primitives aligned to their size (at most max_align) from the
/// end of the encapsulation header.
class CdrIn {
 public:
  explicit CdrIn(std::span<const std::uint8_t> b) : b_(b) {
    if (b_.size() < 4) throw std::runtime_error("cdr: shorter than its encapsulation header");
    if (b_[0] != 0 || (b_[1] != 0x01 && b_[1] != 0x07)) {
      throw std::runtime_error("cdr: encapsulation " + std::to_string(b_[0]) + "," +
                               std::to_string(b_[1]) +
                               ": not little-endian plain CDR (XCDR1 0,1 or XCDR2 0,7)");
    }
    max_align_ = b_[1] == 0x01 ? 8 : 4;
    pos_ = 4;
  }
  template <class T>
  T get() {
    const std::size_t a = std::min(sizeof(T), max_align_);
    pos_ = 4 + (pos_ - 4 + a - 1) / a * a;
    if (pos_ + sizeof(T) > b_.size()) {
      throw std::runtime_error("cdr: " + std::to_string(b_.size()) + " bytes: ends inside a field");
    }
    T v{};
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t max_align_ = 8;
  std::size_t pos_ = 4;
};

struct DbClose {
  void operator()(sqlite3* d) const noexcept { sqlite3_close(d); }
};
struct StmtFinalize {
  void operator()(sqlite3_stmt* s) const noexcept { sqlite3_finalize(s); }
};

}  // namespace

GloveRawRecord decode_glove_raw(std::span<const std::uint8_t> cdr) {
  CdrIn c(cdr);
  GloveRawRecord r;
  r.seq = c.get<std::uint64_t>();
  r.sample_time_ns = c.get<std::uint64_t>();
  (void)c.get<std::uint64_t>();  // publish_time_ns
  r.sensor_count = c.get<std::uint8_t>();
  for (auto& v : r.raw)
    v = c.get<std::uint16_t>();
  (void)c.get<std::uint8_t>();  // has_status
  (void)c.get<std::uint8_t>();  // status
  for (int i = 0; i < 4; ++i)
    (void)c.get<std::uint64_t>();  // records, dropped_frames, resyncs, reconnects: the whole size
  return r;
}

std::vector<GloveRawRecord> read_glove_raw(const std::filesystem::path& dir) {
  std::filesystem::path file;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".db3") file = e.path();
  }
  if (ec) throw std::runtime_error(dir.string() + ": " + ec.message());
  if (file.empty()) throw std::runtime_error(dir.string() + ": no .db3 file (sqlite3 storage)");
  sqlite3* raw_db = nullptr;
  // Read-write, so that sqlite can replay a write-ahead log a killed recorder left.
  const int rc = sqlite3_open_v2(file.c_str(), &raw_db, SQLITE_OPEN_READWRITE, nullptr);
  std::unique_ptr<sqlite3, DbClose> db(raw_db);
  if (rc != SQLITE_OK) throw std::runtime_error(file.string() + ": " + sqlite3_errmsg(raw_db));
  sqlite3_busy_timeout(db.get(), 2000);
  auto prepare = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db.get(), sql, -1, &st, nullptr) != SQLITE_OK) {
      throw std::runtime_error(file.string() + ": " + sql + ": " + sqlite3_errmsg(db.get()));
    }
    return std::unique_ptr<sqlite3_stmt, StmtFinalize>(st);
  };
  auto topic = prepare(
      "SELECT id, type, serialization_format FROM topics WHERE name = '/hapticd/glove_raw'");
  if (sqlite3_step(topic.get()) != SQLITE_ROW) {
    throw std::runtime_error(file.string() +
                             ": no /hapticd/glove_raw topic (record it with "
                             "hapticd-record --topics glove_raw)");
  }
  const std::int64_t id = sqlite3_column_int64(topic.get(), 0);
  const auto* type = reinterpret_cast<const char*>(sqlite3_column_text(topic.get(), 1));
  const auto* format = reinterpret_cast<const char*>(sqlite3_column_text(topic.get(), 2));
  const std::string t = type ? type : "", f = format ? format : "";
  if (t != "hapticd/msg/GloveRaw" || f != "cdr") {
    throw std::runtime_error(file.string() + ": /hapticd/glove_raw is of type '" + t + "' (" + f +
                             "): expected hapticd/msg/GloveRaw (cdr)");
  }
  auto msgs = prepare("SELECT id, data FROM messages WHERE topic_id = ? ORDER BY timestamp, id");
  sqlite3_bind_int64(msgs.get(), 1, id);
  std::vector<GloveRawRecord> out;
  for (int step = sqlite3_step(msgs.get()); step != SQLITE_DONE; step = sqlite3_step(msgs.get())) {
    if (step != SQLITE_ROW) {
      throw std::runtime_error(file.string() + ": read messages: " + sqlite3_errstr(step));
    }
    const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(msgs.get(), 1));
    const auto n = static_cast<std::size_t>(sqlite3_column_bytes(msgs.get(), 1));
    try {
      out.push_back(decode_glove_raw(std::span<const std::uint8_t>(data, data ? n : 0)));
    } catch (const std::exception& e) {
      throw std::runtime_error(file.string() + ": message id " +
                               std::to_string(sqlite3_column_int64(msgs.get(), 0)) + ": " +
                               e.what());
    }
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const GloveRawRecord& a, const GloveRawRecord& b) { return a.seq < b.seq; });
  return out;
}

}  // namespace hapticd::tools::bag
