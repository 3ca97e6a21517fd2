// What the user hears, one part at a time, without ever blocking the glove reading: a line of
// speech or an earcon is started, and the caller keeps reading samples and asks busy() until it
// has been heard. Three voices, by how the tool knows that a part has ended:
//   - reading (no --speak): a reader's time, words x 60 / rate, in sample time;
//   - rendered (--speak with a simulated glove, which runs in sample time faster than the wall
//     clock): espeak-ng renders each line to a WAV file and its length is the line's length in
//     sample time; nothing is played;
//   - playing (--speak with a real glove or the daemon, sample time = CLOCK_MONOTONIC):
//     espeak-ng runs as its own process and the line has been heard when it exits; earcons are
//     played with aplay (alsa-utils) on generated tones, and when aplay or a sound card is
//     missing they are said in words instead.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

namespace hapticd::calibrate {

enum class Earcon : std::uint8_t {
  kHold,      ///< start holding: two rising notes, 0.25 s
  kCaptured,  ///< the pose is captured: a bell-like note, 0.35 s
};

class Voice {
 public:
  virtual ~Voice() = default;
  /// Starts saying `line` at sample time now_ns (after the previous part has been heard).
  virtual void say(std::string_view line, std::uint64_t now_ns) = 0;
  /// Starts an earcon; false when this voice cannot play one (the caller says words instead).
  virtual bool earcon(Earcon e, std::uint64_t now_ns) = 0;
  /// Whether earcon() plays sounds (otherwise the cues are words).
  [[nodiscard]] virtual bool plays_earcons() const { return false; }
  /// True while the part started last is still being heard at sample time now_ns.
  virtual bool busy(std::uint64_t now_ns) = 0;
  /// Waits (wall clock) until the last part has been heard; for the end of the program.
  virtual void finish() {}
  /// A notice to print once ("Speech failed ..."), "" when none; cleared by reading it.
  virtual std::string take_notice() { return {}; }
};

/// Words x 60 / words_per_minute of sample time per line; no earcons.
std::unique_ptr<Voice> make_reading_voice(int words_per_minute);

/// espeak-ng -w renders each line; its length is the line's sample time. On a failure (espeak-ng
/// missing, no WAV written) the voice says so once (take_notice) and falls back to reading time.
/// tones: earcons take their tone's length (a sound card with aplay, as the playing voice finds
/// it); otherwise earcon() returns false and the cues are words (no aplay).
std::unique_ptr<Voice> make_rendered_voice(int words_per_minute, bool tones,
                                           std::string espeak = "espeak-ng");

/// espeak-ng speaks each line as its own process; heard when it exits. Earcons through `player`
/// (aplay), probed once at start with a short silent sound: no player or no sound card, and
/// earcon() returns false. A speech failure is said once and the voice falls back to reading
/// time (wall clock).
std::unique_ptr<Voice> make_playing_voice(int words_per_minute, std::string espeak = "espeak-ng",
                                          std::string player = "aplay");

/// Whether espeak-ng can be run at all (espeak-ng --version exits 0).
bool espeak_runs(const std::string& espeak);

/// The WAV bytes of an earcon (16-bit mono, 22050 Hz), and of `ms` of silence.
std::string earcon_wav(Earcon e);
std::string silence_wav(int ms);
/// The length of a WAV file's audio (s); negative when it is not a PCM WAV this can read.
double wav_seconds(const std::string& path);

}  // namespace hapticd::calibrate
