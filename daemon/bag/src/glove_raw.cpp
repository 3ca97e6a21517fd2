#include "hapticd/daemon/bag/glove_raw.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "hapticd/daemon/bag/reader.hpp"

namespace hapticd::daemon::bag {

GloveRawRecord decode_glove_raw(std::span<const std::uint8_t> cdr) {
  CdrIn c(cdr);
  GloveRawRecord r;
  get_stamp(c, r.seq, r.sample_time_ns);
  r.sensor_count = c.get<std::uint8_t>();
  if (r.sensor_count != 18 && r.sensor_count != 22) {
    throw std::runtime_error("cdr: sensor_count = " + std::to_string(r.sensor_count) +
                             ": not 18 or 22 (not a GloveRaw message?)");
  }
  for (auto& v : r.raw)
    v = c.get<std::uint16_t>();
  const auto has_status = c.get<std::uint8_t>();
  if (has_status > 1) {
    throw std::runtime_error("cdr: has_status = " + std::to_string(has_status) +
                             ": not a boolean (not a GloveRaw message?)");
  }
  (void)c.get<std::uint8_t>();  // status
  for (int i = 0; i < 4; ++i)
    (void)c.get<std::uint64_t>();  // records, dropped_frames, resyncs, reconnects: the whole size
  // A serializer pads to at most the largest alignment; more is another type's message.
  if (c.remaining() >= 8) {
    throw std::runtime_error("cdr: " + std::to_string(c.remaining()) +
                             " bytes after the message (not a GloveRaw message?)");
  }
  return r;
}

std::vector<GloveRawRecord> read_glove_raw(const std::filesystem::path& dir) {
  auto out = decode_topic(dir, "/hapticd/glove_raw", "hapticd/msg/GloveRaw",
                          "record it with hapticd-record --topics glove_raw",
                          [](const StoredMessage& m) { return decode_glove_raw(m.data); });
  std::stable_sort(out.begin(), out.end(),
                   [](const GloveRawRecord& a, const GloveRawRecord& b) { return a.seq < b.seq; });
  return out;
}

}  // namespace hapticd::daemon::bag
