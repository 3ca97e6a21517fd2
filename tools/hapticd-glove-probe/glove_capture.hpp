// Glove captures: the exact bytes a glove sends and the commands sent to it, with timestamps, for
// a lab to record once (hapticd-glove-probe --capture DIR) and for tests to replay through the
// parser and the session (tests/drivers/captures/). A capture directory holds:
//   identity.json  what the glove said it is (sensors, hand, version, info), the device string,
//                  the configured rate, the records captured, "source" (real glove or simulator)
//   io.log         one event per line, t = ns since the capture started (CLOCK_MONOTONIC):
//                    "<t> open <status>", "<t> close", "<t> rx <hex bytes>", "<t> tx <hex bytes>"
//   records.txt    the records the session parsed from it: "<sensor count> <raw>..." per line
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "hapticd/drivers/transport.hpp"

namespace hapticd::glove_capture {

struct Event {
  enum class Kind : std::uint8_t { kOpen, kClose, kRx, kTx };
  std::uint64_t t_ns = 0;
  Kind kind = Kind::kRx;
  std::vector<std::uint8_t> bytes;  // rx/tx
  std::string status;               // open: "ok" or the failure's status name
};

/// Wraps a transport and appends every open/close, every byte read and written to `log`
/// (io.log lines, flushed per line; the caller owns and closes the file).
std::unique_ptr<drivers::Transport> make_recording_transport(
    std::unique_ptr<drivers::Transport> inner, std::FILE* log);

/// Parses io.log; throws std::runtime_error naming path:line and what is wrong.
std::vector<Event> load_io_log(const std::string& path);

/// Replays a log: open() succeeds at a recorded successful open; read() hands out the recorded rx
/// bytes in order, but only up to the next recorded tx (the glove answered a command: the reply
/// comes after the command is written again) and times out there (after at most 1 ms); write()
/// consumes the next recorded tx and counts a mismatch when its bytes differ or none is next;
/// discard_input() does nothing (what was discarded was never read, so never recorded).
class ReplayTransport final : public drivers::Transport {
 public:
  explicit ReplayTransport(std::vector<Event> events) : events_(std::move(events)) {}
  drivers::Status open() noexcept override;
  void close() noexcept override;
  [[nodiscard]] bool is_open() const noexcept override { return open_; }
  drivers::IoResult read(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept override;
  drivers::Status write(std::span<const std::uint8_t> bytes,
                        std::int64_t timeout_ns) noexcept override;
  void discard_input() noexcept override {}
  [[nodiscard]] std::string describe() const override { return "replay"; }
  [[nodiscard]] std::string last_error() const override { return error_; }

  [[nodiscard]] std::size_t tx_mismatches() const noexcept { return tx_mismatches_; }
  [[nodiscard]] bool finished() const noexcept { return next_ >= events_.size(); }
  [[nodiscard]] std::size_t rx_bytes_served() const noexcept { return rx_served_; }

 private:
  std::vector<Event> events_;
  std::size_t next_ = 0;
  std::size_t offset_ = 0;  // into events_[next_] when it is an rx partly read
  bool open_ = false;
  std::size_t tx_mismatches_ = 0;
  std::size_t rx_served_ = 0;
  std::string error_;
};

}  // namespace hapticd::glove_capture
