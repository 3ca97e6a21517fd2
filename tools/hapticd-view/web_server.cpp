// C++17 (see web_server.hpp): websocketpp's server and asio, on one thread of their own.
#include "web_server.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/frame.hpp>
#include <websocketpp/server.hpp>
#include <websocketpp/utf8_validator.hpp>

namespace hapticd::view {
namespace {

using Server = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
using MessagePtr = Server::message_ptr;
using Message = websocketpp::config::asio::message_type;
constexpr std::size_t kChannels = static_cast<std::size_t>(Channel::kCount);

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string content_type(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  return "application/octet-stream";
}

struct File {
  std::string body;
  std::string type;
};

/// One text frame, framed for the wire once (a server's frames are not masked, so the same
/// bytes go to every browser) and queued as it is on each connection: websocketpp sends a
/// prepared message without copying or re-framing it. Empty when `text` is not UTF-8 (a
/// browser would close the connection on it).
MessagePtr prepared_text(std::string text) {
  if (!websocketpp::utf8_validator::validate(text)) return {};
  namespace frame = websocketpp::frame;
  auto msg = std::make_shared<Message>(nullptr, frame::opcode::text, 0);
  msg->set_header(frame::prepare_header(
      frame::basic_header(frame::opcode::text, text.size(), /*fin=*/true, /*mask=*/false),
      frame::extended_header(text.size())));
  msg->set_payload(std::move(text));
  msg->set_prepared(true);
  return msg;
}

}  // namespace

struct WebServer::Impl {
  WebServerOptions options;
  std::map<std::string, File> files;
  Server server;
  std::thread thread;
  std::set<Hdl, std::owner_less<Hdl>> connections;  // the server's thread only
  std::vector<Hdl> held;                            // requests on hold_path, not answered yet
  // Current values a new browser gets at once (scene, status, loop figures); server's thread.
  std::array<MessagePtr, kChannels> current;
  // Pending frames: any thread -> the server's thread.
  std::mutex pending_mutex;
  std::array<std::string, kChannels> pending;
  std::array<bool, kChannels> has_pending{};
  std::array<std::int64_t, kChannels> pending_since{};
  std::array<std::int64_t, kChannels> pending_tag{};
  bool flush_posted = false;
  std::atomic<std::uint64_t> open{0}, total{0}, sent{0}, dropped{0}, http{0};
  bool started = false;
  bool stopped = false;
  std::function<void(Channel, std::int64_t, std::int64_t)>* on_sent = nullptr;

  /// Sends every pending frame to every open browser (server's thread).
  void flush() {
    std::array<std::string, kChannels> frames;
    std::array<bool, kChannels> has{};
    std::array<std::int64_t, kChannels> since{};
    std::array<std::int64_t, kChannels> tags{};
    {
      std::lock_guard<std::mutex> lock(pending_mutex);
      for (std::size_t i = 0; i < kChannels; ++i) {
        if (!has_pending[i]) continue;
        frames[i] = std::move(pending[i]);
        has[i] = true;
        since[i] = pending_since[i];
        tags[i] = pending_tag[i];
        has_pending[i] = false;
      }
      flush_posted = false;
    }
    for (std::size_t i = 0; i < kChannels; ++i) {
      if (!has[i]) continue;
      const bool live = static_cast<Channel>(i) == Channel::kFrame;
      MessagePtr msg = prepared_text(std::move(frames[i]));
      if (!msg) continue;
      for (const auto& hdl : connections) {
        websocketpp::lib::error_code ec;
        Server::connection_ptr con = server.get_con_from_hdl(hdl, ec);
        if (ec) continue;
        if (live && con->get_buffered_amount() > options.max_backlog_bytes) {
          dropped.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        if (!con->send(msg)) sent.fetch_add(1, std::memory_order_relaxed);
      }
      if (on_sent && *on_sent) (*on_sent)(static_cast<Channel>(i), since[i], tags[i]);
      if (!live) current[i] = std::move(msg);
    }
  }

  /// Answers every request held on hold_path (server's thread).
  void release_holds() {
    for (const auto& hdl : held) {
      websocketpp::lib::error_code ec;
      Server::connection_ptr con = server.get_con_from_hdl(hdl, ec);
      if (ec) continue;
      con->set_status(websocketpp::http::status_code::no_content);
      con->send_http_response(ec);
    }
    held.clear();
  }
};

WebServer::WebServer(WebServerOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = std::move(options);
  for (const auto& [url, path] : m.options.files) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("hapticd-view: cannot read " + path.string());
    std::ostringstream body;
    body << in.rdbuf();
    m.files[url] = File{body.str(), content_type(path)};
  }
  m.server.clear_access_channels(websocketpp::log::alevel::all);
  m.server.clear_error_channels(websocketpp::log::elevel::all);
  m.server.set_error_channels(websocketpp::log::elevel::fatal);
  m.server.init_asio();
  m.server.set_reuse_addr(true);
  m.server.set_max_message_size(64 * 1024);  // the page sends only small reports
  // websocketpp closes a request still unanswered after its open-handshake timeout (5 s by
  // default), which would end a held request early: two minutes, for held ones as for others.
  m.server.set_open_handshake_timeout(120'000);

  m.server.set_http_handler([&m](Hdl hdl) {
    m.http.fetch_add(1, std::memory_order_relaxed);
    Server::connection_ptr con = m.server.get_con_from_hdl(hdl);
    std::string path = con->get_resource();
    if (const auto q = path.find('?'); q != std::string::npos) path.resize(q);
    if (!m.options.hold_path.empty() && path == m.options.hold_path) {
      if (!con->defer_http_response()) m.held.push_back(hdl);
      return;
    }
    const auto it = m.files.find(path);
    if (it == m.files.end() || con->get_request().get_method() != "GET") {
      con->set_status(websocketpp::http::status_code::not_found);
      con->set_body("not found: " + path + "\n");
      con->append_header("Content-Type", "text/plain; charset=utf-8");
      return;
    }
    con->set_status(websocketpp::http::status_code::ok);
    con->set_body(it->second.body);
    con->append_header("Content-Type", it->second.type);
    con->append_header("Cache-Control", "no-store");
  });
  m.server.set_open_handler([&m](Hdl hdl) {
    m.connections.insert(hdl);
    m.open.fetch_add(1, std::memory_order_relaxed);
    m.total.fetch_add(1, std::memory_order_relaxed);
    websocketpp::lib::error_code ec;
    Server::connection_ptr con = m.server.get_con_from_hdl(hdl, ec);
    if (ec) return;
    for (std::size_t c = 0; c < kChannels; ++c) {
      if (m.current[c]) (void)con->send(m.current[c]);
    }
  });
  const auto closed = [&m](Hdl hdl) {
    if (m.connections.erase(hdl) > 0) m.open.fetch_sub(1, std::memory_order_relaxed);
  };
  m.server.set_close_handler(closed);
  m.server.set_fail_handler(closed);
  m.server.set_message_handler([&m](Hdl, Server::message_ptr msg) {
    if (m.options.on_message && msg->get_opcode() == websocketpp::frame::opcode::text &&
        m.options.on_message(msg->get_payload())) {
      m.release_holds();
    }
  });

  websocketpp::lib::error_code ec;
  const auto address = asio::ip::make_address(m.options.bind, ec);
  if (ec) {
    throw std::runtime_error("hapticd-view: --bind '" + m.options.bind +
                             "': not an IP address: " + ec.message());
  }
  m.server.listen(asio::ip::tcp::endpoint(address, m.options.port), ec);
  if (ec) {
    throw std::runtime_error("hapticd-view: cannot listen on " + m.options.bind + ":" +
                             std::to_string(m.options.port) + ": " + ec.message());
  }
  m.server.start_accept(ec);
  if (ec) throw std::runtime_error("hapticd-view: cannot accept: " + ec.message());
}

WebServer::~WebServer() {
  stop();
}

void WebServer::start() {
  Impl& m = *impl_;
  if (m.started) return;
  m.started = true;
  m.on_sent = &on_sent;
  m.thread = std::thread([&m] {
    try {
      m.server.run();
    } catch (const std::exception&) {
      // A failure inside asio ends the server; the DDS side goes on, the browsers reconnect.
    }
  });
}

void WebServer::stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  asio::post(m.server.get_io_service(), [&m] {
    websocketpp::lib::error_code ec;
    m.server.stop_listening(ec);
    m.release_holds();
    for (const auto& hdl : m.connections) {
      m.server.close(hdl, websocketpp::close::status::going_away, "hapticd-view stops", ec);
    }
    m.server.stop();
  });
  m.thread.join();
}

std::uint16_t WebServer::port() const noexcept {
  websocketpp::lib::error_code ec;
  const auto ep = impl_->server.get_local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void WebServer::send(Channel channel, std::string text, std::int64_t tag) {
  Impl& m = *impl_;
  const auto c = static_cast<std::size_t>(channel);
  bool post = false;
  {
    std::lock_guard<std::mutex> lock(m.pending_mutex);
    m.pending[c] = std::move(text);
    if (!m.has_pending[c]) m.pending_since[c] = steady_ns();
    m.pending_tag[c] = tag;
    m.has_pending[c] = true;
    post = !m.flush_posted;
    m.flush_posted = true;
  }
  if (post) asio::post(m.server.get_io_service(), [&m] { m.flush(); });
}

WebServerStats WebServer::stats() const noexcept {
  const Impl& m = *impl_;
  return {m.open.load(std::memory_order_relaxed), m.total.load(std::memory_order_relaxed),
          m.sent.load(std::memory_order_relaxed), m.dropped.load(std::memory_order_relaxed),
          m.http.load(std::memory_order_relaxed)};
}

}  // namespace hapticd::view
