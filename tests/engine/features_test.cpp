// Feature file parsing and resolution: exact JSON of the issue, field paths in errors.

#include <gtest/gtest.h>

#include "fixtures.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/io/load.h"

using namespace polymorph;
using nlohmann::json;

namespace {

std::string error_of(const json& j) {
  try {
    parse_features(j);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFeatures);
    return e.what();
  }
  return "";
}

json issue_example() {
  return json::parse(R"({
    "features": [ {"a": 12, "b": 40}, {"a": [0.1, 0.9, 0.0], "b": [0.0, 1.2, 0.1]},
                  {"a": 1, "b": 2}, {"a": 3, "b": 4}, {"a": 5, "b": 6}, {"a": 7, "b": 8},
                  {"a": 9, "b": 10}, {"a": 11, "b": 13} ],
    "chains": [[0, 1]],
    "multichains": [[1, 2, 3]],
    "loops": [[4, 5, 6, 7]],
    "options": {}
  })");
}

}  // namespace

TEST(Features, ParsesTheIssueExample) {
  const FeatureSpec s = parse_features(issue_example());
  ASSERT_EQ(s.features.size(), 8u);
  EXPECT_EQ(s.features[0].a.vertex, 12);
  EXPECT_EQ(s.features[0].b.vertex, 40);
  ASSERT_TRUE(s.features[1].a.point.has_value());
  EXPECT_DOUBLE_EQ((*s.features[1].b.point)[1], 1.2);
  // 1 chain + 2 from the multichain + 4 from the loop (the last closes it).
  ASSERT_EQ(s.chains.size(), 7u);
  EXPECT_EQ(s.chains[0].from, 0);
  EXPECT_EQ(s.chains[1].from, 1);
  EXPECT_EQ(s.chains[2].to, 3);
  EXPECT_EQ(s.chains[6].from, 7);
  EXPECT_EQ(s.chains[6].to, 4);
  EXPECT_EQ(s.chains[6].origin, "loops[0][3..0]");
  EXPECT_EQ(s.options.routing, Routing::kConsistent);
  EXPECT_TRUE(s.options.straighten);
}

TEST(Features, Options) {
  json j = issue_example();
  j["options"] = {{"routing", "sequential"}, {"straighten", false}};
  const FeatureSpec s = parse_features(j);
  EXPECT_EQ(s.options.routing, Routing::kSequential);
  EXPECT_FALSE(s.options.straighten);
  j["options"] = {{"routing", "zigzag"}};
  EXPECT_NE(error_of(j).find("options.routing"), std::string::npos);
  j["options"] = {{"speed", 3}};
  EXPECT_NE(error_of(j).find("options.speed: unknown field"), std::string::npos);
}

TEST(Features, ErrorsNameTheFieldPath) {
  json j = issue_example();
  j["chains"] = json::parse("[[0, 1], [1, 2], [2, 3], [3, 99]]");
  EXPECT_NE(error_of(j).find("chains[3][1]: feature 99 is out of range"), std::string::npos) << error_of(j);
  j["chains"] = json::parse("[[0, 1], [2, 2]]");
  EXPECT_NE(error_of(j).find("chains[1][1]: chain from feature 2 to itself"), std::string::npos) << error_of(j);
  j["chains"] = json::parse("[[0, 1, 2]]");
  EXPECT_NE(error_of(j).find("chains[0]"), std::string::npos);
  j = issue_example();
  j["colour"] = 1;
  EXPECT_NE(error_of(j).find("colour: unknown field"), std::string::npos);
  // The web page's saved files name their meshes; the morph ignores them, a non-object is refused.
  j = issue_example();
  j["meshes"] = json::parse(R"({"a": {"id": "m1", "name": "spot"}, "b": {"id": "m2", "name": "blub"}})");
  EXPECT_EQ(parse_features(j).features.size(), issue_example()["features"].size());
  j["meshes"] = 3;
  EXPECT_NE(error_of(j).find("meshes: expected an object"), std::string::npos) << error_of(j);
  // What `polymorph suggest` adds (correspond/suggest.h) is kept for people and ignored; wrong types are refused.
  j = issue_example();
  j["suggestions"] = json::parse(R"([{"feature": 0, "a": {"vertex": 1, "point": [0, 0, 1]}, "b": {"vertex": 2, "point": [0, 1, 0]}, "confidence": 0.5}])");
  j["alignment"] = json::parse(R"({"method": "pairs"})");
  EXPECT_EQ(parse_features(j).features.size(), issue_example()["features"].size());
  j["suggestions"] = json::object();
  EXPECT_NE(error_of(j).find("suggestions: expected an array"), std::string::npos) << error_of(j);
  j["suggestions"] = json::array();
  j["alignment"] = "pairs";
  EXPECT_NE(error_of(j).find("alignment: expected an object"), std::string::npos) << error_of(j);
  j = issue_example();
  j["features"][2]["c"] = 1;
  EXPECT_NE(error_of(j).find("features[2].c: unknown field"), std::string::npos);
  j = issue_example();
  j["features"][3]["b"] = json::parse("[1, 2]");
  EXPECT_NE(error_of(j).find("features[3].b"), std::string::npos);
  j["features"][3]["b"] = -4;
  EXPECT_NE(error_of(j).find("features[3].b: must not be negative"), std::string::npos);
  j["features"][3]["b"] = "x";
  EXPECT_NE(error_of(j).find("features[3].b"), std::string::npos);
  j = issue_example();
  j["features"][3].erase("a");
  EXPECT_NE(error_of(j).find("features[3].a: is required"), std::string::npos);
  j = issue_example();
  j["multichains"] = json::parse("[[1, 2, 3], [3, 2]]");
  EXPECT_NE(error_of(j).find("multichains[1][0..1]: features 3 and 2 are already joined by multichains[0][1..2]"),
            std::string::npos) << error_of(j);
  j = issue_example();
  j["loops"] = json::parse("[[4, 5]]");
  EXPECT_NE(error_of(j).find("loops[0]: needs at least 3"), std::string::npos);
  EXPECT_NE(error_of(json::array()).find("expected an object"), std::string::npos);
  EXPECT_NE(error_of(json::object()).find("features: is required"), std::string::npos);
}

TEST(Features, ResolveSnapsPointsAndChecksIds) {
  const SurfaceMesh m = test::mesh_of(test::octahedron_data());
  FeatureSpec s = parse_features(json::parse(R"({"features": [
      {"a": [0.9, 0.1, 0.0], "b": 2}, {"a": 4, "b": [0, 0, -3]}], "chains": [[0, 1]]})"));
  const auto a = resolve_features(s, m, 'a');
  const auto b = resolve_features(s, m, 'b');
  EXPECT_EQ(a[0].idx(), 0);
  EXPECT_EQ(a[1].idx(), 4);
  EXPECT_EQ(b[0].idx(), 2);
  EXPECT_EQ(b[1].idx(), 5);
  s.features[1].b = FeatureSide{.vertex = 6, .point = std::nullopt};
  try {
    resolve_features(s, m, 'b');
    FAIL() << "out-of-range id accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFeatures);
    EXPECT_NE(std::string(e.what()).find("features[1].b: vertex 6 is out of range (mesh B has 6 vertices)"), std::string::npos)
        << e.what();
  }
  s.features[1].b = FeatureSide{.vertex = -1, .point = Vec3(0, 1.1, 0)};  // snaps to vertex 2 = feature 0
  try {
    resolve_features(s, m, 'b');
    FAIL() << "feature used twice accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("features[1].b: snaps to vertex 2 of mesh B, already used by features[0].b"),
              std::string::npos) << e.what();
  }
}

TEST(Features, SchemaFileIsValidJson) {
  const json schema = json::parse(io::read_file(std::string(POLYMORPH_SOURCE_DIR) + "/proto/schemas/features.schema.json"));
  EXPECT_EQ(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
  EXPECT_FALSE(schema["additionalProperties"].get<bool>());
  for (const char* k : {"features", "chains", "multichains", "loops", "options", "meshes", "suggestions", "alignment"})
    EXPECT_TRUE(schema["properties"].contains(k)) << k;
}

TEST(Features, RoundTrip) {
  const FeatureSpec s = parse_features(issue_example());
  const FeatureSpec t = parse_features(to_json(s));
  ASSERT_EQ(t.chains.size(), s.chains.size());
  for (size_t i = 0; i < s.chains.size(); ++i) {
    EXPECT_EQ(t.chains[i].from, s.chains[i].from);
    EXPECT_EQ(t.chains[i].to, s.chains[i].to);
  }
  EXPECT_EQ(t.features.size(), s.features.size());
}
