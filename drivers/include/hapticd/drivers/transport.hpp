// Byte links to a glove: serial tty, TCP listener (CyberGlove III WiFi), USB through libusb (FTDI).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "hapticd/drivers/status.hpp"

namespace hapticd::drivers {

/// Result of one read.
struct IoResult {
  Status status = Status::kOk;  ///< kOk (bytes > 0), kTimeout, kDisconnected, kIoError
  std::size_t bytes = 0;
};

/// A byte link. open() may block up to its own timeouts; read/write never throw or allocate.
/// After kDisconnected the owner calls close() and, later, open() again.
class Transport {
 public:
  virtual ~Transport() = default;
  /// Connect; kOk or a failure status with last_error() saying why. Never throws.
  virtual Status open() noexcept = 0;
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;
  /// Read what is available, waiting at most timeout_ns for the first byte.
  virtual IoResult read(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept = 0;
  /// Write all bytes, waiting at most timeout_ns in total.
  virtual Status write(std::span<const std::uint8_t> bytes, std::int64_t timeout_ns) noexcept = 0;
  /// Drop bytes received but not yet read (OS and device buffers).
  virtual void discard_input() noexcept = 0;
  /// "serial:/dev/ttyUSB0" and the like.
  [[nodiscard]] virtual std::string describe() const = 0;
  /// Why the last open() or I/O failed ("open /dev/ttyUSB0: No such file or directory").
  [[nodiscard]] virtual std::string last_error() const = 0;
};

/// Serial tty: 115200 (or `baud`) 8N1, raw, no flow control, VMIN=VTIME=0, ASYNC_LOW_LATENCY
/// where the driver supports it, FTDI latency timer set to 1 ms through sysfs when writable.
std::unique_ptr<Transport> make_serial_transport(std::string path, int baud = 115200);

/// TCP listener for the CyberGlove III WiFi link: listens on address:port, accepts one glove,
/// waits for its 'o' greeting. Binds when constructed (throws std::runtime_error naming the
/// address and port when it cannot); port 0 picks a free port (see tcp_bound_port()).
std::unique_ptr<Transport> make_tcp_listener_transport(std::string address, std::uint16_t port,
                                                       std::int64_t accept_timeout_ns);
/// Port a TCP listener transport is bound to, 0 for any other transport.
std::uint16_t tcp_bound_port(const Transport& t) noexcept;

/// Options of the libusb FTDI transport.
struct UsbFtdiOptions {
  std::uint16_t vendor_id = 0x0403;
  std::uint16_t product_id = 0x6001;
  int baud = 115200;
  std::uint8_t latency_timer_ms = 1;
  /// The FTDI chip's serial number (its iSerialNumber string, as the kernel lists it in sysfs
  /// "serial"): only that device is opened, whatever order devices enumerate in. Empty: the first
  /// vendor_id:product_id device found.
  std::string serial;
};
/// USB FTDI bridge driven directly through libusb (no kernel ftdi_sio): reset, baud divisor,
/// 8N1, no flow control, latency timer, bulk-in with the 2 modem-status bytes per packet
/// stripped; hotplug arrival/removal where libusb supports it.
std::unique_ptr<Transport> make_usb_ftdi_transport(UsbFtdiOptions options = {});

/// Parse a device string: "serial:/dev/ttyUSB0", "usb:0403:6001", "tcp:49500",
/// "tcp:127.0.0.1:49500". Throws std::invalid_argument naming the string for anything else.
std::unique_ptr<Transport> make_transport(std::string_view device, std::int64_t accept_timeout_ns);

/// FTDI helpers, public for tests: the divisor value/index for a baud rate on an FT232R
/// (3 MHz base clock, sub-integer divisors in eighths), and the bulk-in de-framing.
struct FtdiDivisor {
  std::uint16_t value = 0;
  std::uint16_t index = 0;
  int actual_baud = 0;
};
FtdiDivisor ftdi_divisor(int baud) noexcept;
/// Copy the payload of bulk-in data (packets of max_packet bytes, each starting with 2 status
/// bytes) into out; returns payload bytes written.
std::size_t ftdi_strip_status(std::span<const std::uint8_t> in, std::size_t max_packet,
                              std::span<std::uint8_t> out) noexcept;

}  // namespace hapticd::drivers
