// The raw glove records of a bag hapticd-record wrote: the /hapticd/glove_raw messages decoded
// from the CDR stored (hapticd/msg/GloveRaw, daemon/dds/idl/hapticd_msgs.idl), in the order the
// daemon received them. hapticd-glove-sim serves them again (--motion bag:DIR).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace hapticd::daemon::bag {

struct GloveRawRecord {
  std::uint64_t seq = 0;             ///< the driver's record number
  std::uint64_t sample_time_ns = 0;  ///< arrival of the record at the host
  std::uint8_t sensor_count = 0;     ///< 18 or 22
  std::array<std::uint16_t, 22> raw{};
};

/// One GloveRaw message's CDR (XCDR1 or XCDR2, little-endian, with its 4-byte encapsulation
/// header). Throws std::runtime_error saying what is wrong (short, unknown encapsulation, a
/// sensor count other than 18 or 22, a has_status that is not a boolean, bytes after the message).
GloveRawRecord decode_glove_raw(std::span<const std::uint8_t> cdr);

/// Every /hapticd/glove_raw message of the bag in DIR (its .db3 file), ordered by seq. Throws
/// std::runtime_error naming the file (and the message's row id) for a bag without that topic,
/// of another type or serialisation, or a message that does not decode.
std::vector<GloveRawRecord> read_glove_raw(const std::filesystem::path& dir);

}  // namespace hapticd::daemon::bag
