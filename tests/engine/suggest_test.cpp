// Suggested feature pairs (correspond/suggest.h) on real pairs: human_man -> human_woman (same
// connectivity, so the true partner of vertex i is vertex i), spot -> blub without picked pairs
// (they face opposite ways), torus -> bob (genus 1: suggestions must let net completion succeed),
// and bad input.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "fixtures.h"
#include "merged_checks.h"
#include "net_cases.h"
#include "polymorph/correspond/suggest.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/morph.h"

using namespace polymorph;
using namespace polymorph::test;
namespace cr = polymorph::correspond;

namespace {

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

double diagonal(const SurfaceMesh& m) {
  Vec3 lo = m.positions()[0], hi = lo;
  for (const Vec3& p : m.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

/// Euclidean farthest-point sampling of n vertices, from the vertex farthest from vertex 0.
std::vector<int> spread_vertices(const SurfaceMesh& m, int n) {
  std::vector<double> d(m.n_vertices(), 1e300);
  std::vector<int> out;
  size_t cur = 0;
  for (size_t v = 0; v < m.n_vertices(); ++v)
    if ((m.positions()[v] - m.positions()[0]).norm() > (m.positions()[cur] - m.positions()[0]).norm()) cur = v;
  while (static_cast<int>(out.size()) < n) {
    out.push_back(static_cast<int>(cur));
    for (size_t v = 0; v < m.n_vertices(); ++v) d[v] = std::min(d[v], (m.positions()[v] - m.positions()[cur]).norm());
    cur = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
  }
  return out;
}

FeatureSpec identity_pairs(const std::vector<int>& vs) {
  FeatureSpec spec;
  for (int v : vs) {
    FeaturePair p;
    p.a.vertex = v;
    p.b.vertex = v;
    spec.features.push_back(p);
  }
  return spec;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// Same connectivity: vertex i of the man is vertex i of the woman. From 6 pairs i <-> i, the
// suggested partners must land within 2% of the woman's diagonal of the true partner on average.
TEST(Suggest, HumanPartnersLandNearTheTruePartner) {
  const SurfaceMesh man = load("genus0/medium/human_man.obj"), woman = load("genus0/medium/human_woman.obj");
  ASSERT_EQ(man.n_vertices(), woman.n_vertices());
  const FeatureSpec spec = identity_pairs(spread_vertices(man, 6));
  cr::SuggestOptions opt;
  opt.count = 24;
  const auto t0 = std::chrono::steady_clock::now();
  const cr::SuggestResult r = cr::suggest_pairs(man, woman, spec, opt);
  const double ms = ms_since(t0);
  ASSERT_EQ(static_cast<int>(r.suggestions.size()), opt.count);
  const double diag = diagonal(woman);
  double sum = 0.0, worst = 0.0;
  std::set<int> a_used, b_used;
  for (const FeaturePair& f : spec.features) a_used.insert(f.a.vertex), b_used.insert(f.b.vertex);
  for (const cr::Suggestion& s : r.suggestions) {
    const double e = (woman.position(s.b) - woman.position(s.a)).norm() / diag;  // vertex s.a of B is the true partner
    sum += e;
    worst = std::max(worst, e);
    EXPECT_TRUE(a_used.insert(s.a.idx()).second) << "vertex " << s.a.idx() << " of A suggested twice or used by a feature";
    EXPECT_TRUE(b_used.insert(s.b.idx()).second) << "vertex " << s.b.idx() << " of B suggested twice or used by a feature";
    EXPECT_GE(s.confidence, 0.0);
    EXPECT_LE(s.confidence, 1.0);
  }
  const double mean = sum / static_cast<double>(r.suggestions.size());
  std::printf("human_man -> human_woman, 6 pairs, %d suggestions: mean error %.2f%%, max %.2f%% of the diagonal; %s, rms %.4f, "
              "nonrigid rms %.4f; %.0f ms\n",
              opt.count, 100 * mean, 100 * worst, std::string(cr::alignment_method_name(r.alignment.method)).c_str(), r.alignment.rms,
              r.alignment.nonrigid_rms, ms);
  EXPECT_LT(mean, 0.02);
  EXPECT_EQ(r.alignment.method, cr::AlignmentMethod::kPairs);
}

// Dense version of the human measurement (every 7th vertex), with and without the warp.
TEST(Suggest, DISABLED_HumanDenseError) {
  const SurfaceMesh man = load("genus0/medium/human_man.obj"), woman = load("genus0/medium/human_woman.obj");
  const FeatureSpec spec = identity_pairs(spread_vertices(man, 6));
  std::vector<Vertex> q;
  for (size_t v = 0; v < man.n_vertices(); v += 7) q.push_back(Vertex(static_cast<int>(v)));
  const double diag = diagonal(woman);
  for (int rounds : {0, 2, 4, 6, 8}) {
    cr::SuggestOptions opt;
    opt.nonrigid_rounds = rounds;
    const auto t0 = std::chrono::steady_clock::now();
    const auto parts = cr::map_to_b(man, woman, spec, q, opt);
    const double ms = ms_since(t0);
    std::vector<double> e;
    double conf_good = 0, conf_bad = 0;
    int n_good = 0, n_bad = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      e.push_back((woman.position(parts[i].vertex) - woman.position(q[i])).norm() / diag);
      if (e.back() < 0.02) conf_good += parts[i].confidence, ++n_good;
      else conf_bad += parts[i].confidence, ++n_bad;
    }
    std::vector<double> s = e;
    std::sort(s.begin(), s.end());
    double mean = 0;
    for (double x : e) mean += x;
    mean /= static_cast<double>(e.size());
    std::printf("rounds %d: mean %.2f%% median %.2f%% p90 %.2f%% max %.2f%%; confidence good %.2f bad %.2f (%d bad); %.0f ms\n", rounds,
                100 * mean, 100 * s[s.size() / 2], 100 * s[s.size() * 9 / 10], 100 * s.back(), n_good ? conf_good / n_good : 0,
                n_bad ? conf_bad / n_bad : 0, n_bad, ms);
  }
}

namespace {

/// The vertex of m nearest to p.
Vertex nearest(const SurfaceMesh& m, const Vec3& p) { return nearest_vertex(m, p); }

// Spot's nose and blub's nose (examples/spot_blub_pairs.json gives the axis extremes: spot's
// head is toward -z, blub's toward +z).
const Vec3 kSpotNose(0.197703, 0.312949, -0.674218), kSpotTail(-0.007954, -0.078765, 1.057884);
const Vec3 kBlubNose(0.042146, -0.062063, 1.008149), kBlubTail(-0.007347, 0.380644, -1.934315);

}  // namespace

// No pairs picked: the principal-axes starts + ICP search finds the turned alignment (blub's nose
// onto spot's nose). Geometry alone does not tell a cow's front from a fish's (a cow's head and a
// fish's tail fin are both the narrow end): the turned pose is either the one kept or one of the
// alternatives offered with a fit close to it.
TEST(Suggest, SpotBlubWithoutPairsFindsTheTurnedAlignment) {
  const SurfaceMesh spot = load("genus0/small/spot_dec300.obj"), blub = load("genus0/small/blub_dec300.obj");
  cr::Alignment al;
  const auto parts = cr::map_to_b(spot, blub, FeatureSpec{}, {nearest(spot, kSpotNose)}, {}, &al);
  EXPECT_EQ(al.method, cr::AlignmentMethod::kPrincipalAxes);
  EXPECT_GE(al.candidates, 4);
  const double diag = diagonal(spot);
  std::vector<cr::Pose> poses{{al.rotation, al.translation, al.scale, al.rotation_degrees, al.fit}};
  poses.insert(poses.end(), al.alternatives.begin(), al.alternatives.end());
  int turned = -1;
  for (size_t k = 0; k < poses.size(); ++k) {
    const cr::Pose& p = poses[k];
    auto onto_a = [&](const Vec3& x) { return Vec3(p.scale * (p.rotation * x) + p.translation); };
    const double nose = (onto_a(kBlubNose) - kSpotNose).norm() / diag, tail = onto_a(kBlubTail).z();
    const Eigen::AngleAxisd turn(p.rotation);
    std::printf("spot -> blub, no pairs, pose %zu%s: %.1f degrees about (%.2f %.2f %.2f), fit %.4f; blub's nose %.1f%% of spot's diagonal "
                "from spot's, blub's tail at z = %.2f\n",
                k, k == 0 ? " (kept)" : "", p.rotation_degrees, turn.axis().x(), turn.axis().y(), turn.axis().z(), p.fit, 100 * nose, tail);
    if (turned < 0 && p.rotation_degrees > 135.0 && nose < 0.15 && tail > 0.0) turned = static_cast<int>(k);
  }
  EXPECT_GE(turned, 0) << "no pose takes blub's nose onto spot's nose";
  if (turned > 0) {
    EXPECT_LT(poses[static_cast<size_t>(turned)].fit, 1.25 * al.fit);  // offered as a close alternative
  }
  EXPECT_TRUE(parts[0].vertex.is_valid());
}

// One picked pair, nose to nose, settles front and back: blub is turned round (about the
// vertical) and spot's rump lands on blub's back half. A second pair on top (spot's horn, blub's
// dorsal fin) also fixes the roll about the long axis: the horns land on top.
TEST(Suggest, SpotBlubNosePairTurnsBlubRound) {
  const SurfaceMesh spot = load("genus0/small/spot_dec300.obj"), blub = load("genus0/small/blub_dec300.obj");
  const Vec3 spot_horn(0.206645, 0.952947, -0.242556), blub_fin(-0.046541, 1.071669, -0.0679);
  FeatureSpec spec;
  FeaturePair p;
  p.a.vertex = nearest(spot, kSpotNose).idx();
  p.b.vertex = nearest(blub, kBlubNose).idx();
  spec.features.push_back(p);
  for (int pairs : {1, 2}) {
    if (pairs == 2) {
      p.a.vertex = nearest(spot, spot_horn).idx();
      p.b.vertex = nearest(blub, blub_fin).idx();
      spec.features.push_back(p);
    }
    cr::Alignment al;
    const auto parts = cr::map_to_b(spot, blub, spec, {nearest(spot, kSpotTail), nearest(spot, Vec3(-0.2, 0.95, -0.24))}, {}, &al);
    const Eigen::AngleAxisd turn(al.rotation);
    const Vec3 rump = blub.position(parts[0].vertex), horn = blub.position(parts[1].vertex);
    std::printf("spot -> blub, %d pair(s): %.1f degrees about (%.2f %.2f %.2f); rump lands at z = %.2f, the other horn at (%.2f %.2f %.2f)\n",
                pairs, al.rotation_degrees, turn.axis().x(), turn.axis().y(), turn.axis().z(), rump.z(), horn.x(), horn.y(), horn.z());
    EXPECT_EQ(al.method, cr::AlignmentMethod::kPrincipalAxes);
    EXPECT_GT(al.rotation_degrees, 150.0);
    EXPECT_GT(std::abs(turn.axis().y()), 0.8);
    EXPECT_LT(rump.z(), 0.0);
    EXPECT_GT(horn.z(), -0.3);  // in the front half (blub spans z -1.93 .. 1.01)
    if (pairs == 2) {
      EXPECT_GT(horn.y(), 0.2);
    }
  }
}

// Genus 1: from 4 pairs picked by angle round the hole and round the tube, the suggestions cover
// the torus well enough on both sides of the handle that net completion succeeds, and the whole
// morph (feature file = the suggestion document, options.complete_net) is valid.
TEST(Suggest, TorusBobSuggestionsCompleteTheNet) {
  const SurfaceMesh torus = load("genus1/small/torus_16x8.obj"), bob = load("genus1/small/bob_dec300.obj");
  const auto uva = torus_angles(torus, 2, Vec3::Zero()), uvb = torus_angles(bob, 1, Vec3(0.15, 0, 0));
  nlohmann::json doc;
  doc["features"] = nlohmann::json::array();
  for (const auto& [u, v] : {std::pair{0.0, 0.0}, std::pair{M_PI / 2, M_PI}, std::pair{M_PI, 0.0}, std::pair{-M_PI / 2, M_PI}})
    doc["features"].push_back({{"a", torus_vertex_at(uva, u, v)}, {"b", torus_vertex_at(uvb, u, v)}});
  doc["options"] = {{"complete_net", true}};
  cr::SuggestOptions opt;
  opt.count = 16;
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json out = cr::suggest(torus, bob, doc, opt);
  const double ms = ms_since(t0);
  ASSERT_EQ(out["features"].size(), 20u);
  ASSERT_EQ(out["suggestions"].size(), 16u);
  // How far each suggestion is from its true partner by angle (the angles' correspondence).
  double worst = 0.0, sum = 0.0;
  for (const auto& s : out["suggestions"]) {
    const auto& [ua, va] = uva[s["a"]["vertex"].get<size_t>()];
    const auto& [ub, vb] = uvb[s["b"]["vertex"].get<size_t>()];
    const double d = std::hypot(std::remainder(ua - ub, 2 * M_PI), std::remainder(va - vb, 2 * M_PI));
    worst = std::max(worst, d);
    sum += d;
  }
  std::printf("torus -> bob, 4 pairs, 16 suggestions in %.0f ms: angle error mean %.2f, max %.2f rad; alignment %s\n", ms, sum / 16, worst,
              out["alignment"].dump().c_str());
  // Both sides of the handle: features on the inner (cos v < 0) and outer half of the tube, on
  // both meshes.
  for (const auto& [uv, side] : {std::pair{&uva, "a"}, std::pair{&uvb, "b"}}) {
    int inner = 0, outer = 0;
    for (const auto& f : out["features"]) (std::cos((*uv)[f[side].get<size_t>()].second) < 0 ? inner : outer)++;
    EXPECT_GE(inner, 4) << "mesh " << side;
    EXPECT_GE(outer, 4) << "mesh " << side;
  }
  // Too few in all for completion: a warning says so.
  cr::SuggestOptions few;
  few.count = 2;
  const nlohmann::json short_doc = cr::suggest(torus, bob, doc, few);
  ASSERT_TRUE(short_doc["alignment"].contains("warnings"));
  EXPECT_NE(short_doc["alignment"]["warnings"][0].get<std::string>().find("genus 1"), std::string::npos);
  pipeline::MorphRequest req = pipeline::parse_morph_request(out);
  ASSERT_TRUE(req.spec.options.complete_net);
  const pipeline::Morph m = pipeline::run(torus, bob, req);
  expect_merged_invariants(m, 1);
  EXPECT_EQ(static_cast<int>(m.decomposition.patches.size()), 2 * 20);
}

// How often suggest + net completion gives a valid morph on genus-1 pairs, over feature counts
// and pick sets (run with --gtest_also_run_disabled_tests --gtest_filter='*Genus1Census*').
TEST(Suggest, DISABLED_Genus1Census) {
  const SurfaceMesh torus = load("genus1/small/torus_16x8.obj");
  const auto uva = torus_angles(torus, 2, Vec3::Zero());
  for (const char* bname : {"genus1/small/bob_dec300.obj", "genus1/small/bob_dec600.obj", "genus1/medium/bob_tri.obj"}) {
    const SurfaceMesh bob = load(bname);
    const auto uvb = torus_angles(bob, 1, Vec3(0.15, 0, 0));
    int ok_rigid = 0, ok_warped = 0;
    for (double phase : {0.0, 0.4, 0.8, 1.2}) {
      for (int count : {8, 12, 16, 20, 26}) {
       for (int rounds : {0, 6}) {
        nlohmann::json doc;
        doc["features"] = nlohmann::json::array();
        for (int k = 0; k < 4; ++k) {
          const double u = phase + k * M_PI / 2, v = (k % 2) * M_PI + phase;
          doc["features"].push_back({{"a", torus_vertex_at(uva, u, v)}, {"b", torus_vertex_at(uvb, u, v)}});
        }
        doc["options"] = {{"complete_net", true}};
        cr::SuggestOptions opt;
        opt.count = count;
        opt.nonrigid_rounds = rounds;
        std::string result = "ok";
        try {
          const nlohmann::json out = cr::suggest(torus, bob, doc, opt);
          const pipeline::Morph m = pipeline::run(torus, bob, pipeline::parse_morph_request(out));
          if (!m.invariants.ok()) result = "merged: " + m.invariants.problem;
        } catch (const Error& e) {
          result = e.what();
        }
        if (result == "ok") (rounds ? ok_warped : ok_rigid)++;
        std::printf("%s phase %.1f count %d rounds %d: %s\n", bname, phase, count, rounds, result.substr(0, 150).c_str());
       }
      }
    }
    std::printf("%s: valid morphs %d of 20 with the warp, %d of 20 rigid + closest point only\n", bname, ok_warped, ok_rigid);
  }
}

namespace {

/// Runs f, expects an Error of `code` whose message contains `names`.
template <class F>
void expect_error(F&& f, ErrorCode code, const std::string& names) {
  try {
    f();
    ADD_FAILURE() << "expected an error naming '" << names << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_NE(std::string(e.what()).find(names), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(Suggest, BadInputNamesWhatIsWrong) {
  const SurfaceMesh a = mesh_of(sphere_data(2)), b = mesh_of(octahedron_data());
  FeatureSpec spec;
  cr::SuggestOptions opt;
  for (int count : {0, -3, cr::kMaxSuggestions + 1}) {
    opt.count = count;
    expect_error([&] { cr::suggest_pairs(a, b, spec, opt); }, ErrorCode::kInvalidArgument, "count " + std::to_string(count) + " is out of range");
  }
  opt.count = 4;
  expect_error([&] { cr::suggest_pairs(SurfaceMesh{}, b, spec, opt); }, ErrorCode::kEmptyMesh, "mesh A has no faces");
  expect_error([&] { cr::suggest_pairs(a, SurfaceMesh{}, spec, opt); }, ErrorCode::kEmptyMesh, "mesh B has no faces");
  spec = identity_pairs({0, 1});
  spec.features[1].b.vertex = 99;  // the octahedron has 6 vertices
  expect_error([&] { cr::suggest_pairs(a, b, spec, opt); }, ErrorCode::kInvalidFeatures, "features[1].b: vertex 99 is out of range");
  spec = identity_pairs({0, 1, 2});
  spec.features[2].a.vertex = 0;
  expect_error([&] { cr::suggest_pairs(a, b, spec, opt); }, ErrorCode::kInvalidFeatures, "features[2].a");
  expect_error([&] { cr::suggest(a, b, nlohmann::json::parse(R"({"features": [{"a": 0}]})"), opt); }, ErrorCode::kInvalidFeatures,
               "features[0].b");
  expect_error([&] { cr::suggest(a, b, nlohmann::json::parse(R"({"features": [], "suggestions": 3})"), opt); },
               ErrorCode::kInvalidFeatures, "suggestions");
  expect_error([&] { cr::map_to_b(a, b, FeatureSpec{}, {Vertex(0), Vertex(5000)}); }, ErrorCode::kIndexOutOfRange,
               "vertices[1]: vertex 5000 is out of range");
}

// Small meshes: more pairs asked for than free vertices gives what there is, with a warning;
// never a vertex a feature uses, never a partner twice.
TEST(Suggest, NeverReusesAVertex) {
  const SurfaceMesh a = mesh_of(sphere_data(1)), b = mesh_of(octahedron_data());
  const FeatureSpec spec = identity_pairs({0, 1, 2});
  cr::SuggestOptions opt;
  opt.count = 10;
  const cr::SuggestResult r = cr::suggest_pairs(a, b, spec, opt);
  EXPECT_EQ(r.suggestions.size(), 3u);  // the octahedron has 6 vertices, 3 taken
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("only 3 of 10"), std::string::npos) << r.warnings[0];
  std::set<int> ua{0, 1, 2}, ub{0, 1, 2};
  for (const auto& s : r.suggestions) {
    EXPECT_TRUE(ua.insert(s.a.idx()).second);
    EXPECT_TRUE(ub.insert(s.b.idx()).second);
    EXPECT_EQ(s.point_a, a.position(s.a));
    EXPECT_EQ(s.point_b, b.position(s.b));
  }
}

// The answer document is a feature file: the suggestions appended to the features (the chains,
// options and other fields kept), it parses again, and a second run replaces the old suggestions.
TEST(Suggest, DocumentIsAFeatureFile) {
  const SurfaceMesh spot = load("genus0/small/spot_dec300.obj"), blub = load("genus0/small/blub_dec300.obj");
  nlohmann::json doc = nlohmann::json::parse(R"({"features": [{"a": 3, "b": 5}, {"a": [0.2, 0.3, -0.67], "b": 7}, {"a": 40, "b": 41}],
      "chains": [[0, 1]], "options": {"straighten": false}, "meshes": {"a": {"name": "spot"}}})");
  cr::SuggestOptions opt;
  opt.count = 5;
  const nlohmann::json out = cr::suggest(spot, blub, doc, opt);
  ASSERT_EQ(out["features"].size(), 8u);
  EXPECT_EQ(out["chains"], doc["chains"]);
  EXPECT_EQ(out["options"], doc["options"]);
  EXPECT_EQ(out["meshes"], doc["meshes"]);
  EXPECT_EQ(out["features"][1], doc["features"][1]);
  ASSERT_EQ(out["suggestions"].size(), 5u);
  for (size_t k = 0; k < 5; ++k) {
    const auto& s = out["suggestions"][k];
    EXPECT_EQ(s["feature"], 3 + k);
    EXPECT_EQ(out["features"][3 + k]["a"], s["a"]["vertex"]);
    EXPECT_EQ(out["features"][3 + k]["b"], s["b"]["vertex"]);
    EXPECT_EQ(s["a"]["point"].size(), 3u);
    EXPECT_GE(s["confidence"].get<double>(), 0.0);
    EXPECT_LE(s["confidence"].get<double>(), 1.0);
  }
  EXPECT_EQ(out["alignment"]["method"], "pairs");
  EXPECT_EQ(out["alignment"]["pairs"], 3);
  const FeatureSpec again = parse_features(out);
  EXPECT_EQ(again.features.size(), 8u);
  opt.count = 2;
  const nlohmann::json twice = cr::suggest(spot, blub, out, opt);
  EXPECT_EQ(twice["features"].size(), 10u);
  ASSERT_EQ(twice["suggestions"].size(), 2u);
  EXPECT_EQ(twice["suggestions"][0]["feature"], 8);
}

namespace {

struct CliRun {
  int exit_code = -1;
  std::string out;
};

CliRun run_cli(const std::string& args) {
  CliRun r;
  FILE* p = popen((std::string(POLYMORPH_CLI) + " " + args + " 2>/dev/null").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace

// `polymorph suggest`: exit 0 with the document on stdout (or in --out), which `polymorph morph`
// takes as its feature file; usage errors exit 2.
TEST(SuggestCli, PrintsAFeatureFileThatMorphs) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("polymorph-suggest-cli-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string spot = shared_data("genus0/small/spot_dec300.obj"), blub = shared_data("genus0/small/blub_dec300.obj");
  const std::string pairs = std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_pairs.json";
  const CliRun r = run_cli("suggest " + spot + " " + blub + " --features " + pairs + " --count 4");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  EXPECT_EQ(out["features"].size(), 10u);
  EXPECT_EQ(out["suggestions"].size(), 4u);
  EXPECT_EQ(out["alignment"]["method"], "pairs");
  EXPECT_EQ(out["options"]["complete_net"], true);  // the input's options are kept
  const std::string file = (dir / "suggested.json").string();
  const CliRun w = run_cli("suggest " + spot + " " + blub + " --features " + pairs + " --count 4 --compact --out " + file);
  ASSERT_EQ(w.exit_code, 0);
  EXPECT_TRUE(w.out.empty());
  std::ifstream in(file);
  const nlohmann::json written = nlohmann::json::parse(in);
  EXPECT_EQ(written, out);  // deterministic
  const CliRun m = run_cli("morph " + spot + " " + blub + " --features " + file + " --quiet -o " + (dir / "out.glb").string());
  EXPECT_EQ(m.exit_code, 0);
  EXPECT_EQ(run_cli("suggest --help").exit_code, 0);
  EXPECT_NE(run_cli("--help").out.find("suggest"), std::string::npos);
  EXPECT_EQ(run_cli("suggest " + spot + " " + blub + " --features " + pairs + " --count 0").exit_code, 2);
  fs::remove_all(dir);
}

// Timing at 2 x 200k faces (the bench in tests/bench/suggest_bench.cpp measures the same).
TEST(Suggest, DISABLED_Large) {
  const SurfaceMesh a = mesh_of(blob_data(158, 1)), b = mesh_of(blob_data(158, 2));
  std::printf("faces %zu %zu\n", a.n_faces(), b.n_faces());
  for (int picked : {6, 0}) {
    const auto dirs = spread_directions(6);
    FeatureSpec spec;
    for (int k = 0; k < picked; ++k) {
      FeaturePair p;
      p.a.point = dirs[static_cast<size_t>(k)];
      p.b.point = dirs[static_cast<size_t>(k)] * 1.1;
      spec.features.push_back(p);
    }
    cr::SuggestOptions opt;
    opt.count = 20;
    const auto t0 = std::chrono::steady_clock::now();
    const cr::SuggestResult r = cr::suggest_pairs(a, b, spec, opt);
    std::printf("%d picked: %zu suggestions in %.0f ms (%s)\n", picked, r.suggestions.size(), ms_since(t0),
                std::string(cr::alignment_method_name(r.alignment.method)).c_str());
  }
}

// B is A moved by a known similarity: the alignment (B onto A) is its inverse, from pairs and from
// the principal axes alike, and every vertex's partner is itself.
TEST(Suggest, RecoversAKnownSimilarity) {
  const SurfaceMesh a = load("genus0/small/spot_dec600.obj");
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.9, Vec3(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const double s = 1.7;
  const Vec3 t(0.3, -2.0, 1.0);
  SurfaceMesh b = a;
  for (Vec3& p : b.positions()) p = s * (r * p) + t;
  std::vector<Vertex> all;
  for (size_t v = 0; v < a.n_vertices(); ++v) all.push_back(Vertex(static_cast<int>(v)));
  for (const FeatureSpec& spec : {identity_pairs({0, 50, 100, 150}), FeatureSpec{}}) {
    cr::Alignment al;
    const auto parts = cr::map_to_b(a, b, spec, all, {}, &al);
    EXPECT_EQ(al.method, spec.features.empty() ? cr::AlignmentMethod::kPrincipalAxes : cr::AlignmentMethod::kPairs);
    EXPECT_LT((al.rotation - r.transpose()).norm(), 0.02) << al.rotation;
    EXPECT_NEAR(al.scale, 1.0 / s, 0.01);
    EXPECT_LT((al.translation + r.transpose() * t / s).norm(), 0.02) << al.translation.transpose();
    int same = 0;
    for (size_t v = 0; v < all.size(); ++v) {
      same += parts[v].vertex == all[v];
      EXPECT_GE(parts[v].confidence, 0.0);
    }
    EXPECT_GE(same, static_cast<int>(0.98 * static_cast<double>(all.size()))) << spec.features.size() << " pairs";
  }
}
