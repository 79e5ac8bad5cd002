#pragma once
// The request handler: a free function from an HTTP request to a response (or to work that
// makes one on the worker pool). No sockets here, so tests call it directly.

#include <functional>
#include <optional>
#include <string>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "app.h"
#include "polymorph/core/error.h"
#include "service_error.h"

namespace polymorph::server {

namespace http = boost::beast::http;
using HttpRequest = http::request<http::string_body>;
using HttpResponse = http::response<http::string_body>;

struct Reply {
  std::optional<HttpResponse> now;      ///< the answer, when it needs no geometry work
  std::function<HttpResponse()> later;  ///< else: run this on the worker pool (never throws)
};

/// Routes one request. Never throws: errors become error responses.
/// `client` is the remote address (for per-client limits).
Reply handle_request(App& app, const HttpRequest& req, const std::string& client);

/// Runs a Reply to completion on the calling thread (tests, and the session after the pool).
HttpResponse resolve(Reply reply);

/// `{"error": {"code", "message", "details"}}` with the status of `code`.
HttpResponse error_response(unsigned version, bool keep_alive, int status, std::string_view code,
                            const std::string& message, nlohmann::json details = nlohmann::json::object());
/// An engine error or a service error with its status (and Allow, Retry-After,
/// WWW-Authenticate where the code calls for them).
HttpResponse error_response(unsigned version, bool keep_alive, const Error& e);
HttpResponse error_response(unsigned version, bool keep_alive, const ServiceError& e);

/// For a WebSocket upgrade: accepts only GET /api/v1/jobs/{id}/stream with a valid token and an
/// existing job. Returns nullopt and sets job_id when the upgrade may proceed; `follow` (when
/// given) gets the query parameter `follow` (true/1, false/0; absent: false): keep the stream
/// open after `done` for the revisions of trajectory updates (proto/stream-frames.md).
std::optional<HttpResponse> check_stream_upgrade(App& app, const HttpRequest& req, std::string& job_id, bool* follow = nullptr);

/// 503 overloaded with Retry-After (the worker queue is full).
HttpResponse overloaded_response(const HttpRequest& req);

}  // namespace polymorph::server
