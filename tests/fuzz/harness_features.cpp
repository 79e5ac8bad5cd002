// Fuzzes the feature-file parser: bytes -> JSON -> parse_features -> resolve_features on both
// sides of a small mesh pair, and the to_json round trip. A polymorph::Error is an accepted
// outcome; crashes, hangs, leaks, UB, other exceptions and a round trip that changes the spec
// are bugs (the harness aborts).

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <string_view>

#include <nlohmann/json.hpp>

#include "polymorph/features/feature_spec.h"

namespace {

using polymorph::Vec3;

// An octahedron (6 vertices) plus one vertex in no face (id 6), and a tetrahedron.
const polymorph::SurfaceMesh& mesh_a() {
  static const polymorph::SurfaceMesh m = polymorph::SurfaceMesh::from_triangles(
      {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1), Vec3(5, 5, 5)},
      {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
  return m;
}

const polymorph::SurfaceMesh& mesh_b() {
  static const polymorph::SurfaceMesh m = polymorph::SurfaceMesh::from_triangles(
      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}});
  return m;
}

[[noreturn]] void bug(const char* what) {
  std::fprintf(stderr, "harness_features: %s\n", what);
  std::abort();
}

bool same_side(const polymorph::FeatureSide& x, const polymorph::FeatureSide& y) {
  if (x.point.has_value() != y.point.has_value()) return false;
  if (x.point) return *x.point == *y.point;
  return x.vertex == y.vertex;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) return 0;
  polymorph::FeatureSpec spec;
  try {
    spec = polymorph::parse_features(j);
  } catch (const polymorph::Error& e) {
    if (e.code() != polymorph::ErrorCode::kInvalidFeatures) bug("parse_features threw a code other than invalid_features");
    return 0;
  }
  // The serialized spec must parse back to the same features, chains and options.
  polymorph::FeatureSpec again;
  try {
    again = polymorph::parse_features(polymorph::to_json(spec));
  } catch (const polymorph::Error&) {
    bug("to_json of a parsed spec does not parse");
  }
  if (again.features.size() != spec.features.size() || again.chains.size() != spec.chains.size()) bug("round trip changed the counts");
  for (size_t i = 0; i < spec.features.size(); ++i)
    if (!same_side(spec.features[i].a, again.features[i].a) || !same_side(spec.features[i].b, again.features[i].b))
      bug("round trip changed a feature");
  for (size_t i = 0; i < spec.chains.size(); ++i)
    if (spec.chains[i].from != again.chains[i].from || spec.chains[i].to != again.chains[i].to) bug("round trip changed a chain");
  if (spec.options.routing != again.options.routing || spec.options.straighten != again.options.straighten ||
      spec.options.complete_net != again.options.complete_net)
    bug("round trip changed the options");
  for (char side : {'a', 'b'}) {
    const polymorph::SurfaceMesh& m = side == 'a' ? mesh_a() : mesh_b();
    try {
      auto vs = polymorph::resolve_features(spec, m, side);
      if (vs.size() != spec.features.size()) bug("resolve_features lost a feature");
      for (auto v : vs)
        if (!v.is_valid() || static_cast<size_t>(v.idx()) >= m.n_vertices() || m.is_isolated(v)) bug("resolved to a bad vertex");
    } catch (const polymorph::Error& e) {
      if (e.code() != polymorph::ErrorCode::kInvalidFeatures) bug("resolve_features threw a code other than invalid_features");
    }
  }
  return 0;
}
