// polymorphd over real sockets: the daemon is started on a free port of 127.0.0.1 with a temp
// data dir, and a Beast HTTP/WebSocket client drives it.

#include <gtest/gtest.h>

#include <csignal>
#include <set>
#include <thread>

#include "glb_check.h"
#include "harness.h"
#include "polymorph/correspond/suggest.h"
#include "polymorph/export/draco.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/io/load.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/pipeline/pipeline.h"
#include "schema_validator.h"

namespace pt = polymorph::test;
using nlohmann::json;
namespace http = boost::beast::http;

namespace {

const std::string kData = POLYMORPH_SHARED_DATA;
const std::string kSpot = kData + "/genus0/small/spot_dec300.obj";
const std::string kBlub = kData + "/genus0/small/blub_dec300.obj";

struct IgnoreSigpipe {
  IgnoreSigpipe() { std::signal(SIGPIPE, SIG_IGN); }
} ignore_sigpipe;

pt::SchemaSet& schemas() {
  static pt::SchemaSet s(std::string(POLYMORPH_SOURCE_DIR) + "/proto/schemas");
  return s;
}

::testing::AssertionResult valid(const json& v, const std::string& schema) {
  auto errors = schemas().validate(v, schema);
  if (errors.empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << schema << ": " << errors.front() << "\n" << v.dump().substr(0, 600);
}

void expect_error(const pt::HttpAnswer& a, unsigned status, const std::string& code) {
  EXPECT_EQ(a.status, status) << a.body;
  EXPECT_EQ(a.header("content-type"), "application/json");
  json j = a.json();
  EXPECT_TRUE(valid(j, "error.schema.json"));
  if (j.is_object() && j.contains("error")) {
    EXPECT_EQ(j["error"]["code"], code) << a.body;
  }
}

json upload(int port, const std::string& path, const std::string& name, const pt::Headers& h = {}) {
  auto a = pt::http_call(port, http::verb::post, "/api/v1/meshes?name=" + name, pt::read_bytes(path), "model/obj", h);
  EXPECT_EQ(a.status, 201u) << a.body;
  json j = a.json();
  EXPECT_TRUE(valid(j, "mesh.schema.json"));
  return j;
}

json engine_caps(int port) {
  auto h = pt::get(port, "/healthz");
  EXPECT_EQ(h.status, 200u);
  EXPECT_TRUE(valid(h.json(), "health.schema.json"));
  return h.json()["engine"];
}

/// The octahedral net of DESIGN/issue 3: per mesh the vertex farthest along +-x, +-y, +-z from
/// the bounding-box centre (as 3D points, snapped by the engine), the 12 octahedron edges as chains.
json octahedral_features(const std::string& path_a, const std::string& path_b) {
  auto extremes = [](const std::string& path) {
    auto m = polymorph::io::load_mesh_file(path).mesh;
    polymorph::Vec3 lo = m.positions()[0], hi = lo;
    for (const auto& p : m.positions()) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    polymorph::Vec3 c = (lo + hi) / 2;
    std::vector<polymorph::Vec3> out;
    for (int axis = 0; axis < 3; ++axis)
      for (double sign : {1.0, -1.0}) {
        polymorph::Vec3 best = m.positions()[0];
        for (const auto& p : m.positions())
          if (sign * (p - c)[axis] > sign * (best - c)[axis]) best = p;
        out.push_back(best);
      }
    return out;  // +x -x +y -y +z -z
  };
  auto a = extremes(path_a), b = extremes(path_b);
  json f = {{"features", json::array()}, {"chains", json::array()}};
  for (size_t i = 0; i < 6; ++i)
    f["features"].push_back({{"a", {a[i].x(), a[i].y(), a[i].z()}}, {"b", {b[i].x(), b[i].y(), b[i].z()}}});
  for (int i = 0; i < 6; ++i)
    for (int j = i + 1; j < 6; ++j)
      if (i / 2 != j / 2) f["chains"].push_back({i, j});  // every pair except opposite ends of one axis
  return f;
}

/// One binary frame as received, with the patches its `patch` event named.
struct Received {
  std::vector<int> patches;
  pt::Frame frame;
  std::string message;  ///< the whole binary message (envelope + payload)
  bool replay = false;
};

/// Follows a job's stream to its end; checks every text message against the schema and the
/// binary frames against their announcing patch events.
struct StreamResult {
  std::vector<json> events;
  std::vector<Received> frames;                ///< every binary frame, in order
  std::map<int, pt::Frame> final_frames;       ///< newest frame holding each patch
  std::string last_type;
};

/// Reads a stream into `r` until an event of type `until` (true) or the server's close (false);
/// checks every text message against the schema and the binary frames against their announcing
/// patch events.
bool read_stream(pt::WsClient& ws, StreamResult& r, const std::string& until = "") {
  json pending;  // the patch event waiting for its binary frame
  pt::WsMessage m;
  while (ws.read(m)) {
    if (m.text) {
      EXPECT_TRUE(pending.is_null()) << "a patch event was not followed by its frame";
      json e = json::parse(m.data);
      EXPECT_TRUE(valid(e, "stream-event.schema.json"));
      if (r.events.empty()) {
        EXPECT_EQ(e["type"], "hello");
      }
      r.events.push_back(e);
      r.last_type = e["type"];
      if (e["type"] == "patch") pending = e;
      if (!until.empty() && e["type"] == until) return true;
    } else {
      EXPECT_FALSE(pending.is_null()) << "binary frame without a patch event";
      if (pending.is_null()) continue;
      auto frames = pt::parse_frames(m.data);
      EXPECT_EQ(frames.size(), 1u);
      EXPECT_EQ(m.data.size(), pending["bytes"].get<size_t>());
      EXPECT_EQ(frames[0].patch, pending["patch"].get<int>());
      EXPECT_EQ(frames[0].revision, pending["revision"].get<int>());
      EXPECT_EQ(frames[0].patches_total, pending["patches_total"].get<int>());
      const auto patches = pending["patches"].get<std::vector<int>>();
      EXPECT_FALSE(patches.empty());
      if (!patches.empty()) {
        EXPECT_EQ(patches.front(), frames[0].patch);
      }
      for (int p : patches) {
        auto& slot = r.final_frames[p];
        if (frames[0].revision >= slot.revision) slot = frames[0];
      }
      r.frames.push_back({patches, frames[0], m.data, pending["replay"].get<bool>()});
      pending = nullptr;
    }
  }
  EXPECT_TRUE(pending.is_null()) << "the stream closed between a patch event and its frame";
  return false;
}

/// Follows a plain stream (no `follow`) of a job to its end: the server closes it (1000).
StreamResult follow(int port, const std::string& job_id) {
  pt::WsClient ws(port, "/api/v1/jobs/" + job_id + "/stream");
  StreamResult r;
  read_stream(ws, r);
  EXPECT_EQ(ws.close_reason(), 1000);
  return r;
}

/// The patches of each result.drc frame, read from its payload (patch_id of a batch).
std::vector<std::vector<int>> drc_patches(const std::vector<pt::Frame>& frames) {
  std::vector<std::vector<int>> out;
  for (const auto& f : frames) out.push_back(polymorph::exporter::decode_draco_patch(f.payload).patches);
  return out;
}

/// Every patch 0..total-1 exactly once over the frames.
::testing::AssertionResult covers_each_patch_once(const std::vector<std::vector<int>>& frames, int total) {
  std::vector<int> seen(static_cast<size_t>(std::max(total, 0)), 0);
  for (const auto& f : frames)
    for (int p : f) {
      if (p < 0 || p >= total) return ::testing::AssertionFailure() << "patch " << p << " outside 0.." << total - 1;
      ++seen[static_cast<size_t>(p)];
    }
  for (int p = 0; p < total; ++p)
    if (seen[static_cast<size_t>(p)] != 1) return ::testing::AssertionFailure() << "patch " << p << " in " << seen[static_cast<size_t>(p)] << " frames";
  return ::testing::AssertionSuccess();
}

json wait_job(int port, const std::string& id, int seconds = 300) {
  json j;
  for (int i = 0; i < seconds * 10; ++i) {
    auto a = pt::get(port, "/api/v1/jobs/" + id);
    EXPECT_EQ(a.status, 200u);
    j = a.json();
    EXPECT_TRUE(valid(j, "job.schema.json"));
    if (j["state"] != "queued" && j["state"] != "running") return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return j;
}

/// Merged-mesh invariants on result.glb: the base mesh (positions on A) is one closed manifold
/// surface of genus 0 whose area equals A's, and A + the last morph target (P3 - P0) gives B's
/// surface with B's area.
void check_result_glb(const std::string& glb, const std::string& path_a, const std::string& path_b) {
  pt::Glb g = pt::parse_glb(glb);
  const auto& prim = g.json.at("meshes").at(0).at("primitives").at(0);
  auto accessor_floats = [&](int index) {
    const auto& acc = g.json["accessors"][static_cast<size_t>(index)];
    const auto& view = g.json["bufferViews"][acc["bufferView"].get<size_t>()];
    size_t off = view.value("byteOffset", size_t(0)) + acc.value("byteOffset", size_t(0));
    size_t n = acc["count"].get<size_t>() * 3;
    std::vector<float> out(n);
    std::memcpy(out.data(), g.bin.data() + off, n * sizeof(float));
    return out;
  };
  std::vector<float> pos = accessor_floats(prim["attributes"]["POSITION"].get<int>());
  const auto& idx_acc = g.json["accessors"][prim["indices"].get<size_t>()];
  const auto& idx_view = g.json["bufferViews"][idx_acc["bufferView"].get<size_t>()];
  size_t ioff = idx_view.value("byteOffset", size_t(0)) + idx_acc.value("byteOffset", size_t(0));
  size_t ni = idx_acc["count"].get<size_t>();
  std::vector<uint32_t> idx(ni);
  for (size_t i = 0; i < ni; ++i) {
    if (idx_acc["componentType"] == 5125) std::memcpy(&idx[i], g.bin.data() + ioff + 4 * i, 4);
    else {
      uint16_t s;
      std::memcpy(&s, g.bin.data() + ioff + 2 * i, 2);
      idx[i] = s;
    }
  }
  auto surface = [&](const std::vector<float>& p) {
    polymorph::io::MeshData d;
    for (size_t i = 0; i + 2 < p.size(); i += 3) d.positions.emplace_back(p[i], p[i + 1], p[i + 2]);
    for (size_t i = 0; i + 2 < idx.size(); i += 3)
      d.triangles.push_back({static_cast<int>(idx[i]), static_cast<int>(idx[i + 1]), static_cast<int>(idx[i + 2])});
    return d;
  };
  // Welding by position joins seam copies; the surface must then be closed and of genus 0.
  polymorph::io::MeshData da = surface(pos);
  auto welded = polymorph::io::to_surface_mesh(polymorph::io::weld(da).data);
  size_t boundary = 0;
  for (size_t h = 0; h < welded.n_halfedges(); ++h) boundary += welded.is_boundary(polymorph::Halfedge(static_cast<int>(h)));
  EXPECT_EQ(boundary, 0u);
  long chi = long(welded.n_vertices()) - long(welded.n_edges()) + long(welded.n_faces());
  EXPECT_EQ(chi, 2);
  auto A = polymorph::io::load_mesh_file(path_a).mesh;
  auto B = polymorph::io::load_mesh_file(path_b).mesh;
  EXPECT_NEAR(welded.surface_area(), A.surface_area(), 1e-4 * A.surface_area());
  ASSERT_TRUE(prim.contains("targets"));
  ASSERT_GE(prim["targets"].size(), 1u);
  std::vector<float> d3 = accessor_floats(prim["targets"].back()["POSITION"].get<int>());
  ASSERT_EQ(d3.size(), pos.size());
  std::vector<float> pb(pos.size());
  for (size_t i = 0; i < pos.size(); ++i) pb[i] = pos[i] + d3[i];
  polymorph::io::MeshData db = surface(pb);
  double area_b = 0;
  for (const auto& t : db.triangles)
    area_b += 0.5 * (db.positions[static_cast<size_t>(t[1])] - db.positions[static_cast<size_t>(t[0])])
                        .cross(db.positions[static_cast<size_t>(t[2])] - db.positions[static_cast<size_t>(t[0])])
                        .norm();
  EXPECT_NEAR(area_b, B.surface_area(), 1e-4 * B.surface_area());
}

}  // namespace

TEST(Daemon, HealthMetricsAndStaticFiles) {
  pt::TempDir dir;
  std::filesystem::create_directories(dir.path() + "/www/assets");
  std::ofstream(dir.path() + "/www/index.html") << "<!doctype html><title>polymorph</title>";
  std::ofstream(dir.path() + "/www/assets/app.js") << "console.log(1)";
  pt::Daemon d(dir.path() + "/data", {"--static-dir", dir.path() + "/www"});
  engine_caps(d.port());
  auto idx = pt::get(d.port(), "/");
  EXPECT_EQ(idx.status, 200u);
  EXPECT_EQ(idx.header("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(idx.body.find("polymorph"), std::string::npos);
  auto js = pt::get(d.port(), "/assets/app.js");
  EXPECT_EQ(js.status, 200u);
  EXPECT_EQ(js.header("content-type"), "text/javascript");
  EXPECT_EQ(pt::get(d.port(), "/picking").status, 200u);  // client-side route -> index.html
  expect_error(pt::get(d.port(), "/assets/missing.js"), 404, "not_found");
  auto m = pt::get(d.port(), "/metrics");
  EXPECT_EQ(m.status, 200u);
  EXPECT_NE(m.body.find("polymorphd_requests_total{method=\"GET\",status=\"200\"}"), std::string::npos) << m.body;
  EXPECT_NE(m.body.find("polymorphd_queue_depth 0"), std::string::npos);
  // one log line per request: method, path, status, ms
  EXPECT_NE(d.log_text().find("GET /assets/app.js 200 "), std::string::npos) << d.log_text();
}

TEST(Daemon, UploadSpotAndBlubAndSurviveRestart) {
  pt::TempDir dir;
  const std::string data = dir.path() + "/data";
  json spot, blub;
  std::string geometry;
  {
    pt::Daemon d(data);
    spot = upload(d.port(), kSpot, "spot");
    blub = upload(d.port(), kBlub, "blub");
    EXPECT_EQ(spot["vertices"], 152);
    EXPECT_EQ(blub["faces"], 300);
    EXPECT_NE(spot["id"], blub["id"]);
    auto list = pt::get(d.port(), "/api/v1/meshes");
    EXPECT_EQ(list.status, 200u);
    EXPECT_TRUE(valid(list.json(), "mesh-list.schema.json"));
    ASSERT_EQ(list.json()["meshes"].size(), 2u);
    EXPECT_EQ(list.json()["meshes"][0]["id"], blub["id"]);  // newest first
    auto g = pt::get(d.port(), "/api/v1/meshes/" + spot["id"].get<std::string>() + "/geometry");
    ASSERT_EQ(g.status, 200u);
    EXPECT_EQ(g.header("content-type"), "model/gltf-binary");
    EXPECT_EQ(pt::decode_display_glb(g.body).positions.size(), 152u);
    geometry = g.body;
    EXPECT_EQ(d.stop(), 0);  // SIGTERM: clean exit
  }
  pt::Daemon d(data);
  auto again = pt::get(d.port(), "/api/v1/meshes/" + spot["id"].get<std::string>());
  EXPECT_EQ(again.status, 200u);
  EXPECT_EQ(again.json(), spot);
  EXPECT_EQ(pt::get(d.port(), "/api/v1/meshes/" + spot["id"].get<std::string>() + "/geometry").body, geometry);
  EXPECT_EQ(pt::get(d.port(), "/api/v1/meshes").json()["meshes"].size(), 2u);
}

TEST(Daemon, ErrorPathsGiveTheDocumentedStatusAndBody) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data", {"--body-limit", "20000", "--max-faces", "100000"});
  const int port = d.port();
  const std::string unknown = "0123456789abcdef0123456789abcdef";
  json spot = upload(port, kSpot, "spot");
  const std::string sid = spot["id"];

  // bad glTF: a truncated GLB, and a glTF whose buffer points outside the upload
  std::string glb = pt::read_bytes(kData + "/gltf/converted/spot.glb");
  auto real_glb = pt::http_call(port, http::verb::post, "/api/v1/meshes", glb.substr(0, 0) + glb, "model/gltf-binary");
  (void)real_glb;  // larger than the body limit here; only the error bodies below matter
  auto trunc = pt::http_call(port, http::verb::post, "/api/v1/meshes", glb.substr(0, 200), "model/gltf-binary");
  EXPECT_GE(trunc.status, 400u);
  EXPECT_LT(trunc.status, 500u);
  EXPECT_TRUE(valid(trunc.json(), "error.schema.json"));
  const std::string code = trunc.json()["error"]["code"];
  EXPECT_TRUE(code == "parse_error" || code == "unsupported_format") << trunc.body;
  std::string ext_gltf = R"({"asset":{"version":"2.0"},"buffers":[{"uri":"file:///etc/passwd","byteLength":36}],)"
                         R"("bufferViews":[{"buffer":0,"byteLength":36}],)"
                         R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],)"
                         R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]})";
  auto ext = pt::http_call(port, http::verb::post, "/api/v1/meshes", ext_gltf, "model/gltf+json");
  EXPECT_TRUE(valid(ext.json(), "error.schema.json"));
  EXPECT_TRUE(ext.status == 400u || ext.status == 415u) << ext.body;
  if (ext.status == 400u) {
    EXPECT_EQ(ext.json()["error"]["code"], "external_uri");
  }

  // unknown ids, routes, methods
  expect_error(pt::get(port, "/api/v1/meshes/" + unknown), 404, "not_found");
  expect_error(pt::get(port, "/api/v1/jobs/" + unknown), 404, "not_found");
  expect_error(pt::get(port, "/api/v1/jobs/" + unknown + "/result.drc"), 404, "not_found");
  expect_error(pt::http_call(port, http::verb::delete_, "/api/v1/jobs/" + unknown), 404, "not_found");
  auto wrong = pt::http_call(port, http::verb::patch, "/api/v1/meshes/" + sid);
  expect_error(wrong, 405, "method_not_allowed");
  EXPECT_EQ(wrong.header("allow"), "GET");
  expect_error(pt::http_call(port, http::verb::get, "/api/v1/jobs/decompose"), 405, "method_not_allowed");

  // oversize body
  std::string big(50000, '#');
  expect_error(pt::http_call(port, http::verb::post, "/api/v1/meshes", big, "model/obj"), 413, "limit_exceeded");
  EXPECT_EQ(engine_caps(port).is_object(), true);  // still up

  // bad features and job bodies
  expect_error(pt::http_call(port, http::verb::post, "/api/v1/jobs", "{\"mesh_a\":", "application/json"), 400, "parse_error");
  expect_error(pt::post_json(port, "/api/v1/jobs", {{"mesh_a", sid}, {"mesh_b", sid}}), 400, "invalid_features");
  expect_error(pt::post_json(port, "/api/v1/jobs", {{"mesh_a", sid}, {"mesh_b", sid}, {"features", "x"}}), 400, "invalid_features");
  expect_error(pt::post_json(port, "/api/v1/jobs", {{"mesh_a", sid}, {"mesh_b", unknown}, {"features", json::object()}}), 404,
               "not_found");
  if (engine_caps(port)["decompose"].get<bool>()) {
    json bad = {{"features", {{{"a", 0}, {"b", 0}}, {{"a", 1}, {"b", 100000}}}}, {"chains", {{0, 1}}}};
    expect_error(pt::post_json(port, "/api/v1/jobs", {{"mesh_a", sid}, {"mesh_b", sid}, {"features", bad}}), 400,
                 "invalid_features");
  }
  // paths
  expect_error(pt::post_json(port, "/api/v1/meshes/" + sid + "/path", {{"from", 0}}), 400, "invalid_argument");
  expect_error(pt::post_json(port, "/api/v1/meshes/" + sid + "/path", {{"from", 0}, {"to", 152}}), 422, "index_out_of_range");
  if (engine_caps(port)["path"].get<bool>()) {
    auto p = pt::post_json(port, "/api/v1/meshes/" + sid + "/path", {{"from", 0}, {"to", 100}});
    EXPECT_EQ(p.status, 200u) << p.body;
    EXPECT_TRUE(valid(p.json(), "path.schema.json"));
    EXPECT_EQ(p.json()["vertices"].front(), 0);
    EXPECT_EQ(p.json()["vertices"].back(), 100);
  }
  // streams
  expect_error(pt::get(port, "/api/v1/jobs/" + unknown + "/stream"), 404, "not_found");
  EXPECT_THROW(pt::WsClient(port, "/api/v1/jobs/" + unknown + "/stream"), std::exception);
  EXPECT_THROW(pt::WsClient(port, "/api/v1/meshes"), std::exception);
  // the server is still up after all of it
  EXPECT_EQ(pt::get(port, "/healthz").status, 200u);
}

TEST(Daemon, BearerTokenOnEveryApiRoute) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data", {"--token", "tok-123"});
  const int port = d.port();
  expect_error(pt::get(port, "/api/v1/meshes"), 401, "unauthorized");
  expect_error(pt::get(port, "/api/v1/meshes", {{"Authorization", "Bearer nope"}}), 401, "unauthorized");
  expect_error(pt::http_call(port, http::verb::post, "/api/v1/meshes", pt::read_bytes(kSpot), "model/obj"), 401, "unauthorized");
  expect_error(pt::get(port, "/api/v1/jobs/0123456789abcdef0123456789abcdef/stream"), 401, "unauthorized");
  EXPECT_THROW(pt::WsClient(port, "/api/v1/jobs/0123456789abcdef0123456789abcdef/stream"), std::exception);
  EXPECT_EQ(pt::get(port, "/healthz").status, 200u);
  json spot = upload(port, kSpot, "spot", {{"Authorization", "Bearer tok-123"}});
  auto ok = pt::get(port, "/api/v1/meshes/" + spot["id"].get<std::string>(), {{"Authorization", "Bearer tok-123"}});
  EXPECT_EQ(ok.status, 200u);
}

TEST(Daemon, MorphSpotBlubStreamedRestartedAndKilled) {
  pt::TempDir dir;
  const std::string data = dir.path() + "/data";
  auto d = std::make_unique<pt::Daemon>(data);
  if (!engine_caps(d->port())["morph"].get<bool>()) GTEST_SKIP() << "this build has no morph pipeline yet";
  int port = d->port();
  json spot = upload(port, kSpot, "spot"), blub = upload(port, kBlub, "blub");
  json body = {{"mesh_a", spot["id"]}, {"mesh_b", blub["id"]}, {"features", octahedral_features(kSpot, kBlub)}};

  // dry run: patches only
  auto dec = pt::post_json(port, "/api/v1/jobs/decompose", body);
  ASSERT_EQ(dec.status, 200u) << dec.body;
  EXPECT_TRUE(valid(dec.json(), "decomposition.schema.json"));
  EXPECT_EQ(dec.json()["patches"].size(), 8u);

  auto sub = pt::post_json(port, "/api/v1/jobs", body);
  ASSERT_EQ(sub.status, 202u) << sub.body;
  EXPECT_TRUE(valid(sub.json(), "job.schema.json"));
  const std::string id = sub.json()["id"];
  StreamResult s = follow(port, id);
  ASSERT_EQ(s.last_type, "done") << s.events.back().dump();
  json job = wait_job(port, id);
  ASSERT_EQ(job["state"], "done");
  const int total = job["patches"]["total"];
  EXPECT_EQ(total, 8);
  ASSERT_EQ(static_cast<int>(s.final_frames.size()), total);  // every patch delivered
  auto glb = pt::get(port, "/api/v1/jobs/" + id + "/result.glb");
  ASSERT_EQ(glb.status, 200u);
  check_result_glb(glb.body, kSpot, kBlub);
  auto drc = pt::get(port, "/api/v1/jobs/" + id + "/result.drc");
  ASSERT_EQ(drc.status, 200u);
  auto frames = pt::parse_frames(drc.body);
  EXPECT_TRUE(covers_each_patch_once(drc_patches(frames), total));
  {
    const json& draco = job["stats"]["output"]["draco"];
    size_t payload = 0;
    for (const auto& f : frames) payload += f.payload.size();
    EXPECT_EQ(draco["payload_bytes"].get<size_t>(), payload);
    EXPECT_EQ(draco["frames"].get<size_t>(), frames.size());
    std::printf("spot/blub stream: %zu frames, %zu payload bytes, raw float32 %zu, ratio %.4f\n", frames.size(), payload,
                draco["raw_float32_bytes"].get<size_t>(), draco["ratio"].get<double>());
  }
  for (const auto& f : frames) EXPECT_EQ(f.payload, s.final_frames[f.patch].payload) << "patch " << f.patch;

  // a late joiner gets every finished patch (result.drc's frames), then done
  StreamResult late = follow(port, id);
  EXPECT_EQ(late.last_type, "done");
  EXPECT_EQ(static_cast<int>(late.final_frames.size()), total);
  EXPECT_EQ(late.events[0]["replay"], frames.size());
  expect_error(pt::http_call(port, http::verb::delete_, "/api/v1/jobs/" + id), 409, "conflict");
  EXPECT_TRUE(job["stats"]["invariants"].is_object()) << job["stats"].dump();

  // new tangents: trajectories only, a new revision; the old one stays served
  json traj = {{"trajectories", {{{"feature", 4}, {"tangent_a", {0.0, 2.0, 0.0}}, {"tangent_b", {0.0, -2.0, 0.0}}}}},
               {"options", {{"easing", "smoothstep"}}}};
  EXPECT_TRUE(valid(traj, "trajectories-request.schema.json"));
  auto put = pt::http_call(port, http::verb::put, "/api/v1/jobs/" + id + "/trajectories", traj.dump(), "application/json");
  ASSERT_EQ(put.status, 200u) << put.body;
  EXPECT_TRUE(valid(put.json(), "job.schema.json"));
  EXPECT_EQ(put.json()["revision"], 2);
  auto glb_r2 = pt::get(port, "/api/v1/jobs/" + id + "/result.glb");
  ASSERT_EQ(glb_r2.status, 200u);
  EXPECT_NE(glb_r2.body, glb.body);
  check_result_glb(glb_r2.body, kSpot, kBlub);  // same ends, other paths
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + id + "/result.glb?revision=1").body, glb.body);
  expect_error(pt::get(port, "/api/v1/jobs/" + id + "/result.glb?revision=9"), 404, "not_found");
  json bad_traj = {{"trajectories", {{{"feature", 99}}}}};
  auto bt = pt::http_call(port, http::verb::put, "/api/v1/jobs/" + id + "/trajectories", bad_traj.dump(), "application/json");
  expect_error(bt, 400, "invalid_trajectory");
  StreamResult r2 = follow(port, id);  // late joiner of revision 2
  EXPECT_EQ(r2.last_type, "done");
  for (const auto& [p, f] : r2.final_frames) EXPECT_EQ(f.revision, 2) << "patch " << p;
  glb = pt::get(port, "/api/v1/jobs/" + id + "/result.glb");

  // restart on the same data dir: the same result is served
  d.reset();
  d = std::make_unique<pt::Daemon>(data);
  port = d->port();
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + id + "/result.glb").body, glb.body);
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + id).json()["state"], "done");

  // kill -9 while a job runs; after a restart it runs again and finishes
  auto sub2 = pt::post_json(port, "/api/v1/jobs", body);
  ASSERT_EQ(sub2.status, 202u) << sub2.body;
  const std::string id2 = sub2.json()["id"];
  for (int i = 0; i < 3000; ++i) {
    if (pt::get(port, "/api/v1/jobs/" + id2).json()["state"] != "queued") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  d->kill9();
  d = std::make_unique<pt::Daemon>(data);
  port = d->port();
  json j2 = wait_job(port, id2);
  EXPECT_EQ(j2["state"], "done") << j2.dump();
  EXPECT_GE(j2["attempts"].get<int>(), 1);
  auto glb2 = pt::get(port, "/api/v1/jobs/" + id2 + "/result.glb");
  ASSERT_EQ(glb2.status, 200u);
  check_result_glb(glb2.body, kSpot, kBlub);
}

namespace {

/// The job's merged mesh and trajectories, recomputed in this process with the engine (the same
/// calls polymorphd makes: decompose + run_decomposed with default options, then the trajectories
/// of the feature file).
struct Reference {
  polymorph::MergedMesh merged;
  polymorph::morph::Trajectories traj;
  double step = 0;  ///< the stream's position step: largest box side at A or B / (2^12 - 1)
};

Reference reference_morph(const std::string& path_a, const std::string& path_b, const json& features,
                          polymorph::AlignMethod align = polymorph::AlignOptions{}.method) {
  auto a = polymorph::io::load_mesh_file(path_a).mesh;
  auto b = polymorph::io::load_mesh_file(path_b).mesh;
  polymorph::FeatureSpec spec = polymorph::parse_features(features);
  polymorph::pipeline::PipelineOptions opt;
  opt.align.method = align;
  Reference r;
  r.merged = polymorph::pipeline::run(a, b, spec, opt).merged;
  r.traj = polymorph::morph::compute_trajectories(
      r.merged, polymorph::morph::parse_trajectory_settings(features, static_cast<int>(spec.features.size())),
      polymorph::morph::parse_weight_options(features));
  auto side = [](const std::vector<polymorph::Vec3>& p) {
    polymorph::Vec3 lo = p[0], hi = p[0];
    for (const auto& x : p) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
    return (hi - lo).maxCoeff();
  };
  r.step = std::max(side(r.merged.pos_a), side(r.merged.pos_b)) / 4095.0;
  return r;
}

/// Raw float32 size of a decoded payload, the formula of `polymorph morph --draco` stats
/// (DracoPatch::raw_bytes): uint32 indices + every stored attribute as float32 / uint32, without
/// the batch's own patch_id.
size_t raw_float32_bytes(const polymorph::exporter::DecodedDracoPatch& d) {
  size_t comps = 0;
  for (const auto& [name, id] : d.unique_ids)
    if (name != "patch_id") comps += d.attributes.at(name).empty() ? 0 : d.attributes.at(name)[0].size();
  return d.faces.size() * 3 * 4 + d.points * comps * 4;
}

/// Decodes one streamed frame and checks it against the reference: the patches it names, each
/// patch's faces (as merged vertex triples, same orientation) equal to the merged faces of that
/// patch, and A/B positions (and the control points and time windows of a final frame; straight
/// lines for a preview) within the quantization error. Returns the payload's raw float32 size.
size_t check_frame_against(const Reference& ref, const Received& rx) {
  namespace ex = polymorph::exporter;
  const ex::DecodedDracoPatch d = ex::decode_draco_patch(rx.frame.payload);
  EXPECT_EQ(d.patches, rx.patches) << "frame of patch " << rx.frame.patch;
  for (const char* name : {"position_a", "position_b", "control_1", "control_2", "timing", "vertex_id"})
    EXPECT_TRUE(d.attributes.count(name)) << name;
  if (::testing::Test::HasFailure()) return 0;
  const bool final_frame = rx.frame.revision > 0;
  if (final_frame) {
    EXPECT_TRUE(d.attributes.count("normal_a") && d.attributes.count("normal_b"));
  }
  const auto& vid = d.attributes.at("vertex_id");
  const auto* pid = d.attributes.count("patch_id") ? &d.attributes.at("patch_id") : nullptr;
  const double R = ref.step * 4095.0;
  const double tol_pos = 0.5 * ref.step + 1e-6 * R, tol_ctrl = ref.step + 1e-6 * R;
  double worst_a = 0, worst_b = 0, worst_c = 0, worst_t = 0;
  for (size_t i = 0; i < d.points; ++i) {
    const auto v = static_cast<size_t>(vid[i][0]);
    EXPECT_LT(v, ref.merged.n_vertices());
    if (v >= ref.merged.n_vertices()) return 0;
    const polymorph::Vec3 p1 = final_frame ? ref.traj.p1[v] : (2.0 * ref.merged.pos_a[v] + ref.merged.pos_b[v]) / 3.0;
    const polymorph::Vec3 p2 = final_frame ? ref.traj.p2[v] : (ref.merged.pos_a[v] + 2.0 * ref.merged.pos_b[v]) / 3.0;
    for (int c = 0; c < 3; ++c) {
      const auto ci = static_cast<size_t>(c);
      worst_a = std::max(worst_a, std::abs(d.attributes.at("position_a")[i][ci] - ref.merged.pos_a[v][c]));
      worst_b = std::max(worst_b, std::abs(d.attributes.at("position_b")[i][ci] - ref.merged.pos_b[v][c]));
      worst_c = std::max(worst_c, std::abs(d.attributes.at("control_1")[i][ci] - p1[c]));
      worst_c = std::max(worst_c, std::abs(d.attributes.at("control_2")[i][ci] - p2[c]));
    }
    const double start = final_frame ? ref.traj.start[v] : 0.0, end = final_frame ? ref.traj.end[v] : 1.0;
    worst_t = std::max({worst_t, std::abs(d.attributes.at("timing")[i][0] - start), std::abs(d.attributes.at("timing")[i][1] - end)});
  }
  EXPECT_LE(worst_a, tol_pos) << "position_a, frame of patch " << rx.frame.patch << " rev " << rx.frame.revision;
  EXPECT_LE(worst_b, tol_pos) << "position_b, frame of patch " << rx.frame.patch << " rev " << rx.frame.revision;
  EXPECT_LE(worst_c, tol_ctrl) << "control points, frame of patch " << rx.frame.patch << " rev " << rx.frame.revision;
  EXPECT_LE(worst_t, 1.0 / 1023) << "timing, frame of patch " << rx.frame.patch << " rev " << rx.frame.revision;
  // Connectivity, patch by patch: decoded faces as merged vertex triples rotated to start at the
  // smallest id (orientation kept) against the merged faces of that patch.
  auto canon = [](std::array<int, 3> f) {
    while (f[0] > f[1] || f[0] > f[2]) f = {f[1], f[2], f[0]};
    return f;
  };
  std::map<int, std::vector<std::array<int, 3>>> got, want;
  for (const auto& f : d.faces) {
    const int p = pid ? static_cast<int>((*pid)[static_cast<size_t>(f[0])][0]) : rx.frame.patch;
    if (pid) {
      EXPECT_EQ(static_cast<int>((*pid)[static_cast<size_t>(f[1])][0]), p);
      EXPECT_EQ(static_cast<int>((*pid)[static_cast<size_t>(f[2])][0]), p);
    }
    got[p].push_back(canon({static_cast<int>(vid[static_cast<size_t>(f[0])][0]), static_cast<int>(vid[static_cast<size_t>(f[1])][0]),
                            static_cast<int>(vid[static_cast<size_t>(f[2])][0])}));
  }
  for (int p : rx.patches)
    for (size_t f = 0; f < ref.merged.n_faces(); ++f)
      if (ref.merged.face_patch[f] == p) want[p].push_back(canon(ref.merged.faces[f]));
  for (auto* m : {&got, &want})
    for (auto& [p, faces] : *m) std::sort(faces.begin(), faces.end());
  EXPECT_EQ(got.size(), rx.patches.size());
  for (int p : rx.patches) EXPECT_TRUE(got[p] == want[p]) << "faces of patch " << p << ": " << got[p].size() << " streamed, " << want[p].size() << " merged";
  return raw_float32_bytes(d);
}

/// The batches DracoBatcher forms over the reference's patches (what the server must send).
std::vector<std::vector<int>> expected_batches(const polymorph::MergedMesh& m, int total, size_t batch_points) {
  polymorph::exporter::DracoBatcher batcher(batch_points);
  std::vector<std::vector<int>> out;
  for (int p = 0; p < total; ++p)
    for (auto& b : batcher.add(p, polymorph::exporter::draco_patch_points(m, p))) out.push_back(b);
  if (auto last = batcher.finish(); !last.empty()) out.push_back(last);
  return out;
}

/// One igloo-house job through a daemon, followed live: every frame checked against `ref`; the
/// final frames' batches, payload bytes and raw float32 size (the CLI formula), and the bytes of
/// the final frames as sent.
struct StreamedJob {
  std::string id;
  StreamResult live;
  std::vector<std::vector<int>> final_batches, previews;
  size_t streamed = 0, raw = 0;
  std::string final_bytes;
  json job;
  double ratio() const { return raw ? static_cast<double>(streamed) / static_cast<double>(raw) : 1.0; }
};

StreamedJob stream_job(int port, const json& body, const Reference& ref, size_t batch_points) {
  StreamedJob r;
  auto sub = pt::post_json(port, "/api/v1/jobs", body);
  EXPECT_EQ(sub.status, 202u) << sub.body;
  if (sub.status != 202u) return r;
  r.id = sub.json()["id"];
  r.live = follow(port, r.id);
  EXPECT_EQ(r.live.last_type, "done") << r.live.events.back().dump();
  r.job = wait_job(port, r.id);
  EXPECT_EQ(r.job["state"], "done");
  const int total = r.job["patches"]["total"];
  EXPECT_EQ(r.job["stats"]["merged"]["vertices"].get<size_t>(), ref.merged.n_vertices()) << "the reference is another merged mesh";
  EXPECT_EQ(r.job["stats"]["merged"]["faces"].get<size_t>(), ref.merged.n_faces());
  if (::testing::Test::HasFailure()) return r;
  for (const Received& rx : r.live.frames) {
    const size_t raw = check_frame_against(ref, rx);
    r.streamed += rx.frame.payload.size();  // every byte of payload the live subscriber got
    if (rx.frame.revision == 0) {
      r.previews.push_back(rx.patches);
    } else {
      EXPECT_EQ(rx.frame.revision, 1);
      r.raw += raw;
      r.final_batches.push_back(rx.patches);
      r.final_bytes += rx.message;
    }
  }
  const auto want = expected_batches(ref.merged, total, batch_points);
  EXPECT_TRUE(covers_each_patch_once(r.final_batches, total));
  EXPECT_EQ(r.final_batches, want) << "final frames: the DracoBatcher batches, in patch order";
  for (const auto& p : r.previews) EXPECT_TRUE(std::find(want.begin(), want.end(), p) != want.end()) << "a preview is one of the batches";
  const json& draco = r.job["stats"]["output"]["draco"];
  EXPECT_EQ(draco["frames"].get<size_t>(), r.final_batches.size());
  EXPECT_EQ(draco["raw_float32_bytes"].get<size_t>(), r.raw) << "the server's stats use the CLI's raw formula";
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + r.id + "/result.drc").body, r.final_bytes);
  return r;
}

/// The paper's example in examples/igloo_house: the two meshes and the feature file.
struct IglooHouse {
  std::string dir = std::string(POLYMORPH_SOURCE_DIR) + "/examples/igloo_house/";
  std::string igloo = dir + "igloo.obj", house = dir + "house.obj";
  json features = json::parse(pt::read_bytes(dir + "features.json"));
};

/// A late subscriber's frames (all replayed, in order) as bytes.
std::string replayed_bytes(int port, const std::string& id, size_t frames) {
  StreamResult late = follow(port, id);
  EXPECT_EQ(late.last_type, "done");
  EXPECT_EQ(late.events[0]["replay"], frames);
  std::string bytes;
  for (const Received& rx : late.frames) {
    EXPECT_TRUE(rx.replay);
    bytes += rx.message;
  }
  return bytes;
}

}  // namespace

// The paper's igloo-house case through polymorphd: the live stream is batched Draco format 2
// (10 small patches -> one frame, sent when the job ends), every frame decodes to the merged
// mesh's connectivity and A/B positions within the quantization, the streamed payload bytes are
// at most 15% of the same data as raw float32 (the CLI's formula) with the default options, and
// late subscribers (also after a restart) get the same bytes. Unaligned (--align none), the merged
// mesh is about twice as big: more bytes, and within the bar too. With a small
// --stream-batch-points: several frames, batches closed during the overlay are previewed and
// replaced by their final frames.
TEST(Daemon, IglooHouseStreamIsBatchedFormat2AndSmall) {
  const IglooHouse ih;
  const std::string &igloo = ih.igloo, &house = ih.house;
  const json& features = ih.features;
  pt::TempDir dir;
  const std::string data = dir.path() + "/data";
  auto d = std::make_unique<pt::Daemon>(data);
  if (!engine_caps(d->port())["morph"].get<bool>()) GTEST_SKIP() << "this build has no morph pipeline yet";
  int port = d->port();
  json a = upload(port, igloo, "igloo"), b = upload(port, house, "house");
  const json body = {{"mesh_a", a["id"]}, {"mesh_b", b["id"]}, {"features", features}};

  // the defaults (alignment on, batches of up to 4096 points): the size bar
  const Reference aligned = reference_morph(igloo, house, features);
  StreamedJob j1 = stream_job(port, body, aligned, 4096);
  ASSERT_FALSE(::testing::Test::HasFailure());
  EXPECT_EQ(j1.job["patches"]["total"], 10);
  EXPECT_EQ(j1.final_batches.size(), 1u) << "10 small patches fit in one batch";
  EXPECT_TRUE(j1.previews.empty()) << "nothing closes a batch before the overlay ends";
  std::printf("igloo-house stream: %zu frames, %zu payload bytes, raw float32 %zu, ratio %.4f\n", j1.live.frames.size(),
              j1.streamed, j1.raw, j1.ratio());
  EXPECT_LE(j1.ratio(), 0.15) << "every payload byte the live subscriber got, against the raw float32 of the result";
  EXPECT_EQ(replayed_bytes(port, j1.id, j1.final_batches.size()), j1.final_bytes);

  // restart without alignment: job 1 replays the same bytes; the bigger unaligned merged mesh
  // streams more bytes, also within the bar
  d.reset();
  d = std::make_unique<pt::Daemon>(data, std::vector<std::string>{"--align", "none"});
  port = d->port();
  EXPECT_EQ(replayed_bytes(port, j1.id, j1.final_batches.size()), j1.final_bytes) << "replay after a restart";
  const Reference plain = reference_morph(igloo, house, features, polymorph::AlignMethod::kNone);
  StreamedJob j2 = stream_job(port, body, plain, 4096);
  ASSERT_FALSE(::testing::Test::HasFailure());
  EXPECT_EQ(j2.final_batches.size(), 1u);
  std::printf("igloo-house stream, --align none: %zu payload bytes, raw float32 %zu, ratio %.4f\n", j2.streamed, j2.raw, j2.ratio());
  EXPECT_LE(j2.ratio(), 0.15);
  EXPECT_GT(j2.streamed, j1.streamed);

  // small batches: several frames, previews replaced by final frames
  d.reset();
  d = std::make_unique<pt::Daemon>(data, std::vector<std::string>{"--stream-batch-points", "300"});
  port = d->port();
  StreamedJob j3 = stream_job(port, body, aligned, 300);
  ASSERT_FALSE(::testing::Test::HasFailure());
  EXPECT_GT(j3.final_batches.size(), 2u);
  EXPECT_FALSE(j3.previews.empty());
  EXPECT_EQ(replayed_bytes(port, j3.id, j3.final_batches.size()), j3.final_bytes);
  size_t final_payload = 0;
  for (const Received& rx : j3.live.frames)
    if (rx.frame.revision == 1) final_payload += rx.frame.payload.size();
  std::printf("igloo-house stream (--stream-batch-points 300): %zu previews, %zu final frames, final payload %zu bytes, "
              "raw float32 %zu, ratio %.4f\n",
              j3.previews.size(), j3.final_batches.size(), final_payload, j3.raw,
              static_cast<double>(final_payload) / static_cast<double>(std::max<size_t>(j3.raw, 1)));
}

namespace {

/// The feature file after a trajectory update, as polymorphd makes it: `trajectories` replaced,
/// `options` merged over the job's.
json updated_features(json features, const json& update) {
  features["trajectories"] = update.at("trajectories");
  if (update.contains("options")) {
    if (!features.contains("options") || !features["options"].is_object()) features["options"] = json::object();
    features["options"].merge_patch(update["options"]);
  }
  return features;
}

/// `ref` (same merged mesh) with the trajectories of another feature file, computed by the engine.
Reference retrajectory_reference(const Reference& ref, const json& features) {
  Reference r = ref;
  const int n = static_cast<int>(polymorph::parse_features(features).features.size());
  r.traj = polymorph::morph::compute_trajectories(r.merged, polymorph::morph::parse_trajectory_settings(features, n),
                                                  polymorph::morph::parse_weight_options(features));
  return r;
}

/// Largest move of a control point between two trajectory sets of one merged mesh.
double control_point_change(const Reference& a, const Reference& b) {
  double worst = 0;
  for (size_t v = 0; v < a.merged.n_vertices(); ++v)
    worst = std::max({worst, (a.traj.p1[v] - b.traj.p1[v]).norm(), (a.traj.p2[v] - b.traj.p2[v]).norm()});
  return worst;
}

/// Reads a follow stream up to its next `revision` event and checks that revision: only `patch`
/// events (live, this revision) and their frames before it, the frames are the DracoBatcher
/// batches in patch order and each decodes to the merged mesh with `ref`'s trajectories (control
/// points, windows) within the quantization. Returns the bytes of the frames as received.
std::string read_revision(pt::WsClient& ws, StreamResult& r, const Reference& ref, int revision,
                          const std::vector<std::vector<int>>& batches) {
  const size_t first_frame = r.frames.size(), first_event = r.events.size();
  EXPECT_TRUE(read_stream(ws, r, "revision")) << "the follow stream closed before revision " << revision << " (last event "
                                              << r.last_type << ")";
  if (r.last_type != "revision") return "";
  const json& ev = r.events.back();
  EXPECT_EQ(ev["revision"], revision);
  EXPECT_EQ(ev["job"]["revision"], revision);
  EXPECT_EQ(ev["job"]["state"], "done");
  EXPECT_EQ(ev["frames"].get<size_t>(), r.frames.size() - first_frame);
  for (size_t i = first_event; i + 1 < r.events.size(); ++i) EXPECT_EQ(r.events[i]["type"], "patch") << r.events[i].dump();
  std::string bytes;
  std::vector<std::vector<int>> got;
  for (size_t i = first_frame; i < r.frames.size(); ++i) {
    const Received& rx = r.frames[i];
    EXPECT_EQ(rx.frame.revision, revision);
    EXPECT_FALSE(rx.replay);
    check_frame_against(ref, rx);
    got.push_back(rx.patches);
    bytes += rx.message;
  }
  EXPECT_EQ(got, batches) << "revision " << revision << ": the DracoBatcher batches, in patch order";
  return bytes;
}

json put_trajectories(int port, const std::string& id, const json& update, int want_revision) {
  EXPECT_TRUE(valid(update, "trajectories-request.schema.json"));
  auto put = pt::http_call(port, http::verb::put, "/api/v1/jobs/" + id + "/trajectories", update.dump(), "application/json");
  EXPECT_EQ(put.status, 200u) << put.body;
  json job = put.json();
  EXPECT_TRUE(valid(job, "job.schema.json"));
  EXPECT_EQ(job["revision"], want_revision);
  return job;
}

/// Two edits of the igloo-house: curved paths and windows on features 0 and 3, then feature 0
/// straight again with a later window.
const json kUpdate2 = {{"trajectories",
                        {{{"feature", 0}, {"tangent_a", {-1.2, 0.6, 0.4}}, {"tangent_b", {1.0, 0.8, -0.5}}, {"start", 0.1}, {"end", 0.9}},
                         {{"feature", 3}, {"tangent_a", {0.0, 1.5, 0.0}}, {"start", 0.2}, {"end", 1.0}}}},
                       {"options", {{"easing", "linear"}}}};
const json kUpdate3 = {{"trajectories", {{{"feature", 0}, {"start", 0.3}, {"end", 1.0}}}}};

}  // namespace

// A trajectory update of a done job is sent live on its open follow streams (?follow=true): one
// opened while the job ran and one opened after it ended both get, for revisions 2 and 3, the
// DracoBatcher batches of the new revision (patch event + frame each, then a `revision` event),
// decoding to the merged mesh with the new trajectories (recomputed here with the engine), byte
// for byte what result.drc then serves; the streams stay open in between. A plain stream still
// ends at `done`; after the client closes its follow streams an update still works.
TEST(Daemon, TrajectoryUpdateReachesOpenFollowStreams) {
  const IglooHouse ih;
  const std::string &igloo = ih.igloo, &house = ih.house;
  const json& features = ih.features;
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data", {"--stream-batch-points", "300"});
  const int port = d.port();
  if (!engine_caps(port)["morph"].get<bool>()) GTEST_SKIP() << "this build has no morph pipeline yet";
  json a = upload(port, igloo, "igloo"), b = upload(port, house, "house");
  const Reference ref1 = reference_morph(igloo, house, features);
  auto sub = pt::post_json(port, "/api/v1/jobs", {{"mesh_a", a["id"]}, {"mesh_b", b["id"]}, {"features", features}});
  ASSERT_EQ(sub.status, 202u) << sub.body;
  const std::string id = sub.json()["id"];
  const std::string stream = "/api/v1/jobs/" + id + "/stream";

  // opened while the job is queued or running: the usual stream up to `done`, then it stays open
  pt::WsClient during(port, stream + "?follow=true");
  during.set_timeout(30);
  StreamResult s1;
  ASSERT_TRUE(read_stream(during, s1, "done")) << "last event: " << s1.last_type;
  EXPECT_EQ(s1.events.front()["follow"], true);
  json job = wait_job(port, id);
  ASSERT_EQ(job["state"], "done");
  EXPECT_EQ(job["revision"], 1);
  const int total = job["patches"]["total"];
  const auto batches = expected_batches(ref1.merged, total, 300);
  ASSERT_GE(batches.size(), 2u) << "several frames per revision";

  // a plain stream is unchanged: replay, done, close (1000)
  StreamResult plain = follow(port, id);
  EXPECT_EQ(plain.last_type, "done");
  EXPECT_EQ(plain.events.front()["follow"], false);
  // a follow stream opened after the end: the replay of revision 1, done, and it stays open
  pt::WsClient after(port, stream + "?follow=1");
  after.set_timeout(30);
  StreamResult s2;
  ASSERT_TRUE(read_stream(after, s2, "done"));
  EXPECT_EQ(s2.frames.size(), batches.size());

  // revision 2: both open streams get it live
  const json f2 = updated_features(features, kUpdate2);
  const Reference ref2 = retrajectory_reference(ref1, f2);
  ASSERT_GT(control_point_change(ref1, ref2), 20 * ref1.step) << "the edit must move control points far beyond the quantization";
  const auto t0 = std::chrono::steady_clock::now();
  put_trajectories(port, id, kUpdate2, 2);
  const double put_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const std::string drc2 = pt::get(port, "/api/v1/jobs/" + id + "/result.drc").body;
  EXPECT_EQ(read_revision(during, s1, ref2, 2, batches), drc2) << "the live frames are result.drc's, byte for byte";
  std::printf("revision 2 on an open follow stream: %zu frames, %zu bytes (PUT round trip %.1f ms, frames queued before it answered)\n",
              batches.size(), drc2.size(), put_ms);
  EXPECT_EQ(read_revision(after, s2, ref2, 2, batches), drc2);
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + id + "/result.drc?revision=2").body, drc2);

  // revision 3 on the same sockets
  const json f3 = updated_features(f2, kUpdate3);
  const Reference ref3 = retrajectory_reference(ref1, f3);
  ASSERT_GT(control_point_change(ref2, ref3), 20 * ref1.step);
  put_trajectories(port, id, kUpdate3, 3);
  const std::string drc3 = pt::get(port, "/api/v1/jobs/" + id + "/result.drc").body;
  EXPECT_NE(drc3, drc2);
  EXPECT_EQ(read_revision(during, s1, ref3, 3, batches), drc3);
  EXPECT_EQ(read_revision(after, s2, ref3, 3, batches), drc3);

  // the client closes its follow streams; the next update works as before and a late plain
  // subscriber gets it as the replay
  during.close();
  after.close();
  put_trajectories(port, id, kUpdate2, 4);
  const std::string drc4 = pt::get(port, "/api/v1/jobs/" + id + "/result.drc").body;
  StreamResult late = follow(port, id);
  EXPECT_EQ(late.last_type, "done");
  std::string replayed;
  for (const Received& rx : late.frames) {
    EXPECT_EQ(rx.frame.revision, 4);
    EXPECT_TRUE(rx.replay);
    check_frame_against(ref2, rx);
    replayed += rx.message;
  }
  EXPECT_EQ(replayed, drc4);
  EXPECT_EQ(pt::get(port, "/healthz").status, 200u);
}

// An update of a job that has no open stream at all: a new revision as before (the PUT answers
// it, result.drc serves it and decodes to the new trajectories, revision 1 stays served), and a
// later subscriber, plain or follow, gets it as its replay.
TEST(Daemon, TrajectoryUpdateWithoutOpenStreams) {
  const IglooHouse ih;
  const std::string &igloo = ih.igloo, &house = ih.house;
  const json& features = ih.features;
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data");
  const int port = d.port();
  if (!engine_caps(port)["morph"].get<bool>()) GTEST_SKIP() << "this build has no morph pipeline yet";
  json a = upload(port, igloo, "igloo"), b = upload(port, house, "house");
  auto sub = pt::post_json(port, "/api/v1/jobs", {{"mesh_a", a["id"]}, {"mesh_b", b["id"]}, {"features", features}});
  ASSERT_EQ(sub.status, 202u) << sub.body;
  const std::string id = sub.json()["id"];
  json job = wait_job(port, id);
  ASSERT_EQ(job["state"], "done");
  const int total = job["patches"]["total"];
  const std::string drc1 = pt::get(port, "/api/v1/jobs/" + id + "/result.drc").body;

  const Reference ref2 = retrajectory_reference(reference_morph(igloo, house, features), updated_features(features, kUpdate2));
  put_trajectories(port, id, kUpdate2, 2);
  auto drc = pt::get(port, "/api/v1/jobs/" + id + "/result.drc");
  ASSERT_EQ(drc.status, 200u);
  const auto frames = pt::parse_frames(drc.body);
  EXPECT_TRUE(covers_each_patch_once(drc_patches(frames), total));
  for (const auto& f : frames) {
    EXPECT_EQ(f.revision, 2);
    check_frame_against(ref2, {polymorph::exporter::decode_draco_patch(f.payload).patches, f, "", false});
  }
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + id + "/result.drc?revision=1").body, drc1);
  EXPECT_EQ(pt::get(port, "/api/v1/jobs/" + id).json()["revision"], 2);

  StreamResult late = follow(port, id);
  EXPECT_EQ(late.last_type, "done");
  std::string replayed;
  for (const Received& rx : late.frames) replayed += rx.message;
  EXPECT_EQ(replayed, drc.body);
  pt::WsClient ws(port, "/api/v1/jobs/" + id + "/stream?follow=true");
  ws.set_timeout(30);
  StreamResult f;
  ASSERT_TRUE(read_stream(ws, f, "done"));
  EXPECT_EQ(f.events.front()["job"]["revision"], 2);
  replayed.clear();
  for (const Received& rx : f.frames) replayed += rx.message;
  EXPECT_EQ(replayed, drc.body);
  ws.close();
}

TEST(Daemon, DecomposeAndPathPreviewOnSpotBlub) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data");
  const int port = d.port();
  json caps = engine_caps(port);
  if (!caps["decompose"].get<bool>() || !caps["path"].get<bool>()) GTEST_SKIP() << "this build has no decomposition yet";
  json spot = upload(port, kSpot, "spot"), blub = upload(port, kBlub, "blub");
  json body = {{"mesh_a", spot["id"]}, {"mesh_b", blub["id"]}, {"features", octahedral_features(kSpot, kBlub)}};
  EXPECT_TRUE(valid(body, "job-request.schema.json"));
  json dry = body;
  dry["dry_run"] = true;
  for (const auto& [target, req] : {std::pair<std::string, json>{"/api/v1/jobs/decompose", body},
                                    std::pair<std::string, json>{"/api/v1/jobs", dry}}) {
    auto a = pt::post_json(port, target, req);
    ASSERT_EQ(a.status, 200u) << target << ": " << a.body;
    json dec = a.json();
    EXPECT_TRUE(valid(dec, "decomposition.schema.json"));
    ASSERT_EQ(dec["patches"].size(), 8u);  // octahedral net: 8 triangular patches
    EXPECT_EQ(dec["chains"].size(), 12u);
    EXPECT_EQ(dec["features"].size(), 6u);
    EXPECT_EQ(dec["genus"], 0);
    // every face of the (refined) meshes in exactly one patch; per patch the face counts add up
    std::vector<long> count_a(8, 0), count_b(8, 0);
    for (int p : dec["face_patch_a"]) {
      ASSERT_GE(p, 0);
      ASSERT_LT(p, 8);
      ++count_a[static_cast<size_t>(p)];
    }
    for (int p : dec["face_patch_b"]) {
      ASSERT_GE(p, 0);
      ASSERT_LT(p, 8);
      ++count_b[static_cast<size_t>(p)];
    }
    for (size_t p = 0; p < 8; ++p) {
      EXPECT_EQ(dec["patches"][p]["chains"].size(), 3u);
      EXPECT_EQ(dec["patches"][p]["faces_a"].get<long>(), count_a[p]);
      EXPECT_EQ(dec["patches"][p]["faces_b"].get<long>(), count_b[p]);
    }
    // chains run between their features
    for (const auto& c : dec["chains"]) {
      EXPECT_EQ(c["path_a"].front(), dec["features"][c["from"].get<size_t>()]["a"]);
      EXPECT_EQ(c["path_a"].back(), dec["features"][c["to"].get<size_t>()]["a"]);
      EXPECT_EQ(c["path_b"].front(), dec["features"][c["from"].get<size_t>()]["b"]);
      EXPECT_EQ(c["points_a"].size(), c["path_a"].size());
    }
  }
  // no job was created by the dry runs
  EXPECT_TRUE(pt::get(port, "/api/v1/jobs").json()["jobs"].empty());

  // chain preview: a path of edges from one vertex to another
  auto mesh = polymorph::io::load_mesh_file(kSpot).mesh;
  auto p = pt::post_json(port, "/api/v1/meshes/" + spot["id"].get<std::string>() + "/path", {{"from", 3}, {"to", 120}});
  ASSERT_EQ(p.status, 200u) << p.body;
  json path = p.json();
  EXPECT_TRUE(valid(path, "path.schema.json"));
  ASSERT_GE(path["vertices"].size(), 2u);
  EXPECT_EQ(path["vertices"].front(), 3);
  EXPECT_EQ(path["vertices"].back(), 120);
  double length = 0;
  for (size_t i = 0; i + 1 < path["vertices"].size(); ++i) {
    polymorph::Vertex u(path["vertices"][i].get<int>()), v(path["vertices"][i + 1].get<int>());
    ASSERT_TRUE(mesh.find_halfedge(u, v).is_valid()) << "not an edge: " << u.idx() << "-" << v.idx();
    length += (mesh.position(u) - mesh.position(v)).norm();
  }
  EXPECT_NEAR(path["length"].get<double>(), length, 1e-9 * length);
  // a bad feature file is refused with the field path
  json bad = body;
  bad["features"]["chains"].push_back({0, 0});
  expect_error(pt::post_json(port, "/api/v1/jobs/decompose", bad), 400, "invalid_features");
  json nogenus = body;
  nogenus["mesh_b"] = upload(port, kData + "/genus1/small/torus_16x8.obj", "torus")["id"];
  auto ng = pt::post_json(port, "/api/v1/jobs/decompose", nogenus);
  EXPECT_EQ(ng.status, 422u) << ng.body;
  EXPECT_TRUE(valid(ng.json(), "error.schema.json"));
}

// POST /api/v1/jobs/suggest answers the feature file with the suggested pairs, the same document
// as `polymorph suggest` (the engine's correspond::suggest on the same meshes); bad fields are
// 400 naming the field.
TEST(Daemon, SuggestPairsOnSpotBlub) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data");
  const int port = d.port();
  if (!engine_caps(port).value("suggest", false)) GTEST_SKIP() << "this build has no suggested pairs";
  json spot = upload(port, kSpot, "spot"), blub = upload(port, kBlub, "blub");
  const json features = json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_pairs.json"));
  json body = {{"mesh_a", spot["id"]}, {"mesh_b", blub["id"]}, {"features", features}, {"count", 5}};
  EXPECT_TRUE(valid(body, "suggest-request.schema.json"));
  auto a = pt::post_json(port, "/api/v1/jobs/suggest", body);
  ASSERT_EQ(a.status, 200u) << a.body;
  const json out = a.json();
  EXPECT_TRUE(valid(out, "suggest.schema.json"));
  EXPECT_TRUE(valid(out, "features.schema.json"));
  ASSERT_EQ(out["suggestions"].size(), 5u);
  EXPECT_EQ(out["features"].size(), features["features"].size() + 5);
  polymorph::correspond::SuggestOptions opt;
  opt.count = 5;
  const json local = polymorph::correspond::suggest(polymorph::io::load_mesh_file(kSpot).mesh, polymorph::io::load_mesh_file(kBlub).mesh,
                                                    features, opt);
  EXPECT_EQ(out, local);
  // the answer goes back as a job's feature file as it is
  auto dec = pt::post_json(port, "/api/v1/jobs/decompose", {{"mesh_a", spot["id"]}, {"mesh_b", blub["id"]}, {"features", out}});
  EXPECT_EQ(dec.status, 200u) << dec.body;
  // no pairs and no count: the default count, principal axes
  auto none = pt::post_json(port, "/api/v1/jobs/suggest", {{"mesh_a", spot["id"]}, {"mesh_b", blub["id"]}, {"features", {{"features", json::array()}}}});
  ASSERT_EQ(none.status, 200u) << none.body;
  EXPECT_TRUE(valid(none.json(), "suggest.schema.json"));
  EXPECT_EQ(none.json()["suggestions"].size(), 8u);
  EXPECT_EQ(none.json()["alignment"]["method"], "principal_axes_icp");
  // bad input: 400 naming the field, 404 for an unknown mesh, 405 for another method
  auto names = [](const pt::HttpAnswer& r, const std::string& field) {
    EXPECT_NE(r.json()["error"].value("message", "").find(field), std::string::npos) << r.body;
  };
  body["count"] = 0;
  auto zero = pt::post_json(port, "/api/v1/jobs/suggest", body);
  expect_error(zero, 400, "invalid_argument");
  names(zero, "'count'");
  EXPECT_EQ(zero.json()["error"]["details"]["field"], "count");
  body["count"] = 3;
  body["features"]["features"][2]["b"] = 100000;
  auto range = pt::post_json(port, "/api/v1/jobs/suggest", body);
  expect_error(range, 400, "invalid_features");
  names(range, "features[2].b");
  body.erase("features");
  expect_error(pt::post_json(port, "/api/v1/jobs/suggest", body), 400, "invalid_features");
  body["features"] = features;
  body["mesh_b"] = "0123456789abcdef0123456789abcdef";
  expect_error(pt::post_json(port, "/api/v1/jobs/suggest", body), 404, "not_found");
  expect_error(pt::get(port, "/api/v1/jobs/suggest"), 405, "method_not_allowed");
}

TEST(Daemon, CancelQueueFullAndPerClientLimits) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data", {"--job-workers", "1", "--max-queued-jobs", "2", "--max-jobs-per-client", "3"});
  const int port = d.port();
  if (!engine_caps(port)["morph"].get<bool>()) GTEST_SKIP() << "this build has no morph pipeline yet";
  json spot = upload(port, kSpot, "spot"), blub = upload(port, kBlub, "blub");
  json body = {{"mesh_a", spot["id"]}, {"mesh_b", blub["id"]}, {"features", octahedral_features(kSpot, kBlub)}};
  std::vector<std::string> ids;
  std::vector<unsigned> statuses;
  for (int i = 0; i < 5; ++i) {
    auto a = pt::post_json(port, "/api/v1/jobs", body);
    statuses.push_back(a.status);
    if (a.status == 202u) {
      ids.push_back(a.json()["id"]);
      // let the worker take the first job, so the queue holds only the later ones
      for (int k = 0; i == 0 && k < 2000 && pt::get(port, "/api/v1/jobs/" + ids[0]).json()["state"] == "queued"; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    } else if (a.status == 503u) {
      expect_error(a, 503, "overloaded");
      EXPECT_FALSE(a.header("retry-after").empty());
    } else {
      expect_error(a, 429, "limit_exceeded");
    }
  }
  // at most 1 running + 2 waiting fit; a client may hold 3: the 4th and 5th are refused
  EXPECT_EQ(ids.size(), 3u);
  EXPECT_NE(statuses[3], 202u);
  EXPECT_NE(statuses[4], 202u);
  ASSERT_GE(ids.size(), 2u);
  // cancel the last one (queued, or running by now): it ends canceled, and its stream says so
  auto del = pt::http_call(port, http::verb::delete_, "/api/v1/jobs/" + ids.back());
  EXPECT_EQ(del.status, 202u) << del.body;
  EXPECT_TRUE(valid(del.json(), "job.schema.json"));
  json j = wait_job(port, ids.back());
  EXPECT_EQ(j["state"], "canceled") << j.dump();
  EXPECT_EQ(j["error"]["code"], "canceled");
  StreamResult s = follow(port, ids.back());
  EXPECT_EQ(s.last_type, "canceled");
  expect_error(pt::get(port, "/api/v1/jobs/" + ids.back() + "/result.glb"), 409, "conflict");
  // the others finish
  for (size_t i = 0; i + 1 < ids.size(); ++i) EXPECT_EQ(wait_job(port, ids[i])["state"], "done");
  auto list = pt::get(port, "/api/v1/jobs");
  EXPECT_TRUE(valid(list.json(), "job-list.schema.json"));
  EXPECT_EQ(list.json()["jobs"].size(), ids.size());
  auto m = pt::get(port, "/metrics").body;
  EXPECT_NE(m.find("polymorphd_jobs{state=\"canceled\"} 1"), std::string::npos) << m;
  EXPECT_NE(m.find("polymorphd_stage_duration_ms_count{stage=\"overlay\"}"), std::string::npos) << m;
}
