// How calibration's own files (calibrations, pose and glove profiles) go through the common INI
// reader: no inline comments (a user or glove name may hold " ;"), and the last line must end
// with a newline (a truncated file is rejected, not half-read).
#pragma once

#include <cstddef>

#include "hapticd/common/ini.hpp"
#include "hapticd/common/text.hpp"

namespace hapticd::calib::detail {

inline constexpr std::size_t kMaxFileBytes = std::size_t{1} << 20;
/// Lines of the imported vendor formats (imports.cpp), which are not INI.
inline constexpr std::size_t kMaxLineBytes = 4096;

inline constexpr common::IniOptions kIniOptions{
    .inline_comments = false, .require_final_newline = true, .max_file_bytes = kMaxFileBytes};

}  // namespace hapticd::calib::detail

namespace hapticd::calib {
using common::IniEntry;
using common::IniFile;
using common::IniSection;
}  // namespace hapticd::calib
