#pragma once
// Wavefront OBJ reading (v, vt, vn, f with polygons fan-triangulated) and writing.

#include <string>
#include <string_view>

#include "polymorph/io/mesh_data.h"

namespace polymorph::io {

/// Parses OBJ text. \throw Error kParseError naming the line, kIndexOutOfRange naming the face.
MeshData read_obj(std::string_view text);

/// OBJ text of a mesh (positions and faces).
std::string write_obj(const SurfaceMesh& mesh);

}  // namespace polymorph::io
