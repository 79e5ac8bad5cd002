#include "polymorph/io/off.h"

#include <charconv>
#include <cmath>
#include <vector>

#include <nlohmann/json.hpp>

namespace polymorph::io {

namespace {

// Splits text into lines without comments; remembers the 1-based line number.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  /// Next line with at least one token (comments stripped); false at the end.
  bool next(std::vector<std::string_view>& tokens) {
    while (!text_.empty()) {
      ++line_;
      size_t eol = text_.find('\n');
      std::string_view line = text_.substr(0, eol);
      text_.remove_prefix(eol == std::string_view::npos ? text_.size() : eol + 1);
      if (size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
      tokens.clear();
      size_t i = 0;
      while (i < line.size()) {
        while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
        size_t j = i;
        while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
        if (j > i) tokens.push_back(line.substr(i, j - i));
        i = j;
      }
      if (!tokens.empty()) return true;
    }
    return false;
  }
  size_t line() const { return line_; }

 private:
  std::string_view text_;
  size_t line_ = 0;
};

[[noreturn]] void off_error(size_t line, const std::string& msg) {
  throw Error(ErrorCode::kParseError, "OFF line " + std::to_string(line) + ": " + msg, {{"line", line}});
}

double to_double(std::string_view tok, size_t line) {
  double v = 0;
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    off_error(line, "'" + std::string(tok) + "' is not a number");
  return v;
}

long long to_int(std::string_view tok, size_t line) {
  long long v = 0;
  auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (res.ec != std::errc() || res.ptr != tok.data() + tok.size())
    off_error(line, "'" + std::string(tok) + "' is not an integer");
  return v;
}

}  // namespace

MeshData read_off(std::string_view text) {
  LineReader lr(text);
  std::vector<std::string_view> tok;
  if (!lr.next(tok)) throw Error(ErrorCode::kEmptyMesh, "the OFF file is empty");
  bool has_st = false, has_c = false, has_n = false;
  size_t first_count = 0;  // index in tok of the counts when they follow the header on its line
  std::string_view head = tok[0];
  const bool headerless = std::isdigit(static_cast<unsigned char>(head[0]));
  if (!headerless) {
    std::string_view h = head;
    if (h.substr(0, 2) == "ST") {
      has_st = true;
      h.remove_prefix(2);
    }
    if (!h.empty() && h[0] == 'C') {
      has_c = true;
      h.remove_prefix(1);
    }
    if (!h.empty() && h[0] == 'N') {
      has_n = true;
      h.remove_prefix(1);
    }
    if (!h.empty() && (h[0] == '4' || h[0] == 'n'))
      throw Error(ErrorCode::kUnsupportedFormat, "OFF variant '" + std::string(head) + "' (4D or n-D vertices) is not supported");
    if (h != "OFF") off_error(lr.line(), "expected an OFF header, got '" + std::string(head) + "'");
    if (tok.size() > 1 && tok[1] == "BINARY")
      throw Error(ErrorCode::kUnsupportedFormat, "binary OFF is not supported (use ASCII OFF or PLY)");
    if (tok.size() >= 3) {
      first_count = 1;  // "OFF nv nf ne" on one line
    } else if (!lr.next(tok)) {
      off_error(lr.line(), "missing vertex and face counts");
    }
  }
  if (tok.size() < first_count + 2) off_error(lr.line(), "expected vertex and face counts");
  const long long nv = to_int(tok[first_count], lr.line());
  const long long nf = to_int(tok[first_count + 1], lr.line());
  if (nv < 0 || nf < 0) off_error(lr.line(), "negative counts");
  // Every vertex and face needs at least a few bytes: refuse counts the text cannot hold.
  if (static_cast<unsigned long long>(nv) > text.size() || static_cast<unsigned long long>(nf) > text.size())
    off_error(lr.line(), "counts " + std::to_string(nv) + " / " + std::to_string(nf) + " exceed what the file can hold");

  MeshData out;
  out.positions.reserve(static_cast<size_t>(nv));
  std::vector<Vec3> normals;
  std::vector<Vec4> colors;
  std::vector<Vec2> uvs;
  for (long long i = 0; i < nv; ++i) {
    if (!lr.next(tok))
      off_error(lr.line(), "the file ends after " + std::to_string(i) + " of " + std::to_string(nv) + " vertices");
    const size_t L = lr.line();
    const size_t fixed = 3 + (has_n ? 3 : 0) + (has_st ? 2 : 0);
    if (tok.size() < fixed) off_error(L, "vertex " + std::to_string(i) + " has " + std::to_string(tok.size()) + " numbers, expected " + std::to_string(fixed) + " or more");
    Vec3 p(to_double(tok[0], L), to_double(tok[1], L), to_double(tok[2], L));
    size_t c = 3;
    out.positions.push_back(p);
    if (has_n) {
      normals.emplace_back(to_double(tok[c], L), to_double(tok[c + 1], L), to_double(tok[c + 2], L));
      c += 3;
    }
    if (has_c) {
      const size_t nc = tok.size() - fixed;
      if (nc != 3 && nc != 4) off_error(L, "vertex " + std::to_string(i) + " color needs 3 or 4 numbers");
      Vec4 col(to_double(tok[c], L), to_double(tok[c + 1], L), to_double(tok[c + 2], L), nc == 4 ? to_double(tok[c + 3], L) : -1.0);
      const bool bytes = col.head<3>().maxCoeff() > 1.0 || col[3] > 1.0;
      if (bytes) col /= 255.0;
      if (nc == 3) col[3] = 1.0;
      colors.push_back(col);
      c += nc;
    }
    if (has_st) uvs.emplace_back(to_double(tok[c], L), to_double(tok[c + 1], L));
  }
  for (long long f = 0; f < nf; ++f) {
    if (!lr.next(tok))
      off_error(lr.line(), "the file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    const size_t L = lr.line();
    const long long k = to_int(tok[0], L);
    if (k < 3) off_error(L, "face " + std::to_string(f) + " has " + std::to_string(k) + " vertices (at least 3 needed)");
    if (tok.size() < static_cast<size_t>(k) + 1)
      off_error(L, "face " + std::to_string(f) + " lists " + std::to_string(tok.size() - 1) + " of its " + std::to_string(k) + " vertices");
    std::vector<int> poly(static_cast<size_t>(k));
    for (long long j = 0; j < k; ++j) {
      const long long v = to_int(tok[static_cast<size_t>(j) + 1], L);
      if (v < 0 || v >= nv)
        throw Error(ErrorCode::kIndexOutOfRange,
                    "OFF line " + std::to_string(L) + ": face " + std::to_string(f) + " refers to vertex " +
                        std::to_string(v) + " but there are " + std::to_string(nv),
                    {{"line", L}, {"face", f}, {"vertex", v}});
      poly[static_cast<size_t>(j)] = static_cast<int>(v);
    }
    ++out.source_faces;
    for (size_t j = 1; j + 1 < poly.size(); ++j) out.triangles.push_back({poly[0], poly[j], poly[j + 1]});
  }
  // Per-vertex attributes become per-corner ones.
  for (const auto& t : out.triangles)
    for (int v : t) {
      const size_t s = static_cast<size_t>(v);
      if (has_n) out.corner_normals.push_back(normals[s]);
      if (has_c) out.corner_colors.push_back(colors[s]);
      if (has_st) out.corner_uvs.push_back(uvs[s]);
    }
  return out;
}

}  // namespace polymorph::io
