#pragma once
// What polymorphd computes from a loaded mesh itself: the info record and the display glb.

#include <string>

#include <nlohmann/json.hpp>

#include "polymorph/io/load.h"

namespace polymorph::server {

/// The `polymorph info` fields of a loaded mesh: vertices, faces, edges, genus, closed, manifold,
/// components, area, bbox {min, max}, welded_vertices, problems [{code, message}].
nlohmann::json mesh_info(const io::LoadedMesh& loaded);

/// Refuses a mesh that cannot be morphed: open (kOpenBoundary), several pieces
/// (kMultipleComponents), empty (kEmptyMesh). `info` is mesh_info's result.
void require_morphable(const nlohmann::json& info, const std::string& name);

/// glTF 2.0 binary of the welded mesh with one KHR_draco_mesh_compression primitive carrying
/// POSITION and `_VERTEX_ID` (the welded vertex id as an exact float). \throw Error kExportFailed.
std::string geometry_glb(const SurfaceMesh& mesh, int position_bits = 16);

}  // namespace polymorph::server
