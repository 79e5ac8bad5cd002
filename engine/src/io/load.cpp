#include "polymorph/io/load.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

#include <filesystem>

#include "polymorph/io/gltf.h"
#include "polymorph/io/obj.h"
#include "polymorph/io/off.h"
#include "polymorph/io/ply.h"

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
  {
    std::string_view h = s.substr(0, s.find_first_of(" \t\r\n"));
    if (h.size() >= 3 && h.substr(h.size() - 3) == "OFF" && h.size() <= 7) return MeshFormat::kOff;
  }
  if (s.substr(0, 2) == "v " || s.substr(0, 1) == "#" || s.substr(0, 2) == "o " || s.substr(0, 2) == "g " ||
      s.substr(0, 6) == "mtllib")
    return MeshFormat::kObj;
  throw Error(ErrorCode::kUnsupportedFormat,
              "cannot tell the mesh format from the content (expected glb, gltf, obj, off or ply)");
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(ErrorCode::kIoError, "cannot open '" + path + "'", {{"path", path}});
  const std::streamoff size = in.tellg();
  std::string out;
  if (size > 0) {
    out.resize(static_cast<size_t>(size));
    in.seekg(0);
    in.read(out.data(), size);
    if (in.gcount() != size) throw Error(ErrorCode::kIoError, "reading '" + path + "' failed", {{"path", path}});
  } else {
    // Not seekable (a pipe): read in pieces.
    in.clear();
    in.seekg(0);
    std::ostringstream ss;
    ss << in.rdbuf();
    out = ss.str();
  }
  return out;
}

namespace {
MeshData read_any(std::string_view bytes, MeshFormat format, const std::string& base_dir) {
  if (bytes.empty()) throw Error(ErrorCode::kEmptyMesh, "the mesh file is empty");
  if (format == MeshFormat::kAuto) format = sniff_format(bytes);
  switch (format) {
    case MeshFormat::kObj: return read_obj(bytes);
    case MeshFormat::kGlb: return read_gltf(bytes, {.binary = true, .base_dir = base_dir});
    case MeshFormat::kGltf: return read_gltf(bytes, {.binary = false, .base_dir = base_dir});
    case MeshFormat::kOff: return read_off(bytes);
    case MeshFormat::kPly: return read_ply(bytes);
    case MeshFormat::kAuto: break;
  }
  throw Error(ErrorCode::kUnsupportedFormat, "cannot tell the mesh format");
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

MeshFormat resolve(std::string_view bytes, MeshFormat f) {
  return f == MeshFormat::kAuto && !bytes.empty() ? sniff_format(bytes) : f;
}

void check_face_limit(const MeshData& raw, size_t max_faces) {
  if (max_faces == 0 || raw.triangles.size() <= max_faces) return;
  throw Error(ErrorCode::kLimitExceeded,
              "the mesh has " + std::to_string(raw.triangles.size()) + " faces (at most " + std::to_string(max_faces) + ")",
              {{"limit", "faces"}, {"max", max_faces}, {"faces", raw.triangles.size()}});
}

void throw_if_unusable(const MeshReport& report, const std::string& label) {
  try {
    report.throw_if_unusable();
  } catch (const Error& e) {
    if (label.empty()) throw;
    throw Error(e.code(), label + ": " + e.what(), e.details());
  }
}

LoadedMesh finish(const MeshData& raw, const LoadOptions& opt, bool strict) {
  check_face_limit(raw, opt.max_faces);
  WeldResult w = weld(raw, opt.weld);
  MeshReport report = validate(w.data);
  report.welded_vertices = w.merged;
  report.unreferenced_vertices = w.unreferenced;
  if (strict) throw_if_unusable(report, opt.label);
  LoadedMesh out;
  try {
    out.mesh = to_surface_mesh(w.data);
  } catch (const Error&) {
    // The report names the problem better (counts, example element) than the builder.
    for (const MeshProblem& p : report.problems)
      if (p.code != ErrorCode::kOpenBoundary && p.code != ErrorCode::kMultipleComponents)
        throw Error(p.code, p.message, p.details);
    throw;
  }
  out.raw_vertices = raw.positions.size();
  out.welded_vertices = w.merged;
  return out;
}

MeshInspection inspect(const MeshData& raw, MeshFormat format, const LoadOptions& opt) {
  MeshInspection out;
  out.format = format;
  out.raw_vertices = raw.positions.size();
  out.source_faces = raw.source_faces ? raw.source_faces : raw.triangles.size();
  WeldResult w = weld(raw, opt.weld);
  out.report = validate(w.data);
  out.report.welded_vertices = w.merged;
  out.report.unreferenced_vertices = w.unreferenced;
  return out;
}

std::string with_path(const std::string& path, const Error& e) { return path + ": " + e.what(); }

}  // namespace

LoadedMesh load_mesh(std::string_view bytes, const LoadOptions& opt) {
  return finish(read_mesh(bytes, opt.format), opt, false);
}

LoadedMesh load_mesh_file(const std::string& path, const LoadOptions& opt) {
  MeshData raw = read_mesh_file(path, opt.format);
  try {
    return finish(raw, opt, false);
  } catch (const Error& e) {
    throw Error(e.code(), with_path(path, e), e.details());
  }
}

LoadedMesh load_for_morphing(std::string_view bytes, const LoadOptions& opt) {
  return finish(read_mesh(bytes, opt.format), opt, true);
}

LoadedMesh load_for_morphing_file(const std::string& path, const LoadOptions& opt) {
  MeshData raw = read_mesh_file(path, opt.format);
  try {
    return finish(raw, opt, true);
  } catch (const Error& e) {
    throw Error(e.code(), with_path(path, e), e.details());
  }
}

MeshInspection inspect_mesh(std::string_view bytes, const LoadOptions& opt) {
  return inspect(read_mesh(bytes, opt.format), resolve(bytes, opt.format), opt);
}

MeshInspection inspect_mesh_file(const std::string& path, const LoadOptions& opt) {
  const MeshFormat f = opt.format == MeshFormat::kAuto ? format_from_name(path) : opt.format;
  return inspect(read_mesh_file(path, f), f, opt);
}

nlohmann::json MeshInspection::to_json() const {
  nlohmann::json j = report.to_json();
  j["format"] = std::string(format_name(format));
  j["raw_vertices"] = raw_vertices;
  j["source_faces"] = source_faces;
  return j;
}

}  // namespace polymorph::io
