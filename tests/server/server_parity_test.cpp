// One morph, two front ends: `polymorph morph` and a job on a real polymorphd run the same
// pipeline (pipeline::run and the exporters of pipeline/outputs.h), so they must give the same
// stats (except timings and file paths), the same merged mesh, the same glb bytes and the same
// Draco stream. The second case is a glTF upload with an embedded base color texture (the Duck)
// morphed into an OBJ with UVs: the job keeps the texture and cross-fades it, as the CLI does.

#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "harness.h"
#include "net_cases.h"
#include "polymorph/export/draco.h"
#include "polymorph/io/load.h"

namespace pt = polymorph::test;
using nlohmann::json;
namespace http = boost::beast::http;
namespace fs = std::filesystem;

namespace {

const std::string kData = POLYMORPH_SHARED_DATA;

struct IgnoreSigpipe {
  IgnoreSigpipe() { std::signal(SIGPIPE, SIG_IGN); }
} ignore_sigpipe;

struct Result {
  json stats;
  std::string glb;
  std::string drc;
};

Result run_cli(const std::string& a, const std::string& b, const json& features, const pt::TempDir& dir) {
  const std::string feat = dir.path() + "/features.json", glb = dir.path() + "/cli.glb", drc = dir.path() + "/cli.drc",
                    stats = dir.path() + "/cli_stats.json";
  std::ofstream(feat) << features.dump();
  const std::string cmd = std::string(POLYMORPH_CLI) + " morph '" + a + "' '" + b + "' --features '" + feat + "' -o '" + glb +
                          "' --draco '" + drc + "' --stats '" + stats + "' --quiet > /dev/null 2> '" + dir.path() + "/cli.err'";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << pt::read_bytes(dir.path() + "/cli.err");
  if (rc != 0) return {};
  return {json::parse(pt::read_bytes(stats)), pt::read_bytes(glb), pt::read_bytes(drc)};
}

std::string upload(int port, const std::string& path, const std::string& type) {
  auto a = pt::http_call(port, http::verb::post, "/api/v1/meshes?name=" + fs::path(path).stem().string(), pt::read_bytes(path), type);
  EXPECT_EQ(a.status, 201u) << a.body;
  return a.json().value("id", "");
}

Result run_job(int port, const std::string& a, const std::string& type_a, const std::string& b, const json& features,
               const json& fields = json::object()) {
  json body = {{"mesh_a", upload(port, a, type_a)}, {"mesh_b", upload(port, b, "model/obj")}, {"features", features}};
  for (const auto& [k, v] : fields.items()) body[k] = v;
  auto sub = pt::post_json(port, "/api/v1/jobs", body);
  EXPECT_EQ(sub.status, 202u) << sub.body;
  if (sub.status != 202u) return {};
  const std::string id = sub.json()["id"];
  json job;
  for (int i = 0; i < 3000; ++i) {
    job = pt::get(port, "/api/v1/jobs/" + id).json();
    if (job["state"] != "queued" && job["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(job["state"], "done") << job.dump();
  return {job["stats"], pt::get(port, "/api/v1/jobs/" + id + "/result.glb").body,
          pt::get(port, "/api/v1/jobs/" + id + "/result.drc").body};
}

// Drops every "ms" field (stage timings inside the align stats).
void erase_ms(json& j) {
  if (j.is_object()) {
    j.erase("ms");
    for (auto& [key, value] : j.items()) erase_ms(value);
  } else if (j.is_array()) {
    for (auto& value : j) erase_ms(value);
  }
}

// The stats without what depends on the clock or on where a front end wrote its files.
json comparable(json s) {
  s.erase("timings_ms");
  s.erase("cpu_ms");
  erase_ms(s);
  if (s.contains("output")) {
    s["output"].erase("glb");
    if (s["output"].contains("draco")) s["output"]["draco"].erase("path");
  }
  return s;
}

void expect_same(const Result& cli, const Result& job) {
  ASSERT_FALSE(cli.glb.empty());
  ASSERT_FALSE(job.glb.empty());
  const json c = comparable(cli.stats), j = comparable(job.stats);
  EXPECT_EQ(c, j) << "CLI stats:\n" << c.dump(1) << "\njob stats:\n" << j.dump(1);
  EXPECT_EQ(cli.stats["merged"], job.stats["merged"]);
  EXPECT_TRUE(cli.glb == job.glb) << "glb bytes differ: " << cli.glb.size() << " vs " << job.glb.size();
  // The same frames and payloads; only the revision differs (`--draco` writes revision 0, a
  // job's first result is revision 1).
  const auto fc = pt::parse_frames(cli.drc), fj = pt::parse_frames(job.drc);
  ASSERT_EQ(fc.size(), fj.size());
  ASSERT_FALSE(fc.empty());
  for (size_t i = 0; i < fc.size(); ++i) {
    EXPECT_EQ(fc[i].patch, fj[i].patch) << i;
    EXPECT_EQ(fc[i].patches_total, fj[i].patches_total) << i;
    EXPECT_EQ(fc[i].revision, 0) << i;
    EXPECT_EQ(fj[i].revision, 1) << i;
    EXPECT_TRUE(fc[i].payload == fj[i].payload) << "frame " << i << " payloads differ";
  }
}

TEST(Parity, CliAndJobGiveTheSameMorph) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data");
  const std::string a = kData + "/genus0/small/spot_dec300.obj", b = kData + "/genus0/small/blub_dec300.obj";
  const json features = json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"));
  const Result cli = run_cli(a, b, features, dir);
  const Result job = run_job(d.port(), a, "model/obj", b, features);
  expect_same(cli, job);
  EXPECT_EQ(job.stats["invariants"]["ok"], true);
  EXPECT_GT(job.stats["merged"]["faces"].get<int>(), 0);
}

TEST(Parity, GltfUploadKeepsItsTextureAndCrossFades) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data");
  const std::string a = kData + "/gltf/khronos/Duck.glb", b = kData + "/genus0/small/spot_control_mesh.obj";
  const json features =
      pt::octahedral_net(polymorph::io::load_mesh_file(a).mesh, polymorph::io::load_mesh_file(b).mesh);
  const Result cli = run_cli(a, b, features, dir);
  const Result job = run_job(d.port(), a, "model/gltf-binary", b, features);
  expect_same(cli, job);
  const json& tex = job.stats["output"]["textures"];
  EXPECT_EQ(tex["mode"], "crossfade") << tex.dump();
  EXPECT_TRUE(tex["a"].is_string()) << tex.dump();
  EXPECT_EQ(job.stats["output"]["primitives"], 2);
}

}  // namespace

TEST(Parity, ArapJobFieldsGiveTheCliMorphAndKeyShapeFrames) {
  pt::TempDir dir;
  pt::Daemon d(dir.path() + "/data");
  const std::string a = kData + "/genus0/small/spot_dec300.obj", b = kData + "/genus0/small/blub_dec300.obj";
  const json features = json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_facing.json"));
  // The job fields become the feature file's options of the same names, which the CLI reads.
  json with_options = features;
  with_options["options"]["interpolation"] = "arap";
  with_options["options"]["keyframes"] = 9;
  const Result cli = run_cli(a, b, with_options, dir);
  const Result job = run_job(d.port(), a, "model/obj", b, features, {{"interpolation", "arap"}, {"keyframes", 9}});
  expect_same(cli, job);
  EXPECT_EQ(job.stats["interpolation"]["mode"], "arap");
  EXPECT_EQ(job.stats["interpolation"]["keyframes"], 9);
  EXPECT_GE(job.stats["quality"]["volume_ratio_min"].get<double>(), 0.8);
  EXPECT_EQ(job.stats["output"]["mode"], "keyshapes");
  for (const auto& f : pt::parse_frames(job.drc)) {
    const auto p = polymorph::exporter::decode_draco_patch(f.payload);
    EXPECT_EQ(p.format, 3);
    EXPECT_EQ(p.keyframes, 9);
  }
  // Bad values are refused before anything is queued, naming the field.
  const json ids = {{"mesh_a", upload(d.port(), a, "model/obj")}, {"mesh_b", upload(d.port(), b, "model/obj")}, {"features", features}};
  for (const auto& [field, value, text] : {std::tuple{"interpolation", json("wobbly"), "'interpolation' must be"},
                                           std::tuple{"pose_scale", json(1), "must be true or false"},
                                           std::tuple{"keyframes", json(1), "must be an integer in 2..1000"}}) {
    json body = ids;
    body[field] = value;
    auto r = pt::post_json(d.port(), "/api/v1/jobs", body);
    EXPECT_EQ(r.status, 400u) << field << ": " << r.body;
    EXPECT_EQ(r.json()["error"]["details"]["field"], field) << r.body;
    EXPECT_NE(r.body.find(text), std::string::npos) << r.body;
  }
  json many = ids;
  many["interpolation"] = "arap";
  many["keyframes"] = 65;
  auto r = pt::post_json(d.port(), "/api/v1/jobs", many);
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_NE(r.body.find("2..64 for arap"), std::string::npos) << r.body;
}

