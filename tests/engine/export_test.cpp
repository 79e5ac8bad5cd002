// glTF morph export: the animation reproduces the trajectories at every sample, frame 0 is A and
// the last frame is B, the Khronos validator finds no errors.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>

#include "gltf_reader.h"
#include "morph_fixture.h"
#include "polymorph/export/draco.h"
#include "polymorph/export/gltf.h"
#include "polymorph/io/load.h"
#include "polymorph/morph/trajectory.h"

namespace polymorph {
namespace {

using test::Glb;

// Positions the glTF plays at animation sample `s`: base + sum_k weight_k target_k (in double).
std::vector<Vec3> played(const Glb& g, int prim, size_t s) {
  const auto& p = g.doc["meshes"][0]["primitives"][static_cast<size_t>(prim)];
  const auto base = g.floats(p["attributes"]["POSITION"].get<int>());
  const auto& sampler = g.doc["animations"][0]["samplers"][0];
  const auto w = g.floats(sampler["output"].get<int>());
  const size_t nt = p["targets"].size();
  std::vector<Vec3> out(base.size());
  for (size_t i = 0; i < base.size(); ++i) out[i] = Vec3(base[i][0], base[i][1], base[i][2]);
  for (size_t k = 0; k < nt; ++k) {
    const auto t = g.floats(p["targets"][k]["POSITION"].get<int>());
    const double wk = w[s * nt + k][0];
    for (size_t i = 0; i < base.size(); ++i) out[i] += wk * Vec3(t[i][0], t[i][1], t[i][2]);
  }
  return out;
}

double max_dist(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

TEST(ExportGltf, StraightMorphPlaysTheStraightLinesAtEverySample) {
  const auto s = test::sphere_morph(3);
  const auto& m = s.merged;
  exporter::MorphGlbInfo info;
  const std::string glb = exporter::write_morph_glb(m, morph::straight_trajectories(m), {}, &info);
  EXPECT_TRUE(info.bezier);
  EXPECT_EQ(info.targets, 3);
  const Glb g = Glb::parse(glb);
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  ASSERT_EQ(prim["targets"].size(), 3u);
  EXPECT_EQ(g.indices(prim["indices"].get<int>()).size(), m.faces.size() * 3);
  const auto times = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  ASSERT_GE(times.size(), 2u);
  const auto tr = morph::straight_trajectories(m);
  for (size_t s_i = 0; s_i < times.size(); ++s_i) {
    const double time = times[s_i][0] / 2.0;  // default duration 2 s
    EXPECT_LT(max_dist(played(g, 0, s_i), tr.positions(time)), 1e-5) << "sample " << s_i;
  }
  // Frame 0 is A's surface, the last frame B's.
  const auto first = played(g, 0, 0), last = played(g, 0, times.size() - 1);
  EXPECT_LT(max_dist(first, m.pos_a), 1e-6);
  EXPECT_LT(max_dist(last, m.pos_b), 1e-5);
  EXPECT_LT(test::rel_diff(test::area_at(first, m.faces), test::area_at(m.pos_a, m.faces)), 1e-5);
  EXPECT_LT(test::rel_diff(test::area_at(last, m.faces), test::area_at(m.pos_b, m.faces)), 1e-5);
}

TEST(ExportGltf, CurvedTrajectoriesAreExactAtSamplesWithEasing) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.easing = morph::Easing::parse("ease-in-out");
  set.features.push_back({.feature = 4, .tangent_a = Vec3(0, 0, 3), .tangent_b = Vec3(1, 0, -2)});
  set.features.push_back({.feature = 0, .tangent_a = Vec3(0, 2, 0), .tangent_b = std::nullopt});
  const auto tr = morph::compute_trajectories(m, set);
  const Glb g = Glb::parse(exporter::write_morph_glb(m, tr, {.samples = 25, .duration = 3.0}));
  const auto times = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  ASSERT_EQ(times.size(), 25u);
  for (size_t i = 0; i < times.size(); ++i)
    EXPECT_LT(max_dist(played(g, 0, i), tr.positions(times[i][0] / 3.0)), 1e-5) << "sample " << i;
  EXPECT_EQ(g.doc["meshes"][0]["extras"]["polymorph"]["mode"], "bezier");
}

TEST(ExportGltf, PerFeatureTimingFallsBackToKeyShapes) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 2, .start = 0.0, .end = 0.5});
  set.features.push_back({.feature = 3, .start = 0.4, .end = 1.0});
  const auto tr = morph::compute_trajectories(m, set);
  ASSERT_FALSE(tr.uniform_timing());
  exporter::MorphGlbInfo info;
  const Glb g = Glb::parse(exporter::write_morph_glb(m, tr, {.keyframes = 9}, &info));
  EXPECT_FALSE(info.bezier);
  EXPECT_EQ(info.targets, 8);
  const auto times = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  ASSERT_EQ(times.size(), 9u);
  for (size_t k = 0; k < 9; ++k)
    EXPECT_LT(max_dist(played(g, 0, k), tr.positions(static_cast<double>(k) / 8.0)), 1e-5) << "key " << k;
  EXPECT_LT(max_dist(played(g, 0, 8), m.pos_b), 1e-5);
}

TEST(ExportGltf, ValidatorFindsNoErrors) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 2, .tangent_a = Vec3(0.5, 0, 0), .start = 0.1, .end = 0.7});
  const auto tr = morph::compute_trajectories(m, set);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"straight", exporter::write_morph_glb(m)},
      {"keyshapes", exporter::write_morph_glb(m, tr, {.keyframes = 6})},
      {"static", exporter::write_static_glb(tr.positions(0.5), m.faces)},
  };
  for (const auto& [name, bytes] : files) {
    const auto report = test::validate_gltf(bytes, name);
    EXPECT_EQ(report["errors"], 0) << name << ": " << report.dump(1);
    EXPECT_EQ(report["warnings"], 0) << name << ": " << report.dump(1);
  }
}

TEST(ExportGltf, ObjFrameHasEveryVertexAndFace) {
  const auto s = test::sphere_morph(1);
  const std::string obj = exporter::write_obj(s.merged.pos_b, s.merged.faces);
  size_t v = 0, f = 0;
  for (size_t pos = 0; pos < obj.size();) {
    const size_t eol = obj.find('\n', pos);
    const std::string line = obj.substr(pos, eol - pos);
    v += line.rfind("v ", 0) == 0;
    f += line.rfind("f ", 0) == 0;
    pos = eol == std::string::npos ? obj.size() : eol + 1;
  }
  EXPECT_EQ(v, s.merged.n_vertices());
  EXPECT_EQ(f, s.merged.n_faces());
}

TEST(ExportGltf, RejectsMismatchedTrajectories) {
  const auto s = test::sphere_morph(1);
  auto tr = morph::straight_trajectories(s.merged);
  tr.p1.pop_back();
  tr.p0.pop_back();
  try {
    exporter::write_morph_glb(s.merged, tr);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
  MergedMesh empty;
  EXPECT_THROW(exporter::write_morph_glb(empty), Error);
}

}  // namespace
}  // namespace polymorph

namespace polymorph {
namespace {

// Rotates a face so its smallest index comes first (same orientation).
std::array<int, 3> canonical(std::array<int, 3> f) {
  while (f[0] > f[1] || f[0] > f[2]) f = {f[1], f[2], f[0]};
  return f;
}

double range_of(const std::vector<Vec3>& pts, const std::vector<size_t>& which) {
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (size_t i : which) {
    lo = lo.cwiseMin(pts[i]);
    hi = hi.cwiseMax(pts[i]);
  }
  return (hi - lo).maxCoeff();
}

TEST(ExportDraco, RoundTripWithinQuantizationAndSameConnectivity) {
  const auto s = test::sphere_morph(4);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 4, .tangent_a = Vec3(0, 0, 2), .tangent_b = Vec3(1, 1, 0), .start = 0.1, .end = 0.8});
  const auto tr = morph::compute_trajectories(m, set);
  const exporter::DracoPatchOptions opt;
  const auto patches = exporter::encode_draco_patches(m, tr, opt);
  ASSERT_EQ(patches.size(), 8u);
  size_t bytes = 0, raw = 0, faces_total = 0;
  for (const auto& p : patches) {
    bytes += p.bytes.size();
    raw += p.raw_bytes;
    const auto d = exporter::decode_draco_patch(p.bytes);
    EXPECT_EQ(d.patch, p.patch);
    EXPECT_EQ(d.points, p.vertices);
    ASSERT_EQ(d.faces.size(), p.faces);
    faces_total += d.faces.size();
    for (const char* name : {"position_a", "position_b", "control_1_offset", "control_2_offset", "timing", "vertex_id"}) {
      ASSERT_TRUE(d.attributes.count(name)) << name;
      EXPECT_EQ(p.header["attributes"][name], d.unique_ids.at(name)) << name;
    }
    // The decoder rebuilds the absolute control points from their offsets.
    ASSERT_TRUE(d.attributes.count("control_1") && d.attributes.count("control_2"));
    EXPECT_EQ(d.patches, std::vector<int>{p.patch});
    EXPECT_FALSE(d.attributes.count("patch_id"));
    // Map decoded points back to merged vertices and compare.
    std::vector<size_t> ids;
    for (const auto& row : d.attributes.at("vertex_id")) ids.push_back(static_cast<size_t>(row[0]));
    const std::pair<const char*, const std::vector<Vec3>*> checks[] = {
        {"position_a", &tr.p0}, {"position_b", &tr.p3}, {"control_1", &tr.p1}, {"control_2", &tr.p2}};
    // One absolute step for the whole morph: position_bits over the merged mesh's larger box;
    // positions come back within half a step, control points within one.
    std::vector<size_t> all(m.n_vertices());
    for (size_t v = 0; v < all.size(); ++v) all[v] = v;
    const double step = std::max(range_of(tr.p0, all), range_of(tr.p3, all)) / ((1 << opt.position_bits) - 1);
    for (const auto& [name, ref] : checks) {
      const double tol = (name[0] == 'c' ? 1.0 : 0.5) * step + 1e-6;
      const auto& rows = d.attributes.at(name);
      double err = 0;
      for (size_t i = 0; i < ids.size(); ++i)
        err = std::max(err, (Vec3(rows[i][0], rows[i][1], rows[i][2]) - (*ref)[ids[i]]).lpNorm<Eigen::Infinity>());
      EXPECT_LE(err, tol) << name << " patch " << p.patch;
    }
    for (size_t i = 0; i < ids.size(); ++i) {
      EXPECT_NEAR(d.attributes.at("timing")[i][0], tr.start[ids[i]], 1.0 / 1023 + 1e-6);
      EXPECT_NEAR(d.attributes.at("timing")[i][1], tr.end[ids[i]], 1.0 / 1023 + 1e-6);
    }
    std::multiset<std::array<int, 3>> want, got;
    for (size_t f = 0; f < m.faces.size(); ++f)
      if (m.face_patch[f] == p.patch) want.insert(canonical(m.faces[f]));
    for (const auto& f : d.faces)
      got.insert(canonical({static_cast<int>(ids[static_cast<size_t>(f[0])]), static_cast<int>(ids[static_cast<size_t>(f[1])]),
                            static_cast<int>(ids[static_cast<size_t>(f[2])])}));
    EXPECT_EQ(got, want) << "patch " << p.patch;
  }
  EXPECT_EQ(faces_total, m.n_faces());
  EXPECT_LT(bytes, raw / 3);
  // Frames: envelope + payload.
  const std::string frames = exporter::stream_frames(patches);
  EXPECT_EQ(frames.size(), bytes + 24 * patches.size());
  EXPECT_EQ(frames.substr(0, 4), "PMPF");
}

// Small patches batched into one payload: every patch's faces are there, each point tagged with
// its patch, and the bytes drop.
TEST(ExportDraco, BatchedPatchesKeepTheirFacesApart) {
  const auto s = test::sphere_morph(4);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 4, .tangent_a = Vec3(0, 0, 2), .tangent_b = Vec3(1, 1, 0), .start = 0.0, .end = 1.0});
  const auto tr = morph::compute_trajectories(m, set);
  const auto single = exporter::encode_draco_patches(m, tr);
  const auto batched = exporter::encode_draco_patches(m, tr, {.batch_points = 1000000});
  ASSERT_EQ(single.size(), 8u);
  // Payloads encoded on several threads are the same bytes, in patch order.
  const auto threaded = exporter::encode_draco_patches(m, tr, {.threads = 3});
  ASSERT_EQ(threaded.size(), single.size());
  for (size_t i = 0; i < single.size(); ++i) {
    EXPECT_EQ(threaded[i].patch, single[i].patch);
    EXPECT_TRUE(threaded[i].bytes == single[i].bytes) << "payload " << i;
  }
  ASSERT_EQ(batched.size(), 1u);
  EXPECT_EQ(batched[0].patches, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  size_t bytes_single = 0, raw_single = 0;
  for (const auto& p : single) bytes_single += p.bytes.size(), raw_single += p.raw_bytes;
  EXPECT_EQ(batched[0].raw_bytes, raw_single);  // the same points (chain vertices once per patch)
  EXPECT_LT(batched[0].bytes.size(), bytes_single);
  const auto d = exporter::decode_draco_patch(batched[0].bytes);
  EXPECT_EQ(d.patches, batched[0].patches);
  ASSERT_TRUE(d.attributes.count("patch_id") && d.attributes.count("vertex_id"));
  std::multiset<std::array<int, 3>> want, got;
  for (size_t f = 0; f < m.n_faces(); ++f) {
    auto c = canonical(m.faces[f]);
    want.insert({c[0] * 8 + m.face_patch[f], c[1], c[2]});
  }
  for (const auto& f : d.faces) {
    const int patch = static_cast<int>(d.attributes.at("patch_id")[static_cast<size_t>(f[0])][0]);
    for (int k : f) ASSERT_EQ(static_cast<int>(d.attributes.at("patch_id")[static_cast<size_t>(k)][0]), patch);
    auto c = canonical({static_cast<int>(d.attributes.at("vertex_id")[static_cast<size_t>(f[0])][0]),
                        static_cast<int>(d.attributes.at("vertex_id")[static_cast<size_t>(f[1])][0]),
                        static_cast<int>(d.attributes.at("vertex_id")[static_cast<size_t>(f[2])][0])});
    got.insert({c[0] * 8 + patch, c[1], c[2]});
  }
  EXPECT_EQ(got, want);
  // The envelope counts patches, not frames.
  const std::string frames = exporter::stream_frames(batched);
  std::uint32_t total = 0;
  std::memcpy(&total, frames.data() + 12, 4);
  EXPECT_EQ(total, 8u);
}

TEST(ExportDraco, StreamIsAtMostFifteenPercentOfRawFloat32) {
  // 32k merged faces in 8 patches, curved trajectories and per-feature timing, vertex ids on.
  const auto s = test::sphere_morph(6);
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 4, .tangent_a = Vec3(0, 0, 2), .tangent_b = Vec3(1, 1, 0), .start = 0.1, .end = 0.8});
  set.features.push_back({.feature = 1, .tangent_a = Vec3(0, 1, 0), .tangent_b = std::nullopt, .start = 0.3, .end = 1.0});
  const auto tr = morph::compute_trajectories(s.merged, set);
  size_t bytes = 0, raw = 0;
  for (const auto& p : exporter::encode_draco_patches(s.merged, tr)) {
    bytes += p.bytes.size();
    raw += p.raw_bytes;
  }
  const double ratio = static_cast<double>(bytes) / static_cast<double>(raw);
  std::printf("draco: %zu bytes for %zu raw float32 bytes (%.1f%%), %zu merged vertices\n", bytes, raw, 100.0 * ratio,
              s.merged.n_vertices());
  EXPECT_LE(ratio, 0.15);
}

TEST(ExportDraco, RejectsBadInput) {
  const auto s = test::sphere_morph(1);
  const auto tr = morph::straight_trajectories(s.merged);
  EXPECT_THROW(exporter::encode_draco_patch(s.merged, tr, 42), Error);
  EXPECT_THROW(exporter::encode_draco_patch(s.merged, tr, 0, {.position_bits = 40}), Error);
  try {
    exporter::decode_draco_patch("not draco at all");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kParseError);
  }
}

}  // namespace
}  // namespace polymorph

namespace polymorph {
namespace {

// The paper's first example end to end through the CLI: 10 patches, a valid .glb whose first
// frame is the igloo and last frame the house, a filmstrip PNG.
TEST(ExampleIglooHouse, GeneratesAndMorphs) {
  const auto dir = std::filesystem::temp_directory_path() / ("polymorph_igloo_" + std::to_string(::getpid()));
  int st = 0;
  const std::string out = test::run_capture(std::string(POLYMORPH_CLI) + " example igloo-house '" + dir.string() + "' 2>&1", &st);
  ASSERT_EQ(st, 0) << out;
  const auto summary = nlohmann::json::parse(out);
  EXPECT_EQ(summary["patches"], 10);
  EXPECT_EQ(summary["features"], 7);
  const auto igloo = io::load_mesh_file((dir / "igloo.obj").string());
  const auto house = io::load_mesh_file((dir / "house.obj").string());
  const std::string glb = io::read_file((dir / "igloo_house.glb").string());
  const auto report = test::validate_gltf(glb, "igloo_house");
  EXPECT_EQ(report["errors"], 0) << report.dump(1);
  const Glb g = Glb::parse(glb);
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  const auto idx = g.indices(prim["indices"].get<int>());
  std::vector<std::array<int, 3>> faces;
  for (size_t i = 0; i < idx.size(); i += 3)
    faces.push_back({static_cast<int>(idx[i]), static_cast<int>(idx[i + 1]), static_cast<int>(idx[i + 2])});
  const size_t samples = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>()).size();
  EXPECT_LT(test::rel_diff(test::area_at(played(g, 0, 0), faces), igloo.mesh.surface_area()), 1e-5);
  EXPECT_LT(test::rel_diff(test::area_at(played(g, 0, samples - 1), faces), house.mesh.surface_area()), 1e-5);
  const std::string png = io::read_file((dir / "filmstrip.png").string());
  EXPECT_EQ(png.substr(1, 3), "PNG");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace polymorph

namespace polymorph {
namespace {

// polymorph morph with the trajectory/output flags on the igloo-house files in examples/.
TEST(MorphCli, TrajectoryAndOutputFlags) {
  const std::string ex = std::string(POLYMORPH_SOURCE_DIR) + "/examples/igloo_house/";
  const auto dir = std::filesystem::temp_directory_path() / ("polymorph_morphcli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  int st = 0;
  const std::string cmd = std::string(POLYMORPH_CLI) + " morph " + ex + "igloo.obj " + ex + "house.obj --features " + ex +
                          "features.json -o '" + (dir / "m.glb").string() + "' --draco '" + (dir / "m.drc").string() +
                          "' --frames 3 --frames-dir '" + (dir / "frames").string() +
                          "' --frames-format obj --keyframes 7 --check-self-intersections 3 --quiet";
  const std::string out = test::run_capture(cmd, &st);
  ASSERT_EQ(st, 0) << out;
  const auto stats = nlohmann::json::parse(out);
  EXPECT_EQ(stats["output"]["mode"], "keyshapes");
  EXPECT_EQ(stats["output"]["targets"], 6);
  EXPECT_EQ(stats["trajectories"]["uniform_timing"], false);
  ASSERT_EQ(stats["self_intersections"].size(), 3u);
  EXPECT_EQ(stats["self_intersections"][0]["intersecting_pairs"], 0);  // the igloo itself is clean
  EXPECT_TRUE(stats["timings_ms"].contains("trajectories"));
  // The Draco file: PMPF frames whose payloads decode to the merged patches.
  const std::string drc = io::read_file((dir / "m.drc").string());
  size_t at = 0, faces = 0, frames = 0;
  while (at < drc.size()) {
    ASSERT_EQ(drc.substr(at, 4), "PMPF");
    std::uint32_t len;
    std::memcpy(&len, drc.data() + at + 20, 4);
    const auto d = exporter::decode_draco_patch(std::string_view(drc).substr(at + 24, len));
    faces += d.faces.size();
    at += 24 + len;
    ++frames;
  }
  EXPECT_EQ(frames, stats["output"]["draco"]["frames"].get<size_t>());
  EXPECT_EQ(faces, stats["merged"]["faces"].get<size_t>());
  // The paper's small example: its ten small patches share a frame, within the size bar (Draco
  // <= 15% of raw float32) with the default options; the unaligned merged mesh is about twice as
  // big, costs more bytes and is within the bar too.
  std::printf("igloo-house draco: %s\n", stats["output"]["draco"].dump().c_str());
  EXPECT_EQ(stats["output"]["draco"]["frames"].get<size_t>(), 1u);
  EXPECT_LE(stats["output"]["draco"]["ratio"].get<double>(), 0.15);
  {
    int st_none = 0;
    const std::string none_cmd = std::string(POLYMORPH_CLI) + " morph " + ex + "igloo.obj " + ex + "house.obj --features " + ex +
                                 "features.json -o '" + (dir / "n.glb").string() + "' --draco '" + (dir / "n.drc").string() +
                                 "' --align none --quiet";
    const auto none = nlohmann::json::parse(test::run_capture(none_cmd, &st_none));
    ASSERT_EQ(st_none, 0);
    std::printf("igloo-house draco, --align none: %s\n", none["output"]["draco"].dump().c_str());
    EXPECT_LE(none["output"]["draco"]["ratio"].get<double>(), 0.15);
    EXPECT_LT(stats["output"]["draco"]["bytes"].get<size_t>(), none["output"]["draco"]["bytes"].get<size_t>());
  }
  // Frames: first is A (the igloo's area), last is B.
  const auto f0 = io::load_mesh_file((dir / "frames" / "frame_0000.obj").string());
  const auto f2 = io::load_mesh_file((dir / "frames" / "frame_0002.obj").string());
  EXPECT_LT(test::rel_diff(f0.mesh.surface_area(), io::load_mesh_file(ex + "igloo.obj").mesh.surface_area()), 1e-6);
  EXPECT_LT(test::rel_diff(f2.mesh.surface_area(), io::load_mesh_file(ex + "house.obj").mesh.surface_area()), 1e-6);
  // Bad trajectory entries are input errors (exit 2).
  const auto bad = dir / "bad.json";
  auto fj = nlohmann::json::parse(io::read_file(ex + "features.json"));
  fj["trajectories"][0]["start"] = 0.9;
  fj["trajectories"][0]["end"] = 0.1;
  {
    std::ofstream f(bad);
    f << fj.dump();
  }
  test::run_capture(std::string(POLYMORPH_CLI) + " morph " + ex + "igloo.obj " + ex + "house.obj --features '" + bad.string() +
                        "' -o '" + (dir / "x.glb").string() + "' --quiet 2>&1",
                    &st);
  EXPECT_EQ(st, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace polymorph

#include "net_cases.h"
#include "polymorph/export/render.h"
#include "polymorph/pipeline/pipeline.h"

namespace polymorph {
namespace {

// Real textured pair (spot <-> blub, both with UVs and their own textures), octahedral net:
// trajectories, carried attributes, glTF cross-fade and Draco, all on the real merged mesh.
TEST(RealPair, SpotBlubTexturedMorph) {
  const auto a = io::load_mesh_file(test::shared_data("genus0/medium/spot_triangulated.obj"));
  const auto b = io::load_mesh_file(test::shared_data("genus0/medium/blub_triangulated.obj"));
  ASSERT_TRUE(a.mesh.has_corner_uvs());
  ASSERT_TRUE(b.mesh.has_corner_uvs());
  const auto r = pipeline::run(a.mesh, b.mesh, parse_features(test::octahedral_net(a.mesh, b.mesh)));
  ASSERT_TRUE(r.invariants.ok()) << r.invariants.problem;
  const MergedMesh& m = r.merged;

  // Weights: convex, and interior vertices only see the features of their own patch.
  const auto w = morph::compute_trajectory_weights(m);
  std::map<int, std::set<int>> patch_features;
  for (size_t f = 0; f < m.n_faces(); ++f)
    for (int v : m.faces[f])
      if (m.feature[static_cast<size_t>(v)] >= 0) patch_features[m.face_patch[f]].insert(m.feature[static_cast<size_t>(v)]);
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    double sum = 0;
    for (double x : w.row_weights(v)) sum += x;
    ASSERT_NEAR(sum, 1.0, 1e-12) << "vertex " << v;
    if (m.patch[v] < 0) continue;
    for (int f : w.row_features(v)) {
      EXPECT_TRUE(patch_features[m.patch[v]].count(f)) << "vertex " << v << " feature " << f;
    }
  }
  morph::TrajectorySettings set;
  set.easing = morph::Easing::parse("ease-in-out");
  set.features.push_back({.feature = 2, .tangent_a = Vec3(0, 1.5, 0), .tangent_b = Vec3(0.5, -1, 0), .start = 0.0, .end = 0.7});
  const auto tr = morph::compute_trajectories(m, w, set);
  EXPECT_EQ(tr.positions(0.0), m.pos_a);
  EXPECT_EQ(tr.positions(1.0), m.pos_b);
  EXPECT_LT(test::rel_diff(test::area_at(tr.positions(0.0), m.faces), r.decomposition.mesh_a.surface_area()), 1e-9);
  EXPECT_LT(test::rel_diff(test::area_at(tr.positions(1.0), m.faces), r.decomposition.mesh_b.surface_area()), 1e-9);

  // Attributes: an A vertex's carried UV (t = 0) is one of A's corner UVs at that vertex.
  const auto at = morph::carry_attributes(m, r.decomposition.mesh_a, r.decomposition.mesh_b,
                                          {.texture_a = "spot.png", .texture_b = "blub.png"});
  ASSERT_TRUE(at.has_uvs());
  EXPECT_FALSE(at.same_texture);
  const SurfaceMesh& ma = r.decomposition.mesh_a;
  size_t checked = 0;
  for (size_t o = 0; o < at.size(); ++o) {
    const int va = m.vertex_a[static_cast<size_t>(at.vertex[o])];
    if (va < 0) continue;
    double best = 1e9;
    for (Halfedge h : ma.outgoing(Vertex(va))) {
      const Halfedge in = ma.opposite(h);  // points to va: owns va's corner in its face
      if (ma.face(in).is_valid()) best = std::min(best, (ma.corner_uvs()[static_cast<size_t>(in.idx())] - at.uv(o, 0.0)).norm());
    }
    EXPECT_LT(best, 1e-9) << "output vertex " << o;
    ++checked;
  }
  EXPECT_GT(checked, 100u);

  // glTF with both textures cross-fading: valid.
  exporter::Image img{4, 4, std::vector<std::uint8_t>(48, 200)};
  const std::string png = exporter::encode_png(img);
  exporter::MorphGlbInfo info;
  const std::string glb = exporter::write_morph_glb(
      m, tr, {.attributes = &at, .texture_a = {png, "image/png"}, .texture_b = {png, "image/png"}}, &info);
  EXPECT_EQ(info.primitives, 2);
  EXPECT_FALSE(info.bezier);
  const auto report = test::validate_gltf(glb, "spot_blub");
  EXPECT_EQ(report["errors"], 0) << report.dump(1);

  // Draco with attributes: UVs back within quantization, faces complete.
  const exporter::DracoPatchOptions dopt;
  const auto patches = exporter::encode_draco_patches(m, tr, dopt, &at);
  size_t faces = 0;
  for (const auto& p : patches) {
    const auto d = exporter::decode_draco_patch(p.bytes);
    faces += d.faces.size();
    ASSERT_TRUE(d.attributes.count("uv_a") && d.attributes.count("normal_b"));
    EXPECT_EQ(d.attributes.at("uv_a").size(), d.points);
  }
  EXPECT_EQ(faces, m.n_faces());
}

}  // namespace
}  // namespace polymorph

#include <fstream>

#include "polymorph/export/texture.h"

namespace polymorph {
namespace {

// Bytes of the image a glb's texture `t` uses (bufferView images only: what polymorph writes).
std::string texture_bytes(const Glb& g, size_t t) {
  const auto& img = g.doc["images"][g.doc["textures"][t]["source"].get<size_t>()];
  const auto& view = g.doc["bufferViews"][img["bufferView"].get<size_t>()];
  return g.bin.substr(view.value("byteOffset", size_t{0}), view["byteLength"].get<size_t>());
}

// Value of an attribute of primitive `prim` played at animation sample `s`, per output vertex.
std::vector<std::vector<double>> played_attribute(const Glb& g, int prim, const char* name, size_t s) {
  const auto& p = g.doc["meshes"][0]["primitives"][static_cast<size_t>(prim)];
  const auto base = g.floats(p["attributes"][name].get<int>());
  const auto w = g.floats(g.doc["animations"][0]["samplers"][0]["output"].get<int>());
  const size_t nt = p["targets"].size();
  std::vector<std::vector<double>> out(base.size());
  for (size_t i = 0; i < base.size(); ++i) out[i].assign(base[i].begin(), base[i].end());
  for (size_t k = 0; k < nt; ++k) {
    if (!p["targets"][k].contains(name)) continue;
    const auto t = g.floats(p["targets"][k][name].get<int>());
    for (size_t i = 0; i < base.size(); ++i)
      for (size_t c = 0; c < base[i].size(); ++c) out[i][c] += w[s * nt + k][0] * t[i][c];
  }
  return out;
}

struct CliMorph {
  int status = -1;
  std::string output;
  nlohmann::json stats;
  std::string glb;
};

// polymorph morph A B with an octahedral net of their axis-extreme vertices and extra flags.
CliMorph run_cli_morph(const std::string& a, const std::string& b, const std::string& flags, const std::string& tag) {
  const auto dir = std::filesystem::temp_directory_path() / ("polymorph_tex_" + tag + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "features.json");
    f << test::octahedral_net(io::load_mesh_file(a).mesh, io::load_mesh_file(b).mesh).dump();
  }
  CliMorph r;
  r.output = test::run_capture(std::string(POLYMORPH_CLI) + " morph '" + a + "' '" + b + "' --features '" +
                                   (dir / "features.json").string() + "' -o '" + (dir / "m.glb").string() + "' --quiet " +
                                   flags + " 2>&1",
                               &r.status);
  if (r.status == 0) {
    r.stats = nlohmann::json::parse(r.output);
    r.glb = io::read_file((dir / "m.glb").string());
  }
  std::filesystem::remove_all(dir);
  return r;
}

TEST(GltfTexture, FindsTheDucksEmbeddedImage) {
  const std::string duck = io::read_file(test::shared_data("gltf/khronos/Duck.glb"));
  const auto tex = exporter::find_base_color_texture(duck, true);
  ASSERT_TRUE(tex.has_value());
  EXPECT_TRUE(tex->uri.empty());
  EXPECT_TRUE(tex->problem.empty());
  EXPECT_EQ(tex->data.mime_type, exporter::sniff_image_mime(tex->data.bytes));
  EXPECT_FALSE(tex->data.mime_type.empty());
  // The same bytes as the Duck's own bufferView, read independently.
  const Glb g = Glb::parse(duck);
  const auto& img = g.doc["images"][static_cast<size_t>(tex->image)];
  const auto& view = g.doc["bufferViews"][img["bufferView"].get<size_t>()];
  EXPECT_EQ(tex->data.bytes, g.bin.substr(view.value("byteOffset", size_t{0}), view["byteLength"].get<size_t>()));
  // An untextured glTF has none; a broken container is a parse error.
  EXPECT_FALSE(exporter::find_base_color_texture(io::read_file(test::shared_data("gltf/converted/spot.glb")), true));
  try {
    exporter::find_base_color_texture(duck.substr(0, 40), true);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kParseError);
  }
}

// The Duck (a glb with its own texture and UVs) into spot (OBJ with UVs, its texture given by
// --texture-b): the .glb keeps both images and both UV sets, B fades in over A. Spot is its
// 372-triangle control mesh (the same UV layout of spot_texture.png as the 5856-face spot), which
// halves the merged mesh (27k instead of 54k faces): the morph under ASan took most of the test.
TEST(MorphCli, GltfTexturesCrossFade) {
  const std::string duck = test::shared_data("gltf/khronos/Duck.glb");
  const std::string spot = test::shared_data("genus0/small/spot_control_mesh.obj");
  const std::string spot_png = test::shared_data("textures/spot_texture.png");
  const CliMorph r = run_cli_morph(duck, spot, "--texture-b '" + spot_png + "'", "fade");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto& out = r.stats["output"];
  EXPECT_EQ(out["textures"]["mode"], "crossfade");
  EXPECT_EQ(out["textures"]["b"], "spot_texture.png");
  EXPECT_EQ(out["primitives"], 2);
  const auto duck_tex = exporter::find_base_color_texture(io::read_file(duck), true);
  ASSERT_TRUE(duck_tex.has_value());
  EXPECT_EQ(out["textures"]["a"], duck_tex->name);

  const Glb g = Glb::parse(r.glb);
  const auto& prims = g.doc["meshes"][0]["primitives"];
  ASSERT_EQ(prims.size(), 2u);
  ASSERT_EQ(g.doc["images"].size(), 2u);
  // Primitive 0 draws A's image opaque with A's UVs, primitive 1 B's image blended with B's UVs.
  const std::string want[2] = {duck_tex->data.bytes, io::read_file(spot_png)};
  for (size_t k = 0; k < 2; ++k) {
    const auto& mat = g.doc["materials"][prims[k]["material"].get<size_t>()];
    ASSERT_TRUE(mat["pbrMetallicRoughness"].contains("baseColorTexture")) << k;
    EXPECT_EQ(texture_bytes(g, mat["pbrMetallicRoughness"]["baseColorTexture"]["index"].get<size_t>()), want[k]) << k;
    EXPECT_EQ(mat.value("alphaMode", "OPAQUE"), k ? "BLEND" : "OPAQUE");
    ASSERT_TRUE(prims[k]["attributes"].contains("TEXCOORD_0"));
    for (const auto& t : prims[k]["targets"]) EXPECT_FALSE(t.contains("TEXCOORD_0")) << "UVs of two images do not interpolate";
  }
  EXPECT_NE(prims[0]["attributes"]["TEXCOORD_0"], prims[1]["attributes"]["TEXCOORD_0"]);
  // The UVs are the inputs' own: inside the range of each input's texture coordinates.
  const auto in_a = io::load_mesh_file(duck).mesh, in_b = io::load_mesh_file(spot).mesh;
  for (size_t k = 0; k < 2; ++k) {
    const auto& corner = (k ? in_b : in_a).corner_uvs();
    Vec2 lo = corner[0], hi = corner[0];
    for (const Vec2& uv : corner) lo = lo.cwiseMin(uv), hi = hi.cwiseMax(uv);
    for (const auto& uv : g.floats(prims[k]["attributes"]["TEXCOORD_0"].get<int>()))
      for (int c = 0; c < 2; ++c) {
        ASSERT_GE(uv[static_cast<size_t>(c)], lo[c] - 1e-6) << k;
        ASSERT_LE(uv[static_cast<size_t>(c)], hi[c] + 1e-6) << k;
      }
  }
  // Cross-fade: B's alpha is 0 at the first sample, 1 at the last, and rises in between.
  const size_t samples = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>()).size();
  const auto a0 = played_attribute(g, 1, "COLOR_0", 0), amid = played_attribute(g, 1, "COLOR_0", samples / 2),
             a1 = played_attribute(g, 1, "COLOR_0", samples - 1);
  for (size_t i = 0; i < a0.size(); ++i) {
    ASSERT_NEAR(a0[i][3], 0.0, 1e-6) << i;
    ASSERT_NEAR(a1[i][3], 1.0, 1e-6) << i;
    ASSERT_GT(amid[i][3], 0.05) << i;
    ASSERT_LT(amid[i][3], 0.95) << i;
  }
  // The shape still goes from the Duck to spot.
  const auto idx = g.indices(prims[0]["indices"].get<int>());
  std::vector<std::array<int, 3>> faces;
  for (size_t i = 0; i < idx.size(); i += 3)
    faces.push_back({static_cast<int>(idx[i]), static_cast<int>(idx[i + 1]), static_cast<int>(idx[i + 2])});
  EXPECT_LT(test::rel_diff(test::area_at(played(g, 0, 0), faces), in_a.surface_area()), 1e-5);
  EXPECT_LT(test::rel_diff(test::area_at(played(g, 0, samples - 1), faces), in_b.surface_area()), 1e-5);
  const auto report = test::validate_gltf(r.glb, "duck_spot_fade");
  EXPECT_EQ(report["errors"], 0) << report.dump(1);
}

// One image for both sides: one textured primitive whose UVs interpolate from A's to B's (B is
// spot's small control mesh, as above).
TEST(MorphCli, SharedTextureInterpolatesUvs) {
  const std::string spot_png = test::shared_data("textures/spot_texture.png");
  const CliMorph r = run_cli_morph(test::shared_data("gltf/khronos/Duck.glb"), test::shared_data("genus0/small/spot_control_mesh.obj"),
                                   "--texture-a '" + spot_png + "' --texture-b '" + spot_png + "'", "shared");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.stats["output"]["textures"]["mode"], "shared");
  EXPECT_EQ(r.stats["output"]["primitives"], 1);
  const Glb g = Glb::parse(r.glb);
  ASSERT_EQ(g.doc["images"].size(), 1u);
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  ASSERT_TRUE(prim["targets"][0].contains("TEXCOORD_0"));
  EXPECT_EQ(texture_bytes(g, 0), io::read_file(spot_png));
  const auto report = test::validate_gltf(r.glb, "duck_spot_shared");
  EXPECT_EQ(report["errors"], 0) << report.dump(1);
  // A texture that is not an image is bad input.
  const CliMorph bad = run_cli_morph(test::shared_data("gltf/khronos/Duck.glb"), test::shared_data("genus0/small/spot_control_mesh.obj"),
                                     "--texture-b '" + test::shared_data("MANIFEST.tsv") + "'", "bad");
  EXPECT_EQ(bad.status, 2) << bad.output;
}

}  // namespace
}  // namespace polymorph
