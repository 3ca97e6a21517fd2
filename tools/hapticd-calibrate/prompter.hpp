// Screen-free prompts: plain lines a screen reader can follow (cursor tricks only on a terminal)
// and the terminal bell on each confirmed pose. What is spoken and when is voice.hpp's.
#pragma once

#include <cstdio>
#include <string_view>

namespace hapticd::calibrate {

class Prompter {
 public:
  /// out: where lines go (stdout).
  explicit Prompter(std::FILE* out);

  /// Prints a line.
  void line(std::string_view text);
  /// Capture progress 0..1: a bar redrawn in place on a terminal; otherwise a line at each
  /// quarter.
  void progress(double fraction);
  /// End of a progress display.
  void progress_done();
  /// The terminal bell (on a terminal only).
  void bell();

 private:
  std::FILE* out_;
  bool tty_;
  int last_quarter_ = -1;
  bool bar_open_ = false;
};

}  // namespace hapticd::calibrate
