#include "acquisition.hpp"

#include "rt.hpp"

namespace hapticd::daemon {

Acquisition::Acquisition(std::unique_ptr<GloveSource> source, TripleBuffer<GloveInput>& out,
                         std::int64_t read_timeout_ns, RawSink* raw)
    : source_(std::move(source)), out_(out), timeout_ns_(read_timeout_ns), raw_(raw) {}

Acquisition::~Acquisition() {
  stop();
}

std::string Acquisition::start(int priority) {
  thread_ = std::thread([this] { run(); });
  pthread_setname_np(thread_.native_handle(), "hapticd-acq");
  if (priority <= 0) return {};
  const auto r = set_fifo(thread_.native_handle(), priority);
  return r.ok ? std::string{} : r.message;
}

void Acquisition::stop() noexcept {
  stop_.store(true, std::memory_order_release);
  if (source_) source_->stop();
  if (thread_.joinable()) thread_.join();
}

void Acquisition::run() noexcept {
  GloveInput in;
  DeviceHealth last_health = DeviceHealth::kAbsent;
  while (!stop_.load(std::memory_order_acquire)) {
    const ReadStatus rs = source_->read(in, timeout_ns_);
    if (rs == ReadStatus::kClosed) break;
    const DeviceHealth h = rs == ReadStatus::kError ? DeviceHealth::kError : source_->health();
    if (rs == ReadStatus::kRecord) {
      in.health = h;
      if (in.bits != deadband_bits_) {
        deadband_ = calib::Deadband(calib::Deadband::half_width_for_bits(1, in.bits));
        deadband_bits_ = in.bits;
      }
      deadband_.filter(in.raw, in.sensor_count, in.held);
      records_.store(records_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      out_.write(in);
      if (raw_ != nullptr) raw_->push(in);
    } else if (h != last_health) {
      // No record, but the servo thread must learn that the device is gone or back.
      in.health = h;
      out_.write(in);
    }
    last_health = h;
  }
  in.health = DeviceHealth::kError;
  out_.write(in);
}

}  // namespace hapticd::daemon
