#include "polymorph/io/load.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

#include <filesystem>

#include "polymorph/io/gltf.h"
#include "polymorph/io/obj.h"

namespace polymorph::io {

MeshFormat format_from_name(std::string_view name) {
  auto dot = name.rfind('.');
  std::string ext(dot == std::string_view::npos ? name : name.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == "obj") return MeshFormat::kObj;
  if (ext == "off") return MeshFormat::kOff;
  if (ext == "ply") return MeshFormat::kPly;
  if (ext == "glb") return MeshFormat::kGlb;
  if (ext == "gltf") return MeshFormat::kGltf;
  throw Error(ErrorCode::kUnsupportedFormat,
              "unsupported mesh format '" + ext + "' (expected glb, gltf, obj, off or ply)",
              {{"format", ext}});
}

std::string_view format_name(MeshFormat f) {
  switch (f) {
    case MeshFormat::kAuto: return "auto";
    case MeshFormat::kObj: return "obj";
    case MeshFormat::kOff: return "off";
    case MeshFormat::kPly: return "ply";
    case MeshFormat::kGlb: return "glb";
    case MeshFormat::kGltf: return "gltf";
  }
  return "auto";
}

MeshFormat sniff_format(std::string_view bytes) {
  if (bytes.size() >= 4 && bytes.substr(0, 4) == "glTF") return MeshFormat::kGlb;
  size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  std::string_view s = bytes.substr(i);
  if (!s.empty() && s[0] == '{') return MeshFormat::kGltf;
  if (s.substr(0, 3) == "ply") return MeshFormat::kPly;
  if (s.substr(0, 3) == "OFF" || s.substr(0, 4) == "NOFF" || s.substr(0, 4) == "COFF") return MeshFormat::kOff;
  if (s.substr(0, 2) == "v " || s.substr(0, 1) == "#" || s.substr(0, 2) == "o " || s.substr(0, 2) == "g " ||
      s.substr(0, 6) == "mtllib")
    return MeshFormat::kObj;
  throw Error(ErrorCode::kUnsupportedFormat,
              "cannot tell the mesh format from the content (expected glb, gltf, obj, off or ply)");
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::kIoError, "cannot open '" + path + "'", {{"path", path}});
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {
MeshData read_any(std::string_view bytes, MeshFormat format, const std::string& base_dir) {
  if (bytes.empty()) throw Error(ErrorCode::kEmptyMesh, "the mesh file is empty");
  if (format == MeshFormat::kAuto) format = sniff_format(bytes);
  switch (format) {
    case MeshFormat::kObj: return read_obj(bytes);
    case MeshFormat::kGlb: return read_gltf(bytes, {.binary = true, .base_dir = base_dir});
    case MeshFormat::kGltf: return read_gltf(bytes, {.binary = false, .base_dir = base_dir});
    default:
      throw Error(ErrorCode::kUnsupportedFormat,
                  "reading " + std::string(format_name(format)) + " is not built in yet");
  }
}
}  // namespace

MeshData read_mesh(std::string_view bytes, MeshFormat format) { return read_any(bytes, format, {}); }

MeshData read_mesh_file(const std::string& path, MeshFormat format) {
  if (format == MeshFormat::kAuto) format = format_from_name(path);
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  const std::string dir = parent.empty() ? std::string(".") : parent.string();
  const std::string bytes = read_file(path);
  try {
    return read_any(bytes, format, dir);
  } catch (const Error& e) {
    throw Error(e.code(), path + ": " + e.what(), e.details());
  }
}

namespace {
LoadedMesh finish(const MeshData& raw, const LoadOptions& opt) {
  WeldResult w = weld(raw, opt.weld);
  LoadedMesh out{to_surface_mesh(w.data), raw.positions.size(), w.merged};
  return out;
}
}  // namespace

LoadedMesh load_mesh(std::string_view bytes, const LoadOptions& opt) {
  return finish(read_mesh(bytes, opt.format), opt);
}

LoadedMesh load_mesh_file(const std::string& path, const LoadOptions& opt) {
  return finish(read_mesh_file(path, opt.format), opt);
}

}  // namespace polymorph::io
