#pragma once
// The feature file: corresponding feature pairs on A and B, chains between them, options.
//
//   {"features": [{"a": 12, "b": 40}, {"a": [0.1, 0.9, 0.0], "b": [0.0, 1.2, 0.1]}],
//    "chains": [[0, 1]], "multichains": [[1, 2, 3]], "loops": [[4, 5, 6, 7]],
//    "options": {"routing": "consistent", "straighten": true}}
//
// Schema: proto/schemas/features.schema.json.

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

/// One side of a feature pair: a vertex id of the (welded) mesh, or a point that snaps to the
/// nearest vertex.
struct FeatureSide {
  int vertex = -1;               ///< >= 0 when given as an id
  std::optional<Vec3> point;     ///< set when given as a 3D point
};

struct FeaturePair {
  FeatureSide a, b;
};

/// A chain between two features, with where it came from in the file (for error messages).
struct ChainSpec {
  int from = -1, to = -1;
  std::string origin;  ///< e.g. "chains[3]", "multichains[0][1..2]", "loops[1][3..0]"
};

enum class Routing {
  kConsistent,  ///< target embedding first, spanning tree, sector constraint, refinement (default)
  kSequential,  ///< the paper's way: shortest free path in file order, refine when blocked
};

struct NetOptions {
  Routing routing = Routing::kConsistent;
  /// Re-route every chain as the shortest path in its corridor, or, where that runs next to
  /// another chain, along the straight line of the corridor's disk map: the two patches beside
  /// the chain mapped onto the unit disk (docs/ARCHITECTURE.md, Routing, step 7).
  bool straighten = true;
  /// Add the chains the net needs so that every patch is a disk on both meshes
  /// (features/net_completion.h); chains already given are kept.
  bool complete_net = false;
  const std::atomic<bool>* cancel = nullptr;  ///< checked between chains: throws kCanceled
  int threads = 2;  ///< > 1: A's and B's chains are straightened on two threads (not from JSON)
};

struct FeatureSpec {
  std::vector<FeaturePair> features;
  std::vector<ChainSpec> chains;  ///< chains, then multichains, then loops, each expanded
  NetOptions options;
};

/// Parses and checks a feature file. Errors (kInvalidFeatures) name the field path:
/// unknown fields, wrong types, feature indices out of range (`chains[3][1]`), a chain from a
/// feature to itself, the same two features joined twice.
/// \throw Error kInvalidFeatures.
FeatureSpec parse_features(const nlohmann::json& j);

/// Serializes a spec back to the file format (chains all written under "chains").
nlohmann::json to_json(const FeatureSpec& spec);

/// The vertex of `mesh` nearest to p (brute force, O(#V)).
Vertex nearest_vertex(const SurfaceMesh& mesh, const Vec3& p);

/// Resolves one side of every feature to a vertex: ids are range-checked, points snapped.
/// A vertex used by two features is an error naming both (`features[4].b`).
/// \param side 'a' or 'b' (used in messages and to pick the side).
/// \throw Error kInvalidFeatures.
std::vector<Vertex> resolve_features(const FeatureSpec& spec, const SurfaceMesh& mesh, char side);

}  // namespace polymorph
