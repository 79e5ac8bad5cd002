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

/// A warning when patches cover very different shares of the two meshes' areas (more than
/// `ratio` times, on a patch of at least 1% of either mesh): it names the worst three with the
/// features at their corners and both shares, and says how many more there are. Such a net puts
/// features at places that do not correspond; the morph stretches those patches and their maps
/// differ, so the merged mesh grows. Empty when every patch is within `ratio`.
std::vector<std::string> patch_area_warnings(const Decomposition& d, double ratio = 4.0);

/// `{"patches": [{"chains": [...], "faces_a": n, "faces_b": n}, ...], "face_patch_a": [...],
///   "face_patch_b": [...], "warnings": [...]}`; per patch also "reversed": [bool per side].
nlohmann::json summary_json(const Decomposition& d);

}  // namespace polymorph
