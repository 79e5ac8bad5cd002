#include "polymorph/io/ply.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <vector>

namespace polymorph::io {

namespace {

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

size_t size_of(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8: return 1;
    case Type::kInt16:
    case Type::kUint16: return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
  }
  return 1;
}

bool parse_type(std::string_view s, Type* t) {
  if (s == "char" || s == "int8") *t = Type::kInt8;
  else if (s == "uchar" || s == "uint8") *t = Type::kUint8;
  else if (s == "short" || s == "int16") *t = Type::kInt16;
  else if (s == "ushort" || s == "uint16") *t = Type::kUint16;
  else if (s == "int" || s == "int32") *t = Type::kInt32;
  else if (s == "uint" || s == "uint32") *t = Type::kUint32;
  else if (s == "float" || s == "float32") *t = Type::kFloat32;
  else if (s == "double" || s == "float64") *t = Type::kFloat64;
  else return false;
  return true;
}

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool is_list = false;
  Type count_type = Type::kUint8;
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> props;
};

enum class Format { kAscii, kLittle, kBig };

[[noreturn]] void ply_error(const std::string& msg, nlohmann::json details = nlohmann::json::object()) {
  throw Error(ErrorCode::kParseError, "PLY: " + msg, std::move(details));
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

// Reads values one at a time, as text tokens or binary scalars.
class Reader {
 public:
  Reader(std::string_view data, Format f) : data_(data), format_(f) {}

  double scalar(Type t, const std::string& where) {
    if (format_ == Format::kAscii) {
      std::string_view tok = token(where);
      double v = 0;
      if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
      auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
        ply_error(where + ": '" + std::string(tok) + "' is not a number (line " + std::to_string(line_) + ")");
      return v;
    }
    const size_t n = size_of(t);
    if (data_.size() - pos_ < n) ply_error("the file ends inside " + where);
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    if (format_ == Format::kBig) std::reverse(b, b + n);
    switch (t) {
      case Type::kInt8: { int8_t v; std::memcpy(&v, b, 1); return v; }
      case Type::kUint8: return b[0];
      case Type::kInt16: { int16_t v; std::memcpy(&v, b, 2); return v; }
      case Type::kUint16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
      case Type::kInt32: { int32_t v; std::memcpy(&v, b, 4); return v; }
      case Type::kUint32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
      case Type::kFloat32: { float v; std::memcpy(&v, b, 4); return v; }
      case Type::kFloat64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }
  size_t remaining() const { return data_.size() - pos_; }
  bool ascii() const { return format_ == Format::kAscii; }

 private:
  std::string_view token(const std::string& where) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) ply_error("the file ends inside " + where);
    size_t j = pos_;
    while (j < data_.size() && !std::isspace(static_cast<unsigned char>(data_[j]))) ++j;
    std::string_view tok = data_.substr(pos_, j - pos_);
    pos_ = j;
    return tok;
  }

  std::string_view data_;
  Format format_;
  size_t pos_ = 0;

 public:
  size_t line_ = 1;
};

double color_scale(Type t) {
  switch (t) {
    case Type::kUint8: return 1.0 / 255.0;
    case Type::kUint16: return 1.0 / 65535.0;
    default: return 1.0;
  }
}

}  // namespace

MeshData read_ply(std::string_view bytes) {
  // --- header ---
  if (bytes.substr(0, 3) != "ply") ply_error("the file does not start with 'ply'");
  std::vector<Element> elements;
  Format format = Format::kAscii;
  bool have_format = false;
  size_t pos = 0, line_no = 0;
  bool ended = false;
  while (pos < bytes.size()) {
    size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) break;
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    auto t = split(line);
    if (t.empty()) continue;
    if (t[0] == "end_header") {
      ended = true;
      break;
    }
    if (t[0] == "ply" || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "format") {
      if (t.size() < 2) ply_error("header line " + std::to_string(line_no) + ": format needs a value");
      if (t[1] == "ascii") format = Format::kAscii;
      else if (t[1] == "binary_little_endian") format = Format::kLittle;
      else if (t[1] == "binary_big_endian") format = Format::kBig;
      else ply_error("unknown format '" + std::string(t[1]) + "'");
      have_format = true;
    } else if (t[0] == "element") {
      if (t.size() != 3) ply_error("header line " + std::to_string(line_no) + ": element needs a name and a count");
      Element e;
      e.name = std::string(t[1]);
      unsigned long long c = 0;
      auto res = std::from_chars(t[2].data(), t[2].data() + t[2].size(), c);
      if (res.ec != std::errc() || res.ptr != t[2].data() + t[2].size())
        ply_error("header line " + std::to_string(line_no) + ": bad element count '" + std::string(t[2]) + "'");
      if (c > bytes.size()) ply_error("element '" + e.name + "' count " + std::to_string(c) + " exceeds what the file can hold");
      e.count = static_cast<size_t>(c);
      elements.push_back(std::move(e));
    } else if (t[0] == "property") {
      if (elements.empty()) ply_error("header line " + std::to_string(line_no) + ": property before any element");
      Property p;
      if (t.size() == 5 && t[1] == "list") {
        p.is_list = true;
        if (!parse_type(t[2], &p.count_type) || !parse_type(t[3], &p.type))
          ply_error("header line " + std::to_string(line_no) + ": unknown list types");
        p.name = std::string(t[4]);
      } else if (t.size() == 3) {
        if (!parse_type(t[1], &p.type)) ply_error("header line " + std::to_string(line_no) + ": unknown type '" + std::string(t[1]) + "'");
        p.name = std::string(t[2]);
      } else {
        ply_error("header line " + std::to_string(line_no) + ": malformed property");
      }
      elements.back().props.push_back(std::move(p));
    } else {
      ply_error("header line " + std::to_string(line_no) + ": unknown keyword '" + std::string(t[0]) + "'");
    }
  }
  if (!ended) ply_error("the header has no end_header line");
  if (!have_format) ply_error("the header has no format line");

  // --- body ---
  Reader rd(bytes.substr(pos), format);
  rd.line_ = line_no + 1;
  MeshData out;
  std::vector<Vec3> normals;
  std::vector<Vec4> colors;
  std::vector<Vec2> uvs;
  bool have_vertices = false;
  size_t nv = 0;
  for (const Element& e : elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    // Where each wanted property sits in the element (-1: absent).
    int ix = -1, iy = -1, iz = -1, inx = -1, iny = -1, inz = -1, ir = -1, ig = -1, ib = -1, ia = -1, iu = -1, iv = -1, ilist = -1;
    for (size_t k = 0; k < e.props.size(); ++k) {
      const std::string& n = e.props[k].name;
      const int ki = static_cast<int>(k);
      if (e.props[k].is_list) {
        if (is_face && (n == "vertex_indices" || n == "vertex_index")) ilist = ki;
        continue;
      }
      if (n == "x") ix = ki;
      else if (n == "y") iy = ki;
      else if (n == "z") iz = ki;
      else if (n == "nx") inx = ki;
      else if (n == "ny") iny = ki;
      else if (n == "nz") inz = ki;
      else if (n == "red" || n == "r") ir = ki;
      else if (n == "green" || n == "g") ig = ki;
      else if (n == "blue" || n == "b") ib = ki;
      else if (n == "alpha" || n == "a") ia = ki;
      else if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s") iu = ki;
      else if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t") iv = ki;
    }
    if (is_vertex) {
      if (ix < 0 || iy < 0 || iz < 0) ply_error("the vertex element has no x, y, z properties");
      have_vertices = true;
      nv = e.count;
    }
    if (is_face && ilist < 0) ply_error("the face element has no vertex_indices list");
    if (!rd.ascii()) {
      size_t min_size = 0;
      for (const Property& p : e.props) min_size += p.is_list ? size_of(p.count_type) : size_of(p.type);
      if (min_size > 0 && e.count > rd.remaining() / min_size)
        ply_error("element '" + e.name + "' declares " + std::to_string(e.count) + " items but the file is too short");
    }
    const bool has_n = is_vertex && inx >= 0 && iny >= 0 && inz >= 0;
    const bool has_c = is_vertex && ir >= 0 && ig >= 0 && ib >= 0;
    const bool has_uv = is_vertex && iu >= 0 && iv >= 0;
    if (is_vertex) out.positions.reserve(e.count);
    std::vector<double> vals(e.props.size());
    std::vector<int> poly;
    for (size_t i = 0; i < e.count; ++i) {
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (!p.is_list) {
          vals[k] = rd.scalar(p.type, e.name + " " + std::to_string(i));
          continue;
        }
        const double cnt = rd.scalar(p.count_type, e.name + " " + std::to_string(i) + " list length");
        if (!(cnt >= 0) || cnt > 1e6) ply_error(e.name + " " + std::to_string(i) + " has a list of length " + std::to_string(cnt));
        const size_t c = static_cast<size_t>(cnt);
        const bool wanted = static_cast<int>(k) == ilist;
        if (wanted) poly.assign(c, 0);
        for (size_t j = 0; j < c; ++j) {
          const double v = rd.scalar(p.type, e.name + " " + std::to_string(i) + " list");
          if (!wanted) continue;
          if (!(v >= 0) || v >= static_cast<double>(nv) || !have_vertices)
            throw Error(ErrorCode::kIndexOutOfRange,
                        "PLY: face " + std::to_string(i) + " refers to vertex " + std::to_string(static_cast<long long>(v)) +
                            " but there are " + std::to_string(nv),
                        {{"face", i}});
          poly[j] = static_cast<int>(v);
        }
      }
      if (is_vertex) {
        out.positions.emplace_back(vals[static_cast<size_t>(ix)], vals[static_cast<size_t>(iy)], vals[static_cast<size_t>(iz)]);
        if (has_n) normals.emplace_back(vals[static_cast<size_t>(inx)], vals[static_cast<size_t>(iny)], vals[static_cast<size_t>(inz)]);
        if (has_c) {
          const double s = color_scale(e.props[static_cast<size_t>(ir)].type);
          const double sa = ia >= 0 ? color_scale(e.props[static_cast<size_t>(ia)].type) : 1.0;
          colors.emplace_back(vals[static_cast<size_t>(ir)] * s, vals[static_cast<size_t>(ig)] * s,
                              vals[static_cast<size_t>(ib)] * s, ia >= 0 ? vals[static_cast<size_t>(ia)] * sa : 1.0);
        }
        if (has_uv) uvs.emplace_back(vals[static_cast<size_t>(iu)], vals[static_cast<size_t>(iv)]);
      } else if (is_face) {
        if (poly.size() < 3)
          ply_error("face " + std::to_string(i) + " has " + std::to_string(poly.size()) + " vertices (at least 3 needed)", {{"face", i}});
        ++out.source_faces;
        for (size_t j = 1; j + 1 < poly.size(); ++j) out.triangles.push_back({poly[0], poly[j], poly[j + 1]});
      }
    }
  }
  if (!have_vertices) ply_error("the file has no vertex element");
  const bool has_n = normals.size() == out.positions.size() && !normals.empty();
  const bool has_c = colors.size() == out.positions.size() && !colors.empty();
  const bool has_uv = uvs.size() == out.positions.size() && !uvs.empty();
  for (const auto& t : out.triangles)
    for (int v : t) {
      const size_t s = static_cast<size_t>(v);
      if (has_n) out.corner_normals.push_back(normals[s]);
      if (has_c) out.corner_colors.push_back(colors[s]);
      if (has_uv) out.corner_uvs.push_back(uvs[s]);
    }
  return out;
}

}  // namespace polymorph::io
