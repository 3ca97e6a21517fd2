#include "hapticd/daemon/bag/contacts.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "hapticd/daemon/bag/reader.hpp"

namespace hapticd::daemon::bag {
namespace {

std::array<double, 3> vector3(CdrIn& c) {
  std::array<double, 3> v{};
  for (auto& x : v)
    x = c.get<double>();
  return v;
}

}  // namespace

ContactsRecord decode_contacts(std::span<const std::uint8_t> cdr) {
  CdrIn c(cdr);
  ContactsRecord r;
  get_stamp(c, r.seq, r.tick_time_ns);
  for (auto& f : r.fingers) {
    const auto in_contact = c.get<std::uint8_t>();
    if (in_contact > 1) {
      throw std::runtime_error("cdr: in_contact = " + std::to_string(in_contact) +
                               ": not a boolean (not a Contacts message?)");
    }
    f.in_contact = in_contact == 1;
    f.proxy_m = vector3(c);
    f.tracked_m = vector3(c);
    f.point_m = vector3(c);
    f.normal = vector3(c);
    (void)c.get<double>();  // depth_m
    f.object_index = c.get<std::int32_t>();
    (void)c.get<std::uint8_t>();  // segment
    (void)c.get<double>();        // stiffness_n_per_m
    (void)c.get<double>();        // damping_n_s_per_m
  }
  // A serializer pads to at most the largest alignment; more is another type's message.
  if (c.remaining() >= 8) {
    throw std::runtime_error("cdr: " + std::to_string(c.remaining()) +
                             " bytes after the message (not a Contacts message?)");
  }
  return r;
}

std::vector<ContactsRecord> read_contacts(const std::filesystem::path& dir) {
  auto out =
      decode_topic(dir, "/hapticd/contacts", "hapticd/msg/Contacts",
                   "record it with hapticd-record --topics contacts", [](const StoredMessage& m) {
                     ContactsRecord r = decode_contacts(m.data);
                     r.row_id = m.id;
                     return r;
                   });
  std::stable_sort(out.begin(), out.end(),
                   [](const ContactsRecord& a, const ContactsRecord& b) { return a.seq < b.seq; });
  return out;
}

}  // namespace hapticd::daemon::bag
