#pragma once
// Loading meshes from memory (what the server uses) or from a path (CLI, tests).

#include <string>
#include <string_view>

#include "polymorph/io/mesh_data.h"
#include "polymorph/mesh/validate.h"

namespace polymorph::io {

enum class MeshFormat { kAuto, kObj, kOff, kPly, kGlb, kGltf };

/// Format from a file name or extension ("a.glb", "glb", ".obj"). \throw kUnsupportedFormat.
MeshFormat format_from_name(std::string_view name);
/// Format guessed from the bytes (GLB magic, glTF JSON, PLY/OFF headers, else OBJ when plausible).
MeshFormat sniff_format(std::string_view bytes);
std::string_view format_name(MeshFormat f);

struct LoadOptions {
  MeshFormat format = MeshFormat::kAuto;
  WeldOptions weld{};
  /// Loading refuses more triangles than this (as read, before welding) with kLimitExceeded,
  /// details {limit: "faces", max, faces}; 0: no limit.
  size_t max_faces = 0;
  /// When set, the problem that blocks morphing (load_for_morphing) reads "<label>: <message>".
  std::string label{};
};

/// A loaded, welded mesh that is ready for morphing, with what loading did.
struct LoadedMesh {
  SurfaceMesh mesh;
  size_t raw_vertices = 0;     ///< vertices in the file
  size_t welded_vertices = 0;  ///< how many were merged by welding
};

/// Parses bytes into raw triangle data. From memory, every glTF buffer/image URI that is not a
/// `data:` URI is refused (kExternalUri naming it). \throw Error.
MeshData read_mesh(std::string_view bytes, MeshFormat format);
/// Reads a file; glTF buffers may use relative URIs inside the file's own folder (no absolute
/// paths, no "..", no scheme). \throw Error (kIoError when the file cannot be read).
MeshData read_mesh_file(const std::string& path, MeshFormat format = MeshFormat::kAuto);

/// read + weld + to_surface_mesh. \throw Error for unreadable files and non-manifold input.
LoadedMesh load_mesh(std::string_view bytes, const LoadOptions& opt = {});
LoadedMesh load_mesh_file(const std::string& path, const LoadOptions& opt = {});

/// read + weld + validate, then throws the first problem that blocks morphing (open boundary,
/// several components, non-manifold, degenerate faces, NaN, ...) as Error with its code.
/// What the pipeline and the server use. 	hrow Error
LoadedMesh load_for_morphing(std::string_view bytes, const LoadOptions& opt = {});
LoadedMesh load_for_morphing_file(const std::string& path, const LoadOptions& opt = {});

/// What `polymorph info` shows: read + weld + validate, never throwing for topology.
struct MeshInspection {
  MeshFormat format = MeshFormat::kAuto;
  size_t raw_vertices = 0;  ///< vertices in the file (including unreferenced ones)
  size_t source_faces = 0;  ///< faces in the file (polygons before triangulation)
  MeshReport report;
  nlohmann::json to_json() const;  ///< report.to_json() plus format, raw_vertices, source_faces
};
/// 	hrow Error when the bytes cannot be read as a mesh at all.
MeshInspection inspect_mesh(std::string_view bytes, const LoadOptions& opt = {});
MeshInspection inspect_mesh_file(const std::string& path, const LoadOptions& opt = {});

/// Reads a whole file into a string. \throw Error kIoError naming the path.
std::string read_file(const std::string& path);

}  // namespace polymorph::io
