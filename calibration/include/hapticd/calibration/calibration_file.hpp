// Calibration files: one `.ini` per user and glove (paper: "stored in a .ini file for successive
// use"), written atomically, parsed strictly; and importers for the two-point formats of other
// CyberGlove software (spec devices.md): Shadow Robot YAML and asr `.cal`.
#pragma once

#include <string>
#include <string_view>

#include "hapticd/calibration/calibration.hpp"
#include "hapticd/calibration/profiles.hpp"

namespace hapticd::calib {

/// The file text for a calibration (format 1). Throws std::invalid_argument when the calibration
/// cannot be written faithfully (bad sensor count, non-finite or zero gain, metadata with
/// control characters or leading/trailing blanks, unknown hand).
std::string format_calibration(const Calibration& cal);

/// Parses a calibration file's text; `path` names it in messages. All or nothing: any error
/// (including a missing sensor or a missing final [end] section, i.e. a truncated file) throws
/// std::runtime_error naming the file, line, key and value.
Calibration parse_calibration(std::string_view text, const std::string& path);

Calibration load_calibration(const std::string& path);

/// Writes the file atomically (write_file_atomically). Throws on any error; the old file, if
/// any, is then left as it was.
void save_calibration(const std::string& path, const Calibration& cal);

/// Test seam: called once after half the content has been written to the temporary file.
struct AtomicWriteHooks {
  void (*after_partial_write)(void* ctx) = nullptr;
  void* ctx = nullptr;
};

/// Writes content to `path` so that a reader sees either the old file or the whole new one, even
/// if the process dies at any point: writes a temporary file in the same directory, fsyncs it,
/// renames it over `path`, fsyncs the directory. Throws std::runtime_error naming the path and
/// the failing step; removes its temporary file on failure.
void write_file_atomically(const std::string& path, std::string_view content,
                           const AtomicWriteHooks* hooks = nullptr);

/// Shadow Robot YAML: per joint (G_ThumbRotate, G_IndexMPJ, ...) a list of points
/// [normalised raw = (raw - 1) / 254, degrees], piecewise linear; each joint becomes the least
/// squares line through its points (residual kept). Accepted forms, one joint per entry:
///   - [G_IndexMPJ, [[0.31, 0.0], [0.62, 90.0]]]
/// or
///   - name: G_IndexMPJ
///     calibration:
///       - [0.31, 0.0]
///       - [0.62, 90.0]
/// Joints the file does not list keep the glove profile's factory defaults. 8-bit, 22 sensors
/// unless sensor_count says 18 (then DIP joints in the file are an error).
Calibration import_shadow_yaml(const std::string& path, const GloveProfile& glove,
                               int sensor_count = 22);

/// The Shadow Robot YAML text of a calibration (the block form above): every fitted sensor
/// (SensorSource::kFitted) as a joint with two points, at the glove profile's range ends of that
/// sensor, so that import_shadow_yaml gives the same line back (to the 9 significant digits
/// written). Sensors at factory defaults are left out, as the importer then keeps the defaults.
/// Throws std::invalid_argument for a 12-bit calibration (the format's raw is normalised 8-bit)
/// or one with no fitted sensor.
std::string format_shadow_yaml(const Calibration& cal, const GloveProfile& glove);

/// asr `.cal`: 22 lines `angle_rad:raw angle_rad:raw` in 22-sensor record order, a two-point fit
/// per sensor.
Calibration import_asr_cal(const std::string& path, const GloveProfile& glove);

}  // namespace hapticd::calib
