// The fingertip contacts of a bag hapticd-record wrote: the /hapticd/contacts messages decoded
// from the CDR stored (hapticd/msg/Contacts, daemon/dds/idl/hapticd_msgs.idl). hapticd-explore
// analyses them.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace hapticd::daemon::bag {

struct FingerContactRecord {
  bool in_contact = false;
  std::array<double, 3> proxy_m{};    ///< where the fingertip is rendered (never inside a surface)
  std::array<double, 3> tracked_m{};  ///< where the hand puts it
  std::array<double, 3> point_m{};    ///< contact point, world (valid when in_contact)
  std::array<double, 3> normal{};     ///< unit surface normal at the contact
  std::int32_t object_index = -1;     ///< scene object, -1 = none
};

struct ContactsRecord {
  std::int64_t row_id = 0;  ///< the message's row in the bag (named in errors)
  std::uint64_t seq = 0;    ///< servo tick number
  std::uint64_t tick_time_ns = 0;
  std::array<FingerContactRecord, 5> fingers{};  ///< thumb, index, middle, ring, little
};

/// One Contacts message's CDR (XCDR1 or XCDR2, little-endian, with its encapsulation header): it
/// must hold the whole message and nothing more than alignment padding. Throws
/// std::runtime_error saying what is wrong.
ContactsRecord decode_contacts(std::span<const std::uint8_t> cdr);

/// Every /hapticd/contacts message of the bag in DIR, ordered by seq. Throws std::runtime_error
/// naming the file (and the message's row id) for a bag without that topic, of another type, or
/// a message that does not decode.
std::vector<ContactsRecord> read_contacts(const std::filesystem::path& dir);

}  // namespace hapticd::daemon::bag
