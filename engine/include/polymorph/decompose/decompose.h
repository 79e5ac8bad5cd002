#pragma once
// Routing a feature net on two meshes and cutting both into corresponding disk patches.

#include <nlohmann/json.hpp>

#include "polymorph/decompose/decomposition.h"
#include "polymorph/features/feature_spec.h"

namespace polymorph {

/// Routes the net of `spec` on both meshes (with `spec.options`) and decomposes them into
/// patches: patch i on A and on B have the same cycle of chains, every face is in exactly one
/// patch, every patch is a disk with one boundary cycle, counter-clockwise (patch on the left).
/// \throw Error kInvalidFeatures (bad ids, features on fewer than 2 chains),
///        kNotHomeomorphic (genus differs), kInconsistentNet (not planar on a sphere; chain
///        orders differ between A and B, naming the feature and both orders),
///        kRoutingFailed (naming the chain), kPatchNotDisk (naming the patch, its chains, why),
///        kCanceled.
Decomposition decompose(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec);
/// Same with options that override `spec.options`.
Decomposition decompose(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                        const NetOptions& options);

/// Genus of a closed connected mesh from its Euler characteristic.
int mesh_genus(const SurfaceMesh& m);

/// `{"patches": [{"chains": [...], "faces_a": n, "faces_b": n}, ...], "face_patch_a": [...],
///   "face_patch_b": [...], "warnings": [...]}`; per patch also "reversed": [bool per side].
nlohmann::json summary_json(const Decomposition& d);

}  // namespace polymorph
