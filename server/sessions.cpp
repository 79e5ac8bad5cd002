#include "sessions.h"

#include <iostream>

#include "util.h"

namespace polymorph::server {

namespace {
constexpr const char* kServerName = "polymorphd/0.1.0";
}

// --- Listener ---

Listener::Listener(net::io_context& ioc, const tcp::endpoint& endpoint, App& app) : ioc_(ioc), acceptor_(ioc), app_(app) {
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(net::socket_base::max_listen_connections);
}

void Listener::run() { do_accept(); }

void Listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor_.close(ec);
  });
}

void Listener::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
}

void Listener::on_accept(beast::error_code ec, tcp::socket socket) {
  if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
  if (!ec) std::make_shared<HttpSession>(std::move(socket), app_)->run();
  do_accept();
}

// --- HttpSession ---

HttpSession::HttpSession(tcp::socket&& socket, App& app) : stream_(std::move(socket)), app_(app) {
  beast::error_code ec;
  auto ep = stream_.socket().remote_endpoint(ec);
  client_ = ec ? "unknown" : ep.address().to_string();
}

void HttpSession::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
}

void HttpSession::do_read() {
  parser_.emplace();
  parser_->body_limit(app_.cfg.body_limit);
  parser_->header_limit(16 * 1024);
  stream_.expires_after(std::chrono::seconds(app_.cfg.request_timeout_s));
  http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
}

void HttpSession::on_read(beast::error_code ec, std::size_t) {
  t0_ = steady_ms();
  if (ec == http::error::end_of_stream) return do_close();
  if (ec == http::error::body_limit) {
    // The body is larger than allowed: answer 413 and drop the connection (the rest is unread).
    const auto& h = parser_->get();
    method_ = std::string(h.method_string());
    target_ = std::string(h.target());
    auto res = error_response(h.version(), false, 413, "limit_exceeded",
                              "the request body is larger than this server's limit of " + std::to_string(app_.cfg.body_limit) + " bytes",
                              {{"limit", "body"}, {"max", app_.cfg.body_limit}});
    return send(std::move(res));
  }
  if (ec == beast::error::timeout || ec == net::error::operation_aborted || ec == net::error::connection_reset ||
      ec == net::error::eof)
    return do_close();
  if (ec) {
    if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
      method_ = "-";
      target_ = "-";
      return send(error_response(11, false, 400, "parse_error", "malformed HTTP request: " + ec.message()));
    }
    return do_close();
  }
  HttpRequest req = parser_->release();
  method_ = std::string(req.method_string());
  target_ = std::string(req.target());

  if (app_.cfg.role == "worker") {
    // A worker node runs jobs; it answers only what monitoring asks.
    const std::string path = target_.substr(0, target_.find('?'));
    if (path != "/healthz" && path != "/metrics")
      return send(error_response(req.version(), req.keep_alive(),
                                 ServiceError(ServiceCode::kNotFound, "this node only runs jobs (--role worker) and serves /healthz and "
                                                                      "/metrics; send API requests to a node with --role api or all")));
  }
  if (websocket::is_upgrade(req)) {
    std::string job_id;
    bool follow = false;
    if (auto err = check_stream_upgrade(app_, req, job_id, &follow)) {
      err->keep_alive(false);
      return send(std::move(*err));
    }
    log(101);
    app_.metrics.observe_request(method_, 101, steady_ms() - t0_);
    stream_.expires_never();
    std::make_shared<WebsocketSession>(stream_.release_socket(), app_, job_id, follow)->run(std::move(req));
    return;
  }

  Reply reply = handle_request(app_, req, client_);
  if (reply.now) return send(std::move(*reply.now));

  const double queued_at = steady_ms();
  const double limit_ms = app_.cfg.work_timeout_s * 1000.0;
  const unsigned version = req.version();
  const bool keep_alive = req.keep_alive();
  auto self = shared_from_this();
  bool queued = app_.pool.try_submit([self, work = std::move(reply.later), queued_at, limit_ms, version, keep_alive]() {
    HttpResponse res;
    if (steady_ms() - queued_at > limit_ms)
      res = error_response(version, keep_alive, ServiceError(ServiceCode::kTimeout, "the request waited too long for a worker; retry later"));
    else
      res = work();
    net::post(self->stream_.get_executor(), [self, res = std::move(res)]() mutable { self->send(std::move(res)); });
  });
  if (!queued) send(overloaded_response(req));
}

void HttpSession::log(unsigned status) {
  if (!app_.cfg.log) return;
  char ms[32];
  std::snprintf(ms, sizeof ms, "%.1f", steady_ms() - t0_);
  std::string line = now_rfc3339() + " " + method_ + " " + target_.substr(0, target_.find('?')) + " " + std::to_string(status) +
                     " " + ms + "ms client=" + client_ + "\n";
  std::cerr << line << std::flush;
}

void HttpSession::send(HttpResponse res) {
  const unsigned status = res.result_int();
  log(status);
  app_.metrics.observe_request(method_, status, steady_ms() - t0_);
  res_ = std::make_shared<HttpResponse>(std::move(res));
  stream_.expires_after(std::chrono::seconds(app_.cfg.request_timeout_s));
  http::async_write(stream_, *res_,
                    beast::bind_front_handler(&HttpSession::on_write, shared_from_this(), res_->need_eof()));
}

void HttpSession::on_write(bool close, beast::error_code ec, std::size_t) {
  if (ec) return;
  if (close) return do_close();
  res_.reset();
  do_read();
}

void HttpSession::do_close() {
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
}

// --- WebsocketSession ---

WebsocketSession::WebsocketSession(tcp::socket&& socket, App& app, std::string job_id, bool follow)
    : ws_(std::move(socket)), app_(app), job_id_(std::move(job_id)), follow_(follow) {}

WebsocketSession::~WebsocketSession() {
  if (accepted_) app_.metrics.ws_closed();
}

void WebsocketSession::run(HttpRequest req) {
  req_ = std::move(req);
  websocket::stream_base::timeout opt{std::chrono::seconds(app_.cfg.request_timeout_s),
                                      std::chrono::seconds(app_.cfg.ws_idle_timeout_s), true};
  ws_.set_option(opt);
  ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) { res.set(http::field::server, kServerName); }));
  ws_.read_message_max(64 * 1024);
  ws_.async_accept(req_, beast::bind_front_handler(&WebsocketSession::on_accept, shared_from_this()));
}

void WebsocketSession::on_accept(beast::error_code ec) {
  if (ec) return;
  accepted_ = true;
  app_.metrics.ws_opened();
  if (!app_.jobs.subscribe(job_id_, shared_from_this(), follow_)) {
    send_text(nlohmann::json{{"type", "failed"},
                             {"error", {{"code", "not_found"}, {"message", "job " + job_id_ + " not found"}, {"details", nlohmann::json::object()}}}}
                  .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    finish();
  }
  do_read();
}

void WebsocketSession::send_text(std::string json) {
  auto data = std::make_shared<const std::string>(std::move(json));
  net::post(ws_.get_executor(), [self = shared_from_this(), data] { self->enqueue({data, false}); });
}

void WebsocketSession::send_binary(std::shared_ptr<const std::string> bytes) {
  net::post(ws_.get_executor(), [self = shared_from_this(), bytes = std::move(bytes)] { self->enqueue({bytes, true}); });
}

void WebsocketSession::finish() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    self->finishing_ = true;
    if (!self->writing_ && self->queue_.empty()) self->do_close();
  });
}

void WebsocketSession::enqueue(Message m) {
  if (closed_ || overflowed_) return;
  if (queued_bytes_ + m.data->size() > app_.cfg.ws_queue_limit) {
    // The client reads slower than the job produces: drop what waits and close with 1008
    // (proto/stream-frames.md) once the write in flight, if any, is done.
    overflowed_ = true;
    finishing_ = true;
    close_reason_ = websocket::close_reason(websocket::close_code::policy_error, "send queue over " +
                                            std::to_string(app_.cfg.ws_queue_limit) + " bytes: client too slow");
    while (queue_.size() > (writing_ ? 1u : 0u)) {
      queued_bytes_ -= queue_.back().data->size();
      queue_.pop_back();
    }
    if (!writing_) do_close();
    return;
  }
  queued_bytes_ += m.data->size();
  queue_.push_back(std::move(m));
  if (!writing_) do_write();
}

void WebsocketSession::do_write() {
  writing_ = true;
  const Message& m = queue_.front();
  ws_.binary(m.binary);
  ws_.async_write(net::buffer(*m.data), beast::bind_front_handler(&WebsocketSession::on_write, shared_from_this()));
}

void WebsocketSession::on_write(beast::error_code ec, std::size_t) {
  writing_ = false;
  if (ec || (closed_ && !finishing_)) {
    closed_ = true;
    queue_.clear();
    queued_bytes_ = 0;
    return;
  }
  queued_bytes_ -= queue_.front().data->size();
  queue_.pop_front();
  if (!queue_.empty()) return do_write();
  if (finishing_) do_close();
}

void WebsocketSession::do_read() {
  ws_.async_read(buffer_, beast::bind_front_handler(&WebsocketSession::on_read, shared_from_this()));
}

void WebsocketSession::on_read(beast::error_code ec, std::size_t) {
  if (ec) {
    // closed by the peer, idle timeout, or our own close finished; a write in flight still
    // refers to the front message, so the queue is dropped when it completes.
    closed_ = true;
    finishing_ = false;
    if (!writing_) {
      queue_.clear();
      queued_bytes_ = 0;
    }
    return;
  }
  buffer_.consume(buffer_.size());  // clients have nothing to say; pings are handled by Beast
  do_read();
}

void WebsocketSession::do_close() {
  if (closed_) return;
  closed_ = true;
  ws_.async_close(close_reason_, [self = shared_from_this()](beast::error_code) {});
}

}  // namespace polymorph::server
