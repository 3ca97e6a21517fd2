// A rosbag2 (sqlite3 storage) reader for tests that knows only the bag layout and the standard
// ROS 2 message definitions: no hapticd code. It opens DIR/*.db3, lists the topics, reads the
// messages, and decodes CDR by hand (the 4-byte encapsulation header, then XCDR1 alignment of
// each primitive to its size, up to 8, counted from the end of the header; XCDR2 caps it at 4).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace rosbag2_test {

struct Topic {
  std::int64_t id = 0;
  std::string name, type, serialization_format, offered_qos_profiles;
};

struct Message {
  std::int64_t topic_id = 0;
  std::int64_t timestamp = 0;
  std::vector<std::uint8_t> data;
};

class Bag {
 public:
  /// Opens the one *.db3 in `dir` (read-write: sqlite replays a left-over WAL, as after a crash).
  explicit Bag(const std::filesystem::path& dir) {
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() == ".db3") db_path_ = e.path();
    }
    if (db_path_.empty()) throw std::runtime_error(dir.string() + ": no .db3 file");
    if (sqlite3_open_v2(db_path_.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
      throw std::runtime_error(db_path_.string() + ": " + sqlite3_errmsg(db_));
    }
  }
  ~Bag() { sqlite3_close(db_); }
  Bag(const Bag&) = delete;
  Bag& operator=(const Bag&) = delete;

  [[nodiscard]] const std::filesystem::path& db_path() const { return db_path_; }

  /// Rows of a query as strings (NULL as "").
  std::vector<std::vector<std::string>> rows(const std::string& sql) const {
    sqlite3_stmt* st = prepare(sql);
    std::vector<std::vector<std::string>> out;
    while (sqlite3_step(st) == SQLITE_ROW) {
      std::vector<std::string> r;
      for (int c = 0; c < sqlite3_column_count(st); ++c) {
        const auto* t = sqlite3_column_text(st, c);
        r.emplace_back(t ? reinterpret_cast<const char*>(t) : "");
      }
      out.push_back(std::move(r));
    }
    sqlite3_finalize(st);
    return out;
  }

  std::map<std::string, Topic> topics() const {
    std::map<std::string, Topic> out;
    for (const auto& r :
         rows("SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics")) {
      out[r[1]] = Topic{std::stoll(r[0]), r[1], r[2], r[3], r[4]};
    }
    return out;
  }

  std::int64_t count(std::int64_t topic_id) const {
    return std::stoll(
        rows("SELECT COUNT(*) FROM messages WHERE topic_id = " + std::to_string(topic_id))[0][0]);
  }

  /// Messages of one topic in timestamp order (the first `limit`, or all when limit <= 0).
  std::vector<Message> messages(std::int64_t topic_id, int limit = 0) const {
    std::string sql = "SELECT topic_id, timestamp, data FROM messages WHERE topic_id = " +
                      std::to_string(topic_id) + " ORDER BY timestamp, id";
    if (limit > 0) sql += " LIMIT " + std::to_string(limit);
    sqlite3_stmt* st = prepare(sql);
    std::vector<Message> out;
    while (sqlite3_step(st) == SQLITE_ROW) {
      Message m;
      m.topic_id = sqlite3_column_int64(st, 0);
      m.timestamp = sqlite3_column_int64(st, 1);
      const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 2));
      m.data.assign(p, p + sqlite3_column_bytes(st, 2));
      out.push_back(std::move(m));
    }
    sqlite3_finalize(st);
    return out;
  }

 private:
  sqlite3_stmt* prepare(const std::string& sql) const {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) {
      throw std::runtime_error(db_path_.string() + ": " + sql + ": " + sqlite3_errmsg(db_));
    }
    return st;
  }

  std::filesystem::path db_path_;
  sqlite3* db_ = nullptr;
};

/// Little-endian CDR decoding with alignment relative to the end of the encapsulation header.
class Cdr {
 public:
  explicit Cdr(const std::vector<std::uint8_t>& bytes) : b_(bytes) {
    if (b_.size() < 4) throw std::runtime_error("cdr: shorter than its encapsulation header");
    if (b_[0] != 0) throw std::runtime_error("cdr: unknown encapsulation kind");
    switch (b_[1]) {
      case 0x01:
        max_align_ = 8;
        break;  // CDR_LE (XCDR1)
      case 0x07:
      case 0x09:
      case 0x0b:
        max_align_ = 4;
        break;  // XCDR2 little-endian kinds
      default:
        throw std::runtime_error("cdr: not a little-endian encapsulation");
    }
    pos_ = 4;
  }
  std::uint32_t u32() { return prim<std::uint32_t>(); }
  std::int32_t i32() { return prim<std::int32_t>(); }
  std::uint64_t u64() { return prim<std::uint64_t>(); }
  double f64() { return prim<double>(); }
  std::string str() {
    const std::uint32_t n = u32();  // length including the terminating NUL
    need(n);
    if (n == 0 || b_[pos_ + n - 1] != 0) throw std::runtime_error("cdr: string without NUL");
    std::string s(reinterpret_cast<const char*>(&b_[pos_]), n - 1);
    pos_ += n;
    return s;
  }
  std::vector<std::string> strings() {
    const std::uint32_t n = u32();
    std::vector<std::string> out;
    for (std::uint32_t i = 0; i < n; ++i)
      out.push_back(str());
    return out;
  }
  std::vector<double> doubles() {
    const std::uint32_t n = u32();
    std::vector<double> out;
    for (std::uint32_t i = 0; i < n; ++i)
      out.push_back(f64());
    return out;
  }
  [[nodiscard]] std::size_t remaining() const { return b_.size() - pos_; }

 private:
  template <class T>
  T prim() {
    const std::size_t a = sizeof(T) < max_align_ ? sizeof(T) : max_align_;
    const std::size_t off = pos_ - 4;
    pos_ += (a - off % a) % a;
    need(sizeof(T));
    T v;
    std::memcpy(&v, &b_[pos_], sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  void need(std::size_t n) const {
    if (pos_ + n > b_.size()) throw std::runtime_error("cdr: truncated");
  }
  const std::vector<std::uint8_t>& b_;
  std::size_t max_align_ = 8;
  std::size_t pos_ = 4;
};

/// sensor_msgs/msg/JointState as its standard definition spells it.
struct JointState {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  std::string frame_id;
  std::vector<std::string> name;
  std::vector<double> position, velocity, effort;
};

inline JointState decode_joint_state(const std::vector<std::uint8_t>& bytes) {
  Cdr c(bytes);
  JointState j;
  j.sec = c.i32();
  j.nanosec = c.u32();
  j.frame_id = c.str();
  j.name = c.strings();
  j.position = c.doubles();
  j.velocity = c.doubles();
  j.effort = c.doubles();
  return j;
}

}  // namespace rosbag2_test
