// A recorded session served back through a second daemon: the glove records and hand states of
// the two bags, and their comparison (docs/RECORDING.md, "The round trip"). Shared by record_test
// (10 s through hapticd-record) and record_round_trip_test (60 s of the demo session).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "rosbag2_reader.hpp"

namespace hapticd::test {

/// One glove record of a bag's /hapticd/glove_raw (daemon/dds/idl/hapticd_msgs.idl, XCDR1 offsets
/// from the end of the 4-byte header: seq 0, sample_time_ns 8, sensor_count 24, raw[22] 26,
/// reconnects 96).
struct GloveRow {
  std::uint64_t seq = 0, sample_time_ns = 0, reconnects = 0;
  std::array<std::uint16_t, 22> raw{};
};

/// What of a bag's /hapticd/hand_state the glove determines (the wrist, hence the fingertips and
/// contacts, comes from the simulated CyberForce's own motion, not from the bag).
struct HandRow {
  std::uint64_t seq = 0, sample_time_ns = 0;
  bool calibrated = false;
  std::array<double, 22> sensor{}, projected{};
  std::uint32_t active = 0;
  std::array<double, 23> joints{};
};

template <typename T>
T at_offset(const std::vector<std::uint8_t>& cdr, std::size_t off) {
  if (cdr.size() < 4 + off + sizeof(T)) throw std::runtime_error("short message");
  T v;
  std::memcpy(&v, cdr.data() + 4 + off, sizeof(T));
  return v;
}

inline GloveRow glove_row(const std::vector<std::uint8_t>& cdr) {
  GloveRow g;
  g.seq = at_offset<std::uint64_t>(cdr, 0);
  g.sample_time_ns = at_offset<std::uint64_t>(cdr, 8);
  if (at_offset<std::uint8_t>(cdr, 24) != 22) throw std::runtime_error("glove_raw: not 22 sensors");
  for (std::size_t i = 0; i < 22; ++i)
    g.raw[i] = at_offset<std::uint16_t>(cdr, 26 + 2 * i);
  g.reconnects = at_offset<std::uint64_t>(cdr, 96);
  return g;
}

/// HandState: seq 0, sample_time_ns 8, calibrated 33, sensor_angles 40, projected 216,
/// active_constraints 400, then 23 strings (u32 length with the NUL, 4-aligned), then the 23
/// joint angles 8-aligned.
inline HandRow hand_row(const std::vector<std::uint8_t>& cdr) {
  HandRow h;
  h.seq = at_offset<std::uint64_t>(cdr, 0);
  h.sample_time_ns = at_offset<std::uint64_t>(cdr, 8);
  h.calibrated = at_offset<std::uint8_t>(cdr, 33) != 0;
  for (std::size_t i = 0; i < 22; ++i) {
    h.sensor[i] = at_offset<double>(cdr, 40 + 8 * i);
    h.projected[i] = at_offset<double>(cdr, 216 + 8 * i);
  }
  h.active = at_offset<std::uint32_t>(cdr, 400);
  std::size_t off = 404;
  for (int k = 0; k < 23; ++k) {
    off = (off + 3) & ~std::size_t{3};
    off += 4 + at_offset<std::uint32_t>(cdr, off);
  }
  off = (off + 7) & ~std::size_t{7};
  for (std::size_t i = 0; i < 23; ++i)
    h.joints[i] = at_offset<double>(cdr, off + 8 * i);
  return h;
}

/// A recorded session's glove records (by seq) and hand states.
struct Session {
  std::vector<GloveRow> glove;
  std::vector<HandRow> hands;
};

inline Session read_session(const std::string& dir) {
  rosbag2_test::Bag b(dir);
  const auto t = b.topics();
  Session s;
  for (const auto& m : b.messages(t.at("/hapticd/glove_raw").id))
    s.glove.push_back(glove_row(m.data));
  for (const auto& m : b.messages(t.at("/hapticd/hand_state").id))
    s.hands.push_back(hand_row(m.data));
  std::sort(s.glove.begin(), s.glove.end(),
            [](const GloveRow& x, const GloveRow& y) { return x.seq < y.seq; });
  return s;
}

/// Whether the +/-1 count deadband's hold is known at each record of a stream, from the stream
/// alone. After any record r the hold is within 1 count of r, so where the hold before is not
/// known (the stream's first record, or the first after a gap in seq: records the bag lacks) each
/// sensor's hold is one of r-1, r, r+1; the records after narrow that set (a hold farther than
/// 1 count from the record jumps to it). A record is determined when every sensor's set is one
/// value: two daemons that filtered the same records then hold the same counts.
inline std::vector<bool> deadband_determined(const std::vector<GloveRow>& g) {
  std::vector<bool> out(g.size(), false);
  std::array<std::set<int>, 22> held;
  for (std::size_t k = 0; k < g.size(); ++k) {
    const bool gap = k == 0 || g[k].seq != g[k - 1].seq + 1;
    bool known = true;
    for (std::size_t s = 0; s < 22; ++s) {
      const int r = g[k].raw[s];
      std::set<int> next;
      if (gap) {
        next = {r - 1, r, r + 1};
      } else {
        for (int h : held[s])
          next.insert(std::abs(r - h) > 1 ? r : h);
      }
      held[s] = next;
      known = known && next.size() == 1;
    }
    out[k] = known;
  }
  return out;
}

/// The hand state of each glove record that a servo tick computed from it, by the record's
/// position in the stream (records that share an arrival time are left out: which of them a tick
/// took is not known).
inline std::map<std::size_t, HandRow> hands_by_record(const Session& s,
                                                      const std::vector<std::size_t>& position) {
  std::map<std::uint64_t, std::size_t> by_time;
  std::set<std::uint64_t> shared;
  for (std::size_t k = 0; k < s.glove.size(); ++k) {
    if (!by_time.emplace(s.glove[k].sample_time_ns, position[k]).second)
      shared.insert(s.glove[k].sample_time_ns);
  }
  std::map<std::size_t, HandRow> out;
  for (const auto& h : s.hands) {
    const auto it = by_time.find(h.sample_time_ns);
    if (it != by_time.end() && !shared.count(h.sample_time_ns)) out.emplace(it->second, h);
  }
  return out;
}

/// How a second daemon's session (`again`, fed the bag of `first` through the glove simulator)
/// compares with the first.
struct RoundTrip {
  std::string error;  ///< a record of `again` that is not in `first` (then nothing else is set)
  /// Position in first.glove of each record of again.glove.
  std::vector<std::size_t> pos;
  /// Records of `first` skipped while the second daemon did not reconnect (0: served in order).
  std::size_t skipped_without_reconnect = 0;
  /// Hand states compared (both deadband holds known), those differing (> 1e-9 rad in a sensor,
  /// projected or joint angle, or another active_constraints or calibrated, or not calibrated),
  /// the largest difference and the first differing record.
  std::size_t compared = 0, differing = 0;
  double worst = 0.0;
  std::string first_diff;
};

inline RoundTrip compare_round_trip(const Session& first, const Session& again) {
  RoundTrip r;
  const std::size_t n = first.glove.size();
  // Each of the second daemon's records is the bag's next record after the one before (mod n):
  // the counts exactly, in order, from where the recording was; records are skipped only where the
  // second daemon reconnected (the records the simulator sent while it was away).
  std::map<std::array<std::uint16_t, 22>, std::vector<std::size_t>> where;
  for (std::size_t j = 0; j < n; ++j)
    where[first.glove[j].raw].push_back(j);
  std::vector<std::size_t>& pos = r.pos;
  pos.resize(again.glove.size());
  for (std::size_t k = 0; k < again.glove.size(); ++k) {
    const auto it = where.find(again.glove[k].raw);
    if (it == where.end()) {
      r.error = "record seq " + std::to_string(again.glove[k].seq) + " is not in the bag";
      return r;
    }
    if (k == 0) {
      pos[k] = it->second.front();
      continue;
    }
    // The first of its occurrences at or after the expected position (cyclically).
    const std::size_t expect = (pos[k - 1] + again.glove[k].seq - again.glove[k - 1].seq) % n;
    std::size_t best = n;
    for (std::size_t j : it->second) {
      const std::size_t ahead = (j + n - expect) % n;
      if (best == n || ahead < (best + n - expect) % n) best = j;
    }
    pos[k] = best;
    if (best != expect && again.glove[k].reconnects == again.glove[k - 1].reconnects)
      ++r.skipped_without_reconnect;
  }

  // Hand states: where both daemons' deadband holds are determined by the records, the recomputed
  // hand state equals the recorded one.
  std::vector<std::size_t> identity(n);
  for (std::size_t j = 0; j < n; ++j)
    identity[j] = j;
  const auto known1 = deadband_determined(first.glove);
  const auto known2 = deadband_determined(again.glove);
  const auto h1 = hands_by_record(first, identity);
  std::map<std::size_t, HandRow> h2;
  {
    const auto all2 = hands_by_record(again, pos);
    std::set<std::size_t> known_at;
    for (std::size_t k = 0; k < again.glove.size(); ++k)
      if (known2[k]) known_at.insert(pos[k]);
    for (const auto& [j, h] : all2)
      if (known_at.count(j)) h2.emplace(j, h);
  }
  for (const auto& [j, b] : h2) {
    const auto it = h1.find(j);
    if (it == h1.end() || !known1[j]) continue;
    const HandRow& a = it->second;
    ++r.compared;
    double d = 0.0;
    for (std::size_t i = 0; i < 22; ++i)
      d = std::max(
          {d, std::abs(a.sensor[i] - b.sensor[i]), std::abs(a.projected[i] - b.projected[i])});
    for (std::size_t i = 0; i < 23; ++i)
      d = std::max(d, std::abs(a.joints[i] - b.joints[i]));
    r.worst = std::max(r.worst, d);
    if (d > 1e-9 || a.active != b.active || a.calibrated != b.calibrated || !a.calibrated) {
      if (r.differing++ == 0)
        r.first_diff = "record " + std::to_string(j) + ": " + std::to_string(d) + " rad";
    }
  }
  return r;
}

/// "" when `again` was served the bag's records from its first, in order, skipping records only
/// across its own reconnects; else what is wrong. Prints the comparison's figures either way.
inline std::string check_served(const RoundTrip& r, const Session& first, const Session& again) {
  const std::size_t n = first.glove.size();
  std::printf("round trip: %zu bag records, %zu served, %zu hand states compared, worst %.3g rad\n",
              n, again.glove.size(), r.compared, r.worst);
  if (!r.error.empty()) return r.error;
  if (r.pos.empty()) return "no record served";
  // Served from the bag's first record: the second daemon's record seq (from 1) is there.
  if (r.pos.front() != (again.glove.front().seq - 1) % n)
    return "the second daemon's record seq " + std::to_string(again.glove.front().seq) +
           " is the bag's record " + std::to_string(r.pos.front());
  if (r.skipped_without_reconnect != 0)
    return std::to_string(r.skipped_without_reconnect) + " records skipped without a reconnect";
  return "";
}

}  // namespace hapticd::test
