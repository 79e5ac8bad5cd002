// The bad-input corpus of the API: one polymorphd (with a token and small limits) gets every
// case of the table over a real socket; each must get its documented status and error body
// (proto/openapi.yaml, schemas/error.schema.json) naming the element at fault, and afterwards
// the daemon must still answer /healthz and a good API request. Raw cases send bytes that no
// well-behaved client would (garbage, truncated or slow requests); WebSocket cases misuse the
// job stream.

#include <gtest/gtest.h>

#include <functional>
#include <memory>

#include "harness.h"
#include "schema_validator.h"

namespace pt = polymorph::test;
using nlohmann::json;
namespace http = boost::beast::http;

namespace {

const std::string kData = POLYMORPH_SHARED_DATA;
const std::string kToken = "s3cret";
const std::string kUnknownId = "0123456789abcdef0123456789abcdef";
constexpr size_t kBodyLimit = 1 << 20;

pt::SchemaSet& schemas() {
  static pt::SchemaSet s(std::string(POLYMORPH_SOURCE_DIR) + "/proto/schemas");
  return s;
}

pt::Headers auth() { return {{"Authorization", "Bearer " + kToken}}; }

/// The daemon and the ids every case may refer to: {A} spot, {B} blub (both genus 0), {G} bob
/// (genus 1), {J} a done job spot -> blub, {Q} a well-formed id of nothing. ctest runs every case
/// in its own process, so bob and the job (a whole morph: most of a case's time under ASan) are
/// made only for the cases that use them.
struct Env {
  pt::TempDir dir;
  std::unique_ptr<pt::Daemon> daemon;
  std::string a, b;

  Env() {
    daemon = std::make_unique<pt::Daemon>(
        dir.path() + "/data", std::vector<std::string>{"--token", kToken, "--body-limit", std::to_string(kBodyLimit), "--max-faces",
                                                       "1000", "--request-timeout", "2", "--quiet"});
    a = upload(kData + "/genus0/small/spot_dec300.obj");
    b = upload(kData + "/genus0/small/blub_dec300.obj");
  }
  int port() const { return daemon->port(); }
  std::string upload(const std::string& path) {
    auto r = pt::http_call(port(), http::verb::post, "/api/v1/meshes?name=m", pt::read_bytes(path), "application/octet-stream", auth());
    if (r.status != 201) throw std::runtime_error("upload of " + path + " failed: " + r.body);
    return r.json()["id"];
  }
  const std::string& genus1() {
    if (g_.empty()) g_ = upload(kData + "/genus1/small/bob_dec300.obj");
    return g_;
  }
  /// A done job spot -> blub (submitted and waited for on first use).
  const std::string& done_job() {
    if (!job_.empty()) return job_;
    json body = {{"mesh_a", a}, {"mesh_b", b},
                 {"features", json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"))}};
    auto r = pt::post_json(port(), "/api/v1/jobs", body, auth());
    if (r.status != 202) throw std::runtime_error("job submit failed: " + r.body);
    const std::string id = r.json()["id"];
    for (int i = 0; i < 1200; ++i) {
      auto s = pt::get(port(), "/api/v1/jobs/" + id, auth()).json();
      if (s["state"] == "done") return job_ = id;
      if (s["state"] == "failed" || s["state"] == "canceled") throw std::runtime_error("job did not finish: " + s.dump());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    throw std::runtime_error("job did not finish in 120 s");
  }
  std::string expand(std::string s) {
    const std::pair<std::string, std::function<std::string()>> keys[] = {
        {"{A}", [&] { return a; }}, {"{B}", [&] { return b; }}, {"{G}", [&] { return genus1(); }},
        {"{J}", [&] { return done_job(); }}, {"{Q}", [] { return kUnknownId; }}};
    for (const auto& [k, get] : keys) {
      if (s.find(k) == std::string::npos) continue;
      const std::string v = get();
      for (size_t at = s.find(k); at != std::string::npos; at = s.find(k, at + v.size())) s.replace(at, k.size(), v);
    }
    return s;
  }
  size_t mesh_count() const { return pt::get(port(), "/api/v1/meshes", auth()).json()["meshes"].size(); }

 private:
  std::string g_, job_;
};

Env& env() {
  static Env e;
  return e;
}

/// The daemon is up and still right: health, and the info of mesh A.
void expect_still_serving() {
  auto h = pt::get(env().port(), "/healthz");
  EXPECT_EQ(h.status, 200u) << h.body;
  auto m = pt::get(env().port(), "/api/v1/meshes/" + env().a, auth());
  ASSERT_EQ(m.status, 200u) << m.body;
  EXPECT_EQ(m.json()["id"], env().a);
  EXPECT_EQ(m.json()["vertices"], 152);
}

void expect_error(const pt::HttpAnswer& r, unsigned status, const std::string& code, const std::string& names) {
  EXPECT_EQ(r.status, status) << r.body;
  const json j = r.json();
  auto errors = schemas().validate(j, "error.schema.json");
  EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors.front()) << "\n" << r.body;
  if (!j.is_object() || !j.contains("error")) return;
  EXPECT_EQ(j["error"]["code"], code) << r.body;
  const std::string message = j["error"].value("message", "");
  if (!names.empty()) {
    EXPECT_NE(message.find(names), std::string::npos) << "message should name '" << names << "': " << message;
  }
}

const std::string kTetV = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
const std::string kTetF = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

std::string deep(int levels) { return std::string(static_cast<size_t>(levels), '[') + std::string(static_cast<size_t>(levels), ']'); }

std::string features(const std::string& feats, const std::string& chains) {
  return R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": )" + feats + R"(, "chains": )" + chains + "}}";
}
const std::string kSixFeatures =
    R"([{"a": 0, "b": 0}, {"a": 10, "b": 10}, {"a": 20, "b": 20}, {"a": 30, "b": 30}, {"a": 40, "b": 40}, {"a": 50, "b": 50}])";

// --- the HTTP table ---

struct ApiCase {
  std::string name;
  http::verb verb;
  std::string target;  ///< placeholders {A} {B} {G} {J} {Q}
  std::string body;
  std::string content_type;
  int auth = 1;  ///< 1: the right token; 0: none; -1: a wrong one; 2: wrong scheme
  unsigned status;
  std::string code;
  std::string names;  ///< a part of the message that names the element at fault
};

std::ostream& operator<<(std::ostream& os, const ApiCase& c) { return os << c.name; }

std::vector<ApiCase> api_cases() {
  const auto get = http::verb::get, post = http::verb::post, put = http::verb::put, del = http::verb::delete_;
  const std::string jt = "application/json";
  return {
      // routes and methods
      {"UnknownRoute", get, "/api/v1/nope", "", "", 1, 404, "not_found", "/api/v1/nope"},
      {"UnknownApiVersion", get, "/api/v2/meshes", "", "", 1, 404, "not_found", "/api/v1"},
      {"UnknownMeshId", get, "/api/v1/meshes/{Q}", "", "", 1, 404, "not_found", "{Q}"},
      {"MalformedMeshId", get, "/api/v1/meshes/xyz", "", "", 1, 404, "not_found", "xyz"},
      {"BadUtf8InPath", get, "/api/v1/meshes/%ff%fe", "", "", 1, 404, "not_found", "mesh"},
      {"WrongMethodOnCollection", del, "/api/v1/meshes", "", "", 1, 405, "method_not_allowed", "DELETE"},
      {"WrongMethodOnHealth", post, "/healthz", "", "", 1, 405, "method_not_allowed", "POST"},
      {"WrongMethodOnPath", get, "/api/v1/meshes/{A}/path", "", "", 1, 405, "method_not_allowed", "POST"},
      {"WrongMethodOnJob", http::verb::patch, "/api/v1/jobs/{J}", "", "", 1, 405, "method_not_allowed", "PATCH"},
      // tokens
      {"NoToken", get, "/api/v1/meshes", "", "", 0, 401, "unauthorized", "Bearer"},
      {"WrongToken", get, "/api/v1/meshes", "", "", -1, 401, "unauthorized", "token"},
      {"WrongAuthScheme", get, "/api/v1/jobs", "", "", 2, 401, "unauthorized", "Bearer"},
      {"WrongQueryToken", get, "/api/v1/meshes?access_token=nope", "", "", 0, 401, "unauthorized", "token"},
      // uploads
      {"UploadEmptyBody", post, "/api/v1/meshes", "", "", 1, 422, "empty_mesh", "body"},
      {"UploadGarbage", post, "/api/v1/meshes", "garbage garbage garbage", "", 1, 415, "unsupported_format", "format"},
      {"UploadWrongContentType", post, "/api/v1/meshes", kTetV + kTetF, "image/png", 1, 415, "unsupported_format", "image/png"},
      {"UploadUnknownFormatParameter", post, "/api/v1/meshes?format=xyz", kTetV + kTetF, "", 1, 415, "unsupported_format", "xyz"},
      {"UploadTruncatedGlb", post, "/api/v1/meshes", pt::read_bytes(kData + "/gltf/khronos/Box.glb").substr(0, 100), "model/gltf-binary",
       1, 400, "parse_error", "truncated"},
      {"UploadObjIndexOutOfRange", post, "/api/v1/meshes", kTetV + "f 1 2 9\n", "model/obj", 1, 422, "index_out_of_range", "line 5"},
      {"UploadObjNaN", post, "/api/v1/meshes", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nv 0 0 1\n" + kTetF, "model/obj", 1, 422,
       "non_finite_coordinate", "vertex 0"},
      {"UploadObjHugeCoordinate", post, "/api/v1/meshes", "v 0 0 1e999\nv 1 0 0\nv 0 1 0\nv 0 0 1\n" + kTetF, "model/obj", 1, 400,
       "parse_error", "line 1"},
      {"UploadOpenMesh", post, "/api/v1/meshes", pt::read_bytes(kData + "/negative/cube_no_bottom.obj"), "", 1, 422, "open_boundary",
       "boundary"},
      {"UploadTwoComponents", post, "/api/v1/meshes",
       kTetV + kTetF + "v 5 0 0\nv 6 0 0\nv 5 1 0\nv 5 0 1\nf 5 7 6\nf 5 6 8\nf 5 8 7\nf 6 7 8\n", "", 1, 422, "multiple_components",
       "2 separate pieces"},
      {"UploadNonManifoldEdge", post, "/api/v1/meshes", kTetV + kTetF + "v 1 1 1\nf 1 2 5\n", "", 1, 422, "non_manifold_edge", "edge"},
      {"UploadTooManyFaces", post, "/api/v1/meshes", pt::read_bytes(kData + "/genus0/small/spot_low_resolution.obj"), "", 1, 413,
       "limit_exceeded", "1654 faces"},
      {"UploadOffHugeCounts", post, "/api/v1/meshes?format=off", "OFF\n999999999 999999999 0\n0 0 0\n", "", 1, 400, "parse_error", ""},
      {"UploadPlyNegativeCount", post, "/api/v1/meshes?format=ply",
       "ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nend_header\n", "", 1, 400, "parse_error", ""},
      // path queries
      {"PathBodyNotJson", post, "/api/v1/meshes/{A}/path", "{\"from\": ", jt, 1, 400, "parse_error", "JSON"},
      {"PathBodyNotObject", post, "/api/v1/meshes/{A}/path", "[1, 2]", jt, 1, 400, "invalid_argument", "object"},
      {"PathNegativeId", post, "/api/v1/meshes/{A}/path", R"({"from": -1, "to": 3})", jt, 1, 400, "invalid_argument", "'from'"},
      {"PathHugeId", post, "/api/v1/meshes/{A}/path", R"({"from": 0, "to": 99999999999})", jt, 1, 422, "index_out_of_range",
       "99999999999"},
      {"PathFloatId", post, "/api/v1/meshes/{A}/path", R"({"from": 1.5, "to": 2})", jt, 1, 400, "invalid_argument", "'from'"},
      {"PathStringId", post, "/api/v1/meshes/{A}/path", R"({"from": 1, "to": "2"})", jt, 1, 400, "invalid_argument", "'to'"},
      {"PathUnknownField", post, "/api/v1/meshes/{A}/path", R"({"from": 1, "to": 2, "via": 3})", jt, 1, 400, "invalid_argument", "'via'"},
      {"PathUnknownMesh", post, "/api/v1/meshes/{Q}/path", R"({"from": 1, "to": 2})", jt, 1, 404, "not_found", "{Q}"},
      {"PathDeeplyNestedJson", post, "/api/v1/meshes/{A}/path", "{\"from\": " + deep(100000) + "}", jt, 1, 400, "invalid_argument",
       "deeper"},
      // jobs and feature files
      {"JobMissingFeatures", post, "/api/v1/jobs", R"({"mesh_a": "{A}", "mesh_b": "{B}"})", jt, 1, 400, "invalid_features", "'features'"},
      {"JobMeshWrongType", post, "/api/v1/jobs", R"({"mesh_a": 42, "mesh_b": "{B}", "features": {"features": []}})", jt, 1, 400,
       "invalid_argument", "'mesh_a'"},
      {"JobUnknownMesh", post, "/api/v1/jobs", R"({"mesh_a": "{A}", "mesh_b": "{Q}", "features": {"features": []}})", jt, 1, 404,
       "not_found", "{Q}"},
      {"JobUnknownField", post, "/api/v1/jobs", R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": []}, "colour": 1})", jt, 1,
       400, "invalid_argument", "'colour'"},
      {"JobDryRunWrongType", post, "/api/v1/jobs", R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": []}, "dry_run": "yes"})",
       jt, 1, 400, "invalid_argument", "'dry_run'"},
      {"JobDuplicatedFeature", post, "/api/v1/jobs", features(R"([{"a": 0, "b": 0}, {"a": 0, "b": 1}])", "[]"), jt, 1, 400,
       "invalid_features", "features[1].a"},
      {"JobChainToItself", post, "/api/v1/jobs", features(kSixFeatures, "[[0, 1], [1, 1]]"), jt, 1, 400, "invalid_features",
       "chains[1][1]"},
      {"JobChainOutOfRange", post, "/api/v1/jobs", features(kSixFeatures, "[[0, 7]]"), jt, 1, 400, "invalid_features", "chains[0][1]"},
      {"JobChainJoinedTwice", post, "/api/v1/jobs", features(kSixFeatures, "[[0, 1], [1, 0]]"), jt, 1, 400, "invalid_features",
       "chains[1]"},
      {"JobNegativeFeatureId", post, "/api/v1/jobs", features(R"([{"a": -3, "b": 0}])", "[]"), jt, 1, 400, "invalid_features",
       "features[0].a"},
      {"JobHugeFeatureId", post, "/api/v1/jobs", features(R"([{"a": 0, "b": 2000000000}])", "[]"), jt, 1, 400, "invalid_features",
       "features[0].b"},
      {"JobFeatureIdTooLarge", post, "/api/v1/jobs", features(R"([{"a": 99999999999999, "b": 0}])", "[]"), jt, 1, 400, "invalid_features",
       "features[0].a"},
      {"JobFeaturePointWrongArity", post, "/api/v1/jobs", features(R"([{"a": [0.1, 0.2], "b": 0}])", "[]"), jt, 1, 400, "invalid_features",
       "features[0].a"},
      {"JobFeatureWrongType", post, "/api/v1/jobs", features(R"([{"a": 0, "b": "top"}])", "[]"), jt, 1, 400, "invalid_features",
       "features[0].b"},
      {"JobFeatureEndsOneChain", post, "/api/v1/jobs/decompose", features(kSixFeatures, "[[0, 1], [1, 2], [2, 0], [3, 4]]"), jt, 1, 400,
       "invalid_features", "features[3]"},
      // suggested pairs
      {"SuggestCountZero", post, "/api/v1/jobs/suggest", R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": []}, "count": 0})", jt,
       1, 400, "invalid_argument", "'count'"},
      {"SuggestCountNotInteger", post, "/api/v1/jobs/suggest",
       R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": []}, "count": "many"})", jt, 1, 400, "invalid_argument", "'count'"},
      {"SuggestCountHuge", post, "/api/v1/jobs/suggest",
       R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": []}, "count": 99999999999})", jt, 1, 400, "invalid_argument", "'count'"},
      {"SuggestUnknownField", post, "/api/v1/jobs/suggest",
       R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": []}, "dry_run": true})", jt, 1, 400, "invalid_argument", "'dry_run'"},
      {"SuggestMissingFeatures", post, "/api/v1/jobs/suggest", R"({"mesh_a": "{A}", "mesh_b": "{B}"})", jt, 1, 400, "invalid_features",
       "'features'"},
      {"SuggestFeatureOutOfRange", post, "/api/v1/jobs/suggest", features(R"([{"a": 0, "b": 2000}])", "[]"), jt, 1, 400, "invalid_features",
       "features[0].b"},
      {"SuggestUnknownMesh", post, "/api/v1/jobs/suggest", R"({"mesh_a": "{A}", "mesh_b": "{Q}", "features": {"features": []}})",
       jt, 1, 404, "not_found", "{Q}"},
      {"SuggestWrongMethod", get, "/api/v1/jobs/suggest", "", "", 1, 405, "method_not_allowed", "POST"},
      {"JobNotHomeomorphic", post, "/api/v1/jobs/decompose",
       R"({"mesh_a": "{A}", "mesh_b": "{G}", "features": {"features": [{"a": 0, "b": 0}, {"a": 10, "b": 10}, {"a": 20, "b": 20}], "chains": [[0, 1], [1, 2], [2, 0]]}})",
       jt, 1, 422, "not_homeomorphic", "genus"},
      {"JobNetNotDiskOnTorus", post, "/api/v1/jobs/decompose",
       R"({"mesh_a": "{G}", "mesh_b": "{G}", "features": {"features": [{"a": 0, "b": 0}, {"a": 10, "b": 10}, {"a": 20, "b": 20}], "chains": [[0, 1], [1, 2], [2, 0]]}})",
       jt, 1, 422, "patch_not_disk", ""},
      {"JobDeeplyNestedFeatures", post, "/api/v1/jobs",
       R"({"mesh_a": "{A}", "mesh_b": "{B}", "features": {"features": [], "trajectories": )" + deep(200000) + "}}", jt, 1, 400,
       "invalid_argument", "deeper"},
      // results, trajectories, streams
      {"ResultOfUnknownJob", get, "/api/v1/jobs/{Q}/result.glb", "", "", 1, 404, "not_found", "{Q}"},
      {"ResultRevisionNotANumber", get, "/api/v1/jobs/{J}/result.glb?revision=abc", "", "", 1, 400, "invalid_argument", "'revision'"},
      {"ResultRevisionMissing", get, "/api/v1/jobs/{J}/result.drc?revision=999", "", "", 1, 404, "not_found", "revision 999"},
      {"TrajectoriesNotAnArray", put, "/api/v1/jobs/{J}/trajectories", R"({"trajectories": 5})", jt, 1, 400, "invalid_trajectory",
       "'trajectories'"},
      {"TrajectoriesUnknownField", put, "/api/v1/jobs/{J}/trajectories", R"({"trajectories": [], "speed": 2})", jt, 1, 400,
       "invalid_argument", "'speed'"},
      {"StreamWithoutUpgrade", get, "/api/v1/jobs/{J}/stream", "", "", 1, 400, "invalid_argument", "WebSocket"},
      {"CancelUnknownJob", del, "/api/v1/jobs/{Q}", "", "", 1, 404, "not_found", "{Q}"},
  };
}

class ApiBadInput : public ::testing::TestWithParam<ApiCase> {};

TEST_P(ApiBadInput, GetsItsDocumentedErrorAndTheServerStaysUp) {
  const ApiCase& c = GetParam();
  Env& e = env();
  pt::Headers h;
  if (c.auth == 1) h = auth();
  if (c.auth == -1) h = {{"Authorization", "Bearer nope"}};
  if (c.auth == 2) h = {{"Authorization", "Basic czNjcmV0"}};
  // Placeholders first: {G} uploads bob on first use.
  const std::string target = e.expand(c.target), body = e.expand(c.body), names = e.expand(c.names);
  const size_t meshes_before = e.mesh_count();
  auto r = pt::http_call(e.port(), c.verb, target, body, c.content_type, h);
  expect_error(r, c.status, c.code, names);
  if (c.status == 405) {
    EXPECT_FALSE(r.header("allow").empty());
  }
  if (c.status == 401) {
    EXPECT_FALSE(r.header("www-authenticate").empty());
  }
  EXPECT_EQ(e.mesh_count(), meshes_before) << "a refused request stored a mesh";
  expect_still_serving();
}

INSTANTIATE_TEST_SUITE_P(Corpus, ApiBadInput, ::testing::ValuesIn(api_cases()),
                         [](const ::testing::TestParamInfo<ApiCase>& i) { return i.param.name; });

// --- raw bytes on the socket ---

struct RawAnswer {
  bool answered = false;  ///< false: the server closed without a response
  pt::HttpAnswer http;
};

/// Sends bytes; then (optionally) half-closes, or stays silent so that the server's request
/// timeout (2 s here) must end the connection. Reads one response or the close.
RawAnswer raw_call(const std::string& bytes, bool half_close) {
  pt::net::io_context ioc;
  pt::tcp::socket sock(ioc);
  sock.connect(pt::tcp::endpoint(pt::net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(env().port())));
  pt::set_socket_timeouts(sock, 30);
  pt::beast::error_code ec;
  pt::net::write(sock, pt::net::buffer(bytes), ec);
  if (half_close) sock.shutdown(pt::tcp::socket::shutdown_send, ec);
  pt::beast::flat_buffer buf;
  http::response_parser<http::string_body> parser;
  http::read(sock, buf, parser, ec);
  RawAnswer a;
  if (ec) {
    // Closed (eof / reset) with no answer; a 30 s socket timeout would be a hang.
    EXPECT_NE(ec, pt::net::error::would_block) << "the server neither answered nor closed";
    EXPECT_NE(ec, pt::net::error::timed_out) << "the server neither answered nor closed";
    return a;
  }
  a.answered = true;
  a.http.status = parser.get().result_int();
  a.http.body = parser.get().body();
  return a;
}

struct RawCase {
  std::string name;
  std::string bytes;
  bool half_close;
  unsigned status;  ///< 0: the server must close without answering
  std::string code;
};

std::ostream& operator<<(std::ostream& os, const RawCase& c) { return os << c.name; }

std::vector<RawCase> raw_cases() {
  const std::string host = "Host: 127.0.0.1\r\nAuthorization: Bearer " + kToken + "\r\n";
  return {
      {"GarbageRequestLine", "HELLO WORLD\r\n\r\n", true, 400, "parse_error"},
      {"BadHttpVersion", "GET /healthz HTTP/9.9\r\n\r\n", true, 400, "parse_error"},
      {"HeaderTooLarge", "GET /healthz HTTP/1.1\r\nX-Big: " + std::string(20000, 'x') + "\r\n\r\n", true, 400, "parse_error"},
      {"BadContentLength", "POST /api/v1/meshes HTTP/1.1\r\n" + host + "Content-Length: abc\r\n\r\n", true, 400, "parse_error"},
      {"BadChunkedBody", "POST /api/v1/meshes HTTP/1.1\r\n" + host + "Transfer-Encoding: chunked\r\n\r\nzz\r\nxx\r\n", true, 400,
       "parse_error"},
      {"OversizedBody",
       "POST /api/v1/meshes HTTP/1.1\r\n" + host + "Content-Length: " + std::to_string(kBodyLimit + 4096) + "\r\n\r\n" +
           std::string(kBodyLimit + 4096, 'v'),
       false, 413, "limit_exceeded"},
      {"TruncatedUpload", "POST /api/v1/meshes HTTP/1.1\r\n" + host + "Content-Length: 5000\r\n\r\n" + kTetV, true, 400, "parse_error"},
      {"SlowHeaders", "GET /healthz HTTP/1.1\r\nHo", false, 0, ""},
      {"SlowBody", "POST /api/v1/meshes HTTP/1.1\r\n" + host + "Content-Length: 5000\r\n\r\n" + kTetV, false, 0, ""},
  };
}

class RawBadInput : public ::testing::TestWithParam<RawCase> {};

TEST_P(RawBadInput, GetsItsDocumentedErrorOrACloseAndTheServerStaysUp) {
  const RawCase& c = GetParam();
  const size_t meshes_before = env().mesh_count();
  RawAnswer a = raw_call(c.bytes, c.half_close);
  if (c.status == 0) {
    EXPECT_FALSE(a.answered) << a.http.status << " " << a.http.body;
  } else {
    ASSERT_TRUE(a.answered) << "no answer";
    expect_error(a.http, c.status, c.code, "");
  }
  EXPECT_EQ(env().mesh_count(), meshes_before) << "a truncated or refused upload stored a mesh";
  expect_still_serving();
}

INSTANTIATE_TEST_SUITE_P(Corpus, RawBadInput, ::testing::ValuesIn(raw_cases()),
                         [](const ::testing::TestParamInfo<RawCase>& i) { return i.param.name; });

// --- WebSocket misuse ---

/// Sends a WebSocket upgrade request (RFC 6455 headers) and returns the server's answer, which
/// must be a refusal here (anything but 101).
pt::HttpAnswer refused_upgrade(const std::string& target, pt::Headers headers) {
  headers.insert(headers.end(), {{"Connection", "Upgrade"},
                                 {"Upgrade", "websocket"},
                                 {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="},
                                 {"Sec-WebSocket-Version", "13"}});
  auto a = pt::http_call(env().port(), http::verb::get, target, "", "", headers);
  EXPECT_NE(a.status, 101u) << "the upgrade to " << target << " was accepted";
  return a;
}

TEST(WebSocketMisuse, UpgradeOnAMeshRouteIsNotFound) {
  expect_error(refused_upgrade("/api/v1/meshes/" + env().a, auth()), 404, "not_found", "/api/v1/jobs/{id}/stream");
  expect_still_serving();
}

TEST(WebSocketMisuse, UpgradeWithoutTokenIsUnauthorized) {
  expect_error(refused_upgrade("/api/v1/jobs/" + env().done_job() + "/stream", {}), 401, "unauthorized", "Bearer");
  expect_error(refused_upgrade("/api/v1/jobs/" + env().done_job() + "/stream?access_token=nope", {}), 401, "unauthorized", "token");
  expect_still_serving();
}

TEST(WebSocketMisuse, UpgradeOnAnUnknownJobIsNotFound) {
  expect_error(refused_upgrade("/api/v1/jobs/" + kUnknownId + "/stream", auth()), 404, "not_found", kUnknownId);
  expect_error(refused_upgrade("/api/v1/jobs/not-an-id/stream", auth()), 404, "not_found", "not-an-id");
  expect_still_serving();
}

TEST(WebSocketMisuse, UpgradeWithABadFollowValueIsRefused) {
  // `follow` is a boolean (true/1, false/0): anything else is refused before the upgrade.
  expect_error(refused_upgrade("/api/v1/jobs/" + env().done_job() + "/stream?follow=maybe", auth()), 400, "invalid_argument", "'follow'");
  expect_error(refused_upgrade("/api/v1/jobs/" + env().done_job() + "/stream?follow=", auth()), 400, "invalid_argument", "'follow'");
  expect_still_serving();
}

TEST(WebSocketMisuse, OversizedAndGarbageClientMessagesCloseOnlyThatStream) {
  const std::string job = env().done_job();  // before connecting: the server drops idle connections
  for (int round = 0; round < 2; ++round) {
    pt::net::io_context ioc;
    pt::websocket::stream<pt::tcp::socket> ws(ioc);
    ws.next_layer().connect(pt::tcp::endpoint(pt::net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(env().port())));
    pt::set_socket_timeouts(ws.next_layer(), 30);
    ws.set_option(pt::websocket::stream_base::decorator([](pt::websocket::request_type& req) { req.set("Authorization", "Bearer " + kToken); }));
    ws.handshake("127.0.0.1", "/api/v1/jobs/" + job + "/stream");
    pt::beast::error_code ec;
    if (round == 0) {
      ws.binary(true);
      ws.write(pt::net::buffer(std::string(200000, 'x')), ec);  // over the server's 64 KiB message limit
    } else {
      // A frame header that no WebSocket client may send (reserved opcode 0x3, unmasked).
      const char junk[] = {static_cast<char>(0x83), 0x05, 'h', 'e', 'l', 'l', 'o'};
      pt::net::write(ws.next_layer(), pt::net::buffer(junk, sizeof junk), ec);
    }
    // The server ends this stream (after or instead of the replay); read until it does.
    pt::beast::flat_buffer buf;
    int messages = 0;
    while (!ec && messages < 10000) {
      ws.read(buf, ec);
      buf.consume(buf.size());
      ++messages;
    }
    EXPECT_NE(ec, pt::net::error::would_block) << "the server kept a misbehaving stream open";
    expect_still_serving();
  }
}

TEST(WebSocketMisuse, AReaderTooSlowForTheSendQueueIsClosedWith1008) {
  // A daemon whose WebSocket send queue holds only 1 KiB: the replay of a finished job (hello,
  // patch events, Draco frames) is queued at once, so it overflows and the stream is closed
  // with 1008 (proto/stream-frames.md) instead of the queue growing.
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data", {"--ws-queue-limit", "1024", "--quiet"});
  auto up = [&](const std::string& path) {
    auto r = pt::http_call(d.port(), http::verb::post, "/api/v1/meshes", pt::read_bytes(path), "model/obj");
    EXPECT_EQ(r.status, 201u) << r.body;
    return r.json()["id"].get<std::string>();
  };
  const std::string a = up(kData + "/genus0/small/spot_dec300.obj"), b = up(kData + "/genus0/small/blub_dec300.obj");
  json body = {{"mesh_a", a}, {"mesh_b", b},
               {"features", json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"))}};
  auto r = pt::post_json(d.port(), "/api/v1/jobs", body);
  ASSERT_EQ(r.status, 202u) << r.body;
  const std::string job = r.json()["id"];
  for (int i = 0; i < 1200 && pt::get(d.port(), "/api/v1/jobs/" + job).json()["state"] != "done"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(pt::get(d.port(), "/api/v1/jobs/" + job).json()["state"], "done");
  pt::WsClient ws(d.port(), "/api/v1/jobs/" + job + "/stream");
  auto messages = ws.read_all();
  EXPECT_EQ(ws.close_reason(), 1008);
  size_t bytes = 0;
  for (const auto& m : messages) bytes += m.data.size();
  EXPECT_LE(bytes, 1024u + 64u * 1024u) << "more than the queue limit (plus the message in flight) was sent";
  EXPECT_EQ(pt::get(d.port(), "/healthz").status, 200u);
}

// --- a name that is not UTF-8 must not break the mesh list (it once made every list a 500) ---

TEST(Regressions, MeshNameWithInvalidUtf8KeepsTheListWorking) {
  Env& e = env();
  auto r = pt::http_call(e.port(), http::verb::post, "/api/v1/meshes?name=%ff%fe", pt::read_bytes(kData + "/genus1/small/csaszar_torus.obj"),
                         "model/obj", auth());
  ASSERT_EQ(r.status, 201u) << r.body;
  EXPECT_EQ(r.json()["vertices"], 7);
  auto list = pt::get(e.port(), "/api/v1/meshes", auth());
  ASSERT_EQ(list.status, 200u) << list.body;
  EXPECT_TRUE(list.json().is_object());
  expect_still_serving();
}

}  // namespace
