#include "prompter.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace hapticd::calibrate {

Prompter::Prompter(std::FILE* out) : out_(out), tty_(::isatty(::fileno(out)) == 1) {}

void Prompter::line(std::string_view text) {
  progress_done();
  std::fprintf(out_, "%.*s\n", static_cast<int>(text.size()), text.data());
  std::fflush(out_);
}

void Prompter::progress(double fraction) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  if (tty_) {
    const int width = 20;
    const int filled = static_cast<int>(std::lround(fraction * width));
    std::fprintf(out_, "\rmeasuring [%.*s%*s] %3d%%", filled, "####################",
                 width - filled, "", static_cast<int>(std::lround(fraction * 100)));
    std::fflush(out_);
    bar_open_ = true;
    return;
  }
  const int quarter = static_cast<int>(std::floor(fraction * 4.0 + 1e-9));
  if (quarter > last_quarter_) {
    last_quarter_ = quarter;
    std::fprintf(out_, "measuring %d%%\n", quarter * 25);
    std::fflush(out_);
  }
}

void Prompter::progress_done() {
  last_quarter_ = -1;
  if (bar_open_) {
    std::fputc('\n', out_);
    bar_open_ = false;
  }
}

void Prompter::bell() {
  progress_done();
  if (tty_) {
    std::fputc('\a', out_);
    std::fflush(out_);
  }
}

}  // namespace hapticd::calibrate
