#include "pivotal/io/web_server.h"

#include <openssl/rand.h>

#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

namespace pivotal::io {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxIncomingMessageBytes = 4096;
constexpr auto kHttpTimeout = std::chrono::seconds(10);

std::string randomToken() {
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof bytes) != 1) throw std::runtime_error("no random bytes for the page's token");
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (const unsigned char b : bytes) {
    out += hex[b >> 4];
    out += hex[b & 15];
  }
  return out;
}

/// The value of `key` in a list of `key=value` items split at `separator`
/// (a query `a=1&token=x`, a Cookie header `a=1; name=x`), undecoded.
std::optional<std::string> listValue(beast::string_view list, beast::string_view key, char separator) {
  while (!list.empty()) {
    while (!list.empty() && list.front() == ' ') list.remove_prefix(1);
    const std::size_t end = list.find(separator);
    const beast::string_view item = list.substr(0, end);
    if (item.size() > key.size() && item.substr(0, key.size()) == key && item[key.size()] == '=')
      return std::string(item.substr(key.size() + 1));
    if (end == beast::string_view::npos) break;
    list.remove_prefix(end + 1);
  }
  return std::nullopt;
}

bool sameSecret(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

bool isLoopbackAddress(const std::string& ipv4) { return ipv4.rfind("127.", 0) == 0; }

namespace web_detail {

class WsSession;

// Everything of a server; WebServer::Impl is this, so that the sessions
// below can name it.
struct Core {
  // Declared first so that it is destroyed last: the handlers it still holds
  // own sessions whose sockets belong to it.
  net::io_context ioc{1};
  WebServerOptions options;
  std::map<std::string, WebAsset> assets;
  tcp::acceptor acceptor{ioc};
  net::steady_timer timer{ioc};
  std::thread thread;
  int port = 0;
  std::string token;
  bool loopback = true;

  // Shared with the callers of publishState().
  std::mutex mutex;
  std::shared_ptr<const std::string> newest;
  std::uint64_t newest_seq = 0;
  std::atomic<std::uint64_t> caught_up_seq{0};  ///< every page has taken this state
  std::atomic<bool> finished{false};

  std::atomic<std::int64_t> published{0}, sent{0}, skipped{0}, oversized{0}, requests{0}, refused{0}, accepted{0},
      dropped{0};
  std::atomic<int> open_clients{0};

  // The server thread's own.
  std::vector<std::shared_ptr<WsSession>> sessions;

  void log(const std::string& line) const {
    if (options.log) options.log(line);
  }
  void accept();
  void tick();
  [[nodiscard]] Clock::duration period() const {
    const double hz = options.max_rate_hz > 0 ? options.max_rate_hz : 30.0;
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  }
  /// Cookies are kept per host, not per port: one name per server.
  [[nodiscard]] std::string cookieName() const { return "pivotal_token_" + std::to_string(port); }
  [[nodiscard]] bool hostAllowed(beast::string_view host) const {
    if (!loopback) return true;
    const std::string p = ":" + std::to_string(port);
    const std::string h(host);
    return h == "127.0.0.1" + p || h == "localhost" + p || h == "[::1]" + p || h == options.listen.address + p;
  }
};

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(Core& server, tcp::socket socket, std::string peer)
      : server_(server), ws_(std::move(socket)), peer_(std::move(peer)) {}

  void accept(const http::request<http::empty_body>& request) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(kMaxIncomingMessageBytes);
    ws_.text(true);
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closed_) {
        self->closed_ = true;
        return;
      }
      self->open_ = true;
      ++self->server_.accepted;
      ++self->server_.open_clients;
      self->server_.log("page connected from " + self->peer_);
      self->read();
    });
  }

  [[nodiscard]] bool open() const { return open_ && !closed_ && !closing_; }
  [[nodiscard]] bool closed() const { return closed_; }
  [[nodiscard]] bool writing() const { return writing_; }
  [[nodiscard]] std::uint64_t sentSeq() const { return sent_seq_; }
  [[nodiscard]] Clock::time_point writeStarted() const { return write_started_; }

  void send(std::shared_ptr<const std::string> message, std::uint64_t seq) {
    if (sent_seq_ != 0 && seq > sent_seq_ + 1) server_.skipped += static_cast<std::int64_t>(seq - sent_seq_ - 1);
    writing_ = true;
    write_started_ = Clock::now();
    message_ = std::move(message);
    ws_.async_write(net::buffer(*message_), [self = shared_from_this(), seq](beast::error_code ec, std::size_t) {
      self->writing_ = false;
      self->message_.reset();
      if (ec) {
        self->end("write failed: " + ec.message());
        return;
      }
      self->sent_seq_ = seq;
      ++self->server_.sent;
    });
  }

  /// Closes the socket at once (pending operations end with an error);
  /// `dropped`: counted and logged as a dropped page.
  void end(const std::string& why, bool dropped = true) {
    if (closed_) return;
    closed_ = true;
    if (open_) {
      --server_.open_clients;
      if (dropped) {
        ++server_.dropped;
        server_.log("page " + peer_ + " dropped: " + why);
      }
    }
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

  /// A WebSocket close handshake, bounded by the stream's timeouts; a page
  /// still in its handshake or in a write is closed at once (the stream takes
  /// one write at a time).
  void close() {
    if (closed_ || closing_) return;
    if (!open_ || writing_) {
      end("closing", false);
      return;
    }
    closing_ = true;
    ws_.async_close(websocket::close_code::normal,
                    [self = shared_from_this()](beast::error_code) { self->end("", false); });
  }

 private:
  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      if (ec) {
        if (ec == websocket::error::closed) self->server_.log("page " + self->peer_ + " closed");
        self->end(ec.message(), ec != websocket::error::closed);
        return;
      }
      self->in_.consume(n);  // a page sends nothing pivotal uses
      self->read();
    });
  }

  Core& server_;
  websocket::stream<beast::tcp_stream> ws_;
  std::string peer_;
  beast::flat_buffer in_;
  std::shared_ptr<const std::string> message_;
  bool open_ = false;
  bool closed_ = false;
  bool closing_ = false;
  bool writing_ = false;
  std::uint64_t sent_seq_ = 0;
  Clock::time_point write_started_;
};

namespace {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Core& server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}

  void read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(server_.options.max_header_bytes));
    parser_->body_limit(0);
    stream_.expires_after(kHttpTimeout);
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->onRead(ec); });
  }

 private:
  void onRead(beast::error_code ec) {
    if (ec == http::error::header_limit) {
      respond(http::status::request_header_fields_too_large, "request headers too large\n", false);
      return;
    }
    if (ec) {
      shutdown();
      return;
    }
    const http::request<http::empty_body>& req = parser_->get();
    const beast::string_view target = req.target();
    if (target.size() > server_.options.max_target_bytes) {
      respond(http::status::uri_too_long, "URL too long\n", false);
      return;
    }
    const std::size_t question = target.find('?');
    const beast::string_view path = target.substr(0, question);
    const beast::string_view query =
        question == beast::string_view::npos ? beast::string_view() : target.substr(question + 1);
    if (!server_.hostAllowed(req[http::field::host])) {
      respond(http::status::forbidden, "host not allowed\n", false);
      return;
    }
    // The token comes in the query (the printed address) or, for the page's
    // own assets, in the cookie the page got with it.
    bool set_cookie = false;
    if (!server_.token.empty()) {
      const std::optional<std::string> given = listValue(query, "token", '&');
      const std::optional<std::string> cookie = listValue(req[http::field::cookie], server_.cookieName(), ';');
      set_cookie = given && sameSecret(*given, server_.token);
      if (!set_cookie && !(cookie && sameSecret(*cookie, server_.token))) {
        respond(http::status::forbidden, "token required: use the address pivotal printed\n", false);
        return;
      }
    }
    if (req.method() != http::verb::get) {
      respond(http::status::method_not_allowed, "only GET\n", false);
      return;
    }
    if (path == "/ws") {
      upgrade(req);
      return;
    }
    const auto asset = server_.assets.find(std::string(path));
    if (asset == server_.assets.end()) {
      respond(http::status::not_found, "not found\n", req.keep_alive());
      return;
    }
    ++server_.requests;
    auto res = std::make_shared<http::response<http::string_body>>(http::status::ok, req.version());
    headers(*res);
    res->set(http::field::content_type, asset->second.content_type);
    if (set_cookie)
      res->set(http::field::set_cookie,
               server_.cookieName() + "=" + server_.token + "; Path=/; HttpOnly; SameSite=Strict");
    res->body() = asset->second.body;
    res->prepare_payload();
    res->keep_alive(req.keep_alive());
    write(std::move(res));
  }

  void upgrade(const http::request<http::empty_body>& req) {
    if (!websocket::is_upgrade(req)) {
      respond(http::status::bad_request, "WebSocket only\n", false);
      return;
    }
    const std::string origin(req[http::field::origin]);
    if (origin.empty() || origin != "http://" + std::string(req[http::field::host])) {
      server_.log("page refused: Origin '" + origin + "' is not this server");
      respond(http::status::forbidden, "origin not allowed\n", false);
      return;
    }
    if (server_.open_clients.load() >= server_.options.max_clients) {
      respond(http::status::service_unavailable, "too many pages\n", false);
      return;
    }
    ++server_.requests;
    beast::error_code ec;
    const tcp::endpoint peer = stream_.socket().remote_endpoint(ec);
    auto session = std::make_shared<WsSession>(
        server_, stream_.release_socket(), ec ? "?" : peer.address().to_string() + ":" + std::to_string(peer.port()));
    server_.sessions.push_back(session);
    session->accept(req);
  }

  static void headers(http::response<http::string_body>& res) {
    res.set(http::field::server, "pivotal");
    res.set(http::field::cache_control, "no-store");
    res.set("X-Content-Type-Options", "nosniff");
    res.set("Referrer-Policy", "no-referrer");
  }

  void respond(http::status status, const char* text, bool keep_alive) {
    ++server_.requests;
    ++server_.refused;
    auto res = std::make_shared<http::response<http::string_body>>(status, 11);
    headers(*res);
    res->set(http::field::content_type, "text/plain; charset=utf-8");
    res->body() = text;
    res->prepare_payload();
    res->keep_alive(keep_alive);
    write(std::move(res));
  }

  void write(std::shared_ptr<http::response<http::string_body>> res) {
    stream_.expires_after(kHttpTimeout);
    const bool keep = res->keep_alive();
    http::async_write(stream_, *res, [self = shared_from_this(), res, keep](beast::error_code ec, std::size_t) {
      if (ec || !keep) {
        self->shutdown();
        return;
      }
      self->read();
    });
  }

  // Half-closes, then reads (and discards) what the client still sends for
  // at most a second: closing a socket with unread bytes would reset the
  // connection before the client read the answer (a 431 for a long header).
  void shutdown() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.expires_after(std::chrono::seconds(1));
    drain();
  }
  void drain() {
    drain_.resize(4096);
    stream_.async_read_some(net::buffer(drain_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->stream_.close();
        return;
      }
      self->drain();
    });
  }

  Core& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> parser_;
  std::vector<char> drain_;
};

}  // namespace

void Core::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) return;  // closed by finish()
    std::make_shared<HttpSession>(*this, std::move(socket))->read();
    accept();
  });
}

void Core::tick() {
  std::shared_ptr<const std::string> message;
  std::uint64_t seq = 0;
  {
    std::lock_guard<std::mutex> lock(mutex);
    message = newest;
    seq = newest_seq;
  }
  const Clock::time_point now = Clock::now();
  const auto stall = std::chrono::milliseconds(options.stall_timeout_ms);
  bool caught_up = true;
  for (const std::shared_ptr<WsSession>& s : sessions) {
    if (!s->open()) continue;
    if (s->writing()) {
      if (now - s->writeStarted() > stall)
        s->end("took nothing for " + std::to_string(options.stall_timeout_ms) + " ms");
      else
        caught_up = false;
      continue;
    }
    if (message && seq > s->sentSeq()) {
      s->send(message, seq);
      caught_up = false;
    }
  }
  sessions.erase(std::remove_if(sessions.begin(), sessions.end(), [](const auto& s) { return s->closed(); }),
                 sessions.end());
  if (caught_up) caught_up_seq.store(seq);
  timer.expires_after(period());
  timer.async_wait([this](beast::error_code ec) {
    if (!ec) tick();
  });
}

}  // namespace web_detail

struct WebServer::Impl : web_detail::Core {};

WebServer::WebServer(WebServerOptions options) : impl_(std::make_shared<Impl>()) {
  Impl& m = *impl_;
  m.options = std::move(options);
  for (WebAsset& a : m.options.assets) m.assets[a.path] = std::move(a);
  m.options.assets.clear();
  m.loopback = isLoopbackAddress(m.options.listen.address);
  m.token = m.options.token;
  if (m.token.empty() && !m.loopback) m.token = randomToken();
  beast::error_code ec;
  const net::ip::address addr = net::ip::make_address(m.options.listen.address, ec);
  if (ec) throw std::runtime_error("'" + m.options.listen.address + "' is not an IP address");
  const tcp::endpoint endpoint(addr, static_cast<unsigned short>(m.options.listen.port));
  const auto fail = [&](const char* what) {
    throw std::runtime_error(std::string("cannot ") + what + " " + m.options.listen.address + ":" +
                             std::to_string(m.options.listen.port) + ": " + ec.message());
  };
  m.acceptor.open(endpoint.protocol(), ec);
  if (ec) fail("open");
  m.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  m.acceptor.bind(endpoint, ec);
  if (ec) fail("listen on");
  m.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) fail("listen on");
  m.port = m.acceptor.local_endpoint().port();
  m.accept();
  m.tick();
  m.thread = std::thread([&m] { m.ioc.run(); });
}

WebServer::~WebServer() { finish(0); }

int WebServer::port() const { return impl_->port; }
std::string WebServer::address() const { return impl_->options.listen.address; }
std::string WebServer::token() const { return impl_->token; }
std::string WebServer::url() const {
  return "http://" + address() + ":" + std::to_string(port()) + "/" + (token().empty() ? "" : "?token=" + token());
}

void WebServer::publishState(std::string json) {
  Impl& m = *impl_;
  ++m.published;
  if (json.size() > m.options.max_state_bytes) {
    ++m.oversized;
    return;
  }
  auto message = std::make_shared<const std::string>(std::move(json));
  std::lock_guard<std::mutex> lock(m.mutex);
  m.newest = std::move(message);
  ++m.newest_seq;
}

int WebServer::clients() const { return impl_->open_clients.load(); }

WebServerStats WebServer::stats() const {
  const Impl& m = *impl_;
  return {m.published.load(), m.sent.load(),    m.skipped.load(),  m.oversized.load(),
          m.requests.load(),  m.refused.load(), m.accepted.load(), m.dropped.load()};
}

void WebServer::finish(int flush_ms) {
  Impl& m = *impl_;
  if (m.finished.exchange(true)) return;
  std::uint64_t seq = 0;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    seq = m.newest_seq;
  }
  net::post(m.ioc, [&m] {
    beast::error_code ignored;
    m.acceptor.close(ignored);
  });
  const auto poll = [](const Clock::time_point until, const auto& done) {
    while (Clock::now() < until && !done()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  };
  poll(Clock::now() + std::chrono::milliseconds(flush_ms), [&] { return m.caught_up_seq.load() >= seq; });
  net::post(m.ioc, [&m] {
    for (const auto& s : m.sessions) s->close();
  });
  poll(Clock::now() + std::chrono::milliseconds(std::min(flush_ms, 200)), [&] { return m.open_clients.load() == 0; });
  // Then every socket is closed, so that no page waits for the end of the
  // close handshake.
  std::atomic<bool> closed{false};
  net::post(m.ioc, [&m, &closed] {
    for (const auto& s : m.sessions) s->end("", false);
    closed = true;
  });
  poll(Clock::now() + std::chrono::milliseconds(200), [&] { return closed.load(); });
  m.ioc.stop();
  if (m.thread.joinable()) m.thread.join();
}

}  // namespace pivotal::io
