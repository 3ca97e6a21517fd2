#include "glove_capture.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "hapticd/drivers/status.hpp"

namespace hapticd::glove_capture {
namespace {

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

class Recording final : public drivers::Transport {
 public:
  Recording(std::unique_ptr<drivers::Transport> inner, std::FILE* log)
      : inner_(std::move(inner)), log_(log), t0_(now_ns()) {}
  drivers::Status open() noexcept override {
    const auto st = inner_->open();
    const std::string_view name = st == drivers::Status::kOk ? "ok" : drivers::status_name(st);
    std::fprintf(log_, "%llu open %.*s\n", t(), static_cast<int>(name.size()), name.data());
    std::fflush(log_);
    return st;
  }
  void close() noexcept override {
    inner_->close();
    std::fprintf(log_, "%llu close\n", t());
    std::fflush(log_);
  }
  [[nodiscard]] bool is_open() const noexcept override { return inner_->is_open(); }
  drivers::IoResult read(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept override {
    const auto r = inner_->read(buf, timeout_ns);
    if (r.status == drivers::Status::kOk && r.bytes > 0) put("rx", buf.first(r.bytes));
    return r;
  }
  drivers::Status write(std::span<const std::uint8_t> bytes,
                        std::int64_t timeout_ns) noexcept override {
    put("tx", bytes);
    return inner_->write(bytes, timeout_ns);
  }
  void discard_input() noexcept override { inner_->discard_input(); }
  [[nodiscard]] std::string describe() const override { return inner_->describe(); }
  [[nodiscard]] std::string last_error() const override { return inner_->last_error(); }

 private:
  unsigned long long t() const { return static_cast<unsigned long long>(now_ns() - t0_); }
  void put(const char* dir, std::span<const std::uint8_t> b) noexcept {
    std::fprintf(log_, "%llu %s ", t(), dir);
    for (const std::uint8_t x : b)
      std::fprintf(log_, "%02x", x);
    std::fputc('\n', log_);
    std::fflush(log_);
  }
  std::unique_ptr<drivers::Transport> inner_;
  std::FILE* log_;
  std::uint64_t t0_;
};

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::unique_ptr<drivers::Transport> make_recording_transport(
    std::unique_ptr<drivers::Transport> inner, std::FILE* log) {
  return std::make_unique<Recording>(std::move(inner), log);
}

std::vector<Event> load_io_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<Event> out;
  std::string line;
  int n = 0;
  auto fail = [&](const std::string& why) {
    throw std::runtime_error(path + ":" + std::to_string(n) + ": '" + line.substr(0, 60) +
                             "': " + why);
  };
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const auto s1 = line.find(' ');
    if (s1 == std::string::npos) fail("expected '<t_ns> <event> ...'");
    Event e;
    try {
      std::size_t used = 0;
      e.t_ns = std::stoull(line.substr(0, s1), &used);
      if (used != s1) fail("time is not a whole number of ns");
    } catch (const std::logic_error&) {
      fail("time is not a whole number of ns");
    }
    const auto s2 = line.find(' ', s1 + 1);
    const std::string kind =
        line.substr(s1 + 1, s2 == std::string::npos ? std::string::npos : s2 - s1 - 1);
    const std::string rest = s2 == std::string::npos ? std::string() : line.substr(s2 + 1);
    if (!out.empty() && e.t_ns < out.back().t_ns) fail("time goes backwards");
    if (kind == "open") {
      if (rest.empty()) fail("open without a status");
      e.kind = Event::Kind::kOpen;
      e.status = rest;
    } else if (kind == "close") {
      e.kind = Event::Kind::kClose;
    } else if (kind == "rx" || kind == "tx") {
      e.kind = kind == "rx" ? Event::Kind::kRx : Event::Kind::kTx;
      if (rest.empty() || rest.size() % 2 != 0) fail("expected an even number of hex digits");
      for (std::size_t i = 0; i < rest.size(); i += 2) {
        const int hi = hex_digit(rest[i]);
        const int lo = hex_digit(rest[i + 1]);
        if (hi < 0 || lo < 0) fail("not a hex digit");
        e.bytes.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
      }
    } else {
      fail("unknown event '" + kind + "' (open, close, rx, tx)");
    }
    out.push_back(std::move(e));
  }
  if (out.empty()) throw std::runtime_error(path + ": no events");
  return out;
}

drivers::Status ReplayTransport::open() noexcept {
  // Skip to the next recorded open; a failed one fails this open too.
  while (next_ < events_.size() && events_[next_].kind != Event::Kind::kOpen)
    ++next_;
  if (next_ >= events_.size()) {
    error_ = "replay: the capture ends (no more opens)";
    return drivers::Status::kDisconnected;
  }
  const bool ok = events_[next_].status == "ok";
  ++next_;
  offset_ = 0;
  open_ = ok;
  if (!ok) error_ = "replay: the recorded open failed (" + events_[next_ - 1].status + ")";
  return ok ? drivers::Status::kOk : drivers::Status::kDisconnected;
}

void ReplayTransport::close() noexcept {
  open_ = false;
  if (next_ < events_.size() && events_[next_].kind == Event::Kind::kClose) ++next_;
}

drivers::IoResult ReplayTransport::read(std::span<std::uint8_t> buf,
                                        std::int64_t timeout_ns) noexcept {
  if (!open_) return {drivers::Status::kDisconnected, 0};
  if (next_ < events_.size() && events_[next_].kind == Event::Kind::kRx) {
    const auto& b = events_[next_].bytes;
    const std::size_t n = std::min(buf.size(), b.size() - offset_);
    std::copy_n(b.begin() + static_cast<std::ptrdiff_t>(offset_), n, buf.begin());
    offset_ += n;
    rx_served_ += n;
    if (offset_ >= b.size()) {
      ++next_;
      offset_ = 0;
    }
    return {drivers::Status::kOk, n};
  }
  if (next_ < events_.size() && events_[next_].kind == Event::Kind::kClose) {
    return {drivers::Status::kDisconnected, 0};
  }
  std::this_thread::sleep_for(
      std::chrono::nanoseconds(std::clamp<std::int64_t>(timeout_ns, 0, 1'000'000)));
  return {drivers::Status::kTimeout, 0};
}

drivers::Status ReplayTransport::write(std::span<const std::uint8_t> bytes,
                                       std::int64_t /*timeout_ns*/) noexcept {
  if (!open_) return drivers::Status::kDisconnected;
  if (next_ < events_.size() && events_[next_].kind == Event::Kind::kTx) {
    const auto& b = events_[next_].bytes;
    if (!std::equal(b.begin(), b.end(), bytes.begin(), bytes.end())) ++tx_mismatches_;
    ++next_;
    offset_ = 0;
  } else {
    ++tx_mismatches_;
  }
  return drivers::Status::kOk;
}

}  // namespace hapticd::glove_capture
