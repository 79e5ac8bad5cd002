#pragma once
// Beast networking: the listener, one HttpSession per connection, and a WebsocketSession per
// job stream. Each connection runs on its own strand; geometry work goes to the App's pool.

#include <deque>
#include <memory>
#include <optional>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "app.h"
#include "jobs.h"
#include "routes.h"

namespace polymorph::server {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;
using tcp = boost::asio::ip::tcp;

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  /// Binds and listens. \throw boost::system::system_error when the address is taken.
  Listener(net::io_context& ioc, const tcp::endpoint& endpoint, App& app);
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  void run();
  void stop();

 private:
  void do_accept();
  void on_accept(beast::error_code ec, tcp::socket socket);
  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  App& app_;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, App& app);
  void run();

 private:
  void do_read();
  void on_read(beast::error_code ec, std::size_t bytes);
  void send(HttpResponse res);
  void on_write(bool close, beast::error_code ec, std::size_t bytes);
  void do_close();
  void log(unsigned status);

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  App& app_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<HttpResponse> res_;
  std::string client_;
  std::string method_, target_;
  double t0_ = 0;
};

class WebsocketSession : public StreamSink, public std::enable_shared_from_this<WebsocketSession> {
 public:
  /// `follow`: stay open after `done` for the revisions of trajectory updates.
  WebsocketSession(tcp::socket&& socket, App& app, std::string job_id, bool follow = false);
  ~WebsocketSession() override;
  void run(HttpRequest req);

  void send_text(std::string json) override;
  void send_binary(std::shared_ptr<const std::string> bytes) override;
  void finish() override;

 private:
  struct Message {
    std::shared_ptr<const std::string> data;
    bool binary = false;
  };
  void on_accept(beast::error_code ec);
  void enqueue(Message m);
  void do_write();
  void on_write(beast::error_code ec, std::size_t bytes);
  void do_read();
  void on_read(beast::error_code ec, std::size_t bytes);
  void do_close();

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  App& app_;
  std::string job_id_;
  bool follow_ = false;
  HttpRequest req_;
  std::deque<Message> queue_;
  size_t queued_bytes_ = 0;  ///< bytes in queue_ (capped by cfg.ws_queue_limit)
  websocket::close_reason close_reason_{websocket::close_code::normal};
  bool writing_ = false, finishing_ = false, closed_ = false, accepted_ = false, overflowed_ = false;
};

}  // namespace polymorph::server
