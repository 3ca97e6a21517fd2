// USB transport driving an FTDI FT232R bridge (CyberGlove III, 0403:6001) through libusb.
#include <libusb.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/transport.hpp"

namespace hapticd::drivers {
namespace {

// FTDI vendor requests (host to device, vendor, device recipient).
constexpr std::uint8_t kReqOut = 0x40;  // vendor | device | host-to-device
constexpr std::uint8_t kSioReset = 0;
constexpr std::uint8_t kSioSetModemCtrl = 1;
constexpr std::uint8_t kSioSetFlowCtrl = 2;
constexpr std::uint8_t kSioSetBaudRate = 3;
constexpr std::uint8_t kSioSetData = 4;
constexpr std::uint8_t kSioSetLatencyTimer = 9;
constexpr std::uint16_t kResetSio = 0;
constexpr std::uint16_t kPurgeRx = 1;
constexpr std::uint16_t kPurgeTx = 2;
constexpr std::uint16_t kInterfaceA = 1;  // wIndex of the (only) FT232R interface
constexpr unsigned char kEpIn = 0x81;
constexpr unsigned char kEpOut = 0x02;
constexpr std::size_t kMaxPacket = 64;  // full speed
constexpr unsigned kCtrlTimeoutMs = 500;

class UsbFtdiTransport final : public Transport {
 public:
  explicit UsbFtdiTransport(UsbFtdiOptions o) : opt_(o) {
    if (ftdi_divisor(opt_.baud).actual_baud == 0) {
      throw std::invalid_argument("usb: bad baud " + std::to_string(opt_.baud));
    }
    const int r = libusb_init(&ctx_);
    if (r != 0) throw std::runtime_error(std::string("usb: libusb_init: ") + libusb_strerror(r));
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) != 0) {
      libusb_hotplug_register_callback(
          ctx_,
          static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                            LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
          LIBUSB_HOTPLUG_NO_FLAGS, opt_.vendor_id, opt_.product_id, LIBUSB_HOTPLUG_MATCH_ANY,
          &UsbFtdiTransport::on_hotplug, this, &hotplug_);
    }
  }
  ~UsbFtdiTransport() override {
    close();
    if (hotplug_ != 0) libusb_hotplug_deregister_callback(ctx_, hotplug_);
    libusb_exit(ctx_);
  }

  Status open() noexcept override {
    close();
    pump_events();
    left_ = false;
    if (opt_.serial.empty()) {
      h_ = libusb_open_device_with_vid_pid(ctx_, opt_.vendor_id, opt_.product_id);
      if (h_ == nullptr) {
        set_error("no USB device", 0);
        return Status::kDisconnected;
      }
    } else if (const Status st = open_by_serial(); st != Status::kOk) {
      return st;
    }
    dev_ = libusb_get_device(h_);
    libusb_set_auto_detach_kernel_driver(h_, 1);  // ftdi_sio lets go while we hold it
    int r = libusb_claim_interface(h_, 0);
    if (r != 0) return fail("claim interface", r);
    claimed_ = true;
    const FtdiDivisor d = ftdi_divisor(opt_.baud);
    struct Step {
      const char* what;
      std::uint8_t req;
      std::uint16_t value;
      std::uint16_t index;
    };
    const Step steps[] = {
        {"reset", kSioReset, kResetSio, kInterfaceA},
        {"set baud rate", kSioSetBaudRate, d.value, d.index},
        {"set 8N1", kSioSetData, 0x0008, kInterfaceA},
        {"disable flow control", kSioSetFlowCtrl, 0, kInterfaceA},
        {"set DTR/RTS", kSioSetModemCtrl, 0x0303, kInterfaceA},
        {"set latency timer", kSioSetLatencyTimer, opt_.latency_timer_ms, kInterfaceA},
        {"purge rx", kSioReset, kPurgeRx, kInterfaceA},
        {"purge tx", kSioReset, kPurgeTx, kInterfaceA},
    };
    for (const auto& s : steps) {
      r = libusb_control_transfer(h_, kReqOut, s.req, s.value, s.index, nullptr, 0, kCtrlTimeoutMs);
      if (r < 0) return fail(s.what, r);
    }
    return Status::kOk;
  }

  void close() noexcept override {
    if (h_ != nullptr) {
      if (claimed_) libusb_release_interface(h_, 0);
      libusb_close(h_);
    }
    h_ = nullptr;
    dev_ = nullptr;
    claimed_ = false;
    pending_len_ = pending_off_ = 0;
  }
  [[nodiscard]] bool is_open() const noexcept override { return h_ != nullptr; }

  IoResult read(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept override {
    if (h_ == nullptr || left_) return {Status::kDisconnected, 0};
    if (pending_off_ < pending_len_) return take_pending(buf);
    const std::uint64_t deadline =
        monotonic_ns() + static_cast<std::uint64_t>(std::max<std::int64_t>(timeout_ns, 0));
    while (true) {
      const std::uint64_t now = monotonic_ns();
      const unsigned ms = now >= deadline ? 1u
                                          : static_cast<unsigned>(std::max<std::uint64_t>(
                                                1, (deadline - now + 999'999) / 1'000'000));
      int got = 0;
      const int r =
          libusb_bulk_transfer(h_, kEpIn, raw_.data(), static_cast<int>(raw_.size()), &got, ms);
      if (r == LIBUSB_ERROR_NO_DEVICE || r == LIBUSB_ERROR_IO || r == LIBUSB_ERROR_PIPE || left_) {
        set_error("bulk in", r);
        return {Status::kDisconnected, 0};
      }
      if (r != 0 && r != LIBUSB_ERROR_TIMEOUT && r != LIBUSB_ERROR_OVERFLOW) {
        set_error("bulk in", r);
        return {Status::kIoError, 0};
      }
      if (got > 0) {
        pending_len_ =
            ftdi_strip_status({raw_.data(), static_cast<std::size_t>(got)}, kMaxPacket, payload_);
        pending_off_ = 0;
        if (pending_len_ > 0) return take_pending(buf);
      }
      if (monotonic_ns() >= deadline) return {Status::kTimeout, 0};
    }
  }

  Status write(std::span<const std::uint8_t> bytes, std::int64_t timeout_ns) noexcept override {
    if (h_ == nullptr || left_) return Status::kDisconnected;
    std::size_t done = 0;
    const unsigned ms = static_cast<unsigned>(std::max<std::int64_t>(1, timeout_ns / 1'000'000));
    while (done < bytes.size()) {
      int sent = 0;
      const int r =
          libusb_bulk_transfer(h_, kEpOut, const_cast<unsigned char*>(bytes.data() + done),
                               static_cast<int>(bytes.size() - done), &sent, ms);
      if (r == LIBUSB_ERROR_NO_DEVICE || r == LIBUSB_ERROR_IO) {
        set_error("bulk out", r);
        return Status::kDisconnected;
      }
      if (r == LIBUSB_ERROR_TIMEOUT) return Status::kTimeout;
      if (r != 0) {
        set_error("bulk out", r);
        return Status::kIoError;
      }
      done += static_cast<std::size_t>(sent);
    }
    return Status::kOk;
  }

  void discard_input() noexcept override {
    pending_len_ = pending_off_ = 0;
    if (h_ == nullptr) return;
    libusb_control_transfer(h_, kReqOut, kSioReset, kPurgeRx, kInterfaceA, nullptr, 0,
                            kCtrlTimeoutMs);
  }

  [[nodiscard]] std::string describe() const override {
    char buf[32];
    std::snprintf(buf, sizeof buf, "usb:%04x:%04x", opt_.vendor_id, opt_.product_id);
    return opt_.serial.empty() ? std::string(buf) : std::string(buf) + " serial " + opt_.serial;
  }
  [[nodiscard]] std::string last_error() const override { return error_; }

  /// Hotplug events seen (arrivals, removals), for diagnostics.
  [[nodiscard]] unsigned arrivals() const noexcept { return arrivals_.load(); }

 private:
  static int on_hotplug(libusb_context*, libusb_device* dev, libusb_hotplug_event ev,
                        void* self) noexcept {
    auto* t = static_cast<UsbFtdiTransport*>(self);
    // Another bridge of the same kind leaving is not ours leaving.
    if (ev == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT && (t->dev_ == nullptr || dev == t->dev_)) {
      t->left_ = true;
    }
    if (ev == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) ++t->arrivals_;
    return 0;
  }
  /// Opens the vendor_id:product_id device whose sysfs "serial" is opt_.serial: the kernel read
  /// every device's serial number string at enumeration, so no other device is opened to ask.
  Status open_by_serial() noexcept {
    try {
      std::string seen;
      int bus = -1, addr = -1;
      std::error_code ec;
      for (const auto& e : std::filesystem::directory_iterator("/sys/bus/usb/devices", ec)) {
        const auto attr = [&](const char* name) {
          std::ifstream f(e.path() / name);
          std::string v;
          std::getline(f, v);
          return v;
        };
        const auto hex = [](const std::string& v) {
          return v.empty() ? -1L : std::strtol(v.c_str(), nullptr, 16);
        };
        if (hex(attr("idVendor")) != opt_.vendor_id || hex(attr("idProduct")) != opt_.product_id) {
          continue;
        }
        const std::string serial = attr("serial");
        if (serial == opt_.serial) {
          bus = std::atoi(attr("busnum").c_str());
          addr = std::atoi(attr("devnum").c_str());
          break;
        }
        seen += (seen.empty() ? "" : ", ") + (serial.empty() ? std::string("(none)") : serial);
      }
      if (bus < 0) {
        error_ = describe() + ": no such device (" +
                 (seen.empty() ? std::string("no device of this kind") : "serials found: " + seen) +
                 ")";
        return Status::kDisconnected;
      }
      libusb_device** list = nullptr;
      const ssize_t n = libusb_get_device_list(ctx_, &list);
      int r = LIBUSB_ERROR_NOT_FOUND;
      for (ssize_t i = 0; i < n; ++i) {
        if (libusb_get_bus_number(list[i]) == bus && libusb_get_device_address(list[i]) == addr) {
          r = libusb_open(list[i], &h_);
          break;
        }
      }
      if (list != nullptr) libusb_free_device_list(list, 1);
      if (r != 0) {
        h_ = nullptr;
        set_error("open", r);
        return r == LIBUSB_ERROR_ACCESS ? Status::kIoError : Status::kDisconnected;
      }
      return Status::kOk;
    } catch (...) {
      error_ = "usb: out of memory listing devices";
      return Status::kIoError;
    }
  }

  void pump_events() noexcept {
    timeval tv{0, 0};
    libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
  }
  IoResult take_pending(std::span<std::uint8_t> buf) noexcept {
    const std::size_t n = std::min(buf.size(), pending_len_ - pending_off_);
    std::copy_n(payload_.begin() + static_cast<long>(pending_off_), n, buf.begin());
    pending_off_ += n;
    return {Status::kOk, n};
  }
  void set_error(const char* what, int r) noexcept {
    try {
      error_ = describe() + ": " + what + (r != 0 ? std::string(": ") + libusb_error_name(r) : "");
    } catch (...) {
    }
  }
  Status fail(const char* what, int r) noexcept {
    set_error(what, r);
    close();
    return r == LIBUSB_ERROR_NO_DEVICE ? Status::kDisconnected : Status::kIoError;
  }

  UsbFtdiOptions opt_;
  libusb_context* ctx_ = nullptr;
  libusb_device_handle* h_ = nullptr;
  libusb_device* dev_ = nullptr;  ///< the open device (hotplug removals of others are not ours)
  libusb_hotplug_callback_handle hotplug_ = 0;
  bool claimed_ = false;
  std::atomic<bool> left_{false};
  std::atomic<unsigned> arrivals_{0};
  std::array<std::uint8_t, 8 * kMaxPacket> raw_{};
  std::array<std::uint8_t, 8 * kMaxPacket> payload_{};
  std::size_t pending_len_ = 0;
  std::size_t pending_off_ = 0;
  std::string error_;
};

}  // namespace

std::unique_ptr<Transport> make_usb_ftdi_transport(UsbFtdiOptions options) {
  return std::make_unique<UsbFtdiTransport>(options);
}

}  // namespace hapticd::drivers
