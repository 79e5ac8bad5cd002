#pragma once
// The corridor of a chain, mapped to the unit disk: what straightening routes in.

#include <optional>
#include <vector>

#include "polymorph/features/routing.h"

namespace polymorph::decompose_detail {

/// With chain c unrouted from `net` (its old path given), the faces reachable from the faces
/// beside `old_path` without crossing the net: the union of the two patches beside the chain.
/// When that union is a disk, returns per vertex of the mesh its position in a mean-value map
/// of the union onto the unit circle (boundary by arc length, z = 0), vertices outside at a far
/// point; otherwise (not a disk, or the solve fails) nullopt.
std::optional<std::vector<Vec3>> corridor_map(const MeshNet& net, const std::vector<Vertex>& old_path);

}  // namespace polymorph::decompose_detail
