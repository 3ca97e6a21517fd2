#include "hapticd/drivers/transport.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace hapticd::drivers {
namespace {

bool parse_hex16(std::string_view s, std::uint16_t& out) {
  if (s.empty() || s.size() > 4) return false;
  unsigned v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 16);
  if (ec != std::errc() || p != s.data() + s.size()) return false;
  out = static_cast<std::uint16_t>(v);
  return true;
}

bool parse_port(std::string_view s, std::uint16_t& out) {
  unsigned v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || p != s.data() + s.size() || v > 65535) return false;
  out = static_cast<std::uint16_t>(v);
  return true;
}

}  // namespace

std::unique_ptr<Transport> make_transport(std::string_view device, std::int64_t accept_timeout_ns) {
  const auto bad = [&](const char* why) {
    return std::invalid_argument("device '" + std::string(device) + "': " + why +
                                 " (expected serial:/dev/ttyUSB0, usb:0403:6001, tcp:49500 or "
                                 "tcp:127.0.0.1:49500)");
  };
  if (device.starts_with("serial:")) {
    const auto path = device.substr(7);
    if (path.empty()) throw bad("no tty path");
    return make_serial_transport(std::string(path));
  }
  if (device == "usb" || device.starts_with("usb:")) {
    UsbFtdiOptions o;
    if (device.size() > 4) {
      const auto ids = device.substr(4);
      const auto colon = ids.find(':');
      if (colon == std::string_view::npos || !parse_hex16(ids.substr(0, colon), o.vendor_id) ||
          !parse_hex16(ids.substr(colon + 1), o.product_id)) {
        throw bad("bad vendor:product id");
      }
    }
    return make_usb_ftdi_transport(o);
  }
  if (device.starts_with("tcp:")) {
    const auto rest = device.substr(4);
    const auto colon = rest.rfind(':');
    std::string address = "0.0.0.0";
    std::uint16_t port = 0;
    const auto port_text = colon == std::string_view::npos ? rest : rest.substr(colon + 1);
    if (colon != std::string_view::npos) address = std::string(rest.substr(0, colon));
    if (!parse_port(port_text, port)) throw bad("bad port");
    return make_tcp_listener_transport(address, port, accept_timeout_ns);
  }
  throw bad("unknown link type");
}

FtdiDivisor ftdi_divisor(int baud) noexcept {
  FtdiDivisor d;
  if (baud <= 0) return d;
  static constexpr std::uint32_t kFracCode[8] = {0, 3, 2, 4, 1, 5, 6, 7};
  constexpr double kBase = 3'000'000.0;  // 48 MHz / 16
  std::uint32_t eighths = static_cast<std::uint32_t>(std::lround(kBase * 8.0 / baud));
  if (eighths < 8) eighths = 8;
  if (eighths > (0x3fffu << 3) + 7) eighths = (0x3fffu << 3) + 7;
  std::uint32_t encoded = 0;
  if (eighths == 8) {
    encoded = 0;  // 3 Mbaud
  } else if (eighths == 12) {
    encoded = 1;  // 2 Mbaud
  } else {
    encoded = (eighths >> 3) | (kFracCode[eighths & 7] << 14);
  }
  d.value = static_cast<std::uint16_t>(encoded & 0xffff);
  d.index = static_cast<std::uint16_t>(encoded >> 16);
  d.actual_baud = static_cast<int>(std::lround(kBase * 8.0 / eighths));
  return d;
}

std::size_t ftdi_strip_status(std::span<const std::uint8_t> in, std::size_t max_packet,
                              std::span<std::uint8_t> out) noexcept {
  if (max_packet <= 2) return 0;
  std::size_t w = 0;
  for (std::size_t off = 0; off < in.size(); off += max_packet) {
    const std::size_t len = std::min(max_packet, in.size() - off);
    if (len <= 2) continue;
    const std::size_t n = std::min(len - 2, out.size() - w);
    for (std::size_t i = 0; i < n; ++i)
      out[w + i] = in[off + 2 + i];
    w += n;
    if (w == out.size()) break;
  }
  return w;
}

}  // namespace hapticd::drivers
