#include "polymorph/io/obj.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

namespace polymorph::io {

namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string_view next_token(std::string_view& s) {
  const char* p = s.data();
  const char* const e = p + s.size();
  while (p < e && is_blank(*p)) ++p;
  const char* q = p;
  while (q < e && !is_blank(*q)) ++q;
  s = std::string_view(q, static_cast<size_t>(e - q));
  return std::string_view(p, static_cast<size_t>(q - p));
}

// A face corner "v", "v/t", "v//n" or "v/t/n" of plain decimal indices that are in range:
// the common case, parsed without the general path. False when the token needs that path
// (signs, relative or out-of-range indices, other characters, errors).
struct FastCorner { long v, t, n; };
bool fast_corner(std::string_view tok, size_t nv, size_t nt, size_t nn, FastCorner& c) {
  long part[3] = {-1, -1, -1};
  int np = 0;
  size_t i = 0;
  const size_t limit[3] = {nv, nt, nn};
  while (true) {
    if (np == 3) return false;
    size_t digits = 0;
    long x = 0;
    while (i < tok.size() && tok[i] >= '0' && tok[i] <= '9') {
      if (++digits > 15) return false;
      x = 10 * x + (tok[i] - '0');
      ++i;
    }
    if (digits) {
      if (x == 0 || static_cast<size_t>(x) > limit[np]) return false;
      part[np] = x - 1;
    } else if (np == 0) {
      return false;
    }
    ++np;
    if (i == tok.size()) break;
    if (tok[i] != '/') return false;
    ++i;
  }
  c = {part[0], part[1], part[2]};
  return true;
}

double parse_double(std::string_view tok, size_t line) {
  double v = 0;
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    throw Error(ErrorCode::kParseError,
                "OBJ line " + std::to_string(line) + ": '" + std::string(tok) + "' is not a number",
                {{"line", line}});
  return v;
}

// Resolves a 1-based (or negative, relative) OBJ index; returns -1 for an empty field.
long parse_index(std::string_view tok, size_t count, size_t line, const char* what) {
  if (tok.empty()) return -1;
  long v = 0;
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    throw Error(ErrorCode::kParseError,
                "OBJ line " + std::to_string(line) + ": bad " + what + " index '" + std::string(tok) + "'",
                {{"line", line}});
  long resolved = v > 0 ? v - 1 : static_cast<long>(count) + v;
  if (v == 0 || resolved < 0 || resolved >= static_cast<long>(count))
    throw Error(ErrorCode::kIndexOutOfRange,
                "OBJ line " + std::to_string(line) + ": " + what + " index " + std::to_string(v) +
                    " is out of range (" + std::to_string(count) + " defined so far)",
                {{"line", line}});
  return resolved;
}

}  // namespace

MeshData read_obj(std::string_view text) {
  MeshData out;
  std::vector<Vec2> uvs;
  std::vector<Vec3> normals;
  bool any_uv = false, any_normal = false;
  struct Corner { long v, t, n; };
  std::vector<std::array<Corner, 3>> tri_corners;
  std::vector<Corner> poly;  // the corners of the current face line (reused)
  size_t line_no = 0;
  while (!text.empty()) {
    ++line_no;
    size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text.remove_prefix(eol == std::string_view::npos ? text.size() : eol + 1);
    std::string_view rest = line;
    std::string_view tag = next_token(rest);
    if (tag.empty() || tag[0] == '#') continue;
    if (tag == "v") {
      Vec3 p;
      for (int k = 0; k < 3; ++k) {
        auto tok = next_token(rest);
        if (tok.empty())
          throw Error(ErrorCode::kParseError, "OBJ line " + std::to_string(line_no) + ": vertex needs 3 coordinates",
                      {{"line", line_no}});
        p[k] = parse_double(tok, line_no);
      }
      out.positions.push_back(p);
    } else if (tag == "vt") {
      Vec2 t(0, 0);
      for (int k = 0; k < 2; ++k) {
        auto tok = next_token(rest);
        if (!tok.empty()) t[k] = parse_double(tok, line_no);
      }
      uvs.push_back(t);
    } else if (tag == "vn") {
      Vec3 n;
      for (int k = 0; k < 3; ++k) n[k] = parse_double(next_token(rest), line_no);
      normals.push_back(n);
    } else if (tag == "f") {
      poly.clear();
      for (auto tok = next_token(rest); !tok.empty(); tok = next_token(rest)) {
        FastCorner fc;
        if (fast_corner(tok, out.positions.size(), uvs.size(), normals.size(), fc)) {
          any_uv |= fc.t >= 0;
          any_normal |= fc.n >= 0;
          poly.push_back({fc.v, fc.t, fc.n});
          continue;
        }
        std::string_view parts[3];
        int np = 0;
        size_t start = 0;
        for (size_t i = 0; i <= tok.size() && np < 3; ++i)
          if (i == tok.size() || tok[i] == '/') {
            parts[np++] = tok.substr(start, i - start);
            start = i + 1;
          }
        Corner c{parse_index(parts[0], out.positions.size(), line_no, "vertex"),
                 np > 1 ? parse_index(parts[1], uvs.size(), line_no, "texture") : -1,
                 np > 2 ? parse_index(parts[2], normals.size(), line_no, "normal") : -1};
        if (c.v < 0)
          throw Error(ErrorCode::kParseError, "OBJ line " + std::to_string(line_no) + ": face corner without a vertex",
                      {{"line", line_no}});
        any_uv |= c.t >= 0;
        any_normal |= c.n >= 0;
        poly.push_back(c);
      }
      if (poly.size() < 3)
        throw Error(ErrorCode::kParseError,
                    "OBJ line " + std::to_string(line_no) + ": face has fewer than 3 corners",
                    {{"line", line_no}});
      ++out.source_faces;
      for (size_t k = 1; k + 1 < poly.size(); ++k) tri_corners.push_back({poly[0], poly[k], poly[k + 1]});
    }
    // other tags (o, g, s, usemtl, mtllib, l, p) carry nothing we need
  }
  out.triangles.reserve(tri_corners.size());
  for (const auto& tc : tri_corners)
    out.triangles.push_back({static_cast<int>(tc[0].v), static_cast<int>(tc[1].v), static_cast<int>(tc[2].v)});
  if (any_uv) {
    out.corner_uvs.reserve(tri_corners.size() * 3);
    for (const auto& tc : tri_corners)
      for (const auto& c : tc) out.corner_uvs.push_back(c.t >= 0 ? uvs[static_cast<size_t>(c.t)] : Vec2::Zero());
  }
  if (any_normal) {
    out.corner_normals.reserve(tri_corners.size() * 3);
    for (const auto& tc : tri_corners)
      for (const auto& c : tc)
        out.corner_normals.push_back(c.n >= 0 ? normals[static_cast<size_t>(c.n)] : Vec3::Zero());
  }
  return out;
}

std::string write_obj(const SurfaceMesh& mesh) {
  std::ostringstream os;
  os.precision(17);
  for (const auto& p : mesh.positions()) os << "v " << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (size_t f = 0; f < mesh.n_faces(); ++f) {
    auto v = mesh.vertices(Face(static_cast<int>(f)));
    os << "f " << v[0].idx() + 1 << ' ' << v[1].idx() + 1 << ' ' << v[2].idx() + 1 << '\n';
  }
  return os.str();
}

}  // namespace polymorph::io
