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
  for (auto& v : r.raw)
    v = c.get<std::uint16_t>();
  (void)c.get<std::uint8_t>();  // has_status
  (void)c.get<std::uint8_t>();  // status
  for (int i = 0; i < 4; ++i)
    (void)c.get<std::uint64_t>();  // records, dropped_frames, resyncs, reconnects: the whole size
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
