// Fuzzes polymorphd's request handling without sockets: the bytes are parsed as one HTTP
// request by Beast's parser (with the server's header and body limits), then go through
// check_stream_upgrade (WebSocket upgrades) or handle_request + resolve, as a session would.
//
// The placeholders {A_____________________________}, {B_____________________________} and {J_____________________________} (32 characters, as long as an
// id, so that Content-Length stays right) in the input are replaced by the ids of two uploaded
// octahedra and of a morph job between them, so the fuzzer reaches past the id checks.
// Bugs (the harness aborts): an exception out of the handler, a 5xx other than 503, an error
// body that is not {"error": {"code", "message", "details"}}, a JSON response that does not
// parse, a response Beast cannot serialize.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>

#include <boost/beast/http.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include "app.h"
#include "routes.h"

namespace {

namespace ps = polymorph::server;
namespace http = boost::beast::http;

constexpr const char* kOctahedron =
    "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
    "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
constexpr const char* kOctahedronNet =
    R"({"features": [{"a": 0, "b": 0}, {"a": 1, "b": 1}, {"a": 2, "b": 2}, {"a": 3, "b": 3}, {"a": 4, "b": 4}, {"a": 5, "b": 5}],
        "chains": [[0, 2], [2, 1], [1, 3], [3, 0], [0, 4], [2, 4], [1, 4], [3, 4], [0, 5], [2, 5], [1, 5], [3, 5]]})";

[[noreturn]] void bug(const std::string& what, const std::string& detail) {
  std::fprintf(stderr, "harness_http_handler: %s\n%s\n", what.c_str(), detail.substr(0, 2000).c_str());
  std::abort();
}

struct Fixture {
  std::string dir;
  ps::App* app = nullptr;
  std::string a, b, job;
};

ps::HttpResponse call(ps::App& app, http::verb verb, const std::string& target, const std::string& body) {
  ps::HttpRequest r{verb, target, 11};
  r.body() = body;
  r.prepare_payload();
  return ps::resolve(ps::handle_request(app, r, "setup"));
}

std::string id_of(const ps::HttpResponse& r) {
  auto j = nlohmann::json::parse(r.body(), nullptr, false);
  if (!j.is_object() || !j.contains("id")) bug("setup request failed", r.body());
  return j["id"].get<std::string>();
}

Fixture& fixture() {
  // Never destroyed: the atexit hook below runs after static destructors registered later.
  static Fixture& f = *new Fixture([] {
    Fixture x;
    std::string tmpl = (std::filesystem::temp_directory_path() / "polymorph-fuzz-http-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) bug("mkdtemp failed", tmpl);
    x.dir = tmpl;
    ps::ServerConfig cfg;
    cfg.data_dir = x.dir;
    cfg.log = false;
    cfg.body_limit = 1u << 20;
    cfg.max_faces = 100000;
    x.app = new ps::App(cfg);  // lives until exit; its threads are stopped by the atexit hook
    x.a = id_of(call(*x.app, http::verb::post, "/api/v1/meshes?name=a", kOctahedron));
    x.b = id_of(call(*x.app, http::verb::post, "/api/v1/meshes?name=b", kOctahedron));
    nlohmann::json job = {{"mesh_a", x.a}, {"mesh_b", x.b}, {"features", nlohmann::json::parse(kOctahedronNet)}};
    x.job = id_of(call(*x.app, http::verb::post, "/api/v1/jobs", job.dump()));
    for (int i = 0; i < 600; ++i) {  // up to 60 s for the little morph
      auto rec = x.app->jobs.get(x.job);
      if (rec && rec->state != ps::JobState::kQueued && rec->state != ps::JobState::kRunning) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    std::atexit([] {
      Fixture& me = fixture();
      me.app->shutdown();
      std::error_code ec;
      std::filesystem::remove_all(me.dir, ec);
    });
    return x;
  }());
  return f;
}

void replace_all(std::string& s, std::string_view from, const std::string& to) {
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
}

void check_response(const ps::HttpResponse& res, const std::string& input) {
  const unsigned status = res.result_int();
  if (status < 100 || status > 599) bug("status out of range: " + std::to_string(status), input);
  if (status >= 500 && status != 503) bug("server error " + std::to_string(status) + ": " + res.body(), input);
  const auto ct = res[http::field::content_type];
  if (ct == "application/json") {
    auto j = nlohmann::json::parse(res.body(), nullptr, false);
    if (j.is_discarded()) bug("a JSON response does not parse", input);
    if (status >= 400) {
      if (!j.is_object() || !j.contains("error") || !j["error"].is_object() || !j["error"].value("code", nlohmann::json()).is_string() ||
          !j["error"].value("message", nlohmann::json()).is_string() || !j["error"].value("details", nlohmann::json()).is_object())
        bug("an error body does not follow error.schema.json: " + res.body(), input);
    }
  } else if (status >= 400) {
    bug("an error response is not JSON", input);
  }
  std::ostringstream wire;
  wire << res;
  if (!wire) bug("the response does not serialize", input);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Fixture& f = fixture();
  std::string input(reinterpret_cast<const char*>(data), size);
  replace_all(input, "{A_____________________________}", f.a);
  replace_all(input, "{B_____________________________}", f.b);
  replace_all(input, "{J_____________________________}", f.job);

  http::request_parser<http::string_body> parser;
  parser.eager(true);
  parser.header_limit(16 * 1024);
  parser.body_limit(f.app->cfg.body_limit);
  boost::beast::error_code ec;
  std::string_view rest = input;
  while (!parser.is_done()) {
    const size_t n = parser.put(boost::asio::buffer(rest.data(), rest.size()), ec);
    rest.remove_prefix(n);
    if (ec && ec != http::error::need_more) return 0;  // rejected (the session answers 400/413 and closes)
    ec = {};
    if (n == 0) {  // no progress: the input ended, as when the client closes
      if (!parser.got_some()) return 0;
      parser.put_eof(ec);  // a truncated request is an error; a body up to EOF is complete
      if (ec) return 0;
      break;
    }
  }
  if (!parser.is_done()) return 0;
  ps::HttpRequest req = parser.release();
  try {
    if (boost::beast::websocket::is_upgrade(req)) {
      std::string job;
      auto err = ps::check_stream_upgrade(*f.app, req, job);
      if (err) check_response(*err, input);
      else if (job.empty()) bug("an upgrade was accepted without a job", input);
      return 0;
    }
    ps::HttpResponse res = ps::resolve(ps::handle_request(*f.app, req, "fuzz"));
    check_response(res, input);
  } catch (const std::exception& e) {
    bug(std::string("an exception left the handler: ") + e.what(), input);
  }
  return 0;
}
