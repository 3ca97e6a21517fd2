// The simulated CyberGlove: answers the protocol (8-bit binary, ASCII dialect, CG3 16-bit) like
// the firmware, streams records at the configured rate, and injects faults on demand.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/motion.hpp"

namespace hapticd::sim {

struct GloveSimConfig {
  int sensor_count = 22;  ///< 18 or 22
  bool right_hand = true;
  bool cg3 = false;        ///< a CyberGlove III (accepts 1eu/1S/1m, 12-bit sensors)
  std::uint64_t seed = 1;  ///< sensor model, noise and fault randomness
  std::string info = "CyberGlove (hapticd simulator)";
  std::string version = "hapticd-sim 1.0";
  /// SCHED_FIFO priority of SimGloveServer's thread (0: normal scheduling). A real glove streams
  /// on its own clock whatever the host's load; a simulator at normal priority pauses when the
  /// machine is busy, which the daemon rightly reads as glove stalls. Best effort: refused
  /// (not root) means normal scheduling. Tests and the soak use 60, below the daemon's threads.
  int realtime_priority = 0;
  /// Serving a timed RawRecording: a host's new stream (a reconnect's S) goes on with the
  /// recording's time of the first stream instead of resuming at the next record not yet served:
  /// the records due while the host was away are not served. Keeps the replay in step with one
  /// served by the clock (the sim force plug-in's motion=bag: wrist).
  bool raw_keep_time = false;
};

/// Protocol engine, independent of any fd: feed it the host's bytes and the time, it appends
/// what the glove sends. Not thread-safe (SimGloveServer serialises access).
class GloveProtocolSim {
 public:
  GloveProtocolSim(GloveSimConfig cfg, std::shared_ptr<const MotionSource> motion);
  /// Serves recorded raw records exactly (no sensor model, no noise), in order, looping at the
  /// end: at the recording's times from when streaming starts (a record due during a stall is
  /// not sent), or one per period of the configured rate when it has no times. Its sensor count
  /// and bits must be the glove's (cfg.sensor_count; 12 bits for a CG3, else 8): throws
  /// std::invalid_argument otherwise. A CG3 asked for 8-bit records sends count / 16, as it
  /// does for its sensors.
  GloveProtocolSim(GloveSimConfig cfg, std::shared_ptr<const RawRecording> raw);

  /// Bytes from the host at time now_ns; replies appended to out.
  void on_input(const std::uint8_t* data, std::size_t n, std::uint64_t now_ns,
                std::vector<std::uint8_t>& out);
  /// Emit the records due by now_ns.
  void tick(std::uint64_t now_ns, std::vector<std::uint8_t>& out);
  /// When the next record is due (or now + 5 ms when not streaming).
  [[nodiscard]] std::uint64_t next_due_ns(std::uint64_t now_ns) const noexcept;

  // Faults on demand.
  void inject_garbage(std::size_t bytes) noexcept {
    garbage_ += bytes;
  }  ///< random bytes before the next record
  void drop_bytes(std::size_t records) noexcept {
    drop_ += records;
  }  ///< 1 byte lost in each of the next records
  void stall_until(std::uint64_t t_ns) noexcept {
    stall_until_ns_ = t_ns;
  }                                                       ///< silent (no records, no replies)
  void stop_streaming() noexcept { streaming_ = false; }  ///< as after a power cycle

  [[nodiscard]] bool streaming() const noexcept { return streaming_; }
  [[nodiscard]] double rate_hz() const noexcept;
  [[nodiscard]] bool filter_on() const noexcept { return filter_; }
  [[nodiscard]] bool status_byte_on() const noexcept { return status_; }
  [[nodiscard]] std::uint64_t records_sent() const noexcept { return records_sent_; }
  /// The longest time between two records of one stream so far (0 before the second): how long
  /// the glove itself fell silent, by a stall injected or by its thread not being run, which a
  /// test tells apart from a host that mistook its own lateness for a stalled glove.
  [[nodiscard]] std::uint64_t longest_record_gap_ns() const noexcept { return longest_gap_ns_; }
  [[nodiscard]] const GloveSensorModel& model() const noexcept { return model_; }
  /// The true angles of the last record sent (for tests comparing with calibrated output); zeros
  /// when serving a RawRecording (its angles are not known).
  [[nodiscard]] const hand::SensorAngles& last_true_angles() const noexcept { return last_true_; }
  /// Commands understood so far, by first byte, for tests ("?S", "T", ...).
  [[nodiscard]] const std::vector<std::string>& command_log() const noexcept { return log_; }

 private:
  void emit_record(std::uint8_t header, std::uint64_t now_ns, std::vector<std::uint8_t>& out);
  void emit(std::vector<std::uint8_t>& out, const std::uint8_t* b, std::size_t n, bool record);
  bool handle_one(std::uint64_t now_ns, std::vector<std::uint8_t>& out);  // false: need more

  GloveSimConfig cfg_;
  std::shared_ptr<const MotionSource> motion_;
  std::shared_ptr<const RawRecording> raw_;
  std::uint64_t raw_index_ = 0;     // records of raw_ served (or lost to a stall), not wrapped
  std::uint64_t raw_start_ns_ = 0;  // when raw_index_ 0 was (or would have been) due
  bool raw_started_ = false;        // a stream of raw_ was started (raw_start_ns_ is set)
  [[nodiscard]] std::uint64_t raw_due_ns(std::uint64_t index) const noexcept;
  void start_stream(std::uint64_t now_ns) noexcept;  // S / 1S
  GloveSensorModel model_;
  std::mt19937_64 rng_;
  std::vector<std::uint8_t> in_;
  bool streaming_ = false;
  bool cg3_stream_ = false;
  bool status_ = false;
  bool timestamp_ = false;
  bool filter_ = true;                 // firmware default: filter on (the session must turn it off)
  std::uint32_t period_words_ = 1152;  // w1 * w2; 1152 = 100 Hz
  int cg3_k_ = 3;
  std::uint64_t start_ns_ = 0;
  std::uint64_t next_ns_ = 0;
  std::uint64_t stall_until_ns_ = 0;
  std::size_t garbage_ = 0;
  std::size_t drop_ = 0;
  std::uint64_t records_sent_ = 0;
  std::uint64_t last_record_ns_ = 0;  // 0: no record yet in this stream
  std::uint64_t longest_gap_ns_ = 0;
  hand::SensorAngles last_true_{};
  std::vector<std::string> log_;
};

/// Serves a GloveProtocolSim on a pty (as a serial glove) or as a TCP client (CyberGlove III
/// WiFi: connects to the host's listener and sends 'o'), on its own thread.
class SimGloveServer {
 public:
  explicit SimGloveServer(GloveSimConfig cfg, std::shared_ptr<const MotionSource> motion);
  /// Serves recorded raw records (see GloveProtocolSim's constructor).
  SimGloveServer(GloveSimConfig cfg, std::shared_ptr<const RawRecording> raw);
  ~SimGloveServer();
  SimGloveServer(const SimGloveServer&) = delete;
  SimGloveServer& operator=(const SimGloveServer&) = delete;

  /// Create a pty and serve on it. With link_path, a symlink there always points at the current
  /// pty slave (it changes on replug, like /dev/serial/by-id). Throws on failure.
  void serve_pty(const std::string& link_path = "");
  /// Connect to address:port (127.0.0.1 in tests) and serve; reconnects when the host drops it.
  void serve_tcp_client(const std::string& address, std::uint16_t port);
  void stop();

  /// Current pty slave path ("" before serve_pty or while unplugged).
  [[nodiscard]] std::string pty_path() const;

  // Faults.
  void unplug();  ///< pty closed / socket closed; the host sees the device vanish
  void replug();  ///< new pty (link updated) / new connection, glove state reset (not streaming)
  void stall_for(std::uint64_t ns);
  void inject_garbage(std::size_t bytes);
  void drop_bytes(std::size_t records);

  [[nodiscard]] std::uint64_t records_sent() const;
  [[nodiscard]] std::uint64_t longest_record_gap_ns() const;  ///< GloveProtocolSim's
  [[nodiscard]] double rate_hz() const;
  [[nodiscard]] bool filter_on() const;
  [[nodiscard]] std::vector<std::string> command_log() const;

 private:
  void run();
  void apply_realtime_priority() noexcept;
  bool open_pty();
  void close_fd();
  bool connect_tcp();

  mutable std::mutex mu_;
  int realtime_priority_ = 0;
  GloveProtocolSim sim_;
  enum class Mode { kNone, kPty, kTcp } mode_ = Mode::kNone;
  std::string link_path_;
  std::string pty_path_;
  std::string tcp_address_;
  std::uint16_t tcp_port_ = 0;
  int fd_ = -1;
  bool plugged_ = true;
  bool running_ = false;
  std::thread thread_;
};

}  // namespace hapticd::sim
