// The stop request of the tools that run until SIGINT or SIGTERM (hapticd-record, -replay): the
// handler only sets a flag the tool's loop polls. It is installed with sigaction and no
// SA_RESTART, so a blocking sleep returns EINTR and the loop sees the request at once.
#pragma once

namespace hapticd::tools {

/// Installs the SIGINT and SIGTERM handler that sets the stop request.
void install_stop_signals();

/// True once SIGINT or SIGTERM arrived after install_stop_signals().
[[nodiscard]] bool stop_requested() noexcept;

}  // namespace hapticd::tools
