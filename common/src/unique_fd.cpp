#include "hapticd/common/unique_fd.hpp"

#include <unistd.h>

namespace hapticd::common {

void UniqueFd::reset(int fd) noexcept {
  if (fd_ >= 0 && fd_ != fd) ::close(fd_);
  fd_ = fd < 0 ? -1 : fd;
}

}  // namespace hapticd::common
