#pragma once
// Stanford PLY: ascii, binary_little_endian and binary_big_endian.

#include <string_view>

#include "polymorph/io/mesh_data.h"

namespace polymorph::io {

/// Parses a PLY file. Reads the `vertex` element (x, y, z; nx, ny, nz; red, green, blue, alpha as
/// uchar 0-255 or float 0-1; u/v, s/t or texture_u/texture_v) and the `face` element
/// (vertex_indices or vertex_index list; polygons fan-triangulated); other elements and
/// properties are skipped. \throw Error kParseError naming the line or element, kIndexOutOfRange
/// naming the face.
MeshData read_ply(std::string_view bytes);

}  // namespace polymorph::io
