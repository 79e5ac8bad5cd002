#include "polymorph/io/ply.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <vector>

#include <nlohmann/json.hpp>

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

// What the header declares, and where the body starts.
struct Header {
  std::vector<Element> elements;
  Format format = Format::kAscii;
  size_t body = 0;     // offset of the first byte after end_header
  size_t line_no = 0;  // lines read up to end_header
};

std::string header_line(size_t line_no) { return "header line " + std::to_string(line_no); }

void parse_format_line(const std::vector<std::string_view>& t, size_t line_no, Header& h) {
  if (t.size() < 2) ply_error(header_line(line_no) + ": format needs a value");
  if (t[1] == "ascii") h.format = Format::kAscii;
  else if (t[1] == "binary_little_endian") h.format = Format::kLittle;
  else if (t[1] == "binary_big_endian") h.format = Format::kBig;
  else ply_error("unknown format '" + std::string(t[1]) + "'");
}

void parse_element_line(const std::vector<std::string_view>& t, size_t line_no, size_t file_size, Header& h) {
  if (t.size() != 3) ply_error(header_line(line_no) + ": element needs a name and a count");
  Element e;
  e.name = std::string(t[1]);
  unsigned long long c = 0;
  auto res = std::from_chars(t[2].data(), t[2].data() + t[2].size(), c);
  if (res.ec != std::errc() || res.ptr != t[2].data() + t[2].size())
    ply_error(header_line(line_no) + ": bad element count '" + std::string(t[2]) + "'");
  if (c > file_size) ply_error("element '" + e.name + "' count " + std::to_string(c) + " exceeds what the file can hold");
  e.count = static_cast<size_t>(c);
  h.elements.push_back(std::move(e));
}

void parse_property_line(const std::vector<std::string_view>& t, size_t line_no, Header& h) {
  if (h.elements.empty()) ply_error(header_line(line_no) + ": property before any element");
  Property p;
  if (t.size() == 5 && t[1] == "list") {
    p.is_list = true;
    if (!parse_type(t[2], &p.count_type) || !parse_type(t[3], &p.type))
      ply_error(header_line(line_no) + ": unknown list types");
    p.name = std::string(t[4]);
  } else if (t.size() == 3) {
    if (!parse_type(t[1], &p.type)) ply_error(header_line(line_no) + ": unknown type '" + std::string(t[1]) + "'");
    p.name = std::string(t[2]);
  } else {
    ply_error(header_line(line_no) + ": malformed property");
  }
  h.elements.back().props.push_back(std::move(p));
}

Header parse_header(std::string_view bytes) {
  if (bytes.substr(0, 3) != "ply") ply_error("the file does not start with 'ply'");
  Header h;
  bool have_format = false;
  bool ended = false;
  size_t pos = 0;
  while (pos < bytes.size()) {
    size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) break;
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++h.line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    auto t = split(line);
    if (t.empty()) continue;
    if (t[0] == "end_header") {
      ended = true;
      break;
    }
    if (t[0] == "ply" || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "format") {
      parse_format_line(t, h.line_no, h);
      have_format = true;
    } else if (t[0] == "element") {
      parse_element_line(t, h.line_no, bytes.size(), h);
    } else if (t[0] == "property") {
      parse_property_line(t, h.line_no, h);
    } else {
      ply_error(header_line(h.line_no) + ": unknown keyword '" + std::string(t[0]) + "'");
    }
  }
  if (!ended) ply_error("the header has no end_header line");
  if (!have_format) ply_error("the header has no format line");
  h.body = pos;
  return h;
}

// Where each wanted property sits in an element (-1: absent).
struct Slots {
  int x = -1, y = -1, z = -1, nx = -1, ny = -1, nz = -1, r = -1, g = -1, b = -1, a = -1, u = -1, v = -1, list = -1;
};

Slots find_slots(const Element& e, bool is_face) {
  Slots s;
  for (size_t k = 0; k < e.props.size(); ++k) {
    const std::string& n = e.props[k].name;
    const int ki = static_cast<int>(k);
    if (e.props[k].is_list) {
      if (is_face && (n == "vertex_indices" || n == "vertex_index")) s.list = ki;
      continue;
    }
    if (n == "x") s.x = ki;
    else if (n == "y") s.y = ki;
    else if (n == "z") s.z = ki;
    else if (n == "nx") s.nx = ki;
    else if (n == "ny") s.ny = ki;
    else if (n == "nz") s.nz = ki;
    else if (n == "red" || n == "r") s.r = ki;
    else if (n == "green" || n == "g") s.g = ki;
    else if (n == "blue" || n == "b") s.b = ki;
    else if (n == "alpha" || n == "a") s.a = ki;
    else if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s") s.u = ki;
    else if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t") s.v = ki;
  }
  return s;
}

// What the body has produced so far: the mesh, and the per-vertex attributes that become
// per-corner ones at the end.
struct Body {
  MeshData out;
  std::vector<Vec3> normals;
  std::vector<Vec4> colors;
  std::vector<Vec2> uvs;
  bool have_vertices = false;
  size_t nv = 0;
};

// Reads item i of element e: its scalars into vals, the face list (at `list`) into poly; other
// lists are read and dropped.
void read_item(Reader& rd, const Element& e, size_t i, int list, const Body& body, std::vector<double>& vals,
               std::vector<int>& poly) {
  for (size_t k = 0; k < e.props.size(); ++k) {
    const Property& p = e.props[k];
    if (!p.is_list) {
      vals[k] = rd.scalar(p.type, e.name + " " + std::to_string(i));
      continue;
    }
    const double cnt = rd.scalar(p.count_type, e.name + " " + std::to_string(i) + " list length");
    if (!(cnt >= 0) || cnt > 1e6) ply_error(e.name + " " + std::to_string(i) + " has a list of length " + std::to_string(cnt));
    const size_t c = static_cast<size_t>(cnt);
    const bool wanted = static_cast<int>(k) == list;
    if (wanted) poly.assign(c, 0);
    for (size_t j = 0; j < c; ++j) {
      const double v = rd.scalar(p.type, e.name + " " + std::to_string(i) + " list");
      if (!wanted) continue;
      if (!(v >= 0) || v >= static_cast<double>(body.nv) || !body.have_vertices)
        throw Error(ErrorCode::kIndexOutOfRange,
                    "PLY: face " + std::to_string(i) + " refers to vertex " + std::to_string(static_cast<long long>(v)) +
                        " but there are " + std::to_string(body.nv),
                    {{"face", i}});
      poly[j] = static_cast<int>(v);
    }
  }
}

void store_vertex(const Element& e, const Slots& s, const std::vector<double>& vals, Body& body) {
  auto at = [&](int k) { return vals[static_cast<size_t>(k)]; };
  body.out.positions.emplace_back(at(s.x), at(s.y), at(s.z));
  if (s.nx >= 0 && s.ny >= 0 && s.nz >= 0) body.normals.emplace_back(at(s.nx), at(s.ny), at(s.nz));
  if (s.r >= 0 && s.g >= 0 && s.b >= 0) {
    const double sc = color_scale(e.props[static_cast<size_t>(s.r)].type);
    const double sa = s.a >= 0 ? color_scale(e.props[static_cast<size_t>(s.a)].type) : 1.0;
    body.colors.emplace_back(at(s.r) * sc, at(s.g) * sc, at(s.b) * sc, s.a >= 0 ? at(s.a) * sa : 1.0);
  }
  if (s.u >= 0 && s.v >= 0) body.uvs.emplace_back(at(s.u), at(s.v));
}

void store_face(size_t i, const std::vector<int>& poly, Body& body) {
  if (poly.size() < 3)
    ply_error("face " + std::to_string(i) + " has " + std::to_string(poly.size()) + " vertices (at least 3 needed)", {{"face", i}});
  ++body.out.source_faces;
  for (size_t j = 1; j + 1 < poly.size(); ++j) body.out.triangles.push_back({poly[0], poly[j], poly[j + 1]});
}

// Reads every item of one element (ascii or binary, as the Reader was made); vertices and
// faces are kept, other elements read past.
void read_element(Reader& rd, const Element& e, Body& body) {
  const bool is_vertex = e.name == "vertex";
  const bool is_face = e.name == "face";
  const Slots s = find_slots(e, is_face);
  if (is_vertex) {
    if (s.x < 0 || s.y < 0 || s.z < 0) ply_error("the vertex element has no x, y, z properties");
    body.have_vertices = true;
    body.nv = e.count;
  }
  if (is_face && s.list < 0) ply_error("the face element has no vertex_indices list");
  if (!rd.ascii()) {
    size_t min_size = 0;
    for (const Property& p : e.props) min_size += p.is_list ? size_of(p.count_type) : size_of(p.type);
    if (min_size > 0 && e.count > rd.remaining() / min_size)
      ply_error("element '" + e.name + "' declares " + std::to_string(e.count) + " items but the file is too short");
  }
  if (is_vertex) body.out.positions.reserve(e.count);
  std::vector<double> vals(e.props.size());
  std::vector<int> poly;
  for (size_t i = 0; i < e.count; ++i) {
    read_item(rd, e, i, s.list, body, vals, poly);
    if (is_vertex) store_vertex(e, s, vals, body);
    else if (is_face) store_face(i, poly, body);
  }
}

// Vertex attributes that every vertex has become corner attributes.
void add_corner_attributes(Body& body) {
  MeshData& out = body.out;
  const bool has_n = body.normals.size() == out.positions.size() && !body.normals.empty();
  const bool has_c = body.colors.size() == out.positions.size() && !body.colors.empty();
  const bool has_uv = body.uvs.size() == out.positions.size() && !body.uvs.empty();
  for (const auto& t : out.triangles)
    for (int v : t) {
      const size_t s = static_cast<size_t>(v);
      if (has_n) out.corner_normals.push_back(body.normals[s]);
      if (has_c) out.corner_colors.push_back(body.colors[s]);
      if (has_uv) out.corner_uvs.push_back(body.uvs[s]);
    }
}

}  // namespace

MeshData read_ply(std::string_view bytes) {
  const Header h = parse_header(bytes);
  Reader rd(bytes.substr(h.body), h.format);
  rd.line_ = h.line_no + 1;
  Body body;
  for (const Element& e : h.elements) read_element(rd, e, body);
  if (!body.have_vertices) ply_error("the file has no vertex element");
  add_corner_attributes(body);
  return std::move(body.out);
}

}  // namespace polymorph::io
