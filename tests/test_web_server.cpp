// The server of `--serve` (io::WebServer) against a Boost.Beast client on
// 127.0.0.1: only its own assets, 404/414/431 for anything else, the token
// beyond loopback, the WebSocket's Origin and Host checks, bounded messages,
// and a page that stops reading never holding up publishState() or the
// other pages. No assertion on wall time: slow machines (and the
// sanitizers) only make the bounded rates easier to meet.
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "pivotal/io/web_server.h"
#include "web_test_client.h"

namespace pivotal::test {
namespace {

io::WebServerOptions options(const std::string& listen = "127.0.0.1:0") {
  io::WebServerOptions o;
  o.listen = io::parsePublishAddress(listen);
  o.assets = {{"/", "text/html; charset=utf-8", "<html>page</html>"},
              {"/app.js", "application/javascript", "console.log(1);"}};
  return o;
}

std::string originOf(int port) { return "http://" + hostOf(port); }

struct Reply {
  int status = -1;
  std::string body;
};

Reply get(int port, const std::string& target, const std::string& host = "", http::verb verb = http::verb::get,
          const std::string& upgrade_origin = "", const std::string& cookie = "") {
  net::io_context ioc;
  tcp::socket s(ioc);
  s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
  http::request<http::empty_body> req(verb, target, 11);
  req.set(http::field::host, host.empty() ? hostOf(port) : host);
  if (!cookie.empty()) req.set(http::field::cookie, cookie);
  if (!upgrade_origin.empty()) {  // a WebSocket handshake, to see its status
    req.set(http::field::connection, "Upgrade");
    req.set(http::field::upgrade, "websocket");
    req.set(http::field::sec_websocket_version, "13");
    req.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
    if (upgrade_origin != "-") req.set(http::field::origin, upgrade_origin);
  }
  http::write(s, req);
  beast::flat_buffer b;
  http::response<http::string_body> res;
  beast::error_code ec;
  http::read(s, b, res, ec);
  if (ec) return {};
  return {static_cast<int>(res.result_int()), res.body()};
}

std::string state(int seq, std::size_t padding = 0) {
  return nlohmann::json{{"seq", seq}, {"pad", std::string(padding, 'x')}}.dump();
}

/// Reads until the state with `seq` arrives (or the stream ends); returns how many came.
int readUntil(WsClient& c, int seq) {
  for (int n = 1; n < 100000; ++n) {
    const std::optional<std::string> m = readMessage(c);
    if (!m) return -n;
    if (nlohmann::json::parse(*m)["seq"] == seq) return n;
  }
  return -1;
}

TEST(WebServer, ServesItsAssetsAndNothingElse) {
  io::WebServer server(options());
  EXPECT_TRUE(server.token().empty());
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()) + "/");
  const Reply page = get(server.port(), "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.body, "<html>page</html>");
  EXPECT_EQ(get(server.port(), "/app.js").status, 200);
  EXPECT_EQ(get(server.port(), "/?x=1").status, 200);
  for (const char* bad : {"/../etc/passwd", "/..%2Fetc%2Fpasswd", "/%2e%2e/etc/passwd", "/app.js/..", "/a%2Fb",
                          "//app.js", "/APP.JS", "/etc/passwd", "/nothing", "../app.js", "/app.js%00"}) {
    const Reply r = get(server.port(), bad);
    EXPECT_EQ(r.status, 404) << bad;
    EXPECT_EQ(r.body.find("root"), std::string::npos) << bad;
  }
  EXPECT_EQ(get(server.port(), "/" + std::string(2000, 'a')).status, 414);
  EXPECT_EQ(get(server.port(), "/?" + std::string(2000, 'a')).status, 414);
  EXPECT_EQ(get(server.port(), "/" + std::string(20000, 'a')).status, 431);
  EXPECT_EQ(get(server.port(), "/", "", http::verb::post).status, 405);
  EXPECT_EQ(get(server.port(), "/ws").status, 400);  // not an upgrade
  // A loopback server answers loopback host names only (DNS rebinding).
  EXPECT_EQ(get(server.port(), "/", "localhost:" + std::to_string(server.port())).status, 200);
  EXPECT_EQ(get(server.port(), "/", "attacker.example:" + std::to_string(server.port())).status, 403);
  EXPECT_GE(server.stats().refused, 15);
}

TEST(WebServer, BeyondLoopbackEveryRequestNeedsTheToken) {
  io::WebServer server(options("0.0.0.0:0"));
  const std::string token = server.token();
  ASSERT_EQ(token.size(), 32U);
  EXPECT_NE(server.url().find("?token=" + token), std::string::npos);
  EXPECT_NE(io::WebServer(options("0.0.0.0:0")).token(), token);  // random each time
  EXPECT_EQ(get(server.port(), "/").status, 403);
  EXPECT_EQ(get(server.port(), "/?token=").status, 403);
  EXPECT_EQ(get(server.port(), "/?token=" + std::string(32, '0')).status, 403);
  EXPECT_EQ(get(server.port(), "/?token=" + token.substr(0, 31)).status, 403);
  EXPECT_EQ(get(server.port(), "/?token=" + token).status, 200);
  EXPECT_EQ(get(server.port(), "/app.js?token=" + token).status, 200);
  EXPECT_EQ(get(server.port(), "/nothing?token=" + token).status, 404);
  // The page's own assets load with the cookie its first answer set.
  const std::string cookie = "pivotal_token_" + std::to_string(server.port());
  EXPECT_EQ(get(server.port(), "/app.js", "", http::verb::get, "", cookie + "=" + token).status, 200);
  EXPECT_EQ(get(server.port(), "/app.js", "", http::verb::get, "", "a=1; " + cookie + "=" + token).status, 200);
  EXPECT_EQ(get(server.port(), "/app.js", "", http::verb::get, "", cookie + "=" + std::string(32, '0')).status, 403);
  EXPECT_EQ(get(server.port(), "/app.js", "", http::verb::get, "", "pivotal_token_1=" + token).status, 403);
  EXPECT_FALSE(openWs(server.port(), "/ws", originOf(server.port()))->open);
  EXPECT_FALSE(openWs(server.port(), "/ws?token=bad", originOf(server.port()))->open);
  EXPECT_EQ(get(server.port(), "/ws?token=bad", "", http::verb::get, originOf(server.port())).status, 403);
  EXPECT_EQ(get(server.port(), "/ws?token=" + token, "", http::verb::get, originOf(server.port())).status, 101);
  EXPECT_TRUE(openWs(server.port(), "/ws?token=" + token, originOf(server.port()))->open);
}

TEST(WebServer, WebSocketChecksItsOrigin) {
  io::WebServer server(options());
  const int port = server.port();
  for (const std::string& origin : {std::string(), std::string("http://attacker.example"), std::string("null"),
                                    "http://127.0.0.1:" + std::to_string(port + 1), "https://" + hostOf(port)}) {
    EXPECT_FALSE(openWs(port, "/ws", origin)->open) << origin;
    EXPECT_EQ(get(port, "/ws", "", http::verb::get, origin.empty() ? "-" : origin).status, 403) << origin;
  }
  // Origin and Host agree, but the Host is not a loopback name (DNS rebinding).
  const std::string rebound = "attacker.example:" + std::to_string(port);
  EXPECT_FALSE(openWs(port, "/ws", "http://" + rebound, rebound)->open);
  EXPECT_TRUE(openWs(port, "/ws", originOf(port))->open);
  const std::string local = "localhost:" + std::to_string(port);
  EXPECT_TRUE(openWs(port, "/ws", "http://" + local, local)->open);
}

TEST(WebServer, SendsTheNewestStateAtABoundedRate) {
  io::WebServer server(options());
  const auto c = openWs(server.port(), "/ws", originOf(server.port()));
  ASSERT_TRUE(c->open);
  const auto started = std::chrono::steady_clock::now();
  constexpr int kStates = 2000;
  for (int i = 0; i < kStates; ++i) {
    server.publishState(state(i));
    if (i % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const int received = readUntil(*c, kStates - 1);
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ASSERT_GT(received, 0) << "the last state never came";
  // Coalesced: at most about 30 a second, never one per publish.
  EXPECT_LE(received, 30.0 * elapsed_s + 3.0);
  EXPECT_LT(received, kStates);
  EXPECT_GT(server.stats().skipped, 0);
  EXPECT_EQ(server.stats().published, kStates);
}

TEST(WebServer, APageThatStopsReadingHoldsUpNeitherPublishingNorOtherPages) {
  io::WebServerOptions o = options();
  o.stall_timeout_ms = 300;
  io::WebServer server(o);
  const auto stuck = openWs(server.port(), "/ws", originOf(server.port()));  // never reads
  const auto reader = openWs(server.port(), "/ws", originOf(server.port()));
  ASSERT_TRUE(stuck->open && reader->open);
  int received = 0;
  std::thread reading([&] { received = readUntil(*reader, -1); });
  // Large states fill the stuck page's socket; publishing goes on regardless
  // and the stuck page is dropped once it took nothing for 300 ms.
  int i = 0;
  for (; i < 100000 && server.stats().clients_dropped == 0; ++i) {
    server.publishState(state(i, 256 * 1024));
    if (i % 10 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  server.publishState(state(-1));
  reading.join();
  EXPECT_EQ(server.stats().clients_dropped, 1) << "after " << i << " states";
  EXPECT_GT(received, 0) << "the reading page did not get the newest state";
  EXPECT_EQ(server.clients(), 1);
  EXPECT_EQ(server.stats().published, i + 1);
  EXPECT_GT(server.stats().skipped, 0);
}

TEST(WebServer, MessagesAreBoundedBothWays) {
  io::WebServerOptions o = options();
  o.max_state_bytes = 1000;
  io::WebServer server(o);
  const auto c = openWs(server.port(), "/ws", originOf(server.port()));
  ASSERT_TRUE(c->open);
  server.publishState(state(1, 2000));  // too large: counted, not sent
  server.publishState(state(2));
  const std::optional<std::string> m = readMessage(*c);
  ASSERT_TRUE(m);
  EXPECT_EQ(nlohmann::json::parse(*m)["seq"], 2);
  EXPECT_EQ(server.stats().oversized, 1);
  // A page that sends more than 4 kB is closed.
  c->ws.write(net::buffer(std::string(10000, 'y')));
  EXPECT_FALSE(readMessage(*c));
  for (int k = 0; k < 200 && server.clients() > 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server.clients(), 0);
}

TEST(WebServer, FinishDeliversTheLastStateThenCloses) {
  io::WebServer server(options());
  const auto c = openWs(server.port(), "/ws", originOf(server.port()));
  ASSERT_TRUE(c->open);
  server.publishState(state(41));
  server.finish(2000);
  const std::optional<std::string> m = readMessage(*c);
  ASSERT_TRUE(m);
  EXPECT_EQ(nlohmann::json::parse(*m)["seq"], 41);
  EXPECT_FALSE(readMessage(*c));  // closed
  server.finish();                // idempotent
}

TEST(WebServer, RefusesAnAddressItCannotBind) {
  io::WebServer first(options());
  EXPECT_THROW(io::WebServer(options("127.0.0.1:" + std::to_string(first.port()))), std::runtime_error);
}

}  // namespace
}  // namespace pivotal::test
