#include "voice.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <thread>
#include <utility>
#include <vector>

extern char** environ;

namespace hapticd::calibrate {
namespace {

constexpr int kWavRate = 22050;

double reading_seconds(std::string_view text, int wpm) {
  int words = 0;
  bool in_word = false;
  for (char c : text) {
    const bool space = c == ' ' || c == '\t' || c == '\n';
    if (!space && !in_word) ++words;
    in_word = !space;
  }
  return 60.0 * words / wpm;
}

std::uint64_t monotonic_now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

std::uint64_t ns_of(double s) {
  return static_cast<std::uint64_t>(std::max(0.0, s) * 1e9);
}

/// A child process: stdout to /dev/null, stderr to `err_fd` (or /dev/null).
pid_t spawn(const std::vector<std::string>& args, int err_fd) {
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  if (err_fd >= 0) {
    posix_spawn_file_actions_adddup2(&fa, err_fd, 2);
  } else {
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = -1;
  const int rc = ::posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

/// Exit status of a child, waiting at most timeout_s (then it is killed): -1 when it did not
/// exit normally.
int wait_child(pid_t pid, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (r < 0 && errno != EINTR) return -1;
    if (std::chrono::steady_clock::now() >= end) {
      ::kill(pid, SIGKILL);
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void put_u32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_u16(std::string& s, std::uint16_t v) {
  s.push_back(static_cast<char>(v & 0xff));
  s.push_back(static_cast<char>(v >> 8));
}

std::string wav_of(const std::vector<double>& samples) {
  std::string s = "RIFF";
  const auto data_bytes = static_cast<std::uint32_t>(samples.size() * 2);
  put_u32(s, 36 + data_bytes);
  s += "WAVEfmt ";
  put_u32(s, 16);
  put_u16(s, 1);  // PCM
  put_u16(s, 1);  // mono
  put_u32(s, kWavRate);
  put_u32(s, kWavRate * 2);
  put_u16(s, 2);
  put_u16(s, 16);
  s += "data";
  put_u32(s, data_bytes);
  for (double v : samples) {
    const auto q = static_cast<std::int16_t>(std::lround(std::clamp(v, -1.0, 1.0) * 32767.0));
    put_u16(s, static_cast<std::uint16_t>(q));
  }
  return s;
}

// A note of `hz` for `s` seconds with a 5 ms attack and an exponential decay (tau_s).
void note(std::vector<double>& out, double hz, double s, double tau_s, double amp) {
  const int n = static_cast<int>(s * kWavRate);
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / kWavRate;
    const double env = std::min(1.0, t / 0.005) * std::exp(-t / tau_s) *
                       std::min(1.0, (s - t) / 0.005);  // no click at the end
    out.push_back(amp * env * std::sin(2.0 * std::numbers::pi * hz * t));
  }
}

class ReadingVoice final : public Voice {
 public:
  explicit ReadingVoice(int wpm) : wpm_(wpm) {}
  void say(std::string_view line, std::uint64_t now_ns) override {
    until_ns_ = now_ns + ns_of(reading_seconds(line, wpm_));
  }
  bool earcon(Earcon, std::uint64_t) override { return false; }
  bool busy(std::uint64_t now_ns) override { return now_ns < until_ns_; }

 private:
  int wpm_;
  std::uint64_t until_ns_ = 0;
};

std::filesystem::path make_temp_dir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string templ =
      std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/hapticd-calibrate-XXXXXX";
  if (::mkdtemp(templ.data()) == nullptr) return {};
  return templ;
}

class RenderedVoice final : public Voice {
 public:
  RenderedVoice(int wpm, std::string espeak, bool tones)
      : wpm_(wpm), espeak_(std::move(espeak)), dir_(make_temp_dir()), tones_(tones) {}
  ~RenderedVoice() override {
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }
  void say(std::string_view line, std::uint64_t now_ns) override {
    double s = -1.0;
    if (ok_ && !dir_.empty()) {
      const std::string wav = (dir_ / "line.wav").string();
      std::error_code ec;
      std::filesystem::remove(wav, ec);
      const pid_t pid =
          spawn({espeak_, "-s", std::to_string(wpm_), "-w", wav, "--", std::string(line)}, -1);
      const int rc = pid > 0 ? wait_child(pid, 30.0) : -1;
      s = rc == 0 ? wav_seconds(wav) : -1.0;
      if (s < 0.0) {
        ok_ = false;
        notice_ = "Speech failed (" + espeak_ + " rendered no sound); continuing in text.";
      }
    }
    if (s < 0.0) s = reading_seconds(line, wpm_);
    until_ns_ = now_ns + ns_of(s);
  }
  bool earcon(Earcon e, std::uint64_t now_ns) override {
    if (!tones_) return false;
    // As long as the tone the playing voice plays (its WAV's audio).
    const std::string wav = earcon_wav(e);
    until_ns_ = now_ns + ns_of(static_cast<double>(wav.size() - 44) / (2.0 * kWavRate));
    return true;
  }
  [[nodiscard]] bool plays_earcons() const override { return tones_; }
  bool busy(std::uint64_t now_ns) override { return now_ns < until_ns_; }
  std::string take_notice() override { return std::exchange(notice_, std::string()); }

 private:
  int wpm_;
  std::string espeak_;
  std::filesystem::path dir_;
  bool tones_;
  bool ok_ = true;
  std::string notice_;
  std::uint64_t until_ns_ = 0;
};

class PlayingVoice final : public Voice {
 public:
  PlayingVoice(int wpm, std::string espeak, std::string player)
      : wpm_(wpm), espeak_(std::move(espeak)), player_(std::move(player)), dir_(make_temp_dir()) {
    errors_ = std::tmpfile();
    if (dir_.empty()) return;
    bool written = true;
    for (const auto& [name, bytes] : {std::pair{"hold.wav", earcon_wav(Earcon::kHold)},
                                      std::pair{"captured.wav", earcon_wav(Earcon::kCaptured)},
                                      std::pair{"probe.wav", silence_wav(20)}}) {
      std::ofstream f(dir_ / name, std::ios::binary);
      f << bytes;
      written = written && static_cast<bool>(f);
    }
    // The probe: a player that cannot play 20 ms of silence has no sound card to play on.
    const pid_t pid = written ? spawn({player_, "-q", (dir_ / "probe.wav").string()}, -1) : -1;
    earcons_ = pid > 0 && wait_child(pid, 3.0) == 0;
  }
  ~PlayingVoice() override {
    finish();
    if (errors_ != nullptr) std::fclose(errors_);
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }

  void say(std::string_view line, std::uint64_t now_ns) override {
    finish();
    if (speech_ && errors_ != nullptr) {
      ::ftruncate(::fileno(errors_), 0);
      child_ =
          spawn({espeak_, "-s", std::to_string(wpm_), "--", std::string(line)}, ::fileno(errors_));
      child_is_speech_ = true;
      // A voice that hangs must not hang the calibration: twice a reader's time, and 3 s.
      give_up_ns_ = now_ns + ns_of(2.0 * reading_seconds(line, wpm_) + 3.0);
      if (child_ > 0) return;
      speech_failed("could not be run");
    }
    until_ns_ = now_ns + ns_of(reading_seconds(line, wpm_));
  }

  bool earcon(Earcon e, std::uint64_t now_ns) override {
    finish();
    if (!earcons_) return false;
    give_up_ns_ = now_ns + ns_of(5.0);
    child_ = spawn(
        {player_, "-q", (dir_ / (e == Earcon::kHold ? "hold.wav" : "captured.wav")).string()}, -1);
    child_is_speech_ = false;
    if (child_ > 0) return true;
    earcons_ = false;
    return false;
  }

  [[nodiscard]] bool plays_earcons() const override { return earcons_; }

  bool busy(std::uint64_t now_ns) override {
    if (child_ > 0) {
      int status = 0;
      const pid_t r = ::waitpid(child_, &status, WNOHANG);
      if (r == child_) {
        reaped(status);
        return false;
      }
      if (r < 0 && errno != EINTR) {  // lost
        reaped(-1);
        return false;
      }
      if (now_ns < give_up_ns_) return true;
      // Hung: stopped, and said in text (or in words) from now on.
      ::kill(child_, SIGKILL);
      while (::waitpid(child_, &status, 0) < 0 && errno == EINTR) {
      }
      if (child_is_speech_) speech_failed("did not finish");
      reaped(-1);
      return false;
    }
    return now_ns < until_ns_;
  }

  // Sample time is CLOCK_MONOTONIC for the real-time sources this voice serves.
  void finish() override {
    while (child_ > 0 && busy(monotonic_now_ns()))
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }

  std::string take_notice() override { return std::exchange(notice_, std::string()); }

 private:
  void reaped(int status) {
    child_ = -1;
    const bool exited_ok = status >= 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (!child_is_speech_) {
      if (!exited_ok) earcons_ = false;  // said in words from now on
      return;
    }
    // espeak-ng exits 0 even when it has no audio output; what it wrote to stderr tells.
    struct stat st {};
    const bool complained =
        errors_ != nullptr && ::fstat(::fileno(errors_), &st) == 0 && st.st_size > 0;
    if (!exited_ok || complained) speech_failed(complained ? "could not play sound" : "failed");
  }
  void speech_failed(const char* why) {
    if (!speech_) return;
    speech_ = false;
    notice_ = "Speech failed (" + espeak_ + " " + why + "); continuing in text.";
  }

  int wpm_;
  std::string espeak_;
  std::string player_;
  std::filesystem::path dir_;
  std::FILE* errors_ = nullptr;  ///< espeak-ng's stderr (ALSA complaints mean no sound)
  bool speech_ = true;
  bool earcons_ = false;
  pid_t child_ = -1;
  bool child_is_speech_ = true;
  std::uint64_t give_up_ns_ = 0;
  std::uint64_t until_ns_ = 0;
  std::string notice_;
};

}  // namespace

std::unique_ptr<Voice> make_reading_voice(int words_per_minute) {
  return std::make_unique<ReadingVoice>(words_per_minute);
}
std::unique_ptr<Voice> make_rendered_voice(int words_per_minute, bool tones, std::string espeak) {
  return std::make_unique<RenderedVoice>(words_per_minute, std::move(espeak), tones);
}
std::unique_ptr<Voice> make_playing_voice(int words_per_minute, std::string espeak,
                                          std::string player) {
  return std::make_unique<PlayingVoice>(words_per_minute, std::move(espeak), std::move(player));
}

bool espeak_runs(const std::string& espeak) {
  const pid_t pid = spawn({espeak, "--version"}, -1);
  return pid > 0 && wait_child(pid, 10.0) == 0;
}

std::string earcon_wav(Earcon e) {
  std::vector<double> s;
  if (e == Earcon::kHold) {
    note(s, 660.0, 0.11, 0.2, 0.5);  // E5 then A5: "now"
    note(s, 880.0, 0.14, 0.2, 0.5);
  } else {
    note(s, 1318.5, 0.35, 0.12, 0.6);  // a bell's E6
  }
  return wav_of(s);
}

std::string silence_wav(int ms) {
  return wav_of(std::vector<double>(static_cast<std::size_t>(ms * kWavRate / 1000), 0.0));
}

double wav_seconds(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string h(44, '\0');
  if (!f.read(h.data(), 44)) return -1.0;
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i)
      v = (v << 8) | static_cast<unsigned char>(h[at + static_cast<std::size_t>(i)]);
    return v;
  };
  if (h.compare(0, 4, "RIFF") != 0 || h.compare(8, 4, "WAVE") != 0) return -1.0;
  const std::uint32_t byte_rate = u32(28);
  if (byte_rate == 0) return -1.0;
  // espeak-ng writes the data size as it streams (0x7ffff000 while unknown): use the file size.
  f.seekg(0, std::ios::end);
  const auto size = static_cast<double>(f.tellg());
  return std::max(0.0, size - 44.0) / byte_rate;
}

}  // namespace hapticd::calibrate
