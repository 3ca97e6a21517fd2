// Serial tty transport: 8N1 raw at the configured baud, no flow control, low latency.
#include <fcntl.h>
#include <linux/serial.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "fd_io.hpp"
#include "hapticd/drivers/transport.hpp"

namespace hapticd::drivers {
namespace {

speed_t baud_constant(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 921600:
      return B921600;
    default:
      return 0;
  }
}

// The FTDI kernel driver's 16 ms latency timer delays every record: lower it through sysfs
// when the attribute exists and is writable (udev rules usually grant that). Best effort.
void lower_ftdi_latency(const std::string& path) {
  char real[PATH_MAX];
  if (::realpath(path.c_str(), real) == nullptr) return;
  std::string name(real);
  name = name.substr(name.find_last_of('/') + 1);
  std::ofstream f("/sys/class/tty/" + name + "/device/latency_timer");
  if (f) f << "1\n";
}

class SerialTransport final : public detail::FdTransport {
 public:
  SerialTransport(std::string path, int baud)
      : FdTransport(false, "serial"), path_(std::move(path)), baud_(baud) {
    if (baud_constant(baud) == 0) {
      throw std::invalid_argument("serial " + path_ + ": unsupported baud " + std::to_string(baud));
    }
  }
  ~SerialTransport() override { close(); }

  Status open() noexcept override {
    close();
    fd_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) return fail("open");
    termios tio{};
    if (::tcgetattr(fd_, &tio) != 0) return fail("tcgetattr");
    ::cfmakeraw(&tio);
    tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS | CSIZE);
    tio.c_cflag |= CS8 | CLOCAL | CREAD;
    tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    const speed_t sp = baud_constant(baud_);
    ::cfsetispeed(&tio, sp);
    ::cfsetospeed(&tio, sp);
    if (::tcsetattr(fd_, TCSANOW, &tio) != 0) return fail("tcsetattr");
    ::ioctl(fd_, TIOCEXCL);  // one owner at a time
    serial_struct ss{};
    if (::ioctl(fd_, TIOCGSERIAL, &ss) == 0) {  // not on ptys or Bluetooth: fine
      ss.flags |= ASYNC_LOW_LATENCY;
      ::ioctl(fd_, TIOCSSERIAL, &ss);
    }
    lower_ftdi_latency(path_);
    ::tcflush(fd_, TCIOFLUSH);
    return Status::kOk;
  }

  void close() noexcept override {
    // Exclusive mode stays on the tty while anyone else holds it open (a pty's master, a serial
    // proxy): released first, or our own reconnect gets EBUSY unless we run as root.
    if (fd_ >= 0) {
      ::ioctl(fd_, TIOCNXCL);
      ::close(fd_);
    }
    fd_ = -1;
  }
  void discard_input() noexcept override {
    if (fd_ >= 0) ::tcflush(fd_, TCIFLUSH);
  }
  [[nodiscard]] std::string describe() const override { return "serial:" + path_; }

 private:
  Status fail(const char* what) noexcept {
    err_ = errno;
    try {
      what_ = std::string(what) + " " + path_;
    } catch (...) {
    }
    close();
    return err_ == ENOENT || err_ == ENODEV || err_ == ENXIO || err_ == EIO ? Status::kDisconnected
                                                                            : Status::kIoError;
  }
  std::string path_;
  int baud_;
};

}  // namespace

std::unique_ptr<Transport> make_serial_transport(std::string path, int baud) {
  return std::make_unique<SerialTransport>(std::move(path), baud);
}

}  // namespace hapticd::drivers
