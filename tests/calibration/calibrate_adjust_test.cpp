// hapticd-calibrate adjust, driven through a pty as a user at a terminal would: the angle printed
// (the text voice) as the simulated hand moves, at most once a second and only when it changed;
// the arrow keys' steps exactly in the saved file; q and SIGINT leave the file byte-identical and
// the terminal as it was; an unknown sensor named in the error.
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "hapticd/calibration/calibration_file.hpp"
#include "shell_output.hpp"
#include "test_files.hpp"

namespace {

using namespace hapticd;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kTool = std::string(HAPTICD_BIN_DIR) + "/hapticd-calibrate";

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The tool on a pty: what it printed, with when each line arrived.
class PtyRun {
 public:
  explicit PtyRun(const std::vector<std::string>& args) {
    start_ = Clock::now();
    const pid_t parent = ::getpid();
    pid_ = ::forkpty(&fd_, nullptr, nullptr, nullptr);
    if (pid_ == 0) {
      // Never outlives an aborted test (the check closes the race with a parent already gone).
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(kTool.c_str()));
      for (const auto& a : args)
        argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(kTool.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ~PtyRun() {
    if (pid_ > 0 && status_ < 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) ::close(fd_);
  }
  PtyRun(const PtyRun&) = delete;
  PtyRun& operator=(const PtyRun&) = delete;

  /// Reads for up to `seconds`, or until `until` has been printed (when given).
  bool read_for(double seconds, const std::string& until = {}) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      if (!until.empty() && out_.find(until) != std::string::npos) return true;
      struct pollfd p {
        fd_, POLLIN, 0
      };
      if (::poll(&p, 1, 20) <= 0) continue;
      char buf[512];
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) break;  // the child has gone (EIO on the master)
      for (ssize_t i = 0; i < n; ++i) {
        if (buf[i] == '\r') continue;
        if (buf[i] == '\n') {
          lines_.push_back({std::chrono::duration<double>(Clock::now() - start_).count(), line_});
          line_.clear();
        } else {
          line_ += buf[i];
        }
        out_ += buf[i];
      }
    }
    return until.empty() || out_.find(until) != std::string::npos;
  }
  void keys(const std::string& k) {
    ASSERT_EQ(::write(fd_, k.data(), k.size()), ssize_t(k.size()));
  }
  /// Waits (bounded) for the exit; the wait status.
  int wait(double seconds = 5.0) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      read_for(0.05);
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) return status_ = st;
    }
    return -1;
  }
  /// The pty's line discipline flags (master and slave share them on Linux).
  tcflag_t lflag() const {
    struct termios t {};
    ::tcgetattr(fd_, &t);
    return t.c_lflag;
  }
  pid_t pid() const { return pid_; }
  const std::string& out() const { return out_; }
  struct Line {
    double t_s;
    std::string text;
  };
  const std::vector<Line>& lines() const { return lines_; }

 private:
  Clock::time_point start_;
  pid_t pid_ = -1;
  int fd_ = -1;
  int status_ = -1;
  std::string out_;
  std::string line_;
  std::vector<Line> lines_;
};

struct CalibrateAdjust : ::testing::Test {
  fs::path dir;
  std::string file;
  void SetUp() override {
    dir = test::fresh_test_dir("calib_adjust");
    file = (dir / "al.ini").string();
    const auto r = test::shell_output(kTool + " --user al --simulate compliant --out " + file +
                                      " >/dev/null 2>&1");
    ASSERT_EQ(r.status, 0) << "the guided calibration the test adjusts";
  }
  void TearDown() override { fs::remove_all(dir); }
  std::vector<std::string> args(const std::string& sensor = "index_pip") const {
    return {"adjust", "--user",     "al",        "--file",     file, "--sensor",
            sensor,   "--simulate", "compliant", "--sim-pose", "b1"};
  }
};

constexpr std::size_t kIndexPip = static_cast<std::size_t>(hand::Sensor::kIndexPip);

TEST_F(CalibrateAdjust, SaysTheAngleAsTheHandMovesAndSavesExactlyTheStepsPressed) {
  const calib::Calibration before = calib::load_calibration(file);
  PtyRun run(args());
  ASSERT_TRUE(run.read_for(5.0, "degrees.")) << run.out();
  EXPECT_EQ(run.lflag() & (ICANON | ECHO), 0u) << "raw mode while it runs";
  // The simulated user closes the fist over about a second: the angle is said as it changes.
  run.read_for(3.0);
  // Net: gain up one step, the angle up two counts.
  run.keys("\x1b[A\x1b[A\x1b[B\x1b[C\x1b[C\x1b[C\x1b[D");
  ASSERT_TRUE(run.read_for(3.0, "gain +1 step (x1.0200), offset +2 steps")) << run.out();
  run.read_for(1.5);
  run.keys("s");
  ASSERT_TRUE(run.read_for(3.0, "Saved index_pip")) << run.out();
  run.keys("q");
  const int st = run.wait();
  ASSERT_TRUE(WIFEXITED(st)) << st << run.out();
  EXPECT_EQ(WEXITSTATUS(st), 0) << run.out();
  EXPECT_NE(run.lflag() & ICANON, 0u) << "the terminal restored";
  EXPECT_NE(run.lflag() & ECHO, 0u) << "the terminal restored";

  // The angles: at most one a second, each one different from the one before, and the fist's
  // (index PIP target 110 degrees) among them, after the flat hand's.
  std::vector<PtyRun::Line> said;
  for (const auto& l : run.lines()) {
    if (l.text.starts_with("index_pip: ") && l.text.ends_with(" degrees.")) said.push_back(l);
  }
  ASSERT_GE(said.size(), 2u) << run.out();
  bool fist = false;
  for (std::size_t k = 0; k < said.size(); ++k) {
    const int deg = std::stoi(said[k].text.substr(11));
    fist = fist || (deg > 90 && deg < 130);
    if (k == 0) continue;
    EXPECT_NE(said[k].text, said[k - 1].text) << "said again unchanged";
    // The tool keeps them 1 s apart on its clock; this reader, on a loaded machine, may get two
    // a little closer, but never together.
    EXPECT_GT(said[k].t_s - said[k - 1].t_s, 0.2) << said[k].text;
  }
  // At most one a second on average (saying each sample's angle would be 100 a second).
  EXPECT_LE(static_cast<double>(said.size() - 1), said.back().t_s - said.front().t_s + 0.5)
      << run.out();
  EXPECT_TRUE(fist) << run.out();

  const calib::Calibration after = calib::load_calibration(file);
  ASSERT_GT(before.gain_rad_per_count[kIndexPip], 0.0);
  EXPECT_NEAR(after.gain_rad_per_count[kIndexPip], before.gain_rad_per_count[kIndexPip] * 1.02,
              1e-12 * before.gain_rad_per_count[kIndexPip]);
  EXPECT_NEAR(after.offset_counts[kIndexPip], before.offset_counts[kIndexPip] - 2.0, 1e-9);
  EXPECT_EQ(after.source[kIndexPip], calib::SensorSource::kFitted);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    if (i == kIndexPip) continue;
    EXPECT_EQ(after.gain_rad_per_count[i], before.gain_rad_per_count[i]) << i;
    EXPECT_EQ(after.offset_counts[i], before.offset_counts[i]) << i;
  }
  EXPECT_EQ(after.meta.user, before.meta.user);
  EXPECT_EQ(after.meta.created_utc, before.meta.created_utc);
}

TEST_F(CalibrateAdjust, QuitLeavesTheFileByteIdentical) {
  const std::string bytes = slurp(file);
  PtyRun run({"adjust", "--user", "al", "--file", file, "--finger", "ring", "--joint", "mp",
              "--simulate", "compliant"});
  ASSERT_TRUE(run.read_for(5.0, "degrees.")) << run.out();
  EXPECT_NE(run.out().find("Adjusting ring_mp"), std::string::npos) << run.out();
  run.keys("\x1b[A\x1b[A\x1b[C");
  ASSERT_TRUE(run.read_for(3.0, "gain +2 steps")) << run.out();
  run.keys("q");
  const int st = run.wait();
  ASSERT_TRUE(WIFEXITED(st)) << run.out();
  EXPECT_EQ(WEXITSTATUS(st), 0);
  EXPECT_NE(run.out().find("not saved"), std::string::npos) << run.out();
  EXPECT_EQ(slurp(file), bytes);
  EXPECT_NE(run.lflag() & (ICANON | ECHO), 0u);
}

TEST_F(CalibrateAdjust, InterruptRestoresTheTerminalAndSavesNothing) {
  const std::string bytes = slurp(file);
  PtyRun run(args("thumb_ip"));
  ASSERT_TRUE(run.read_for(5.0, "degrees.")) << run.out();
  run.keys("\x1b[B");
  ASSERT_TRUE(run.read_for(3.0, "gain -1 step")) << run.out();
  ASSERT_EQ(run.lflag() & (ICANON | ECHO), 0u);
  ::kill(run.pid(), SIGINT);
  const int st = run.wait();
  ASSERT_TRUE(WIFSIGNALED(st)) << st << run.out();
  EXPECT_EQ(WTERMSIG(st), SIGINT);
  EXPECT_EQ(run.lflag() & (ICANON | ECHO), tcflag_t(ICANON | ECHO)) << "the terminal restored";
  EXPECT_EQ(slurp(file), bytes);
}

// The user name is the calibration's own rule (sources.hpp's plain_name): letters, digits, _ - .,
// at most 64 of them, as the calibration that wrote the file allows; anything else is refused
// before a file is read.
TEST_F(CalibrateAdjust, AUserNameTheCalibrationWouldRefuseIsRefused) {
  for (const std::string& user : {std::string(65, 'a'), std::string(".."), std::string("a/b")}) {
    const auto r = test::shell_output(kTool + " adjust --user '" + user + "' --file " + file +
                                      " --sensor index_pip --simulate compliant 2>&1 </dev/null");
    EXPECT_EQ(r.status, 2) << user << ": " << r.out;
    EXPECT_NE(r.out.find("--user '" + user + "': use letters, digits, _ - ."), std::string::npos)
        << r.out;
  }
  const auto ok = test::shell_output(kTool + " adjust --user " + std::string(64, 'a') +
                                     " --file /nonexistent.ini --sensor index_pip --simulate "
                                     "compliant 2>&1 </dev/null");
  EXPECT_EQ(ok.out.find("use letters, digits"), std::string::npos) << "64 is allowed: " << ok.out;
}

TEST_F(CalibrateAdjust, UnknownSensorIsNamedInTheError) {
  auto r = test::shell_output(kTool + " adjust --user al --file " + file +
                              " --sensor index_tip --simulate compliant 2>&1 </dev/null");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--sensor index_tip: no such sensor"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("index_pip"), std::string::npos) << "the names it knows: " << r.out;
  r = test::shell_output(kTool + " adjust --user al --file " + file +
                         " --finger index --joint ip --simulate compliant 2>&1 </dev/null");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--finger index --joint ip: no such sensor"), std::string::npos) << r.out;
  // A file that is not there: named.
  r = test::shell_output(kTool + " adjust --user al --file " + (dir / "none.ini").string() +
                         " --sensor index_pip --simulate compliant 2>&1 </dev/null");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("none.ini"), std::string::npos) << r.out;
  // An 18-sensor glove has no DIP sensors.
  const std::string f18 = (dir / "al18.ini").string();
  ASSERT_EQ(test::shell_output(kTool + " --user al --simulate compliant --sim-sensors 18 --out " +
                               f18 + " >/dev/null 2>&1")
                .status,
            0);
  r = test::shell_output(kTool + " adjust --user al --file " + f18 +
                         " --sensor index_dip --simulate compliant --sim-sensors 18 2>&1 "
                         "</dev/null");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("index_dip: an 18-sensor glove does not measure it"), std::string::npos)
      << r.out;
}

}  // namespace
