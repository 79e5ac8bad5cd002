// polymorphd without sockets: hashes, ids, the store, and the request handler called directly.

#include <gtest/gtest.h>

#include <filesystem>

#include <sqlite3.h>
#include <set>
#include <thread>

#include "app.h"
#include "glb_check.h"
#include "harness.h"
#include "jobs.h"
#include "polymorph/export/draco.h"
#include "polymorph/io/load.h"
#include "routes.h"
#include "schema_validator.h"
#include "store.h"
#include "store_open.h"
#include "util.h"

namespace ps = polymorph::server;
namespace pt = polymorph::test;
using nlohmann::json;

namespace {

const std::string kSpot = std::string(POLYMORPH_SHARED_DATA) + "/genus0/small/spot_dec300.obj";
const std::string kBlub = std::string(POLYMORPH_SHARED_DATA) + "/genus0/small/blub_dec300.obj";
const std::string kOpen = std::string(POLYMORPH_SHARED_DATA) + "/negative/cube_no_bottom.obj";

pt::SchemaSet& schemas() {
  static pt::SchemaSet s(std::string(POLYMORPH_SOURCE_DIR) + "/proto/schemas");
  return s;
}

void expect_valid(const json& v, const std::string& schema) {
  auto errors = schemas().validate(v, schema);
  EXPECT_TRUE(errors.empty()) << schema << ": " << (errors.empty() ? "" : errors.front()) << "\n" << v.dump().substr(0, 400);
}

ps::HttpRequest make_req(ps::http::verb verb, const std::string& target, std::string body = "", std::string type = "") {
  ps::HttpRequest r{verb, target, 11};
  if (!type.empty()) r.set(ps::http::field::content_type, type);
  r.body() = std::move(body);
  r.prepare_payload();
  return r;
}

ps::HttpResponse call(ps::App& app, ps::http::verb verb, const std::string& target, std::string body = "", std::string type = "") {
  return ps::resolve(ps::handle_request(app, make_req(verb, target, std::move(body), std::move(type)), "10.0.0.1"));
}

void expect_error(const ps::HttpResponse& r, unsigned status, const std::string& code) {
  EXPECT_EQ(r.result_int(), status) << r.body();
  json j = json::parse(r.body(), nullptr, false);
  expect_valid(j, "error.schema.json");
  if (j.is_object() && j.contains("error")) {
    EXPECT_EQ(j["error"]["code"], code) << r.body();
  }
}

ps::ServerConfig test_config(const std::string& dir) {
  ps::ServerConfig c;
  c.data_dir = dir;
  c.log = false;
  if (pt::on_postgres()) {  // the pg.* run of this suite: a database of its own per data dir
    c.database = pt::pg_database_for(dir);
    c.lease_s = 2;
  }
  return c;
}

/// The store of the suite's backend (SQLite in `dir`, or PostgreSQL in the pg.* run).
std::unique_ptr<ps::Store> open_test_store(const std::string& dir) {
  ps::ServerConfig c = test_config(dir);
  return ps::open_store(c);
}

}  // namespace

TEST(Util, Sha256KnownVectors) {
  EXPECT_EQ(ps::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(ps::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  // 56 bytes: the length field spills into a second padding block.
  EXPECT_EQ(ps::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(ps::sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Util, RandomIdsAre128BitHexAndDistinct) {
  std::set<std::string> seen;
  for (int i = 0; i < 1000; ++i) {
    std::string id = ps::random_id();
    EXPECT_TRUE(ps::is_id(id)) << id;
    seen.insert(id);
  }
  EXPECT_EQ(seen.size(), 1000u);
  EXPECT_FALSE(ps::is_id("abc"));
  EXPECT_FALSE(ps::is_id(std::string(32, 'G')));
}

TEST(Store, RecordsAndBlobsSurviveReopen) {
  pt::TempDir dir;
  std::string blob_sha, job_id = ps::random_id(), mesh_id = ps::random_id();
  {
    auto store = open_test_store(dir.path());
    blob_sha = store->put_blob("hello blob");
    EXPECT_EQ(blob_sha, ps::sha256_hex("hello blob"));
    EXPECT_EQ(store->put_blob("hello blob"), blob_sha);  // same content, same address
    ps::MeshRecord m{mesh_id, "spot", "obj", blob_sha, 10, ps::now_rfc3339(), {{"vertices", 4}}};
    store->put_mesh(m);
    ps::JobRecord j;
    j.id = job_id;
    j.mesh_a = j.mesh_b = mesh_id;
    j.features = {{"features", json::array()}};
    j.client = "10.0.0.1";
    j.state = ps::JobState::kRunning;
    j.stage = "overlay";
    j.created_at = j.updated_at = ps::now_rfc3339();
    store->put_job(j);
    store->put_revision({job_id, 1, blob_sha, blob_sha, nullptr, ps::now_rfc3339()});
    store->put_revision({job_id, 2, blob_sha, blob_sha, json{{"trajectories", json::array()}}, ps::now_rfc3339()});
    store->put_patch_frame(job_id, 1, {1, blob_sha});
    store->put_patch_frame(job_id, 1, {0, blob_sha});
    store->put_patch_frame(job_id, 1, {2, blob_sha, {2, 3, 4}});  // a batched frame
  }
  auto store = open_test_store(dir.path());
  EXPECT_EQ(store->get_blob(blob_sha).value_or(""), "hello blob");
  EXPECT_FALSE(store->get_blob(std::string(64, '0')).has_value());
  auto m = store->get_mesh(mesh_id);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->name, "spot");
  EXPECT_EQ(m->info["vertices"], 4);
  auto j = store->get_job(job_id);
  ASSERT_TRUE(j);
  EXPECT_EQ(j->state, ps::JobState::kRunning);
  EXPECT_EQ(j->stage, "overlay");
  EXPECT_EQ(store->jobs_in_state(ps::JobState::kRunning).size(), 1u);
  EXPECT_EQ(store->get_revision(job_id, 0)->revision, 2);  // newest
  EXPECT_EQ(store->get_revision(job_id, 1)->revision, 1);
  EXPECT_FALSE(store->get_revision(job_id, 3).has_value());
  auto frames = store->patch_frames(job_id, 1);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].patch, 0);
  EXPECT_EQ(frames[0].patches, std::vector<int>{0});
  EXPECT_EQ(frames[1].patch, 1);
  EXPECT_EQ(frames[2].patch, 2);
  EXPECT_EQ(frames[2].patches, (std::vector<int>{2, 3, 4}));
  store->delete_patch_frames(job_id, 1);
  EXPECT_TRUE(store->patch_frames(job_id, 1).empty());
  // No temp files left behind by the atomic writes.
  EXPECT_TRUE(std::filesystem::is_empty(std::filesystem::path(dir.path()) / (pt::on_postgres() ? "blob-cache" : "blobs") / "tmp"));
}

// A data dir written before batched frames (patch_frames without the `patches` column) opens,
// its frames read as one patch each, and new batched frames are stored beside them.
TEST(Store, OpensPatchFramesOfOlderDataDirs) {
  if (pt::on_postgres()) GTEST_SKIP() << "SQLite data dirs only (the PostgreSQL schema has its own migrations)";
  pt::TempDir dir;
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir.path() + "/polymorph.db").c_str(), &db), SQLITE_OK);
    const char* old_schema =
        "CREATE TABLE patch_frames(job_id TEXT NOT NULL, revision INTEGER NOT NULL, patch INTEGER NOT NULL,"
        " sha256 TEXT NOT NULL, PRIMARY KEY(job_id, revision, patch));"
        "INSERT INTO patch_frames VALUES('j', 1, 0, 'aa'), ('j', 1, 1, 'bb');";
    EXPECT_EQ(sqlite3_exec(db, old_schema, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  auto store = ps::open_sqlite_store(dir.path());
  store->put_patch_frame("j", 2, {0, "cc", {0, 1}});
  auto old = store->patch_frames("j", 1);
  ASSERT_EQ(old.size(), 2u);
  EXPECT_EQ(old[1].patches, std::vector<int>{1});
  EXPECT_EQ(old[1].sha256, "bb");
  auto batched = store->patch_frames("j", 2);
  ASSERT_EQ(batched.size(), 1u);
  EXPECT_EQ(batched[0].patches, (std::vector<int>{0, 1}));
}

// The stream's batching rule (exporter::DracoBatcher, shared with polymorph morph --draco):
// a patch that would overflow the pending batch closes it; a batch reaching the limit closes at
// once (a big patch leaves alone as soon as it is done); 0 = one patch per batch.
TEST(Frames, DracoBatcherRule) {
  using Batches = std::vector<std::vector<int>>;
  polymorph::exporter::DracoBatcher b(4096);
  EXPECT_EQ(b.add(0, 100), Batches{});
  EXPECT_EQ(b.add(1, 5000), (Batches{{0}, {1}}));
  EXPECT_EQ(b.add(2, 3000), Batches{});
  EXPECT_EQ(b.add(3, 1000), Batches{});
  EXPECT_EQ(b.pending_points(), 4000u);
  EXPECT_EQ(b.add(4, 96), (Batches{{2, 3, 4}}));  // exactly the limit
  EXPECT_EQ(b.add(5, 4096), (Batches{{5}}));
  EXPECT_EQ(b.add(6, 10), Batches{});
  EXPECT_EQ(b.finish(), std::vector<int>{6});
  EXPECT_TRUE(b.finish().empty());
  polymorph::exporter::DracoBatcher one(0);
  EXPECT_EQ(one.add(0, 3), (Batches{{0}}));
  EXPECT_EQ(one.add(1, 3), (Batches{{1}}));
  EXPECT_TRUE(one.finish().empty());
}

TEST(Frames, EnvelopeRoundTrip) {
  std::string payload = "DRACO\x01\x02";
  std::string f = ps::encode_frame(3, 8, 2, payload);
  ASSERT_EQ(f.size(), 24 + payload.size());
  auto frames = pt::parse_frames(f + ps::encode_frame(4, 8, 2, "x"));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].patch, 3);
  EXPECT_EQ(frames[0].patches_total, 8);
  EXPECT_EQ(frames[0].revision, 2);
  EXPECT_EQ(frames[0].payload, payload);
  EXPECT_EQ(frames[1].payload, "x");
}

TEST(Handler, UploadInfoGeometryWithoutSockets) {
  pt::TempDir dir;
  ps::App app(test_config(dir.path()));
  auto r = call(app, ps::http::verb::post, "/api/v1/meshes?name=spot", pt::read_bytes(kSpot), "model/obj");
  ASSERT_EQ(r.result_int(), 201u) << r.body();
  json m = json::parse(r.body());
  expect_valid(m, "mesh.schema.json");
  EXPECT_EQ(m["vertices"], 152);  // MANIFEST.tsv
  EXPECT_EQ(m["faces"], 300);
  EXPECT_EQ(m["genus"], 0);
  EXPECT_EQ(m["closed"], true);
  EXPECT_EQ(m["components"], 1);
  EXPECT_EQ(m["sha256"], ps::sha256_hex(pt::read_bytes(kSpot)));
  EXPECT_EQ(r[ps::http::field::location], "/api/v1/meshes/" + m["id"].get<std::string>());

  auto g = call(app, ps::http::verb::get, "/api/v1/meshes/" + m["id"].get<std::string>());
  ASSERT_EQ(g.result_int(), 200u);
  EXPECT_EQ(json::parse(g.body()), m);

  // The display glb: one Draco point per welded vertex, _VERTEX_ID = engine id.
  auto geo = call(app, ps::http::verb::get, "/api/v1/meshes/" + m["id"].get<std::string>() + "/geometry");
  ASSERT_EQ(geo.result_int(), 200u) << geo.body();
  EXPECT_EQ(geo[ps::http::field::content_type], "model/gltf-binary");
  auto mesh = polymorph::io::load_mesh_file(kSpot).mesh;
  pt::DisplayMesh d = pt::decode_display_glb(geo.body());
  ASSERT_EQ(d.positions.size(), mesh.n_vertices());
  ASSERT_EQ(d.faces.size(), mesh.n_faces());
  const double ext = (polymorph::Vec3(m["bbox"]["max"][0], m["bbox"]["max"][1], m["bbox"]["max"][2]) -
                      polymorph::Vec3(m["bbox"]["min"][0], m["bbox"]["min"][1], m["bbox"]["min"][2]))
                         .maxCoeff();
  std::set<int> ids;
  for (size_t p = 0; p < d.positions.size(); ++p) {
    const int id = static_cast<int>(d.vertex_id[p]);
    ASSERT_EQ(static_cast<float>(id), d.vertex_id[p]);
    ASSERT_GE(id, 0);
    ASSERT_LT(id, static_cast<int>(mesh.n_vertices()));
    ids.insert(id);
    const polymorph::Vec3& x = mesh.position(polymorph::Vertex(id));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.positions[p][static_cast<size_t>(k)], x[k], ext * 1e-4) << "point " << p;
  }
  EXPECT_EQ(ids.size(), mesh.n_vertices());
  // Faces map to the same vertex triples (through the ids), up to rotation.
  std::set<std::array<int, 3>> want, got;
  auto canon = [](std::array<int, 3> t) {
    while (t[0] != std::min({t[0], t[1], t[2]})) t = {t[1], t[2], t[0]};
    return t;
  };
  for (size_t f = 0; f < mesh.n_faces(); ++f) {
    auto vs = mesh.vertices(polymorph::Face(static_cast<int>(f)));
    want.insert(canon({vs[0].idx(), vs[1].idx(), vs[2].idx()}));
  }
  for (const auto& f : d.faces)
    got.insert(canon({static_cast<int>(d.vertex_id[f[0]]), static_cast<int>(d.vertex_id[f[1]]), static_cast<int>(d.vertex_id[f[2]])}));
  EXPECT_EQ(got, want);
}

TEST(Handler, ErrorPathsWithoutSockets) {
  pt::TempDir dir;
  auto cfg = test_config(dir.path());
  cfg.max_faces = 100;
  ps::App app(cfg);
  using ps::http::verb;
  const std::string unknown = ps::random_id();
  expect_error(call(app, verb::get, "/api/v1/meshes/" + unknown), 404, "not_found");
  expect_error(call(app, verb::get, "/api/v1/meshes/not-an-id"), 404, "not_found");
  expect_error(call(app, verb::get, "/api/v1/jobs/" + unknown), 404, "not_found");
  expect_error(call(app, verb::get, "/api/v1/jobs/" + unknown + "/result.glb"), 404, "not_found");
  expect_error(call(app, verb::delete_, "/api/v1/jobs/" + unknown), 404, "not_found");
  expect_error(call(app, verb::get, "/api/v1/nothing"), 404, "not_found");
  expect_error(call(app, verb::get, "/api/v2/meshes"), 404, "not_found");
  auto r405 = call(app, verb::delete_, "/api/v1/meshes");
  expect_error(r405, 405, "method_not_allowed");
  EXPECT_EQ(r405[ps::http::field::allow], "GET, POST");
  expect_error(call(app, verb::put, "/healthz"), 405, "method_not_allowed");
  expect_error(call(app, verb::post, "/api/v1/meshes", pt::read_bytes(kSpot), "image/png"), 415, "unsupported_format");
  expect_error(call(app, verb::post, "/api/v1/meshes?format=stl", pt::read_bytes(kSpot)), 415, "unsupported_format");
  expect_error(call(app, verb::post, "/api/v1/meshes", "", "model/obj"), 422, "empty_mesh");
  expect_error(call(app, verb::post, "/api/v1/meshes", pt::read_bytes(kOpen), "model/obj"), 422, "open_boundary");
  expect_error(call(app, verb::post, "/api/v1/meshes", pt::read_bytes(kSpot), "model/obj"), 413, "limit_exceeded");
  expect_error(call(app, verb::post, "/api/v1/meshes", "this is not a mesh at all"), 415, "unsupported_format");
  expect_error(call(app, verb::post, "/api/v1/jobs", "{not json", "application/json"), 400, "parse_error");
  expect_error(call(app, verb::post, "/api/v1/jobs", "[1,2]", "application/json"), 400, "invalid_argument");
  expect_error(call(app, verb::post, "/api/v1/jobs", json{{"mesh_a", unknown}, {"mesh_b", unknown}, {"features", json::object()}}.dump()),
               404, "not_found");
  expect_error(call(app, verb::post, "/api/v1/jobs", json{{"mesh_a", "x"}, {"mesh_b", unknown}, {"features", json::object()}}.dump()),
               400, "invalid_argument");
  expect_error(call(app, verb::post, "/api/v1/jobs", json{{"mesh_a", unknown}, {"surprise", 1}}.dump()), 400, "invalid_argument");
  expect_error(call(app, verb::post, "/api/v1/meshes/" + unknown + "/path", "{\"from\": 0, \"to\": 1}"), 404, "not_found");
  expect_error(call(app, verb::post, "/api/v1/meshes/" + unknown + "/path", "{\"from\": -1, \"to\": 1}"), 400, "invalid_argument");
  expect_error(call(app, verb::get, "/api/v1/jobs/" + unknown + "/stream"), 404, "not_found");
  expect_error(call(app, verb::put, "/api/v1/jobs/" + unknown + "/trajectories", "{\"trajectories\": []}"), 404, "not_found");
  expect_error(call(app, verb::put, "/api/v1/jobs/" + unknown + "/trajectories", "{\"trajectories\": 3}"), 400, "invalid_trajectory");
  expect_error(call(app, verb::get, "/no-such-file.js"), 404, "not_found");
  expect_error(call(app, verb::get, "/../../etc/passwd"), 404, "not_found");
}

TEST(Handler, TokenGuardsEveryApiRoute) {
  pt::TempDir dir;
  auto cfg = test_config(dir.path());
  cfg.token = "s3cret";
  ps::App app(cfg);
  auto with = [&](const std::string& target, const std::string& auth) {
    auto req = make_req(ps::http::verb::get, target);
    if (!auth.empty()) req.set(ps::http::field::authorization, auth);
    return ps::resolve(ps::handle_request(app, req, "10.0.0.1"));
  };
  expect_error(with("/api/v1/meshes", ""), 401, "unauthorized");
  expect_error(with("/api/v1/meshes", "Bearer wrong"), 401, "unauthorized");
  expect_error(with("/api/v1/meshes", "Bearer s3cret-and-more"), 401, "unauthorized");
  expect_error(with("/api/v1/jobs/" + ps::random_id(), "Basic czNjcmV0"), 401, "unauthorized");
  EXPECT_EQ(with("/api/v1/meshes", "Bearer s3cret").result_int(), 200u);
  EXPECT_EQ(with("/api/v1/meshes?access_token=s3cret", "").result_int(), 200u);
  EXPECT_EQ(with("/healthz", "").result_int(), 200u);
  EXPECT_EQ(with("/metrics", "").result_int(), 200u);
}

TEST(Handler, HealthAndMetricsMatchTheContract) {
  pt::TempDir dir;
  ps::App app(test_config(dir.path()));
  auto h = call(app, ps::http::verb::get, "/healthz");
  ASSERT_EQ(h.result_int(), 200u);
  expect_valid(json::parse(h.body()), "health.schema.json");
  auto m = call(app, ps::http::verb::get, "/metrics");
  ASSERT_EQ(m.result_int(), 200u);
  for (const char* name : {"polymorphd_requests_total", "polymorphd_jobs{state=\"queued\"}", "polymorphd_queue_depth",
                           "polymorphd_stage_duration_ms", "polymorphd_ws_connections"})
    EXPECT_NE(m.body().find(name), std::string::npos) << name;
}

TEST(Jobs, RunningJobsGoBackToTheQueueOnStart) {
  // A job a crashed process left "running" is started again (attempts + 1) by the next one.
  pt::TempDir dir;
  std::string job_id = ps::random_id(), mesh_id;
  {
    ps::App app(test_config(dir.path()));
    auto r = call(app, ps::http::verb::post, "/api/v1/meshes", pt::read_bytes(kSpot), "model/obj");
    ASSERT_EQ(r.result_int(), 201u);
    mesh_id = json::parse(r.body())["id"];
    ps::JobRecord j;
    j.id = job_id;
    j.mesh_a = mesh_id;
    j.mesh_b = mesh_id;
    j.features = {{"features", json::array()}, {"chains", json::array()}};
    j.client = "10.0.0.1";
    j.state = ps::JobState::kRunning;
    j.stage = "overlay";
    j.attempts = 1;
    j.created_at = j.updated_at = ps::now_rfc3339();
    app.store->put_job(j);
    app.shutdown();
  }
  ps::App app(test_config(dir.path()));
  std::optional<ps::JobRecord> j;
  for (int i = 0; i < 600; ++i) {
    j = app.jobs.get(job_id);
    if (j && ps::is_terminal(j->state)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(j);
  EXPECT_TRUE(ps::is_terminal(j->state)) << ps::job_state_name(j->state);
  EXPECT_EQ(j->attempts, 2);
  expect_valid(ps::job_json(*j), "job.schema.json");
}
