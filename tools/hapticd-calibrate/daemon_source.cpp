// The running hapticd as the source of raw samples: its hapticd/glove_raw topic over DDS, and the
// command service to hand the new calibration back (docs/DDS.md, docs/CALIBRATION.md).
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "sources.hpp"

namespace hapticd::calibrate {
namespace {

namespace dds = daemon::dds;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", s);
  return buf;
}

class DaemonSourceImpl final : public DaemonSource {
 public:
  explicit DaemonSourceImpl(const DaemonSourceOptions& o)
      : o_(o),
        participant_(
            dds::ParticipantConfig{o.domain_id, o.dds_config, "hapticd-calibrate", o.security}),
        glove_topic_(dds::make_topic<dds::GloveRawMsg>(participant_, dds::kGloveRawTopic)),
        status_topic_(dds::make_topic<dds::DaemonStatusMsg>(participant_, dds::kStatusTopic)),
        // Best-effort like the writer; a deeper history than the writer's keep-last 1 so that a
        // record is not lost while the tool is busy printing a prompt.
        glove_reader_(participant_, glove_topic_, dds::qos::state().keep_last(256)),
        status_reader_(participant_, status_topic_, dds::qos_for_topic(dds::kStatusTopic)),
        commands_(participant_) {
    connect();
  }

  [[nodiscard]] int sensor_count() const override { return sensor_count_; }
  [[nodiscard]] int bits() const override { return o_.bits; }
  [[nodiscard]] std::string glove_id() const override { return glove_id_; }

  bool next(RawSample& out, std::string& error) override {
    // A status that arrived after connect() (it follows discovery) is checked here too.
    if (status_reader_.wait(0ms)) poll_status();
    if (std::string why = other_hand(); !why.empty()) {
      error = std::move(why);
      return false;
    }
    const auto deadline =
        Clock::now() + std::chrono::milliseconds(static_cast<long>(o_.no_data_timeout_s * 1000));
    while (queue_.empty()) {
      if (!error_.empty()) {
        error = error_;
        return false;
      }
      if (Clock::now() >= deadline) {
        poll_status();
        error = "no glove record from hapticd for " + seconds_text(o_.no_data_timeout_s) + " s";
        if (glove_reader_.matched() == 0) {
          error += ": hapticd left DDS domain " + std::to_string(o_.domain_id);
        } else if (status_ && status_->state == "stopping") {
          error += ": hapticd is stopping";
        } else if (status_ && status_->stale) {
          error += ": hapticd reports its glove stale (disconnected?)";
        } else {
          error += ": hapticd stopped, or its glove is disconnected";
        }
        return false;
      }
      if (glove_reader_.wait(100ms)) take();
      // A daemon that stops cleanly deletes its writer: no need to wait for the timeout.
      if (queue_.empty() && had_writer_ && glove_reader_.matched() == 0) {
        error = "hapticd left DDS domain " + std::to_string(o_.domain_id) +
                " (its glove_raw publisher is gone)";
        return false;
      }
    }
    out = queue_.front();
    queue_.pop_front();
    return true;
  }

  HandOff hand_off(const std::string& calibration_text, double timeout_s) override {
    HandOff h;
    h.command = std::string(dds::kCmdSetCalibration);
    const auto reply =
        commands_.call(h.command, calibration_text,
                       std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)));
    if (!reply) return h;
    h.replied = true;
    h.ok = reply->ok;
    h.message = reply->message;
    return h;
  }

 private:
  struct Status {
    std::string state;
    std::string calibration_file;
    bool stale = false;
    int sensor_count = 0;
    std::string glove_hand;  ///< what the daemon's glove answered ?R ("" not known)
  };

  /// Why the daemon's glove is not the hand being calibrated ("" when it is, or not known): the
  /// status's glove_hand (what its ?R said) against --hand.
  [[nodiscard]] std::string other_hand() const {
    const std::string want(hand::side_name(o_.side));
    if (!status_ || status_->glove_hand.empty() || status_->glove_hand == want) return {};
    return "hapticd's glove is a " + status_->glove_hand +
           " glove (its ?R answer, in hapticd/status), but --hand " + want + " calibrates the " +
           want + " hand: give --hand " + status_->glove_hand;
  }

  void poll_status() {
    status_reader_.take([&](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
      Status s;
      s.state = m.state != nullptr ? m.state : "";
      s.calibration_file = m.calibration_file != nullptr ? m.calibration_file : "";
      s.stale = m.stale;
      s.sensor_count = m.glove_sensor_count;
      s.glove_hand = m.glove_hand != nullptr ? m.glove_hand : "";
      status_ = s;
    });
  }

  void take() {
    const int max_raw = o_.bits == 12 ? 4094 : 255;
    glove_reader_.take(
        [&](const dds::GloveRawMsg& m, const dds_sample_info_t&) {
          had_writer_ = true;
          if (!error_.empty()) return;
          if (m.sensor_count != 18 && m.sensor_count != 22) {
            error_ = "hapticd sent a glove record with " + std::to_string(m.sensor_count) +
                     " sensors (a glove has 18 or 22)";
            return;
          }
          if (sensor_count_ != 0 && m.sensor_count != sensor_count_) {
            error_ = "hapticd's glove changed from " + std::to_string(sensor_count_) + " to " +
                     std::to_string(m.sensor_count) + " sensors during the calibration";
            return;
          }
          RawSample s;
          s.t_ns = m.sample_time_ns;
          for (int i = 0; i < m.sensor_count; ++i) {
            const auto idx = static_cast<std::size_t>(i);
            if (m.raw[idx] > max_raw) {
              error_ = "hapticd's glove sent raw value " + std::to_string(m.raw[idx]) +
                       ", above the " + std::to_string(o_.bits) +
                       "-bit range: name its device profile with --glove-profile "
                       "(e.g. cyberglove3-22 for a 12-bit glove)";
              return;
            }
            s.raw[idx] = m.raw[idx];
          }
          sensor_count_ = m.sensor_count;
          queue_.push_back(s);
        },
        64);
  }

  void connect() {
    const auto deadline =
        Clock::now() + std::chrono::milliseconds(static_cast<long>(o_.connect_timeout_s * 1000));
    while (queue_.empty() && error_.empty() && Clock::now() < deadline) {
      if (glove_reader_.wait(100ms)) take();
      if (glove_reader_.matched() > 0) had_writer_ = true;
    }
    poll_status();
    if (!error_.empty()) throw std::runtime_error(error_);
    // The status is transient-local: it follows discovery closely, give it a moment.
    const auto status_deadline = Clock::now() + 1s;
    while (!status_ && !queue_.empty() && Clock::now() < status_deadline) {
      if (status_reader_.wait(50ms)) poll_status();
    }
    const std::string where = "DDS domain " + std::to_string(o_.domain_id);
    if (queue_.empty()) {
      if (!had_writer_) {
        throw std::runtime_error("no hapticd found on " + where + " within " +
                                 seconds_text(o_.connect_timeout_s) +
                                 " s (nobody publishes hapticd/glove_raw): is hapticd running, "
                                 "on this domain (--domain) and DDS config (--dds-config)?");
      }
      std::string why = "hapticd is running on " + where + " but sent no glove record within " +
                        seconds_text(o_.connect_timeout_s) + " s";
      if (status_ && status_->stale) why += " (it reports the glove stale: is it connected?)";
      throw std::runtime_error(why);
    }
    // The hand being calibrated against the daemon's glove: a left glove's calibration is not
    // made as a right hand's (the daemon would refuse it after all the poses).
    if (const std::string why = other_hand(); !why.empty()) throw std::runtime_error(why);
    // The new file's glove identity: the one of the calibration the daemon has in force.
    glove_id_ = "hapticd-glove";
    if (status_ && !status_->calibration_file.empty()) {
      try {
        const auto cal = calib::load_calibration(status_->calibration_file);
        if (!cal.meta.glove.empty()) glove_id_ = cal.meta.glove;
      } catch (const std::exception&) {
        // Missing or broken (the daemon then runs uncalibrated): keep the generic name.
      }
    }
  }

  DaemonSourceOptions o_;
  dds::Participant participant_;
  dds::Topic glove_topic_;
  dds::Topic status_topic_;
  dds::Reader<dds::GloveRawMsg> glove_reader_;
  dds::Reader<dds::DaemonStatusMsg> status_reader_;
  dds::CommandClient commands_;
  std::deque<RawSample> queue_;
  std::optional<Status> status_;
  std::string error_;
  std::string glove_id_ = "hapticd-glove";
  int sensor_count_ = 0;
  bool had_writer_ = false;
};

}  // namespace

std::unique_ptr<DaemonSource> make_daemon_source(const DaemonSourceOptions& options) {
  return std::make_unique<DaemonSourceImpl>(options);
}

}  // namespace hapticd::calibrate
