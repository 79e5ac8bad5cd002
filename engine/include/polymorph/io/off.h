#pragma once
// Object File Format (OFF, with the C/N/ST/4 prefixes for colors, normals, texture coordinates).

#include <string_view>

#include "polymorph/io/mesh_data.h"

namespace polymorph::io {

/// Parses ASCII OFF text (OFF, COFF, NOFF, STOFF, CNOFF, ... headers; '#' comments; polygon faces
/// fan-triangulated). Per-vertex colors (0-255 integers or 0-1 floats), normals and texture
/// coordinates become per-corner attributes.
/// \throw Error kParseError naming the line, kIndexOutOfRange naming the face, kUnsupportedFormat
///        for binary OFF or 4OFF/nOFF.
MeshData read_off(std::string_view text);

}  // namespace polymorph::io
