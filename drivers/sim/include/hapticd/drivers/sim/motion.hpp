// Motion sources for the simulated glove: what the simulated hand does over time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hapticd/hand_model/sensors.hpp"

namespace hapticd::sim {

/// True sensor angles (radians, Sensor order) as a function of time. Deterministic.
class MotionSource {
 public:
  virtual ~MotionSource() = default;
  virtual void angles_at(double t_s, hand::SensorAngles& out_rad) const noexcept = 0;
};

/// A held pose reached by a smooth (raised-cosine) move from the previous one.
struct Keyframe {
  std::string name;  ///< pose name ("a1") or script label
  hand::SensorAngles angles_rad{};
  double move_s = 0.5;  ///< time to move here from the previous keyframe
  double hold_s = 2.0;  ///< time held after arriving
};

/// Plays keyframes in order (optionally looping); before the first, holds the first.
class KeyframeMotion final : public MotionSource {
 public:
  explicit KeyframeMotion(std::vector<Keyframe> frames, bool loop = true);
  void angles_at(double t_s, hand::SensorAngles& out_rad) const noexcept override;
  [[nodiscard]] double duration_s() const noexcept { return total_s_; }
  [[nodiscard]] const std::vector<Keyframe>& frames() const noexcept { return frames_; }
  /// Index of the keyframe being held (or moved to) at t.
  [[nodiscard]] std::size_t frame_at(double t_s) const noexcept;

 private:
  std::vector<Keyframe> frames_;
  bool loop_;
  double total_s_ = 0.0;
};

/// The calibration poses of a pose profile file (config/poses/*.ini, written by the calibration
/// module): [profile] poses = a1 b1 ...; per pose [pose.X.targets] and [pose.X.implied]
/// (sensor = degrees, or "degrees +- sd"). Sensors a pose does not mention are held at 0.
/// Throws std::runtime_error naming the file, line and key for a malformed value.
std::vector<Keyframe> load_pose_keyframes(const std::string& path, double move_s, double hold_s);

/// A scripted sequence: one keyframe per line, "move_s hold_s name sensor=deg sensor=deg ...";
/// '#' comments. Sensors not named keep the previous line's value. Throws "file:line: ...".
std::vector<Keyframe> load_motion_script(const std::string& path);

/// Smooth random motion: each sensor a sum of three slow sinusoids (0.05..0.6 Hz) inside its
/// anatomical range; DIPs follow 2/3 of their PIP (constraint 9), abduction shrinks as the MP
/// flexes (constraint 10), so the hand stays inside the constraints.
class RandomMotion final : public MotionSource {
 public:
  explicit RandomMotion(std::uint64_t seed);
  void angles_at(double t_s, hand::SensorAngles& out_rad) const noexcept override;

 private:
  struct Wave {
    double amp, freq_hz, phase;
  };
  std::array<std::array<Wave, 3>, hand::kMaxSensors> waves_{};
  hand::SensorAngles lo_{}, hi_{};
};

/// Replay of a recorded joint-angle CSV: header "time_s,<sensor>,<sensor>,..." (sensor names as
/// sensor_name(); radians, or degrees when the name ends in "_deg"), rows in increasing time.
/// Linear interpolation, loops at the end. Throws "file:line: ..." on a malformed file.
class CsvReplayMotion final : public MotionSource {
 public:
  static CsvReplayMotion load(const std::string& path);
  void angles_at(double t_s, hand::SensorAngles& out_rad) const noexcept override;
  [[nodiscard]] std::size_t rows() const noexcept { return times_.size(); }

 private:
  std::vector<double> times_;
  std::vector<hand::SensorAngles> rows_;
};

/// Recorded raw records served exactly, instead of a motion through the sensor model: every
/// record the raw counts of every sensor (record order), optionally with its time. No sensor
/// model, no noise, no calibration: the glove sends these counts as they are.
struct RawRecording {
  int sensor_count = 22;        ///< 18 or 22
  int bits = 8;                 ///< 8 (counts 1..255) or 12 (counts 1..4094): what the wire carries
  std::vector<double> times_s;  ///< one per record, strictly increasing; empty: the glove's rate
  std::vector<hand::RawCounts> records;

  /// A CSV of raw counts: one record per line, sensor_count integers (record order), or a time in
  /// seconds then sensor_count integers; commas between values; '#' comments and blank lines
  /// skipped. Every record line has the same shape. Throws std::runtime_error "file:line: ..."
  /// naming the value for a wrong column count, a count outside the bits' range, a time that is
  /// not a finite number or not increasing.
  static RawRecording load_csv(const std::string& path, int sensor_count, int bits);

  /// Checks a recording built in code (e.g. decoded from a bag); throws std::invalid_argument
  /// "source: record N: ..." for the same faults as load_csv.
  void validate(const std::string& source) const;
};

/// A fixed pose.
class ConstantMotion final : public MotionSource {
 public:
  explicit ConstantMotion(const hand::SensorAngles& a) : a_(a) {}
  void angles_at(double, hand::SensorAngles& out_rad) const noexcept override { out_rad = a_; }

 private:
  hand::SensorAngles a_;
};

}  // namespace hapticd::sim
