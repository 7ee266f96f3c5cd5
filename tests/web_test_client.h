#pragma once
// A page's side of io::WebServer for the tests and the benchmark: a
// Boost.Beast WebSocket client on 127.0.0.1 with bounded reads.

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <memory>
#include <optional>
#include <string>

namespace pivotal::test {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

inline std::string hostOf(int port) { return "127.0.0.1:" + std::to_string(port); }

struct WsClient {
  net::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  bool open = false;
};

inline std::unique_ptr<WsClient> openWs(int port, const std::string& target, const std::string& origin,
                                        const std::string& host = "") {
  auto c = std::make_unique<WsClient>();
  c->ws.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
  c->ws.set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
    if (!origin.empty()) r.set(http::field::origin, origin);
  }));
  beast::error_code ec;
  c->ws.handshake(host.empty() ? hostOf(port) : host, target, ec);
  c->open = !ec;
  return c;
}

/// The next message, or nothing (closed, or none within `timeout`).
inline std::optional<std::string> readMessage(WsClient& c,
                                              std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  beast::flat_buffer b;
  beast::error_code result;
  bool done = false;
  c.ws.async_read(b, [&](beast::error_code ec, std::size_t) {
    result = ec;
    done = true;
  });
  c.ioc.restart();
  c.ioc.run_for(timeout);
  if (!done) {
    beast::error_code ignored;
    c.ws.next_layer().close(ignored);
    c.ioc.restart();
    c.ioc.run();
    return std::nullopt;
  }
  if (result) return std::nullopt;
  return beast::buffers_to_string(b.data());
}

}  // namespace pivotal::test
