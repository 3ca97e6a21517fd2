// A real glove as the source of raw samples: any transport the drivers offer
// ("serial:/dev/ttyUSB0", "usb:0403:6001", "tcp:49500"), through a GloveSession.
#include <stdexcept>

#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/transport.hpp"
#include "sources.hpp"

namespace hapticd::calibrate {
namespace {

/// The profile's session settings, the glove bound to the hand being calibrated.
drivers::GloveSessionConfig bound_config(const drivers::GloveProfile& profile, hand::Side side) {
  drivers::GloveSessionConfig c = drivers::session_config_from(profile);
  c.expected_side = side;
  c.expected_side_source = "--hand " + std::string(hand::side_name(side));
  return c;
}

class DeviceSource final : public SampleSource {
 public:
  DeviceSource(const std::string& device, const drivers::GloveProfile& profile, hand::Side side,
               double no_data_timeout_s)
      : device_(device),
        profile_(profile),
        no_data_timeout_ns_(static_cast<std::int64_t>(no_data_timeout_s * 1e9)),
        session_(
            [device] {
              return drivers::make_transport(device, /*accept_timeout_ns=*/30'000'000'000LL);
            },
            bound_config(profile, side)) {
    // Parse the device string now, so a typo is reported before any prompt.
    (void)drivers::make_transport(device, 1);
  }
  ~DeviceSource() override { session_.stop(); }

  [[nodiscard]] int sensor_count() const override {
    const auto info = session_.info();
    return info.sensor_count == 18 || info.sensor_count == 22 ? info.sensor_count
                                                              : profile_.sensor_count;
  }
  [[nodiscard]] int bits() const override { return profile_.resolution_bits; }
  [[nodiscard]] std::string glove_id() const override {
    const auto info = session_.info();
    std::string id(info.info.data());
    std::string clean;
    for (char c : id) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '-' || c == '_' || c == '.';
      clean += ok ? c : '_';
    }
    if (clean.empty()) clean = "glove";
    return clean.substr(0, 48);
  }

  [[nodiscard]] std::string link_report() const override {
    const auto c = session_.counters();
    return "Glove link: " + std::to_string(c.records) + " records, " +
           std::to_string(c.reconnects) + " reconnects, " + std::to_string(c.stalls) + " stalls.";
  }

  bool next(RawSample& out, std::string& error) override {
    drivers::GloveSample s;
    std::int64_t waited = 0;
    for (;;) {
      const drivers::Status st = session_.read(s, 100'000'000);
      if (st == drivers::Status::kOk) break;
      if (st != drivers::Status::kTimeout) {
        error = std::string(drivers::status_name(st)) + ": " + session_.last_error();
        return false;
      }
      waited += 100'000'000;
      if (waited >= no_data_timeout_ns_) {
        error = "no record from " + device_ + " for " +
                std::to_string(no_data_timeout_ns_ / 1'000'000'000) + " s (" +
                std::string(drivers::session_state_name(session_.state())) + ")";
        const std::string why = session_.last_error();
        if (!why.empty()) error += ": " + why;
        return false;
      }
    }
    out.t_ns = s.host_time_ns;
    out.raw = s.raw;
    return true;
  }

 private:
  std::string device_;
  drivers::GloveProfile profile_;
  std::int64_t no_data_timeout_ns_;
  drivers::GloveSession session_;
};

}  // namespace

std::unique_ptr<SampleSource> make_device_source(const std::string& device,
                                                 const drivers::GloveProfile& profile,
                                                 hand::Side side, double no_data_timeout_s) {
  return std::make_unique<DeviceSource>(device, profile, side, no_data_timeout_s);
}

}  // namespace hapticd::calibrate
