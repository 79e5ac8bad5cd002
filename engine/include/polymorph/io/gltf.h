#pragma once
// glTF 2.0 reading (.glb and .gltf, KHR_draco_mesh_compression) and .glb writing.

#include <string>
#include <string_view>

#include "polymorph/io/mesh_data.h"

namespace polymorph::io {

struct GltfReadOptions {
  bool binary = true;  ///< true: the bytes are a .glb container; false: .gltf JSON text
  /// Folder of the file the bytes came from. Empty (loading from memory): every buffer and image
  /// URI that is not a `data:` URI is refused. Set: relative URIs inside this folder are allowed
  /// (no absolute path, no "..", no scheme), anything else is refused.
  std::string base_dir;
};

/// Reads every triangle primitive (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN) of the default scene
/// with node transforms (matrix or TRS, nested) applied; Draco-compressed primitives are
/// decoded. Carries NORMAL, TEXCOORD_0 and COLOR_0 as per-corner attributes and the name (or URI)
/// of the first base-color texture.
/// \throw Error kParseError (malformed container/JSON, bad accessor), kIndexOutOfRange
///        (accessor or index outside its buffer), kExternalUri (refused URI, named),
///        kUnsupportedPrimitive (POINTS/LINES, naming mesh and primitive), kIoError (missing
///        relative buffer file), kEmptyMesh (no triangles).
MeshData read_gltf(std::string_view bytes, const GltfReadOptions& opt = {});

/// A .glb of the mesh: one node, one primitive with POSITION (float32), NORMAL (area-weighted
/// vertex normals, float32) and uint32 indices.
std::string write_glb(const SurfaceMesh& mesh);
/// Writes write_glb(mesh) to `path`. \throw Error kIoError naming the path.
void write_glb_file(const SurfaceMesh& mesh, const std::string& path);

/// Writes bytes to a file. \throw Error kIoError naming the path.
void write_file(const std::string& path, std::string_view bytes);

}  // namespace polymorph::io
