#pragma once
// Suggested feature pairs (docs/ARCHITECTURE.md, "Suggested pairs"): from the pairs a person
// picked, align B to A, estimate where every point of A lands on B, and propose more pairs spread
// over A, each with a confidence in [0, 1].
//
//   rigid:     >= 3 picked pairs: the similarity (rotation, translation, uniform scale) of the pairs
//              (Umeyama). Fewer (none included): the principal-axes frames of A and B with their
//              sign flips (proper rotations; also the swapped orders of axes whose variances are
//              nearly equal), each refined by symmetric rigid ICP with scale; the close fits go on
//              through the warp and the one that fits best after it is kept.
//   nonrigid:  a Gaussian RBF displacement field that interpolates the picked pairs, refined over a
//              few coarse-to-fine rounds by closest points (A's samples onto B and B's onto A, each
//              facing the same way) as soft constraints.
//   pairs:     farthest-point sampling on A (edge-path distance, starting from the picked features),
//              each partner the closest point of B facing the same way from the warped point,
//              snapped to vertices; a vertex a feature uses is never suggested, no partner twice.
//
// The engine reads no files here: meshes and the feature spec come in as objects.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/features/feature_spec.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::correspond {

/// The most pairs one call proposes.
constexpr int kMaxSuggestions = 1000;

struct SuggestOptions {
  int count = 8;                ///< pairs to propose, 1..kMaxSuggestions
  int threads = 2;              ///< thread budget (core/parallel.h)
  int icp_samples = 600;        ///< surface samples per mesh for the rigid search
  int icp_iterations = 20;      ///< ICP rounds per start (the coarse scan of every start uses fewer)
  int nonrigid_rounds = 6;      ///< coarse-to-fine refinement rounds of the warp; 0: rigid + closest point
  int nonrigid_controls = 250;  ///< control samples per mesh in each round
};

enum class AlignmentMethod {
  kPairs,          ///< Umeyama fit of >= 3 picked pairs
  kPrincipalAxes,  ///< principal-axes starts + symmetric ICP (fewer than 3 pairs, or collinear ones)
};
/// "pairs" or "principal_axes_icp".
std::string_view alignment_method_name(AlignmentMethod m);

/// A similarity taking B onto A: x_A ~ scale * rotation * x_B + translation.
struct Pose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Vec3 translation = Vec3::Zero();
  double scale = 1.0;
  double rotation_degrees = 0.0;  ///< angle of `rotation`
  /// How well the warped A fits B from this pose: RMS closest-point distance of A's controls onto
  /// B plus B's onto A, as a fraction of B's diagonal (lower is better).
  double fit = 0.0;
};

/// How B was aligned to A: x_A ~ scale * rotation * x_B + translation.
struct Alignment {
  AlignmentMethod method = AlignmentMethod::kPairs;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Vec3 translation = Vec3::Zero();
  double scale = 1.0;
  double rotation_degrees = 0.0;  ///< angle of `rotation`
  /// RMS distance after the rigid stage as a fraction of B's bounding-box diagonal: between the
  /// picked pairs (pairs), or between the surfaces (symmetric closest points, principal axes).
  double rms = 0.0;
  int pairs = 0;       ///< picked pairs
  int candidates = 0;  ///< ICP starts tried (0 for pairs)
  int nonrigid_rounds = 0;
  /// RMS distance of A's control samples to B after the warp, as a fraction of B's diagonal.
  double nonrigid_rms = 0.0;
  double fit = 0.0;  ///< Pose::fit of the pose kept
  /// Principal axes: the other rigid fits that scored close to the kept one, each carried through
  /// the warp, best fit first. Between shapes of different kinds (a cow and a fish) geometry alone
  /// may not tell front from back: these are the poses a person can flip to (or one picked pair
  /// decides).
  std::vector<Pose> alternatives;
};

/// Where a vertex of A lands on B.
struct Partner {
  Vertex vertex;                     ///< nearest vertex of B to `surface_point`
  Vec3 surface_point = Vec3::Zero(); ///< closest point of B from the warped point
  double residual = 0.0;             ///< distance warped point -> surface_point / B's diagonal
  double normal_agreement = 0.0;     ///< warped normal of A . normal of B at the vertex
  double confidence = 0.0;           ///< in [0, 1]
};

struct Suggestion {
  Vertex a, b;
  Vec3 point_a = Vec3::Zero(), point_b = Vec3::Zero();  ///< the vertices' positions
  double confidence = 0.0;
};

struct SuggestResult {
  std::vector<Suggestion> suggestions;  ///< in the order chosen (farthest first)
  Alignment alignment;
  int genus = 0;                        ///< of A (from its Euler characteristic)
  std::vector<std::string> warnings;    ///< e.g. fewer pairs found than asked for
};

/// Proposes options.count pairs beyond spec's features.
/// \throw Error kEmptyMesh (a mesh without faces), kInvalidArgument (count out of range, naming
///        it and the range), kInvalidFeatures (a feature out of range or used twice, naming it:
///        "features[3].b").
SuggestResult suggest_pairs(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                            const SuggestOptions& options = {});

/// Partners on B of the given vertices of A under the correspondence suggest_pairs uses (the
/// same alignment and warp), for tools and tests. options.count is not used.
/// \throw Error as suggest_pairs; kIndexOutOfRange for a vertex that A does not have.
std::vector<Partner> map_to_b(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                              const std::vector<Vertex>& vertices, const SuggestOptions& options = {},
                              Alignment* alignment = nullptr);

/// {"method", "rms", "scale", "rotation" (3 rows), "translation", "rotation_degrees", "pairs",
///  "candidates", "fit", "nonrigid": {"rounds", "rms"}, "alternatives": [{"rotation", "translation",
///  "scale", "rotation_degrees", "fit"}]}.
nlohmann::json to_json(const Alignment& alignment);

/// The answer of `polymorph suggest` and POST /api/v1/jobs/suggest (proto/schemas/suggest.schema.json):
/// the feature file `feature_doc` with the suggested pairs appended to "features" (vertex ids),
/// plus "suggestions" [{"feature", "a": {"vertex", "point"}, "b": {...}, "confidence"}] and
/// "alignment". Earlier "suggestions"/"alignment" of the document are replaced.
nlohmann::json suggestion_document(const nlohmann::json& feature_doc, const SuggestResult& result);

/// parse_features + suggest_pairs + suggestion_document: what the front ends call.
/// \throw Error as parse_features and suggest_pairs.
nlohmann::json suggest(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& feature_doc,
                       const SuggestOptions& options = {});

}  // namespace polymorph::correspond
