// hapticd-view's HTTP and WebSocket side (websocketpp on asio, Debian libwebsocketpp-dev and
// libasio-dev). This header names no websocketpp type: web_server.cpp is compiled as C++17,
// because websocketpp 0.8.2 does not compile as C++20 (template-ids on constructors).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace hapticd::view {

/// Frames a browser receives. kScene is the current value every browser must get (sent at once
/// to a new browser, and to all when it changes, whatever their backlog); the others are live
/// frames: only the newest one not yet sent is kept, and a browser whose send backlog is above
/// WebServerOptions::max_backlog_bytes misses it (dropped, counted), so a slow browser never
/// queues frames nor slows the others.
enum class Channel : std::uint8_t { kScene = 0, kFrame, kStatus, kLoop, kCount };

struct WebServerOptions {
  std::string bind = "127.0.0.1";  ///< address to listen on (loopback by default)
  std::uint16_t port = 8765;       ///< 0: any free port (see WebServer::port())
  /// URL path ("/", "/viewer.js", ...) -> file served with its content type; nothing else is.
  std::map<std::string, std::filesystem::path> files;
  std::size_t max_backlog_bytes = 256 * 1024;
  /// A text message from a browser (the page's self-check report), on the server's thread;
  /// returning true answers every request held on `hold_path`.
  std::function<bool(const std::string&)> on_message;
  /// A URL whose GET is answered (204) only when on_message returns true or the server stops:
  /// the self-checking page keeps one open so that headless Chromium's virtual time (which
  /// pauses while a fetch is pending) does not run out, and the screenshot wait for its report.
  std::string hold_path = "/hold";
};

struct WebServerStats {
  std::uint64_t connections_open = 0;
  std::uint64_t connections_total = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_dropped = 0;  ///< live frames a browser missed (backlog too long)
  std::uint64_t http_requests = 0;
};

class WebServer {
 public:
  /// Reads the files and listens (throws std::runtime_error naming the address, port or file).
  explicit WebServer(WebServerOptions options);
  ~WebServer();  ///< stop()s
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  /// Runs the server's thread (the only thread that touches a connection).
  void start();
  /// Closes every connection and joins the thread (idempotent).
  void stop();

  /// The port listened on.
  [[nodiscard]] std::uint16_t port() const noexcept;

  /// Hands `text` to every open browser on `channel` (any thread; never blocks on a browser:
  /// it replaces the channel's pending frame and wakes the server's thread once). There each
  /// frame is framed once and the same buffer queued on every connection. `tag` comes back with
  /// on_sent (the frame that was sent: the newest given).
  void send(Channel channel, std::string text, std::int64_t tag = 0);

  [[nodiscard]] WebServerStats stats() const noexcept;

  /// Called on the server's thread after each frame is handed to the sockets: channel, the time
  /// the oldest frame it replaced was given to send() (steady clock, ns) and the sent frame's
  /// tag; for the sample-to-send latency. May be empty.
  std::function<void(Channel, std::int64_t, std::int64_t)> on_sent;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hapticd::view
