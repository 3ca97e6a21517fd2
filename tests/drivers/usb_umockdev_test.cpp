// The libusb FTDI transport against an emulated FT232R under umockdev: the real libusb code
// issues real usbfs ioctls, answered here by an FTDI emulator whose "firmware" is the simulated
// glove. Run under umockdev-wrapper (ctest does).
#include <gtest/gtest.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/transport.hpp"

using namespace hapticd;
using drivers::Status;

namespace {

constexpr const char* kNode = "/dev/bus/usb/001/002";
constexpr const char* kSysPath = "/sys/devices/pci0000:00/usb1/1-1";

// FT232R: device, configuration, interface (vendor class, 2 endpoints), bulk IN 0x81, OUT 0x02.
constexpr const char* kDevice =
    "P: /devices/pci0000:00/usb1/1-1\n"
    "N: bus/usb/001/002\n"
    "E: SUBSYSTEM=usb\n"
    "E: DEVTYPE=usb_device\n"
    "E: BUSNUM=001\n"
    "E: DEVNUM=002\n"
    "E: DEVNAME=/dev/bus/usb/001/002\n"
    "E: PRODUCT=403/6001/600\n"
    "A: idVendor=0403\\n\n"
    "A: idProduct=6001\\n\n"
    "A: busnum=1\\n\n"
    "A: devnum=2\\n\n"
    "A: speed=12\\n\n"
    "A: bConfigurationValue=1\\n\n"
    "H: descriptors=120100020000000803040160000601020301"
    "09022000010100a02d"
    "0904000002ffffff02"
    "07058102400000"
    "07050202400000\n";

// A second FT232R on the same bus (1-2, device 3) with a serial number, and the first one's
// serial number: two gloves' bridges, told apart only by their serials.
std::string ftdi_device(const char* port, int devnum, const char* serial) {
  std::string d = kDevice;
  auto replace = [&](const std::string& from, const std::string& to) {
    d.replace(d.find(from), from.size(), to);
  };
  char dev3[4];
  std::snprintf(dev3, sizeof dev3, "%03d", devnum);
  replace("usb1/1-1\n", std::string("usb1/") + port + "\n");
  replace("N: bus/usb/001/002", std::string("N: bus/usb/001/") + dev3);
  replace("DEVNUM=002", std::string("DEVNUM=") + dev3);
  replace("DEVNAME=/dev/bus/usb/001/002", std::string("DEVNAME=/dev/bus/usb/001/") + dev3);
  replace("A: devnum=2", "A: devnum=" + std::to_string(devnum));
  replace("A: speed=12", std::string("A: serial=") + serial + "\\n\nA: speed=12");
  return d;
}

struct ControlRequest {
  std::uint8_t type, request;
  std::uint16_t value, index;
  bool operator==(const ControlRequest&) const = default;
};

// The emulated FTDI chip. The ioctl handler runs on umockdev's thread: everything under mu_.
class FtdiEmulator {
 public:
  explicit FtdiEmulator(std::shared_ptr<sim::GloveProtocolSim> firmware)
      : firmware_(std::move(firmware)) {}

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<FtdiEmulator*>(self)->handle(client) ? TRUE : FALSE;
  }

  std::vector<ControlRequest> controls() {
    std::lock_guard lk(mu_);
    return controls_;
  }
  void queue_bytes(const std::vector<std::uint8_t>& b) {
    std::lock_guard lk(mu_);
    fifo_.insert(fifo_.end(), b.begin(), b.end());
  }
  void set_unplugged(bool u) {
    std::lock_guard lk(mu_);
    unplugged_ = u;
  }
  std::size_t disconnect_claims() {
    std::lock_guard lk(mu_);
    return disconnect_claims_;
  }
  std::size_t status_only_packets() {
    std::lock_guard lk(mu_);
    return status_only_;
  }

 private:
  struct Urb {
    UMockdevIoctlData* urb = nullptr;  // resolved usbdevfs_urb (we hold a reference)
    UMockdevIoctlData* buf = nullptr;  // resolved buffer
    int status = 0;
  };

  bool handle(UMockdevIoctlClient* client) {
    std::lock_guard lk(mu_);
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    if (unplugged_) {
      umockdev_ioctl_client_complete(client, -1, ENODEV);
      return true;
    }
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        *reinterpret_cast<guint32*>(d->data) =
            USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
            USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        g_object_unref(d);
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_RESET:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESETEP:
      case USBDEVFS_SETCONFIGURATION:
      case USBDEVFS_SETINTERFACE:
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      case USBDEVFS_DISCONNECT_CLAIM:  // claim, detaching ftdi_sio if it were bound
        ++disconnect_claims_;
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      case USBDEVFS_IOCTL:      // kernel driver (dis)connect: none bound
      case USBDEVFS_GETDRIVER:  // no kernel driver bound
        umockdev_ioctl_client_complete(client, -1, ENODATA);
        return true;
      case USBDEVFS_SUBMITURB:
        submit(client, arg);
        return true;
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY:
        reap(client, arg);
        return true;
      case USBDEVFS_DISCARDURB: {
        const auto addr = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
        for (auto it = in_.begin(); it != in_.end(); ++it) {
          if (it->urb->client_addr == addr) {
            it->status = -ENOENT;
            done_.push_back(*it);
            in_.erase(it);
            umockdev_ioctl_client_complete(client, 0, 0);
            return true;
          }
        }
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return true;
      }
      default:
        std::fprintf(stderr, "ftdi emulator: unhandled ioctl 0x%lx\n", request);
        return false;
    }
  }

  void submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    Urb u;
    u.urb = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
    auto* urb = reinterpret_cast<usbdevfs_urb*>(u.urb->data);
    u.buf = umockdev_ioctl_data_resolve(u.urb, offsetof(usbdevfs_urb, buffer),
                                        static_cast<gsize>(urb->buffer_length), nullptr);
    if (urb->type == USBDEVFS_URB_TYPE_CONTROL) {
      const std::uint8_t* s = u.buf->data;
      controls_.push_back({s[0], s[1], static_cast<std::uint16_t>(s[2] | (s[3] << 8)),
                           static_cast<std::uint16_t>(s[4] | (s[5] << 8))});
      urb->actual_length = 0;
      done_.push_back(u);
    } else if (urb->type == USBDEVFS_URB_TYPE_BULK && (urb->endpoint & 0x80) == 0) {
      std::vector<std::uint8_t> reply;
      if (firmware_) {
        firmware_->on_input(u.buf->data, static_cast<std::size_t>(urb->buffer_length),
                            drivers::monotonic_ns(), reply);
      }
      fifo_.insert(fifo_.end(), reply.begin(), reply.end());
      urb->actual_length = urb->buffer_length;
      done_.push_back(u);
    } else {
      in_.push_back(u);
    }
    umockdev_ioctl_client_complete(client, 0, 0);
  }

  // Complete a pending bulk-in URB the way an FT232R does: 64-byte packets, each starting with
  // the two modem-status bytes; with nothing to send, a status-only packet per latency period.
  bool complete_in(Urb& u, std::uint64_t now) {
    auto* urb = reinterpret_cast<usbdevfs_urb*>(u.urb->data);
    if (fifo_.empty() && now < last_in_ns_ + 1'000'000) return false;
    std::size_t n = 0;
    auto* dst = u.buf->data;
    const auto cap = static_cast<std::size_t>(urb->buffer_length);
    do {
      if (n + 2 > cap) break;
      dst[n++] = 0x01;  // modem status: CTS, DSR...
      dst[n++] = 0x60;  // line status: THRE, TEMT
      for (std::size_t k = 0; k < 62 && !fifo_.empty() && n < cap; ++k) {
        dst[n++] = fifo_.front();
        fifo_.pop_front();
      }
    } while (!fifo_.empty() && n + 2 < cap);
    if (n == 2) ++status_only_;
    std::memcpy(urb->buffer, dst, n);  // same address space: write the caller's buffer too
    urb->actual_length = static_cast<int>(n);
    last_in_ns_ = now;
    return true;
  }

  void reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    const std::uint64_t now = drivers::monotonic_ns();
    if (firmware_) {
      std::vector<std::uint8_t> out;
      firmware_->tick(now, out);
      fifo_.insert(fifo_.end(), out.begin(), out.end());
    }
    if (done_.empty() && !in_.empty() && complete_in(in_.front(), now)) {
      done_.push_back(in_.front());
      in_.pop_front();
    }
    if (done_.empty()) {
      umockdev_ioctl_client_complete(client, -1, EAGAIN);
      return;
    }
    Urb u = done_.front();
    done_.pop_front();
    auto* urb = reinterpret_cast<usbdevfs_urb*>(u.urb->data);
    urb->status = u.status;
    if (u.status != 0) urb->actual_length = 0;
    UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
    umockdev_ioctl_data_set_ptr(ptr, 0, u.urb);
    g_object_unref(ptr);
    g_object_unref(u.buf);
    g_object_unref(u.urb);
    umockdev_ioctl_client_complete(client, 0, 0);
  }

  std::mutex mu_;
  std::shared_ptr<sim::GloveProtocolSim> firmware_;
  std::vector<ControlRequest> controls_;
  std::deque<std::uint8_t> fifo_;
  std::deque<Urb> in_, done_;
  std::uint64_t last_in_ns_ = 0;
  std::size_t status_only_ = 0;
  std::size_t disconnect_claims_ = 0;
  bool unplugged_ = false;
};

class UsbFtdi : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* preload = std::getenv("LD_PRELOAD");
    ASSERT_TRUE(preload != nullptr && std::strstr(preload, "umockdev") != nullptr)
        << "run under umockdev-wrapper";
    testbed_ = umockdev_testbed_new();
    ASSERT_TRUE(umockdev_in_mock_environment());
    handler_ = umockdev_ioctl_base_new();
  }
  void TearDown() override {
    for (auto* h : more_handlers_)
      g_object_unref(h);
    if (handler_ != nullptr) g_object_unref(handler_);
    if (testbed_ != nullptr) g_object_unref(testbed_);
  }
  void plug(FtdiEmulator& emu) {
    g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(&FtdiEmulator::on_ioctl), &emu);
    ASSERT_TRUE(umockdev_testbed_attach_ioctl(testbed_, kNode, handler_, nullptr));
    GError* err = nullptr;
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, kDevice, &err))
        << (err != nullptr ? err->message : "");
  }
  /// Another emulated bridge at `node` described by `device` (ftdi_device), its own handler.
  void plug_another(FtdiEmulator& emu, const char* node, const std::string& device) {
    UMockdevIoctlBase* h = umockdev_ioctl_base_new();
    more_handlers_.push_back(h);
    g_signal_connect(h, "handle-ioctl", G_CALLBACK(&FtdiEmulator::on_ioctl), &emu);
    ASSERT_TRUE(umockdev_testbed_attach_ioctl(testbed_, node, h, nullptr));
    GError* err = nullptr;
    ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, device.c_str(), &err))
        << (err != nullptr ? err->message : "");
  }
  UMockdevTestbed* testbed_ = nullptr;
  UMockdevIoctlBase* handler_ = nullptr;
  std::vector<UMockdevIoctlBase*> more_handlers_;
};

}  // namespace

TEST_F(UsbFtdi, OpenSetsUpTheBridgeLikeTheDatasheetSays) {
  FtdiEmulator emu(nullptr);
  plug(emu);
  auto t = drivers::make_usb_ftdi_transport({});
  ASSERT_EQ(t->open(), Status::kOk) << t->last_error();
  const std::vector<ControlRequest> want = {
      {0x40, 0, 0, 1},       // reset
      {0x40, 3, 0x001A, 0},  // baud divisor for 115200 (3 MHz / 26)
      {0x40, 4, 0x0008, 1},  // 8 data bits, no parity, 1 stop bit
      {0x40, 2, 0, 1},       // no flow control
      {0x40, 1, 0x0303, 1},  // DTR, RTS on
      {0x40, 9, 1, 1},       // latency timer 1 ms
      {0x40, 0, 1, 1},       // purge rx
      {0x40, 0, 2, 1},       // purge tx
  };
  EXPECT_EQ(emu.controls(), want);
  EXPECT_EQ(emu.disconnect_claims(), 1u);  // claimed with the kernel driver detached
  t->close();
}

// Two bridges of the same kind: `serial` opens the one with that serial number, whichever
// enumerates first; no other device is opened (its emulator sees no request at all).
TEST_F(UsbFtdi, SerialNumberSelectsTheDeviceWhateverTheEnumerationOrder) {
  FtdiEmulator a(nullptr), b(nullptr);
  plug_another(a, "/dev/bus/usb/001/002", ftdi_device("1-1", 2, "FTAAAA01"));
  plug_another(b, "/dev/bus/usb/001/003", ftdi_device("1-2", 3, "FTBBBB02"));
  drivers::UsbFtdiOptions o;
  o.serial = "FTBBBB02";
  auto t = drivers::make_usb_ftdi_transport(o);
  ASSERT_EQ(t->open(), Status::kOk) << t->last_error();
  EXPECT_EQ(b.controls().size(), 8u);  // reset ... purge tx, on the chosen bridge
  EXPECT_TRUE(a.controls().empty());
  EXPECT_NE(t->describe().find("serial FTBBBB02"), std::string::npos) << t->describe();
  t->close();
  o.serial = "FTAAAA01";
  auto t2 = drivers::make_usb_ftdi_transport(o);
  ASSERT_EQ(t2->open(), Status::kOk) << t2->last_error();
  EXPECT_EQ(a.controls().size(), 8u);
  EXPECT_EQ(b.controls().size(), 8u);  // untouched the second time
}

TEST_F(UsbFtdi, AnUnknownSerialNumberOpensNothingAndNamesTheSerialsFound) {
  FtdiEmulator a(nullptr);
  plug_another(a, "/dev/bus/usb/001/002", ftdi_device("1-1", 2, "FTAAAA01"));
  drivers::UsbFtdiOptions o;
  o.serial = "FTNOPE99";
  auto t = drivers::make_usb_ftdi_transport(o);
  EXPECT_EQ(t->open(), Status::kDisconnected);  // it may be plugged in later: the session retries
  EXPECT_NE(t->last_error().find("usb:0403:6001 serial FTNOPE99: no such device"),
            std::string::npos)
      << t->last_error();
  EXPECT_NE(t->last_error().find("serials found: FTAAAA01"), std::string::npos) << t->last_error();
  EXPECT_TRUE(a.controls().empty());
}

TEST_F(UsbFtdi, BulkInStripsTheStatusBytesOfEveryPacket) {
  FtdiEmulator emu(nullptr);
  plug(emu);
  auto t = drivers::make_usb_ftdi_transport({});
  ASSERT_EQ(t->open(), Status::kOk) << t->last_error();
  std::vector<std::uint8_t> sent(300);
  for (std::size_t i = 0; i < sent.size(); ++i)
    sent[i] = static_cast<std::uint8_t>(i * 7 + 3);
  emu.queue_bytes(sent);
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 128> buf{};
  const auto end = drivers::monotonic_ns() + 3'000'000'000u;
  while (got.size() < sent.size() && drivers::monotonic_ns() < end) {
    const auto r = t->read(buf, 100'000'000);
    ASSERT_TRUE(r.status == Status::kOk || r.status == Status::kTimeout) << t->last_error();
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(r.bytes));
  }
  EXPECT_EQ(got, sent);
  // With nothing queued the chip sends status-only packets: reads time out with no bytes.
  const auto r = t->read(buf, 20'000'000);
  EXPECT_EQ(r.status, Status::kTimeout);
  EXPECT_EQ(r.bytes, 0u);
  EXPECT_GT(emu.status_only_packets(), 0u);
}

TEST_F(UsbFtdi, GloveSessionStreamsAndSurvivesUnplug) {
  auto firmware = std::make_shared<sim::GloveProtocolSim>(sim::GloveSimConfig{},
                                                          std::make_shared<sim::RandomMotion>(7));
  FtdiEmulator emu(firmware);
  plug(emu);
  drivers::GloveSessionConfig cfg;
  cfg.stall_periods = 30;
  cfg.backoff_min_ns = 20'000'000;
  cfg.backoff_max_ns = 100'000'000;
  drivers::GloveSession s(drivers::make_usb_ftdi_transport({}), cfg);
  drivers::GloveSample smp;
  int got = 0;
  auto end = drivers::monotonic_ns() + 5'000'000'000u;
  while (got < 20 && drivers::monotonic_ns() < end)
    got += s.read(smp, 100'000'000) == Status::kOk;
  ASSERT_EQ(got, 20) << s.last_error();
  EXPECT_EQ(s.info().sensor_count, 22);
  EXPECT_EQ(s.counters().dropped_frames, 0u);  // every status byte pair was stripped
  EXPECT_EQ(s.counters().resyncs, 0u);
  EXPECT_TRUE(smp.has_status);
  // Unplug: the device node answers ENODEV and the device leaves the testbed.
  emu.set_unplugged(true);
  umockdev_testbed_remove_device(testbed_, kSysPath);
  end = drivers::monotonic_ns() + 2'000'000'000u;
  while (s.state() == drivers::SessionState::kStreaming && drivers::monotonic_ns() < end) {
    s.read(smp, 20'000'000);
  }
  EXPECT_NE(s.state(), drivers::SessionState::kStreaming);
  EXPECT_GE(s.counters().disconnects + s.counters().stalls, 1u);
  // Replug.
  emu.set_unplugged(false);
  GError* err = nullptr;
  ASSERT_TRUE(umockdev_testbed_add_from_string(testbed_, kDevice, &err));
  got = 0;
  end = drivers::monotonic_ns() + 5'000'000'000u;
  while (got < 10 && drivers::monotonic_ns() < end)
    got += s.read(smp, 100'000'000) == Status::kOk;
  EXPECT_EQ(got, 10) << s.last_error();
  EXPECT_GE(s.counters().reconnects, 1u);
}
