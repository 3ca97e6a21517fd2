// The scene on DDS and hapticd-view, against hapticd on simulated devices with the demo scene (its
// own DDS domain, loopback): hapticd/scene reaches a late joiner at once and follows load_scene;
// headless Chromium (Debian chromium) opens hapticd-view's page, which checks from inside that the
// scene, the hand and its contacts arrived and reports where it drew the fingertips; the
// screenshot (written to the build folder, viewer-screenshot.png) is checked pixel by pixel
// there; and browsers that never read, vanish, or the viewer killed change nothing in the daemon.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <png.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "sim_glove_fixture.hpp"
#include "test_domain.hpp"
#include "time_scale.hpp"
#include "websocket_client.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;

constexpr std::uint64_t kSeed = 18;
const std::uint32_t kDomain = dds::test::test_domain_id();
const std::string kBuildScene = HAPTICD_BIN_DIR "/../config/scenes/demo.ini";
const std::string kScreenshot = HAPTICD_BIN_DIR "/../viewer-screenshot.png";
constexpr const char* kChromium = "/usr/bin/chromium";

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  [[nodiscard]] std::array<int, 3> at(int x, int y) const {
    const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

std::optional<Image> read_png(const std::string& path) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&img, path.c_str())) return std::nullopt;
  img.format = PNG_FORMAT_RGB;
  Image out;
  out.width = static_cast<int>(img.width);
  out.height = static_cast<int>(img.height);
  out.rgb.resize(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, out.rgb.data(), 0, nullptr)) return std::nullopt;
  return out;
}

bool near_colour(const std::array<int, 3>& c, std::uint32_t hex, int tol) {
  return std::abs(c[0] - static_cast<int>((hex >> 16) & 0xFF)) <= tol &&
         std::abs(c[1] - static_cast<int>((hex >> 8) & 0xFF)) <= tol &&
         std::abs(c[2] - static_cast<int>(hex & 0xFF)) <= tol;
}

/// A browser that never reads: a WebSocket handshake by hand on a TCP socket, then nothing.
class SilentBrowser {
 public:
  explicit SilentBrowser(int port) {
    // A small receive buffer: the backlog builds up in the viewer.
    fd_ = open_websocket(port, 4096);
    connected_ = fd_ >= 0;
    char buf[12] = {};
    timeval tv{10, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    upgraded_ = connected_ && ::recv(fd_, buf, sizeof buf, MSG_WAITALL) == sizeof buf &&
                std::string(buf, sizeof buf) == "HTTP/1.1 101";
  }
  ~SilentBrowser() { vanish(); }
  /// Gone without a close handshake (a reset, as when a browser is killed).
  void vanish() {
    if (fd_ < 0) return;
    linger l{1, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_LINGER, &l, sizeof l);
    ::close(fd_);
    fd_ = -1;
  }
  [[nodiscard]] bool upgraded() const { return upgraded_; }

 private:
  int fd_ = -1;
  bool connected_ = false, upgraded_ = false;
};

/// A browser that reads: the WebSocket handshake by hand, then the server's (unmasked) text
/// frames, parsed by RFC 6455's framing, on a thread of its own, until stopped.
class ReadingBrowser {
 public:
  explicit ReadingBrowser(int port) : fd_(open_websocket(port)) {
    if (fd_ < 0) return;
    timeval tv{0, 200'000};  // recv returns now and then: stop() is seen
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    thread_ = std::thread([this] { run(); });
  }
  ~ReadingBrowser() { stop(); }
  ReadingBrowser(const ReadingBrowser&) = delete;
  ReadingBrowser& operator=(const ReadingBrowser&) = delete;
  /// Stops reading; messages() is complete after it.
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  /// The text messages received, in order (after stop()).
  [[nodiscard]] const std::vector<std::string>& messages() const { return messages_; }
  /// Frames so far with a calibrated hand, contacts and a force command (at any time).
  [[nodiscard]] std::size_t whole_frames() const {
    return whole_frames_.load(std::memory_order_relaxed);
  }
  /// Scene messages so far.
  [[nodiscard]] std::size_t scenes() const { return scenes_.load(std::memory_order_relaxed); }

 private:
  void run() {
    std::string in;
    char buf[1 << 16];
    bool upgraded = false;
    while (!stop_) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n == 0) break;
      if (n < 0) continue;  // the timeout
      in.append(buf, static_cast<std::size_t>(n));
      if (!upgraded) {
        const auto end = in.find("\r\n\r\n");
        if (end == std::string::npos) continue;
        if (in.rfind("HTTP/1.1 101", 0) != 0) break;
        in.erase(0, end + 4);
        upgraded = true;
      }
      // Whole frames: FIN + opcode, length (7 bits, or 126 + 16 bits, or 127 + 64 bits), payload.
      while (in.size() >= 2) {
        const auto b = [&](std::size_t i) { return static_cast<std::uint8_t>(in[i]); };
        std::uint64_t len = b(1) & 0x7F;
        std::size_t head = 2;
        if (len == 126) {
          if (in.size() < 4) break;
          len = (std::uint64_t{b(2)} << 8) | b(3);
          head = 4;
        } else if (len == 127) {
          if (in.size() < 10) break;
          len = 0;
          for (std::size_t i = 2; i < 10; ++i)
            len = (len << 8) | b(i);
          head = 10;
        }
        if (in.size() < head + len) break;
        if ((b(0) & 0x0F) == 0x1) {
          messages_.emplace_back(in.substr(head, len));
          const std::string& m = messages_.back();
          // A whole frame, told by its text (the test parses it after stop()).
          if (m.find(R"("calibrated":true)") != std::string::npos &&
              m.find(R"("contacts":[)") != std::string::npos &&
              m.find(R"("force":{)") != std::string::npos)
            whole_frames_.fetch_add(1, std::memory_order_relaxed);
          if (m.find(R"("type":"scene")") != std::string::npos)
            scenes_.fetch_add(1, std::memory_order_relaxed);
        }
        in.erase(0, head + len);
      }
    }
  }

  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::vector<std::string> messages_;
  std::atomic<std::size_t> whole_frames_{0};
  std::atomic<std::size_t> scenes_{0};
};

class Viewer : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(kBuildScene)) << "no demo scene (target demo-scene)";
    glove_ = std::make_unique<SimGloveForDaemon>(dir_.path(), kSeed);
    participant_ = std::make_unique<dds::Participant>(
        dds::ParticipantConfig{kDomain, dds::test::loopback_config(), "viewer-test"});
    hand_topic_.emplace(dds::make_topic<dds::HandStateMsg>(*participant_, dds::kHandStateTopic));
    status_topic_.emplace(dds::make_topic<dds::DaemonStatusMsg>(*participant_, dds::kStatusTopic));
    scene_topic_.emplace(dds::make_topic<dds::SceneMsg>(*participant_, dds::kSceneTopic));
    hand_reader_.emplace(*participant_, *hand_topic_, dds::qos_for_topic(dds::kHandStateTopic));
    status_reader_.emplace(*participant_, *status_topic_, dds::qos_for_topic(dds::kStatusTopic));
  }

  void start_daemon() {
    daemon_ = std::make_unique<ChildProcess>(HAPTICD_BIN_DIR "/hapticd",
                                             glove_->daemon_args(kBuildScene, kDomain),
                                             std::vector<std::string>{}, daemon_err());
    // Running: hand states arrive (the scene is published before the loop starts).
    ASSERT_TRUE(eventually([&] { return latest_seq() > 0; }, 30s)) << read_file(daemon_err());
  }

  /// hapticd-view on a free port; returns the port it printed.
  int start_viewer(std::vector<std::string> extra = {}) {
    std::vector<std::string> args{
        "--port",       "0",
        "--domain",     std::to_string(kDomain),
        "--dds-config", HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml"};
    args.insert(args.end(), extra.begin(), extra.end());
    viewer_ = std::make_unique<ChildProcess>(HAPTICD_BIN_DIR "/hapticd-view", args,
                                             std::vector<std::string>{}, viewer_out());
    int port = 0;
    const std::regex re("serving http://127\\.0\\.0\\.1:([0-9]+)/");
    (void)eventually(
        [&] {
          std::smatch m;
          const std::string out = read_file(viewer_out());
          if (std::regex_search(out, m, re)) port = std::stoi(m[1]);
          return port > 0;
        },
        20s);
    return port;
  }

  /// The newest hand state's seq (the servo tick), or 0 when none is waiting.
  std::uint64_t latest_seq() {
    std::uint64_t seq = 0;
    hand_reader_->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) { seq = m.seq; });
    return seq;
  }
  /// The states of the status samples waiting, in order.
  std::vector<std::string> take_status() {
    std::vector<std::string> states;
    status_reader_->take([&](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
      states.emplace_back(std::string(m.state) + (m.calibrated ? " calibrated" : "") +
                          (m.forces_enabled ? " forces" : ""));
    });
    return states;
  }

  std::string daemon_err() const { return (dir_.path() / "hapticd.err").string(); }
  std::string viewer_out() const { return (dir_.path() / "viewer.out").string(); }

  TempDir dir_;
  std::unique_ptr<SimGloveForDaemon> glove_;
  std::unique_ptr<dds::Participant> participant_;
  std::optional<dds::Topic> hand_topic_, status_topic_, scene_topic_;
  std::optional<dds::Reader<dds::HandStateMsg>> hand_reader_;
  std::optional<dds::Reader<dds::DaemonStatusMsg>> status_reader_;
  std::unique_ptr<ChildProcess> daemon_, viewer_;
};

struct SceneSeen {
  std::uint64_t seq = 0;
  std::vector<std::string> names;
  std::vector<std::uint32_t> triangles, touch_triangles;
  std::vector<double> stiffness, y;
  std::vector<bool> decimated;
};

std::optional<SceneSeen> wait_scene(dds::Reader<dds::SceneMsg>& r, std::chrono::milliseconds t) {
  std::optional<SceneSeen> seen;
  (void)eventually(
      [&] {
        r.take([&](const dds::SceneMsg& m, const dds_sample_info_t&) {
          SceneSeen s;
          s.seq = m.seq;
          for (std::uint32_t i = 0; i < m.objects._length; ++i) {
            const auto& o = m.objects._buffer[i];
            s.names.emplace_back(o.name);
            s.triangles.push_back(o.mesh.triangles._length / 3);
            s.touch_triangles.push_back(o.mesh.touch_triangles);
            s.stiffness.push_back(o.material.stiffness_n_per_m);
            s.y.push_back(o.pose.position_m.y);
            s.decimated.push_back(o.mesh.decimated);
            EXPECT_EQ(o.id, static_cast<std::int32_t>(i));
            EXPECT_EQ(o.mesh.vertices_m._length % 3, 0U);
          }
          seen = s;
        });
        return seen.has_value();
      },
      t);
  return seen;
}

TEST_F(Viewer, SceneReachesALateJoinerAtOnceAndFollowsLoadScene) {
  start_daemon();
  // Joins after the daemon published: transient-local gives it the scene at once.
  dds::Reader<dds::SceneMsg> late(*participant_, *scene_topic_,
                                  dds::qos_for_topic(dds::kSceneTopic));
  const auto s = wait_scene(late, 5s);
  ASSERT_TRUE(s) << "no scene for a late joiner";
  EXPECT_EQ(s->seq, 1U);
  ASSERT_EQ(s->names, (std::vector<std::string>{"sculpture", "shell"}));
  EXPECT_EQ(s->stiffness, (std::vector<double>{600, 400}));
  EXPECT_DOUBLE_EQ(s->y[0], 0.45);
  // The ~100k-triangle sculpture is within the display budget: sent whole.
  EXPECT_GT(s->triangles[0], 90'000U);
  EXPECT_EQ(s->triangles[0], s->touch_triangles[0]);
  EXPECT_FALSE(s->decimated[0]);

  // A scene loaded live is republished: the new one, and seq counts it.
  const std::string one = dir_.write(
      "one.ini",
      "[scene]\nname = one\n[object.shell]\nmesh = " +
          (std::filesystem::path(kBuildScene).parent_path() / "meshes/demo-shell.ply").string() +
          "\nunits = mm\nstiffness_n_per_m = 300\n");
  dds::CommandClient client(*participant_);
  const auto r = client.call(std::string(dds::kCmdLoadScene), one, 30s);
  ASSERT_TRUE(r && r->ok) << (r ? r->message : "no reply");
  const auto s2 = wait_scene(late, 5s);
  ASSERT_TRUE(s2) << "load_scene not republished";
  EXPECT_EQ(s2->seq, 2U);
  EXPECT_EQ(s2->names, (std::vector<std::string>{"shell"}));
  EXPECT_EQ(s2->stiffness, (std::vector<double>{300}));
  // And another late joiner gets the new scene, not the first.
  dds::Reader<dds::SceneMsg> later(*participant_, *scene_topic_,
                                   dds::qos_for_topic(dds::kSceneTopic));
  const auto s3 = wait_scene(later, 5s);
  ASSERT_TRUE(s3);
  EXPECT_EQ(s3->seq, 2U);
}

TEST_F(Viewer, ChromiumShowsTheSceneTheHandAndItsContacts) {
  ASSERT_TRUE(std::filesystem::exists(kChromium))
      << kChromium << " is missing: tools/setup-deps installs Debian's chromium";
  start_daemon();
  const std::string report = (dir_.path() / "report.json").string();
  const int port = start_viewer({"--report", report});
  ASSERT_GT(port, 0) << read_file(viewer_out());
  std::filesystem::remove(kScreenshot);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/?selftest";
  ChildProcess browser(
      kChromium,
      {"--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
       "--hide-scrollbars", "--user-data-dir=" + (dir_.path() / "chromium").string(),
       "--window-size=960,640", "--virtual-time-budget=120000", "--screenshot=" + kScreenshot, url},
      {"HOME=" + dir_.path().string()}, (dir_.path() / "chromium.log").string());
  const auto rc = browser.wait_exit(180s);
  ASSERT_TRUE(rc.has_value()) << "chromium did not finish";
  EXPECT_EQ(*rc, 0) << read_file((dir_.path() / "chromium.log").string());
  ASSERT_TRUE(std::filesystem::exists(report)) << "the page sent no self-check report\n"
                                               << read_file(viewer_out());
  const auto j = nlohmann::json::parse(read_file(report));
  // From the page itself: the scene, the hand and the contacts arrived, and what it says.
  ASSERT_EQ(j["scene"]["objects"].size(), 2U) << j.dump(1);
  EXPECT_EQ(j["scene"]["objects"][0]["name"], "sculpture");
  EXPECT_GT(j["scene"]["triangles"].get<int>(), 90'000);
  EXPECT_GE(j["hand_frames"].get<int>(), 5);
  EXPECT_GE(j["contact_frames"].get<int>(), 5);
  EXPECT_GE(j["touching_frames"].get<int>(), 1) << "no contact seen by the page: " << j.dump();
  EXPECT_TRUE(j["calibrated"].get<bool>());
  EXPECT_EQ(j["aria_live"], "polite");
  const std::string said = j["status_text"];
  EXPECT_NE(said.find("Hand calibrated."), std::string::npos) << said;
  EXPECT_NE(said.find("Forces off."), std::string::npos) << said;

  // The screenshot: the fingertips are drawn where the page says they are.
  const auto img = read_png(kScreenshot);
  ASSERT_TRUE(img) << "no readable screenshot at " << kScreenshot;
  // The canvas sits at the page's top left, in CSS pixels (device pixel ratio 1); headless
  // Chromium may size the page for the screenshot after the page sized its canvas.
  ASSERT_EQ(j["device_pixel_ratio"].get<double>(), 1.0);
  ASSERT_LE(j["canvas"]["width"].get<int>(), img->width);
  ASSERT_LE(j["canvas"]["height"].get<int>(), img->height);
  const auto tip = j["tip_colour"].get<std::uint32_t>();
  const auto background = j["background"].get<std::uint32_t>();
  int tips_checked = 0, tips_under_panel = 0;
  ASSERT_TRUE(j.contains("panel")) << "the page did not say where its status panel is";
  for (const auto& t : j["fingertips_px"]) {
    const int x = static_cast<int>(std::lround(t["x"].get<double>()));
    const int y = static_cast<int>(std::lround(t["y"].get<double>()));
    if (!t["visible"].get<bool>() || x < 0 || y < 0 || x >= img->width || y >= img->height)
      continue;
    const int r = std::max(1, static_cast<int>(t["radius"].get<double>() * 0.5));
    // Under the translucent status panel a fingertip is darkened: not checked there (the panel
    // grows when the status wraps, as it does when the run is slow and more is said).
    const auto& panel = j["panel"];
    const double px0 = panel["x"].get<double>(), py0 = panel["y"].get<double>();
    if (x + r >= px0 && x - r <= px0 + panel["width"].get<double>() && y + r >= py0 &&
        y - r <= py0 + panel["height"].get<double>()) {
      ++tips_under_panel;
      continue;
    }
    int hits = 0;
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        const int px = std::clamp(x + dx, 0, img->width - 1);
        const int py = std::clamp(y + dy, 0, img->height - 1);
        hits += near_colour(img->at(px, py), tip, 40) ? 1 : 0;
      }
    }
    EXPECT_GT(hits, 0) << "no fingertip colour at " << x << "," << y;
    ++tips_checked;
  }
  EXPECT_GE(tips_checked, 3) << "fingertips off screen or under the panel (" << tips_under_panel
                             << "): " << j["fingertips_px"].dump() << " panel "
                             << j["panel"].dump();
  // Not a picture of fingertips only: the background, the scene and the fingertips all show.
  std::size_t tip_px = 0, bg_px = 0, other = 0;
  for (int y = 0; y < img->height; y += 2) {
    for (int x = 0; x < img->width; x += 2) {
      const auto c = img->at(x, y);
      if (near_colour(c, tip, 40)) {
        ++tip_px;
      } else if (near_colour(c, background, 6)) {
        ++bg_px;
      } else {
        ++other;
      }
    }
  }
  const std::size_t total = tip_px + bg_px + other;
  EXPECT_GT(bg_px, total / 10);
  EXPECT_GT(other, total / 20) << "the scene and the hand are not drawn";
  EXPECT_LT(tip_px, total / 10);
  std::printf("screenshot: %s\n", kScreenshot.c_str());
}

TEST_F(Viewer, SilentVanishingBrowsersAndAKilledViewerChangeNothingInTheDaemon) {
  start_daemon();
  const int port = start_viewer();
  ASSERT_GT(port, 0) << read_file(viewer_out());
  (void)take_status();
  const auto errors = [&] {  // the daemon's error lines (<3>) so far
    std::size_t n = 0;
    for (std::size_t p = 0; (p = read_file(daemon_err()).find("<3>", p)) != std::string::npos; ++p)
      ++n;
    return n;
  };
  const std::size_t errors_before = errors();
  {
    // Three browsers that never read: the viewer drops their live frames rather than queueing.
    std::vector<std::unique_ptr<SilentBrowser>> browsers;
    for (int i = 0; i < 3; ++i)
      browsers.push_back(std::make_unique<SilentBrowser>(port));
    for (const auto& b : browsers)
      ASSERT_TRUE(b->upgraded());
    std::this_thread::sleep_for(scaled(2s));
    browsers[0]->vanish();  // gone without a close handshake
    std::this_thread::sleep_for(scaled(1s));
    // The viewer still serves a new browser.
    SilentBrowser again(port);
    EXPECT_TRUE(again.upgraded());
    viewer_->signal(SIGKILL);  // the viewer crashes with browsers connected
    (void)viewer_->wait_exit(10s);
  }
  // The daemon goes on as before: running, streaming, calibrated, forces as they were, no error.
  ASSERT_FALSE(daemon_->wait_exit(0ms).has_value()) << read_file(daemon_err());
  std::uint64_t first = 0;
  ASSERT_TRUE(eventually([&] { return (first = latest_seq()) > 0; }, 2s));
  std::this_thread::sleep_for(scaled(1s));
  std::uint64_t last = 0;
  ASSERT_TRUE(eventually([&] { return (last = latest_seq()) > 0; }, 2s));
  EXPECT_GT(last, first + 100) << "the servo loop stalled after the viewer died";
  // A stale flicker on a loaded machine may republish the status; its substance stays.
  for (const auto& st : take_status())
    EXPECT_TRUE(st == "running calibrated" || st == "stale calibrated") << st;
  EXPECT_EQ(errors(), errors_before) << read_file(daemon_err());
}

// Every browser gets the live frames at --rate-hz, each the newest hand state when it was sent
// (seq rising), whole (5 fingertips, 15 capsules, the contacts and forces as the page reads them),
// and the same bytes for all: a frame is encoded and framed once for every browser.
TEST_F(Viewer, LiveFramesReachEveryBrowserWholeAndTheSame) {
  start_daemon();
  const int port = start_viewer({"--rate-hz", "30"});
  ASSERT_GT(port, 0) << read_file(viewer_out());
  ReadingBrowser a(port), b(port);
  const auto t0 = std::chrono::steady_clock::now();
  // Until both browsers have their scene and have had whole frames for a while: under TSan,
  // beside another test on a 2-core machine, the scene's transient-local delivery to the viewer,
  // the glove's calibration and the first contacts take longer than any fixed window (stop 26's
  // CI run; here, no scene within 7 s).
  constexpr std::size_t kWhole = 30;
  const bool enough = eventually(
      [&] {
        return a.whole_frames() >= kWhole && b.whole_frames() >= kWhole && a.scenes() > 0 &&
               b.scenes() > 0;
      },
      30s);
  std::printf("scene and %zu whole frames in both browsers after %.1f s (%zu and %zu scenes)\n",
              kWhole, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              a.scenes(), b.scenes());
  // A second scene would come now if the viewer sent one twice.
  std::this_thread::sleep_for(scaled(500ms));
  a.stop();
  b.stop();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(enough) << "after " << seconds << " s: whole frames " << a.whole_frames() << " and "
                      << b.whole_frames() << ", scenes " << a.scenes() << " and " << b.scenes()
                      << " (of " << a.messages().size() << " and " << b.messages().size()
                      << " messages)\n"
                      << read_file(viewer_out()) << read_file(daemon_err());
  std::map<std::uint64_t, std::string> frames_a;
  std::size_t scenes = 0;
  for (const auto* browser : {&a, &b}) {
    std::uint64_t last_seq = 0;
    std::size_t frames = 0;
    // The first frames may come before the glove's first record is calibrated (a slow start under
    // a sanitizer): uncalibrated until the first calibrated frame, calibrated from then on.
    bool calibrated = false;
    std::size_t with_contacts = 0;
    for (const std::string& text : browser->messages()) {
      const auto j = nlohmann::json::parse(text, nullptr, false);
      ASSERT_FALSE(j.is_discarded()) << "not JSON: " << text.substr(0, 200);
      if (j["type"] == "scene") ++scenes;
      if (j["type"] != "frame") continue;
      ++frames;
      const auto seq = j["seq"].get<std::uint64_t>();
      EXPECT_GT(seq, last_seq) << "frames out of order or repeated";
      last_seq = seq;
      const auto& h = j["hand"];
      ASSERT_EQ(h["fingertips"].size(), 5U) << text;
      for (const auto& t : h["fingertips"]) {
        ASSERT_EQ(t.size(), 3U);
        for (const auto& x : t)
          EXPECT_TRUE(x.is_number() && std::abs(x.get<double>()) < 10.0) << t;
      }
      ASSERT_EQ(h["phalanges"].size(), 15U);
      for (const auto& p : h["phalanges"]) {
        ASSERT_EQ(p.size(), 7U);
        EXPECT_GT(p[6].get<double>(), 0.0) << "capsule radius";
      }
      EXPECT_EQ(h["wrist"].size(), 7U);
      if (h["calibrated"].get<bool>()) {
        calibrated = true;
      } else {
        EXPECT_FALSE(calibrated) << "a calibrated hand became uncalibrated: "
                                 << text.substr(0, 200);
      }
      EXPECT_GT(j["limits"]["wrist_n"].get<double>(), 0.0);
      // No contacts or force sample yet in the first frames of a slow start (TSan): such a frame
      // carries the hand alone, without the keys; every later one is whole. (`contains` first:
      // a const json's operator[] on a missing key is undefined, and stop 26's CI run read a
      // "contacts" of size 1 from a frame that had none.)
      if (!j.contains("contacts") || !j.contains("force")) {
        EXPECT_EQ(with_contacts, 0U) << "a frame without contacts or force after whole ones";
        continue;
      }
      ++with_contacts;
      ASSERT_EQ(j["contacts"].size(), 5U) << text.substr(0, 300);
      for (const auto& c : j["contacts"]) {
        for (const char* k : {"proxy", "tracked", "point", "normal"})
          EXPECT_EQ(c[k].size(), 3U) << k;
        EXPECT_TRUE(c["in_contact"].is_boolean());
        EXPECT_TRUE(c["object"].is_number_integer());
      }
      EXPECT_EQ(j["force"]["tension_n"].size(), 5U);
      EXPECT_EQ(j["force"]["finger_saturated"].size(), 5U);
      EXPECT_TRUE(j["force"]["enabled"].is_boolean());
      if (browser == &a) {
        frames_a[seq] = text;
      } else if (const auto it = frames_a.find(seq); it != frames_a.end()) {
        EXPECT_EQ(it->second, text) << "the same frame differs between two browsers";
      }
    }
    // At most --rate-hz (30) a second, with a margin for timer slack; and some at all.
    EXPECT_GE(frames, 5U) << "browser received " << browser->messages().size() << " messages";
    EXPECT_TRUE(calibrated) << "no frame with a calibrated hand";
    EXPECT_GT(with_contacts, 0U) << "no frame carried the five fingertips' contacts";
    EXPECT_LE(static_cast<double>(frames), 30.0 * seconds * 1.2 + 5.0);
  }
  EXPECT_EQ(scenes, 2U) << "each browser gets the scene once on connect";
}

TEST_F(Viewer, ViewerDropsFramesForABrowserThatDoesNotRead) {
  start_daemon();
  const int port = start_viewer();
  ASSERT_GT(port, 0) << read_file(viewer_out());
  SilentBrowser slow(port);
  ASSERT_TRUE(slow.upgraded());
  std::this_thread::sleep_for(scaled(3s));
  viewer_->signal(SIGTERM);
  const auto rc = viewer_->wait_exit(10s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
  const std::string out = read_file(viewer_out());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("([0-9]+) frames sent, ([0-9]+) dropped")))
      << out;
  EXPECT_GT(std::stoull(m[2]), 0U) << "frames queued for a browser that reads nothing: " << out;
}

TEST(ViewerCli, BadArgumentsAreUsageErrorsAndABusyPortIsNamed) {
  TempDir dir;
  const auto out = (dir.path() / "out").string();
  ChildProcess bad(HAPTICD_BIN_DIR "/hapticd-view", {"--port", "70000"}, {}, out);
  EXPECT_EQ(bad.wait_exit(20s), 2) << read_file(out);
  ChildProcess bind(HAPTICD_BIN_DIR "/hapticd-view", {"--bind", "not-an-address", "--port", "0"},
                    {}, out);
  EXPECT_EQ(bind.wait_exit(20s), 1);
  EXPECT_NE(read_file(out).find("--bind 'not-an-address'"), std::string::npos) << read_file(out);
}

}  // namespace
}  // namespace hapticd::test
