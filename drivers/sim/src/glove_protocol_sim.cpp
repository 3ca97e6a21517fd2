// The simulated glove's side of the protocol (glove_sim.hpp, GloveProtocolSim): the commands of
// the 8-bit binary, ASCII and CG3 16-bit dialects and the glove's replies, the records from the
// sensor model or a raw recording at the configured rate, and the faults injected on demand. No
// file descriptor: SimGloveServer (glove_sim_server.cpp) carries its bytes on a pty or TCP.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "hapticd/drivers/cyberglove_protocol.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"

namespace hapticd::sim {

namespace cg = drivers::cyberglove;

namespace {

/// The `count` unsigned numbers after the command letter of an ASCII-dialect line ("t 1 115"),
/// each at most 65535; false when the line has fewer, more, or a malformed or larger one.
bool parse_ascii_args(const std::string& line, std::size_t count, std::array<unsigned, 2>& out) {
  const char* p = line.data() + 1;
  const char* const end = line.data() + line.size();
  for (std::size_t i = 0; i < count; ++i) {
    if (p == end || *p != ' ') return false;
    while (p != end && *p == ' ')
      ++p;
    unsigned v = 0;
    const auto [next, ec] = std::from_chars(p, end, v);
    if (ec != std::errc{} || v > 65535) return false;
    out[i] = v;
    p = next;
  }
  while (p != end && *p == ' ')
    ++p;
  return p == end;
}

/// The glove's reply to the query ?q: the sensor count (S), gain (G), hand (R), info (i) or
/// version (V), "?qe?" for any other; 0-terminated.
std::vector<std::uint8_t> query_reply(const GloveSimConfig& cfg, std::uint8_t q) {
  std::vector<std::uint8_t> r = {'?', q};
  switch (q) {
    case 'S':
      r.push_back(static_cast<std::uint8_t>(cfg.sensor_count));
      break;
    case 'G':
      r.push_back(3);
      break;
    case 'R':
      r.push_back(cfg.right_hand ? 1 : 2);  // 0 would end the reply: left hand is sent as 2
      break;
    case 'i':
      r.insert(r.end(), cfg.info.begin(), cfg.info.end());
      break;
    case 'V':
      r.insert(r.end(), cfg.version.begin(), cfg.version.end());
      break;
    default:
      r = {'?', q, 'e', '?'};
  }
  r.push_back(0);
  return r;
}

}  // namespace

GloveProtocolSim::GloveProtocolSim(GloveSimConfig cfg, std::shared_ptr<const MotionSource> motion)
    : cfg_(std::move(cfg)),
      motion_(std::move(motion)),
      model_(GloveSensorModel::random_glove(cfg_.seed, cfg_.sensor_count, cfg_.cg3 ? 12 : 8)),
      rng_(cfg_.seed ^ 0x9e3779b97f4a7c15ull) {
  if (cfg_.sensor_count != 18 && cfg_.sensor_count != 22) {
    throw std::invalid_argument("glove sim: sensor_count must be 18 or 22");
  }
  if (cfg_.cg3 && cfg_.sensor_count != 22)
    throw std::invalid_argument("glove sim: CG3 has 22 sensors");
  if (!motion_) throw std::invalid_argument("glove sim: no motion source");
}

GloveProtocolSim::GloveProtocolSim(GloveSimConfig cfg, std::shared_ptr<const RawRecording> raw)
    : GloveProtocolSim(cfg, std::make_shared<ConstantMotion>(hand::SensorAngles{})) {
  if (!raw) throw std::invalid_argument("glove sim: no raw recording");
  raw->validate("glove sim: raw recording");
  if (raw->sensor_count != cfg_.sensor_count) {
    throw std::invalid_argument("glove sim: the raw recording has " +
                                std::to_string(raw->sensor_count) + " sensors, the glove " +
                                std::to_string(cfg_.sensor_count));
  }
  const int bits = cfg_.cg3 ? 12 : 8;
  if (raw->bits != bits) {
    throw std::invalid_argument("glove sim: the raw recording has " + std::to_string(raw->bits) +
                                "-bit counts, the glove " + std::to_string(bits) + "-bit");
  }
  raw_ = std::move(raw);
}

std::uint64_t GloveProtocolSim::raw_due_ns(std::uint64_t index) const noexcept {
  const auto n = raw_->records.size();
  const auto& t = raw_->times_s;
  const std::uint64_t lap = index / n;
  const std::size_t k = static_cast<std::size_t>(index % n);
  // One lap lasts the recording's span plus its mean interval (the rate's period for one record).
  const double mean = n > 1 ? (t.back() - t.front()) / static_cast<double>(n - 1) : 1.0 / rate_hz();
  const double lap_s = t.back() - t.front() + mean;
  const double at_s = static_cast<double>(lap) * lap_s + (t[k] - t.front());
  return raw_start_ns_ + static_cast<std::uint64_t>(std::llround(at_s * 1e9));
}

double GloveProtocolSim::rate_hz() const noexcept {
  if (cg3_stream_) return 30.0 * cg3_k_;
  const double r = 115200.0 / std::max<std::uint32_t>(period_words_, 1);
  return filter_ ? r / 2.5 : r;  // the on-glove filter cuts the rate 2-3x
}

std::uint64_t GloveProtocolSim::next_due_ns(std::uint64_t now_ns) const noexcept {
  if (!streaming_) return now_ns + 5'000'000;
  return std::max(next_ns_, stall_until_ns_);
}

void GloveProtocolSim::emit(std::vector<std::uint8_t>& out, const std::uint8_t* b, std::size_t n,
                            bool record) {
  if (record && garbage_ > 0) {  // bursts land in the record stream
    for (; garbage_ > 0; --garbage_)
      out.push_back(static_cast<std::uint8_t>(rng_()));
  }
  if (record && drop_ > 0 && n > 2) {
    --drop_;
    const std::size_t skip = 1 + rng_() % (n - 2);
    out.insert(out.end(), b, b + skip);
    out.insert(out.end(), b + skip + 1, b + n);
    return;
  }
  out.insert(out.end(), b, b + n);
}

void GloveProtocolSim::emit_record(std::uint8_t header, std::uint64_t now_ns,
                                   std::vector<std::uint8_t>& out) {
  const double t_s = static_cast<double>(now_ns - start_ns_) * 1e-9;
  cg::Record rec;
  if (raw_) {  // exactly the recorded counts; a poll ('G') sends the next one too
    rec.raw = raw_->records[static_cast<std::size_t>(raw_index_ % raw_->records.size())];
    ++raw_index_;
  } else {
    motion_->angles_at(t_s, last_true_);
    model_.sample(last_true_, rng_, rec.raw);
  }
  std::array<std::uint8_t, 64> buf{};
  std::size_t n = 0;
  if (cg3_stream_) {
    const auto ms = static_cast<std::uint64_t>(t_s * 1000.0);
    const unsigned frame = static_cast<unsigned>((ms % 1000) * 30 / 1000) + 1;
    char tbuf[32];
    std::snprintf(
        tbuf, sizeof tbuf, "%02u:%02u:%02u:%02u:%1uS", static_cast<unsigned>(ms / 3'600'000 % 24),
        static_cast<unsigned>(ms / 60'000 % 60), static_cast<unsigned>(ms / 1000 % 60), frame % 100,
        static_cast<unsigned>(records_sent_ % static_cast<unsigned>(cg3_k_)) % 10);
    std::memcpy(rec.cg3_time.data(), tbuf, rec.cg3_time.size());
    n = cg::encode_cg3(rec, buf);
  } else {
    if (model_.bits == 12) {
      for (auto& v : rec.raw)
        v = static_cast<std::uint16_t>(std::clamp(v / 16, 1, 255));
    }
    rec.header = header;
    rec.status = drivers::kStatusPlugged;
    const auto ms = static_cast<std::uint64_t>(t_s * 1000.0);
    for (std::size_t i = 0; i < 5; ++i) {
      rec.glove_time[i] = static_cast<std::uint8_t>((ms >> (7 * i)) % 127 + 1);  // never 0
    }
    n = cg::encode_binary8(rec, {static_cast<std::uint8_t>(cfg_.sensor_count), timestamp_, status_},
                           buf);
  }
  if (n == 0) return;
  ++records_sent_;
  if (last_record_ns_ != 0 && now_ns > last_record_ns_)
    longest_gap_ns_ = std::max(longest_gap_ns_, now_ns - last_record_ns_);
  last_record_ns_ = now_ns;
  emit(out, buf.data(), n, true);
}

void GloveProtocolSim::tick(std::uint64_t now_ns, std::vector<std::uint8_t>& out) {
  if (!streaming_ || now_ns < stall_until_ns_) {
    if (streaming_ && now_ns < stall_until_ns_) next_ns_ = stall_until_ns_;
    return;
  }
  if (raw_ && !raw_->times_s.empty()) {  // at the recording's own times
    for (auto due = raw_due_ns(raw_index_); due <= now_ns; due = raw_due_ns(raw_index_)) {
      if (due < stall_until_ns_) {
        ++raw_index_;  // due while the glove was stalled: lost, as the time goes on
      } else {
        emit_record('S', due, out);
      }
    }
    next_ns_ = raw_due_ns(raw_index_);
    return;
  }
  const auto period = static_cast<std::uint64_t>(1e9 / rate_hz());
  if (next_ns_ + 5 * period < now_ns) next_ns_ = now_ns;  // fell behind (e.g. after a stall)
  while (next_ns_ <= now_ns) {
    emit_record('S', next_ns_, out);
    next_ns_ += period;
  }
}

void GloveProtocolSim::start_stream(std::uint64_t now_ns) noexcept {
  streaming_ = true;
  last_record_ns_ = 0;  // the time a stream was off is no gap in it
  next_ns_ = now_ns + static_cast<std::uint64_t>(1e9 / rate_hz());
  if (raw_ && !raw_->times_s.empty()) {
    // A recording resumes where it was: the next record not yet served goes out one period from
    // now and the rest keep their spacing (the recording's time is shifted by the pause). A host
    // that reconnects restarts the stream: it misses nothing of the recording, and a recorded
    // gap (say the recording daemon's own reconnect) is served as the gap it was. Untimed
    // records go on from raw_index_ at the rate's period. (Unsigned arithmetic: the shifted start
    // may wrap; raw_due_ns adds the offset back.)
    if (cfg_.raw_keep_time && raw_started_) {
      // raw_keep_time: the recording's time goes on; what fell due while the host was away is
      // not served (as records due during a stall are lost).
      while (raw_due_ns(raw_index_) < next_ns_)
        ++raw_index_;
    } else {
      const std::uint64_t offset_ns = raw_due_ns(raw_index_) - raw_start_ns_;
      raw_start_ns_ = next_ns_ - offset_ns;
    }
    raw_started_ = true;
  }
}

void GloveProtocolSim::on_input(const std::uint8_t* data, std::size_t n, std::uint64_t now_ns,
                                std::vector<std::uint8_t>& out) {
  if (start_ns_ == 0) start_ns_ = now_ns;
  in_.insert(in_.end(), data, data + n);
  if (now_ns < stall_until_ns_) {  // a stalled glove hears nothing
    in_.clear();
    return;
  }
  while (!in_.empty() && handle_one(now_ns, out)) {
  }
  if (in_.size() > 256) in_.clear();  // junk without an end
}

bool GloveProtocolSim::handle_one(std::uint64_t now_ns, std::vector<std::uint8_t>& out) {
  const std::uint8_t c = in_[0];
  auto reply = [&](std::initializer_list<std::uint8_t> b) {
    std::vector<std::uint8_t> v(b);
    emit(out, v.data(), v.size(), false);
  };
  auto consume = [&](std::size_t k, std::string what) {
    in_.erase(in_.begin(), in_.begin() + static_cast<long>(k));
    log_.push_back(std::move(what));
    return true;
  };
  auto flag = [](std::uint8_t b) { return b == 1 || b == '1'; };
  switch (c) {
    case cg::kStop:
      streaming_ = false;
      cg3_stream_ = false;
      return consume(1, "^C");
    case 'G':
      emit_record('G', now_ns, out);
      return consume(1, "G");
    case 'S':
      start_stream(now_ns);
      return consume(1, "S");
    case '?': {
      if (in_.size() < 2) return false;
      const std::uint8_t q = in_[1];
      const std::vector<std::uint8_t> r = query_reply(cfg_, q);
      emit(out, r.data(), r.size(), false);
      return consume(2, std::string("?") + static_cast<char>(q));
    }
    case '^':
      if (in_.size() < 2) return false;
      if (in_[1] == 'R') {
        streaming_ = false;
        status_ = timestamp_ = false;
        filter_ = true;
        period_words_ = 1152;
      }
      reply({'^', in_[1], '\r', '\n', 0});
      return consume(2, std::string("^") + static_cast<char>(in_[1]));
    case 'T': {
      if (in_.size() < 5) return false;
      const std::uint32_t w1 = (in_[1] << 8) | in_[2];
      const std::uint32_t w2 = (in_[3] << 8) | in_[4];
      if (w1 * w2 < 115200 / 1000) {  // faster than 1 kHz
        reply({'e', 's', 0});
      } else {
        period_words_ = w1 * w2;
        reply({'T', 0});
      }
      return consume(5, "T");
    }
    case 'D':
    case 'U':
    case 'F':
      if (in_.size() < 2) return false;
      (c == 'D' ? timestamp_ : c == 'U' ? status_ : filter_) = flag(in_[1]);
      reply({c, 0});
      return consume(2, std::string(1, static_cast<char>(c)) + (flag(in_[1]) ? "1" : "0"));
    case 't':
    case 'u':
    case 'f':
    case 'l': {  // ASCII dialect: a line ending in '\r'
      const auto cr = std::find(in_.begin(), in_.end(), '\r');
      if (cr == in_.end()) return false;
      const std::string line(in_.begin(), cr);
      std::array<unsigned, 2> v{};
      if (c == 't' && parse_ascii_args(line, 2, v) && v[0] * v[1] >= 115) {
        period_words_ = v[0] * v[1];
      } else if (c == 'u' && parse_ascii_args(line, 1, v)) {
        status_ = v[0] != 0;
      } else if (c == 'f' && parse_ascii_args(line, 1, v)) {
        filter_ = v[0] != 0;
      }
      return consume(static_cast<std::size_t>(cr - in_.begin()) + 1, line);
    }
    case '1': {  // CyberGlove III 16-bit commands: 1eu, 1S, 1m k
      if (!cfg_.cg3) break;
      if (in_.size() < 2) return false;
      if (in_[1] == 'S') {
        cg3_stream_ = true;
        start_stream(now_ns);
        return consume(2, "1S");
      }
      if (in_[1] == 'e') {
        if (in_.size() < 3) return false;
        return consume(3, "1e" + std::string(1, static_cast<char>(in_[2])));
      }
      if (in_[1] == 'm') {
        std::size_t k = 2;
        while (k < in_.size() && in_[k] == ' ')
          ++k;
        if (k >= in_.size()) return false;
        if (in_[k] >= '1' && in_[k] <= '9') cg3_k_ = in_[k] - '0';
        return consume(k + 1, "1m");
      }
      break;
    }
    case '\r':
    case '\n':
    case ' ':
      in_.erase(in_.begin());
      return true;
    default:
      break;
  }
  reply({'e', '?', 0});
  return consume(1, "unknown");
}

}  // namespace hapticd::sim
