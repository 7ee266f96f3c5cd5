#pragma once
// pivotal's page in the browser (`--serve [ADDR:]PORT`): an HTTP server for a
// fixed table of assets (the page, its script, three.js, the mesh) and a
// WebSocket that pushes the newest live state (JSON) to every page.
//
// Send policy: the capture never waits on a page. publishState() only stores
// the newest state under a short lock; the server's own thread sends it to
// each page at most `max_rate_hz` times a second. A page whose previous
// message is still being written is skipped (it receives the newest state once
// it has taken the last one, never a backlog); one that takes nothing for
// `stall_timeout_ms` is dropped.
//
// Safety: 127.0.0.1 unless another address is asked for, and then every
// request must carry `?token=` with the random token url() shows (or the
// cookie, HttpOnly and SameSite=Strict, that a request with it got, so that
// the page's own scripts load). Only the
// asset table is served, by exact path (no file is ever read from disk): any
// other path (`..`, `%2F`, ...) is 404, a target longer than
// `max_target_bytes` is 414 and headers beyond `max_header_bytes` 431. The
// WebSocket (`/ws`) requires an Origin equal to `http://` + the Host it was
// asked on; a loopback server also requires that Host to be a loopback name
// (against DNS rebinding). Incoming WebSocket messages are capped at 4 kB,
// outgoing states at `max_state_bytes` (a larger one is counted, not sent).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/igtl_publisher.h"

namespace pivotal::io {

/// One file the server answers with.
struct WebAsset {
  std::string path;          ///< exact request path, e.g. "/" or "/three.min.js"
  std::string content_type;  ///< e.g. "text/html; charset=utf-8"
  std::string body;
};

struct WebServerOptions {
  PublishAddress listen;  ///< parsePublishAddress("[ADDR:]PORT"); port 0 picks a free one
  std::vector<WebAsset> assets;
  double max_rate_hz = 30.0;              ///< [1/s] states sent to one page at most this often
  std::size_t max_state_bytes = 4 << 20;  ///< a larger state is not sent (counted in stats().oversized)
  std::size_t max_target_bytes = 1024;    ///< a longer request target is answered 414
  std::size_t max_header_bytes = 8192;    ///< larger request headers are answered 431
  int stall_timeout_ms = 2000;            ///< a page that takes no message for this long is dropped
  int max_clients = 8;                    ///< further WebSockets are refused (503)
  /// Required in every request's query (`?token=...`) or cookie when not empty. Left
  /// empty, a random one is made when `listen` is not a loopback address.
  std::string token;
  /// Called from the server's thread with one line about a page
  /// (connected, dropped and why). Empty: silent.
  std::function<void(const std::string&)> log;
};

struct WebServerStats {
  std::int64_t published = 0;  ///< states handed to publishState()
  std::int64_t sent = 0;       ///< states written whole to a page (summed over pages)
  std::int64_t skipped = 0;    ///< states a page never received because a newer one came first (summed)
  std::int64_t oversized = 0;  ///< states larger than max_state_bytes, not sent
  std::int64_t requests = 0;   ///< HTTP requests answered (any status)
  std::int64_t refused = 0;    ///< of those, answered 403/404/405/414/431/503
  std::int64_t clients_accepted = 0;
  std::int64_t clients_dropped = 0;  ///< stalled, sent too much, or lost (not: closed by the page)
};

/// True for 127.0.0.0/8.
bool isLoopbackAddress(const std::string& ipv4);

class WebServer {
 public:
  /// Binds and starts listening now. Throws std::runtime_error when the
  /// address cannot be bound.
  explicit WebServer(WebServerOptions options);
  ~WebServer();  ///< finish(0)
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  [[nodiscard]] int port() const;
  [[nodiscard]] std::string address() const;
  [[nodiscard]] std::string token() const;  ///< empty: none required
  /// The page's address: `http://ADDR:PORT/`, with `?token=...` when one is required.
  [[nodiscard]] std::string url() const;

  /// Stores `json` as the newest state; returns at once (never waits on a page).
  void publishState(std::string json);

  [[nodiscard]] int clients() const;  ///< WebSockets open now
  [[nodiscard]] WebServerStats stats() const;

  /// Lets every page take the newest state for at most `flush_ms`, then
  /// closes every connection and stops the thread. Idempotent.
  void finish(int flush_ms = 1000);

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace pivotal::io
