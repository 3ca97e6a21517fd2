// Reading a bag hapticd-record wrote (or any rosbag2 sqlite3 bag): the stored messages of one
// topic, and a little-endian CDR reader for decoding them. Shared by glove_raw.cpp (the glove
// simulator's bag: motion) and hapticd-explore (the contacts).
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hapticd::daemon::bag {

/// One stored message: its row id (named in errors), its timestamp (ns since the epoch) and its
/// CDR bytes with the 4-byte encapsulation header.
struct StoredMessage {
  std::int64_t id = 0;
  std::int64_t timestamp_ns = 0;
  std::vector<std::uint8_t> data;
};

/// The .db3 file of the bag in `dir`. Throws std::runtime_error naming `dir` (missing, not a
/// folder, no .db3 file).
std::filesystem::path bag_database(const std::filesystem::path& dir);

/// Every message of the topic `bag_name` in the bag in `dir`, ordered by timestamp (then row id).
/// The topic must be of type `type` in serialisation "cdr". Throws std::runtime_error naming the
/// file: no such topic (`hint` appended, e.g. how to record it), another type, a file that is not
/// a readable database.
std::vector<StoredMessage> read_topic(const std::filesystem::path& dir, std::string_view bag_name,
                                      std::string_view type, std::string_view hint = {});

/// read_topic's messages (its checks and order) handed to `fn` one at a time, none kept: what a
/// long bag of large messages (hand states, 2 kB at 1 kHz) is read through.
void for_each_message(const std::filesystem::path& dir, std::string_view bag_name,
                      std::string_view type, std::string_view hint,
                      const std::function<void(const StoredMessage&)>& fn);

/// Every message of the topic `bag_name` (read_topic's checks), each turned into a record by
/// `decode(const StoredMessage&)`; a message it throws on is an error naming the file and the
/// message's row id.
template <class Decode>
auto decode_topic(const std::filesystem::path& dir, std::string_view bag_name,
                  std::string_view type, std::string_view hint, Decode decode) {
  using Record = decltype(decode(std::declval<const StoredMessage&>()));
  std::vector<Record> out;
  for_each_message(dir, bag_name, type, hint, [&](const StoredMessage& m) {
    try {
      out.push_back(decode(m));
    } catch (const std::exception& e) {
      throw std::runtime_error(bag_database(dir).string() + ": message id " + std::to_string(m.id) +
                               ": " + e.what());
    }
  });
  return out;
}

/// A little-endian CDR reader: primitives aligned to their size (at most 8 in XCDR1, 4 in XCDR2)
/// from the end of the encapsulation header. Throws std::runtime_error saying what is wrong.
class CdrIn {
 public:
  explicit CdrIn(std::span<const std::uint8_t> b);
  template <class T>
  T get() {
    const std::size_t a = sizeof(T) < max_align_ ? sizeof(T) : max_align_;
    pos_ = 4 + (pos_ - 4 + a - 1) / a * a;
    if (pos_ + sizeof(T) > b_.size()) {
      throw std::runtime_error("cdr: " + std::to_string(b_.size()) + " bytes: ends inside a field");
    }
    T v{};
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  /// Skips a CDR string (a 4-aligned u32 length counting the NUL, then the bytes) of at most
  /// `max_length` characters.
  void skip_string(std::size_t max_length) {
    const auto n = get<std::uint32_t>();
    if (n == 0 || n - 1 > max_length) {
      throw std::runtime_error("cdr: a string of length field " + std::to_string(n) + ": not 1.." +
                               std::to_string(max_length + 1));
    }
    if (pos_ + n > b_.size()) {
      throw std::runtime_error("cdr: " + std::to_string(b_.size()) +
                               " bytes: ends inside a string");
    }
    pos_ += n;
  }
  /// Bytes not read yet.
  [[nodiscard]] std::size_t remaining() const noexcept { return b_.size() - pos_; }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t max_align_ = 8;
  std::size_t pos_ = 4;
};

/// The opening of a hapticd message with one time of its own (hapticd_msgs.idl: GloveRaw,
/// ForceCommand, Contacts): `seq`, that time (a GloveRaw's sample_time_ns, the others'
/// tick_time_ns) into `time_ns`, then publish_time_ns, the publisher's, read past.
inline void get_stamp(CdrIn& c, std::uint64_t& seq, std::uint64_t& time_ns) {
  seq = c.get<std::uint64_t>();
  time_ns = c.get<std::uint64_t>();
  (void)c.get<std::uint64_t>();  // publish_time_ns
}

}  // namespace hapticd::daemon::bag
