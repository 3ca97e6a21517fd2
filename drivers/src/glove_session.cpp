#include "hapticd/drivers/glove_session.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <ctime>
#include <mutex>

#include "hapticd/common/names.hpp"

namespace hapticd::drivers {

namespace cg = cyberglove;

std::uint64_t monotonic_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

std::optional<hand::Side> glove_side(const GloveInfo& info) noexcept {
  if (info.right_hand < 0) return std::nullopt;
  return info.right_hand == 1 ? hand::Side::kRight : hand::Side::kLeft;
}

namespace {
constexpr std::array<std::string_view, 5> kSessionStateNames = {
    "idle", "connecting", "streaming", "reconnecting", "stopped",
};
static_assert(kSessionStateNames.size() == static_cast<std::size_t>(SessionState::kStopped) + 1);
}  // namespace

std::string_view session_state_name(SessionState s) noexcept {
  return common::name_at(kSessionStateNames, s);
}

GloveSessionConfig session_config_from(const GloveProfile& p) {
  GloveSessionConfig c;
  c.protocol = p.protocol;
  c.rate_hz = p.default_rate_hz;
  c.status_byte = p.status_byte && p.protocol == GloveProtocol::kBinary8;
  c.timestamp = p.timestamp && p.protocol == GloveProtocol::kBinary8;
  c.expected_sensor_count = p.sensor_count;
  c.stall_periods = p.stall_periods;
  return c;
}

namespace {

// Longest single wait inside read(): bounds how long stop() from another thread takes.
constexpr std::uint64_t kSliceNs = 50'000'000;

void sleep_ns(std::int64_t ns) noexcept {
  if (ns <= 0) return;
  timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  while (::clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR) {
  }
}

template <std::size_t N>
void copy_text(std::array<char, N>& dst, std::span<const std::uint8_t> src) noexcept {
  dst.fill('\0');
  std::size_t k = 0;
  for (auto b : src) {
    if (k + 1 >= N) break;
    dst[k++] = (b >= 0x20 && b < 0x7f) ? static_cast<char>(b) : '?';
  }
}

}  // namespace

struct GloveSession::Impl {
  TransportFactory factory;
  GloveSessionConfig cfg;
  std::unique_ptr<Transport> link;
  cg::Binary8Parser p8;
  cg::Cg3Parser p16;
  std::array<std::uint8_t, 4096> buf{};
  std::size_t head = 0;
  std::size_t tail = 0;
  std::uint64_t chunk_time_ns = 0;  // when the bytes in buf were read
  std::uint64_t seq = 0;
  // When the latest record was taken off the link: a backlog found waiting counts as arrived
  // when it is read (the latest it can have arrived), so a late caller can delay a stall verdict
  // by its own lateness but never cause one.
  std::uint64_t last_record_ns = 0;
  std::uint64_t grace_until_ns = 0;  // no stall verdict before the first record is due
  std::uint64_t next_attempt_ns = 0;
  std::int64_t backoff_ns = 0;
  bool streaming = false;
  bool ever_connected = false;
  std::uint64_t rate_window_start_ns = 0;
  std::uint64_t rate_window_count = 0;
  std::int64_t period_ns = 10'000'000;

  std::atomic<std::uint64_t> records{0}, dropped{0}, resyncs{0}, reconnects{0}, stalls{0},
      disconnects{0}, error_records{0}, connect_failures{0};
  std::atomic<bool> stop_requested{false};
  std::mutex io_mu;  // held by read() and stop(): never by the servo thread
  mutable std::mutex info_mu;
  GloveInfo info{};
  std::string last_error;

  void set_error(std::string e) {
    std::lock_guard lk(info_mu);
    last_error = std::move(e);
  }

  void publish_parser_counters() noexcept {
    const auto& c = cfg.protocol == GloveProtocol::kBinary8 ? p8.counters() : p16.counters();
    dropped.store(c.dropped_frames);
    resyncs.store(c.resyncs);
    error_records.store(c.error_records);
  }

  Status send(const cg::Command& c) noexcept { return link->write(c.span(), cfg.reply_timeout_ns); }

  // Read and drop input until the line has been quiet for quiet_ns (at most max_ns).
  void drain(std::int64_t quiet_ns, std::int64_t max_ns) noexcept {
    const std::uint64_t end = monotonic_ns() + static_cast<std::uint64_t>(max_ns);
    std::array<std::uint8_t, 512> junk{};
    while (monotonic_ns() < end) {
      const auto r = link->read(junk, quiet_ns);
      if (r.status != Status::kOk) break;
    }
    link->discard_input();
  }

  // Send a command and wait for its reply; data (queries) copied to `data`.
  Status transact(const cg::Command& c, char reply_char, bool is_query,
                  std::array<std::uint8_t, 128>& data, std::size_t& data_len) noexcept {
    data_len = 0;
    Status s = send(c);
    if (s != Status::kOk) return s;
    std::array<std::uint8_t, 512> acc{};
    std::size_t n = 0;
    const std::uint64_t deadline =
        monotonic_ns() + static_cast<std::uint64_t>(cfg.reply_timeout_ns);
    while (true) {
      const auto rep = is_query ? cg::decode_query_reply({acc.data(), n}, reply_char)
                                : cg::decode_set_reply({acc.data(), n}, reply_char);
      if (rep.kind == cg::Reply::Kind::kOk) {
        data_len = std::min(rep.data.size(), data.size());
        std::copy_n(rep.data.begin(), data_len, data.begin());
        return Status::kOk;
      }
      if (rep.kind == cg::Reply::Kind::kError) return Status::kDeviceError;
      if (rep.kind == cg::Reply::Kind::kMalformed || n == acc.size()) return Status::kProtocolError;
      const std::uint64_t now = monotonic_ns();
      if (now >= deadline) return Status::kTimeout;
      const auto r =
          link->read({acc.data() + n, acc.size() - n}, static_cast<std::int64_t>(deadline - now));
      if (r.status == Status::kOk) {
        n += r.bytes;
      } else if (r.status != Status::kTimeout) {
        return r.status;
      }
    }
  }

  Status query_number(char c, int& out) noexcept {
    std::array<std::uint8_t, 128> d{};
    std::size_t len = 0;
    const Status s = transact(cg::query(c), c, true, d, len);
    if (s != Status::kOk) return s;
    out = cg::reply_number({d.data(), len});
    return out < 0 ? Status::kProtocolError : Status::kOk;
  }

  // Connect, step 1: the transport made (once) and opened, and any stream left running stopped.
  Status open_link(std::string& why) {
    if (!link) {
      try {
        link = factory ? factory() : nullptr;
      } catch (const std::exception& e) {
        why = e.what();
        return Status::kIoError;
      }
      if (!link) {
        why = "no transport";
        return Status::kIoError;
      }
    }
    Status s = link->open();
    if (s != Status::kOk) {
      why = link->last_error();
      return s;
    }
    // Stop any stream left running (twice: a lost first byte must not leave it streaming).
    send(cg::stop_streaming());
    drain(20'000'000, 300'000'000);
    send(cg::stop_streaming());
    drain(10'000'000, 100'000'000);
    return Status::kOk;
  }

  // Connect, step 2: the glove's sensor count, status, side, identity and version into `gi`,
  // each checked against what the session was configured to expect.
  Status probe(GloveInfo& gi, std::string& why) {
    std::array<std::uint8_t, 128> d{};
    std::size_t len = 0;
    const Status s = query_number('S', gi.sensor_count);
    if (s != Status::kOk) {
      why = "probe ?S: " + std::string(status_name(s));
      return s;
    }
    if (gi.sensor_count != 18 && gi.sensor_count != 22) {
      why = "glove reports " + std::to_string(gi.sensor_count) + " sensors (?S); expected 18 or 22";
      return Status::kProtocolError;
    }
    if (cfg.expected_sensor_count != 0 && gi.sensor_count != cfg.expected_sensor_count) {
      why = "glove reports " + std::to_string(gi.sensor_count) + " sensors, profile says " +
            std::to_string(cfg.expected_sensor_count);
      return Status::kProtocolError;
    }
    if (query_number('G', gi.glove_status) != Status::kOk) gi.glove_status = -1;
    // ?R: 1 = right. A left glove's 0 would end the reply, so an empty answer means left.
    if (transact(cg::query('R'), 'R', true, d, len) == Status::kOk) {
      gi.right_hand = len == 0 ? 0 : cg::reply_number({d.data(), len});
    }
    // The side it is bound to against the side it says it is for: a left glove is not posed as a
    // right hand (nor the other way round).
    if (const auto said = glove_side(gi); cfg.expected_side && said && *said != cfg.expected_side) {
      why = "glove ?R = " + std::to_string(gi.right_hand) + ": a " +
            std::string(hand::side_name(*said)) + " glove, bound as " +
            std::string(hand::side_name(*cfg.expected_side)) +
            (cfg.expected_side_source.empty() ? "" : " (" + cfg.expected_side_source + ")");
      return Status::kProtocolError;
    }
    if (transact(cg::query('i'), 'i', true, d, len) == Status::kOk)
      copy_text(gi.info, {d.data(), len});
    if (transact(cg::query('V'), 'V', true, d, len) == Status::kOk) {
      copy_text(gi.version, {d.data(), len});
    }
    // The glove's own identity against the configured one: the wrong glove is not streamed.
    if (!cfg.expected_info.empty() && cfg.expected_info != gi.info.data()) {
      why = "glove identity ?i = '" + std::string(gi.info.data()) + "', expected '" +
            cfg.expected_info + "'";
      return Status::kProtocolError;
    }
    if (!cfg.expected_version.empty() && cfg.expected_version != gi.version.data()) {
      why = "glove version ?V = '" + std::string(gi.version.data()) + "', expected '" +
            cfg.expected_version + "'";
      return Status::kProtocolError;
    }
    return Status::kOk;
  }

  // Connect, step 3: the record format and rate configured, the stream started.
  Status start_stream(GloveInfo& gi, std::string& why) {
    std::array<std::uint8_t, 128> d{};
    std::size_t len = 0;
    Status s = Status::kOk;
    if (cfg.protocol == GloveProtocol::kBinary8) {
      const auto w = cg::period_words(cfg.rate_hz);
      gi.configured_rate_hz = cg::rate_from_period_words(w[0], w[1]);
      if (cfg.ascii_config) {
        for (const auto& c : {cg::ascii_period(w[0], w[1]), cg::ascii_status_byte(cfg.status_byte),
                              cg::ascii_filter(false)}) {
          if ((s = send(c)) != Status::kOk) return s;
        }
        drain(20'000'000, 200'000'000);
        // The ASCII dialect has no documented timestamp switch: use the binary one.
        if ((s = transact(cg::set_timestamp(cfg.timestamp), 'D', false, d, len)) != Status::kOk) {
          why = "D: " + std::string(status_name(s));
          return s;
        }
      } else {
        struct Step {
          cg::Command cmd{};
          char c = 0;
        };
        const Step steps[] = {{cg::set_period(w[0], w[1]), 'T'},
                              {cg::set_filter(false), 'F'},
                              {cg::set_status_byte(cfg.status_byte), 'U'},
                              {cg::set_timestamp(cfg.timestamp), 'D'}};
        for (const auto& st : steps) {
          s = transact(st.cmd, st.c, false, d, len);
          if (s != Status::kOk) {
            why = std::string("configure ") + st.c + ": " + std::string(status_name(s));
            return s == Status::kDeviceError ? Status::kProtocolError : s;
          }
        }
      }
      p8.set_format({static_cast<std::uint8_t>(gi.sensor_count), cfg.timestamp, cfg.status_byte});
      if ((s = send(cg::start_streaming())) != Status::kOk) return s;
    } else {
      const int k = std::clamp(static_cast<int>(std::lround(cfg.rate_hz / 30.0)), 1, 9);
      gi.configured_rate_hz = 30.0 * k;
      if ((s = send(cg::cg3_rate_multiple(k))) != Status::kOk) return s;
      if ((s = send(cg::cg3_stream_usb())) != Status::kOk) return s;
      drain(10'000'000, 100'000'000);
      p16.reset();
      if ((s = send(cg::cg3_start())) != Status::kOk) return s;
    }
    return Status::kOk;
  }

  Status connect(std::string& why) {
    GloveInfo gi{};
    Status s = open_link(why);
    if (s == Status::kOk) s = probe(gi, why);
    if (s == Status::kOk) s = start_stream(gi, why);
    if (s != Status::kOk) return s;
    period_ns = static_cast<std::int64_t>(1e9 / std::max(gi.configured_rate_hz, 1.0));
    head = tail = 0;
    {
      std::lock_guard lk(info_mu);
      info = gi;
    }
    return Status::kOk;
  }

  // The back-off, written once: the next attempt no sooner than backoff_ns from now, and the
  // delay after it doubled up to the cap.
  void schedule_retry(std::uint64_t now) noexcept {
    next_attempt_ns = now + static_cast<std::uint64_t>(backoff_ns);
    backoff_ns = std::min(backoff_ns * 2, cfg.backoff_max_ns);
  }

  void lose_link(std::uint64_t now, const char* why) {
    if (link) {
      set_error(std::string(why) + ": " + link->last_error());
      link->close();
    }
    streaming = false;
    schedule_retry(now);
  }

  // Streaming begins (after a successful connect() at `now`).
  void begin_streaming(std::uint64_t now) noexcept {
    if (ever_connected) ++reconnects;
    ever_connected = true;
    streaming = true;
    backoff_ns = cfg.backoff_min_ns;
    last_record_ns = now;
    grace_until_ns = now + static_cast<std::uint64_t>(cfg.start_grace_ns);
    rate_window_start_ns = now;
    rate_window_count = 0;
  }

  // Step 1, connect: kOk when streaming; otherwise the status read() returns now (kTimeout past
  // the deadline, kProtocolError for a refused configuration) or kAgain to loop again.
  enum class Next : std::uint8_t { kOk, kReturn, kAgain };
  Next connect_step(std::atomic<SessionState>& state, std::uint64_t deadline,
                    Status& ret) noexcept {
    std::uint64_t now = monotonic_ns();
    if (now < next_attempt_ns) {
      if (now >= deadline) {
        ret = Status::kTimeout;
        return Next::kReturn;
      }
      sleep_ns(static_cast<std::int64_t>(std::min({next_attempt_ns, deadline, now + kSliceNs}) -
                                         now));  // stop() seen
      return Next::kAgain;
    }
    state.store(ever_connected ? SessionState::kReconnecting : SessionState::kConnecting);
    std::string why;
    Status s = Status::kIoError;
    try {
      s = connect(why);
    } catch (...) {
      s = Status::kIoError;
      why = "out of memory while connecting";
    }
    now = monotonic_ns();
    if (s == Status::kOk) {
      begin_streaming(now);
      state.store(SessionState::kStreaming);
      return Next::kOk;
    }
    ++connect_failures;
    try {
      set_error(why);
    } catch (...) {
    }
    if (link) link->close();
    schedule_retry(now);
    if (s == Status::kProtocolError || now >= deadline) {
      ret = s == Status::kProtocolError ? s : Status::kTimeout;
      return Next::kReturn;
    }
    return Next::kAgain;
  }

  // Step 2, parse: the next record of what is buffered into `out`; false when the buffer is used
  // up (it is then empty).
  bool parse_step(GloveSample& out) noexcept {
    while (head < tail) {
      cg::Record rec;
      cg::ParseEvent ev = cg::ParseEvent::kNeedMore;
      std::span<const std::uint8_t> in(buf.data() + head, tail - head);
      const std::size_t used =
          cfg.protocol == GloveProtocol::kBinary8 ? p8.parse(in, rec, ev) : p16.parse(in, rec, ev);
      head += used;
      const std::uint64_t dropped_before = dropped.load(std::memory_order_relaxed);
      publish_parser_counters();
      // A damaged frame is still a sign of life: it holds off the stall verdict, so a burst of
      // corruption costs a resync, not a reconnect.
      if (dropped.load(std::memory_order_relaxed) != dropped_before) {
        last_record_ns = chunk_time_ns;
      }
      if (ev != cg::ParseEvent::kRecord) continue;
      out.host_time_ns = chunk_time_ns;
      out.seq = ++seq;
      out.sensor_count = rec.sensor_count;
      out.raw = rec.raw;
      out.has_status = rec.has_status;
      out.status = rec.status;
      out.has_glove_time = rec.has_glove_time;
      out.glove_time = rec.glove_time;
      ++records;
      last_record_ns = chunk_time_ns;
      grace_until_ns = 0;  // the first record ends the start-up grace
      return true;
    }
    head = tail = 0;
    return false;
  }

  // Step 3, the rate window: the measured rate over the last second of records.
  void rate_step(std::atomic<double>& rate_hz) noexcept {
    ++rate_window_count;
    const std::uint64_t span = chunk_time_ns - rate_window_start_ns;
    if (span >= 1'000'000'000u) {
      rate_hz.store(static_cast<double>(rate_window_count) * 1e9 / static_cast<double>(span));
      rate_window_start_ns = chunk_time_ns;
      rate_window_count = 0;
    }
  }

  // Reads from the link into the (empty) buffer, waiting up to wait_ns (0: only what is already
  // waiting). True when bytes came; false on a timeout or a lost link (then streaming is false).
  bool fill(std::int64_t wait_ns) noexcept {
    const auto r = link->read(buf, wait_ns);
    const std::uint64_t now = monotonic_ns();
    if (r.status == Status::kOk && r.bytes > 0) {
      chunk_time_ns = now;
      tail = r.bytes;
      return true;
    }
    if (r.status != Status::kOk && r.status != Status::kTimeout) {
      ++disconnects;
      try {
        lose_link(now, "link lost");
      } catch (...) {
      }
    }
    return false;
  }

  // Step 4, the stall verdict, taken only with nothing waiting on the link: the glove is stalled
  // when no record has arrived for stall_periods periods (not before the start-up grace ends).
  [[nodiscard]] std::uint64_t stall_at() const noexcept {
    return std::max(grace_until_ns,
                    last_record_ns + static_cast<std::uint64_t>(cfg.stall_periods * period_ns));
  }
};

GloveSession::GloveSession(TransportFactory factory, GloveSessionConfig config)
    : impl_(std::make_unique<Impl>()) {
  if (!(config.rate_hz > 0.0) || !std::isfinite(config.rate_hz) || config.rate_hz > 1000.0) {
    throw std::invalid_argument("glove session: rate_hz = " + std::to_string(config.rate_hz) +
                                ": must be in (0, 1000]");
  }
  if (config.expected_sensor_count != 0 && config.expected_sensor_count != 18 &&
      config.expected_sensor_count != 22) {
    throw std::invalid_argument(
        "glove session: expected_sensor_count = " + std::to_string(config.expected_sensor_count) +
        ": must be 0, 18 or 22");
  }
  if (config.stall_periods < 2) config.stall_periods = 2;
  impl_->factory = std::move(factory);
  impl_->cfg = config;
  impl_->backoff_ns = config.backoff_min_ns;
}

GloveSession::GloveSession(std::unique_ptr<Transport> transport, GloveSessionConfig config)
    : GloveSession(TransportFactory{}, config) {
  impl_->link = std::move(transport);
}

GloveSession::~GloveSession() {
  stop();
}

// One record: connect when not streaming (step 1), hand out the next buffered record (steps 2
// and 3); with none buffered, first take what is already waiting on the link, and only when
// nothing is waiting judge a stall (step 4), so a caller that comes back late gets the records
// that arrived meanwhile and never a reconnect for its own lateness.
Status GloveSession::read(GloveSample& out, std::int64_t timeout_ns) noexcept {
  Impl& m = *impl_;
  if (m.stop_requested.load()) return Status::kNotActive;
  std::lock_guard io(m.io_mu);
  const std::uint64_t deadline =
      monotonic_ns() + static_cast<std::uint64_t>(std::max<std::int64_t>(timeout_ns, 0));
  while (true) {
    if (m.stop_requested.load()) return Status::kNotActive;
    if (!m.streaming) {
      Status ret = Status::kTimeout;
      const Impl::Next st = m.connect_step(state_, deadline, ret);
      if (st == Impl::Next::kReturn) return ret;
      if (st == Impl::Next::kAgain) continue;
    }
    if (m.parse_step(out)) {
      m.rate_step(rate_hz_);
      return Status::kOk;
    }
    if (m.fill(0)) continue;     // what arrived while the caller was away
    if (!m.streaming) continue;  // the link was lost
    const std::uint64_t now = monotonic_ns();
    const std::uint64_t stall_at = m.stall_at();
    if (now >= stall_at) {
      ++m.stalls;
      try {
        m.lose_link(now, "stall: no record");
      } catch (...) {
      }
      continue;
    }
    if (now >= deadline) return Status::kTimeout;
    m.fill(static_cast<std::int64_t>(std::min({deadline, stall_at, now + kSliceNs}) - now));
  }
}

void GloveSession::stop() noexcept {
  Impl& m = *impl_;
  m.stop_requested.store(true);
  std::lock_guard io(m.io_mu);
  if (m.link && m.link->is_open()) {
    m.link->write(cyberglove::stop_streaming().span(), 50'000'000);
    m.link->close();
  }
  m.streaming = false;
  state_.store(SessionState::kStopped);
}

GloveCounters GloveSession::counters() const noexcept {
  const Impl& m = *impl_;
  GloveCounters c;
  c.records = m.records.load();
  c.dropped_frames = m.dropped.load();
  c.resyncs = m.resyncs.load();
  c.reconnects = m.reconnects.load();
  c.stalls = m.stalls.load();
  c.disconnects = m.disconnects.load();
  c.error_records = m.error_records.load();
  c.connect_failures = m.connect_failures.load();
  return c;
}

GloveInfo GloveSession::info() const noexcept {
  std::lock_guard lk(impl_->info_mu);
  return impl_->info;
}

std::string GloveSession::last_error() const {
  std::lock_guard lk(impl_->info_mu);
  return impl_->last_error;
}

}  // namespace hapticd::drivers
