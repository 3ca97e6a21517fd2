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
/// contacts, comes from the simulated CyberForce: its own motion, or the bag's wrist poses served
/// again with plugin_config motion=bag:DIR).
struct HandRow {
  std::uint64_t seq = 0, sample_time_ns = 0, tick_time_ns = 0;
  bool calibrated = false;
  std::array<double, 22> sensor{}, projected{};
  std::uint32_t active = 0;
  std::array<double, 23> joints{};
  std::array<double, 3> wrist{};  ///< wrist_pose.position_m
};

/// One finger of a bag's /hapticd/contacts message.
struct FingerRow {
  bool in_contact = false;
  std::int32_t object = -1;
  std::array<double, 3> tracked{}, point{};
};

/// A bag's /hapticd/contacts message (the tick's seq, as its hand state's).
struct ContactRow {
  std::uint64_t seq = 0;
  std::array<FingerRow, 5> fingers{};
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

/// HandState: seq 0, sample_time_ns 8, tick_time_ns 16, calibrated 33, sensor_angles 40,
/// projected 216, active_constraints 400, then 23 strings (u32 length with the NUL, 4-aligned),
/// then the 23 joint angles 8-aligned, 15 capsules (7 doubles), 5 fingertips, the wrist pose.
inline HandRow hand_row(const std::vector<std::uint8_t>& cdr) {
  HandRow h;
  h.seq = at_offset<std::uint64_t>(cdr, 0);
  h.sample_time_ns = at_offset<std::uint64_t>(cdr, 8);
  h.tick_time_ns = at_offset<std::uint64_t>(cdr, 16);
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
  off += 8 * (23 + 7 * 15 + 3 * 5);  // joints, the 15 capsules, the 5 fingertips
  for (std::size_t i = 0; i < 3; ++i)
    h.wrist[i] = at_offset<double>(cdr, off + 8 * i);
  return h;
}

/// Contacts: seq 0, then five FingerContacts of 136 bytes from 24 (in_contact +0, proxy +8,
/// tracked +32, point +56, normal +80, depth +104, object_index +112, segment +116, stiffness
/// +120, damping +128).
inline ContactRow contact_row(const std::vector<std::uint8_t>& cdr) {
  ContactRow c;
  c.seq = at_offset<std::uint64_t>(cdr, 0);
  for (std::size_t f = 0; f < 5; ++f) {
    const std::size_t base = 24 + 136 * f;
    FingerRow& r = c.fingers[f];
    r.in_contact = at_offset<std::uint8_t>(cdr, base) != 0;
    for (std::size_t i = 0; i < 3; ++i) {
      r.tracked[i] = at_offset<double>(cdr, base + 32 + 8 * i);
      r.point[i] = at_offset<double>(cdr, base + 56 + 8 * i);
    }
    r.object = at_offset<std::int32_t>(cdr, base + 112);
  }
  return c;
}

/// A recorded session's glove records (by seq), hand states and contacts (by seq; empty when
/// the bag has no /hapticd/contacts).
struct Session {
  std::vector<GloveRow> glove;
  std::vector<HandRow> hands;
  std::map<std::uint64_t, ContactRow> contacts;
};

inline Session read_session(const std::string& dir) {
  rosbag2_test::Bag b(dir);
  const auto t = b.topics();
  Session s;
  for (const auto& m : b.messages(t.at("/hapticd/glove_raw").id))
    s.glove.push_back(glove_row(m.data));
  for (const auto& m : b.messages(t.at("/hapticd/hand_state").id))
    s.hands.push_back(hand_row(m.data));
  if (const auto c = t.find("/hapticd/contacts"); c != t.end()) {
    for (const auto& m : b.messages(c->second.id)) {
      const ContactRow row = contact_row(m.data);
      s.contacts.emplace(row.seq, row);
    }
  }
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
/// `skip_before[k]`, when given, marks a record the stream reached past records of its source it
/// did not get (a served stream's skip across a reconnect, hapticd-glove-sim --keep-time): a gap
/// as well, though its seq follows on.
inline std::vector<bool> deadband_determined(const std::vector<GloveRow>& g,
                                             const std::vector<bool>& skip_before = {}) {
  std::vector<bool> out(g.size(), false);
  std::array<std::set<int>, 22> held;
  for (std::size_t k = 0; k < g.size(); ++k) {
    const bool gap =
        k == 0 || g[k].seq != g[k - 1].seq + 1 || (k < skip_before.size() && skip_before[k]);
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
  /// The wrist replay (the second daemon on plugin_config motion=bag:): for each compared
  /// record, how far the second daemon's wrist was from the first daemon's recorded wrist at
  /// the same time since each session's first tick (the time the replay serves), metres, sorted.
  std::vector<double> wrist_m;
  /// Per compared record, how much later after its session's first tick the second daemon had
  /// the glove record than the first had it (ns, sorted). The wrist replay serves by time from
  /// the first tick, the glove simulator by record from the first record, each read when the
  /// machine lets the daemon read it: this is how far out of step the two replays are there.
  std::vector<std::int64_t> glove_lag_ns;
  /// The contacts of the compared records in step within kInStep_ns (both daemons' contacts
  /// found by the hand state's seq): fingers compared, fingers whose in_contact or touched
  /// object differ (and the first), the tracked fingertip distances (every finger) and the
  /// contact point distances (fingers in contact in both), sorted.
  static constexpr std::int64_t kInStep_ns = 15'000'000;
  std::size_t in_step = 0, contact_fingers = 0, contact_differing = 0;
  std::string first_contact_diff;
  std::vector<double> tracked_m, point_m;
};

/// The q-quantile of sorted values (the value at index floor(q * (n - 1))); 0 when empty.
inline double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  return sorted[static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1))];
}

inline double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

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
  std::vector<bool> skipped(again.glove.size(), false);
  for (std::size_t k = 1; k < again.glove.size(); ++k)
    skipped[k] = pos[k] != (pos[k - 1] + 1) % n;
  const auto known2 = deadband_determined(again.glove, skipped);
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
  // The first daemon's wrist at `t` ns after its first tick (linear between its hand states).
  std::vector<std::pair<std::uint64_t, std::array<double, 3>>> path1;
  for (const auto& h : first.hands)
    path1.emplace_back(h.tick_time_ns - first.hands.front().tick_time_ns, h.wrist);
  std::sort(path1.begin(), path1.end());
  auto recorded_wrist = [&path1](std::uint64_t t) {
    auto it = std::lower_bound(path1.begin(), path1.end(), t,
                               [](const auto& p, std::uint64_t v) { return p.first < v; });
    if (it == path1.end()) return path1.back().second;
    if (it == path1.begin() || it->first == t) return it->second;
    const auto& [t0, p0] = *(it - 1);
    const auto& [t1, p1] = *it;
    const double u = static_cast<double>(t - t0) / static_cast<double>(t1 - t0);
    std::array<double, 3> p{};
    for (std::size_t i = 0; i < 3; ++i)
      p[i] = p0[i] + u * (p1[i] - p0[i]);
    return p;
  };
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
      continue;
    }
    const std::int64_t lag = (static_cast<std::int64_t>(b.sample_time_ns) -
                              static_cast<std::int64_t>(again.hands.front().tick_time_ns)) -
                             (static_cast<std::int64_t>(a.sample_time_ns) -
                              static_cast<std::int64_t>(first.hands.front().tick_time_ns));
    r.glove_lag_ns.push_back(lag);
    r.wrist_m.push_back(
        distance(b.wrist, recorded_wrist(b.tick_time_ns - again.hands.front().tick_time_ns)));
    if (std::abs(lag) > RoundTrip::kInStep_ns) continue;
    // In step: the same hand at the same wrist pose; the tick's contacts (the hand state's seq).
    const auto ca = first.contacts.find(a.seq), cb = again.contacts.find(b.seq);
    if (ca == first.contacts.end() || cb == again.contacts.end()) continue;
    ++r.in_step;
    for (std::size_t f = 0; f < 5; ++f) {
      const FingerRow &x = ca->second.fingers[f], &y = cb->second.fingers[f];
      ++r.contact_fingers;
      const double dt = distance(x.tracked, y.tracked);
      r.tracked_m.push_back(dt);
      if (x.in_contact && y.in_contact) r.point_m.push_back(distance(x.point, y.point));
      if (x.in_contact != y.in_contact || x.object != y.object) {
        if (r.contact_differing++ == 0)
          r.first_contact_diff = "record " + std::to_string(j) + " finger " + std::to_string(f) +
                                 ": in_contact " + std::to_string(x.in_contact) + "/" +
                                 std::to_string(y.in_contact) + ", object " +
                                 std::to_string(x.object) + "/" + std::to_string(y.object) +
                                 ", tracked " + std::to_string(dt * 1e3) + " mm apart";
      }
    }
  }
  std::sort(r.wrist_m.begin(), r.wrist_m.end());
  std::sort(r.tracked_m.begin(), r.tracked_m.end());
  std::sort(r.point_m.begin(), r.point_m.end());
  std::sort(r.glove_lag_ns.begin(), r.glove_lag_ns.end());
  return r;
}

/// "" when `again` was served the bag's records from its first, in order, skipping records only
/// across its own reconnects; else what is wrong. Prints the comparison's figures either way.
inline std::string check_served(const RoundTrip& r, const Session& first, const Session& again) {
  const std::size_t n = first.glove.size();
  std::printf("round trip: %zu bag records, %zu served, %zu hand states compared, worst %.3g rad\n",
              n, again.glove.size(), r.compared, r.worst);
  if (!r.wrist_m.empty()) {
    std::printf(
        "wrist: second daemon's less the recorded at the same time since the first tick:"
        " median %.3g mm, p99 %.3g mm, worst %.3g mm\n",
        quantile(r.wrist_m, 0.5) * 1e3, quantile(r.wrist_m, 0.99) * 1e3, r.wrist_m.back() * 1e3);
  }
  std::printf(
      "contacts of the %zu records in step (glove within %.0f ms): %zu fingers, %zu in contact in"
      " both, %zu differ in in_contact/object%s%s; tracked fingertips apart median %.3g mm, p99"
      " %.3g mm, worst %.3g mm; contact points median %.3g mm, p99 %.3g mm, worst %.3g mm\n",
      r.in_step, static_cast<double>(RoundTrip::kInStep_ns) * 1e-6, r.contact_fingers,
      r.point_m.size(), r.contact_differing, r.first_contact_diff.empty() ? "" : ", first ",
      r.first_contact_diff.c_str(), quantile(r.tracked_m, 0.5) * 1e3,
      quantile(r.tracked_m, 0.99) * 1e3, quantile(r.tracked_m, 1.0) * 1e3,
      quantile(r.point_m, 0.5) * 1e3, quantile(r.point_m, 0.99) * 1e3,
      quantile(r.point_m, 1.0) * 1e3);
  if (!r.glove_lag_ns.empty()) {
    const auto& l = r.glove_lag_ns;
    auto ms = [&](double q) {
      const auto i = static_cast<std::size_t>(q * static_cast<double>(l.size() - 1));
      return static_cast<double>(l[i]) * 1e-6;
    };
    std::printf(
        "glove record after the first tick, second daemon less first (ms): min %.2f, p1 %.2f,"
        " p10 %.2f, median %.2f, p90 %.2f, p99 %.2f, max %.2f\n",
        ms(0), ms(0.01), ms(0.1), ms(0.5), ms(0.9), ms(0.99), ms(1));
    auto first_glove = [](const Session& s) {
      return (static_cast<double>(s.glove.front().sample_time_ns) -
              static_cast<double>(s.hands.front().tick_time_ns)) *
             1e-6;
    };
    std::printf(
        "first glove record after the first tick: %.2f ms and %.2f ms; reconnects %llu and"
        " %llu\n",
        first_glove(first), first_glove(again),
        static_cast<unsigned long long>(first.glove.back().reconnects),
        static_cast<unsigned long long>(again.glove.back().reconnects));
  }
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
