#include "polymorph/export/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "polymorph/core/error.h"

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

namespace polymorph::exporter {

Camera fit_camera(const std::vector<std::vector<Vec3>>& sets, const Vec3& direction) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& s : sets)
    for (const auto& p : s) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  Camera c;
  c.direction = direction;
  if (!(lo.array() <= hi.array()).all()) return c;
  c.center = 0.5 * (lo + hi);
  c.radius = std::max(1e-9, 0.5 * (hi - lo).norm());
  return c;
}

Image render(const std::vector<Vec3>& pos, const std::vector<std::array<int, 3>>& faces,
             const std::vector<Vec3>& face_colors, const RenderOptions& opt) {
  if (opt.width <= 0 || opt.height <= 0 || opt.width > 8192 || opt.height > 8192)
    throw Error(ErrorCode::kInvalidArgument, "render: image size " + std::to_string(opt.width) + "x" + std::to_string(opt.height));
  Image img;
  img.width = opt.width;
  img.height = opt.height;
  const size_t npx = static_cast<size_t>(opt.width) * static_cast<size_t>(opt.height);
  img.rgb.resize(npx * 3);
  for (size_t i = 0; i < npx; ++i)
    for (size_t c = 0; c < 3; ++c) img.rgb[3 * i + c] = opt.background[c];
  std::vector<double> depth(npx, std::numeric_limits<double>::infinity());

  const Vec3 f = opt.camera.direction.normalized();
  Vec3 r = f.cross(opt.camera.up);
  if (r.norm() < 1e-12) r = f.cross(Vec3(1, 0, 0));
  r.normalize();
  const Vec3 u = r.cross(f);
  const double scale = 0.5 * std::min(opt.width, opt.height) / opt.camera.radius;
  const Vec3 light = opt.light.normalized();
  std::vector<Vec3> screen(pos.size());
  for (size_t i = 0; i < pos.size(); ++i) {
    const Vec3 d = pos[i] - opt.camera.center;
    screen[i] = Vec3(0.5 * opt.width + scale * d.dot(r), 0.5 * opt.height - scale * d.dot(u), d.dot(f));
  }
  for (size_t fi = 0; fi < faces.size(); ++fi) {
    const auto& t = faces[fi];
    for (int v : t)
      if (v < 0 || static_cast<size_t>(v) >= pos.size())
        throw Error(ErrorCode::kInvalidArgument, "render: face " + std::to_string(fi) + " uses vertex " + std::to_string(v));
    const Vec3 &a = screen[static_cast<size_t>(t[0])], &b = screen[static_cast<size_t>(t[1])], &c = screen[static_cast<size_t>(t[2])];
    Vec3 n = (pos[static_cast<size_t>(t[1])] - pos[static_cast<size_t>(t[0])]).cross(pos[static_cast<size_t>(t[2])] - pos[static_cast<size_t>(t[0])]);
    if (n.norm() < 1e-300) continue;
    n.normalize();
    if (n.dot(f) > 0) n = -n;  // the side facing the camera
    const double shade = 0.3 + 0.7 * std::max(0.0, n.dot(light));
    const Vec3 base = fi < face_colors.size() ? face_colors[fi] : Vec3(0.8, 0.8, 0.8);
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(opt.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(opt.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
        const double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double z = w0 * a.z() + w1 * b.z() + w2 * c.z();
        const size_t k = static_cast<size_t>(y) * static_cast<size_t>(opt.width) + static_cast<size_t>(x);
        if (z >= depth[k]) continue;
        depth[k] = z;
        for (size_t ch = 0; ch < 3; ++ch)
          img.rgb[3 * k + ch] = static_cast<std::uint8_t>(std::clamp(base[static_cast<Eigen::Index>(ch)] * shade, 0.0, 1.0) * 255.0 + 0.5);
      }
  }
  return img;
}

Image filmstrip(const std::vector<Image>& frames, int gap, std::array<std::uint8_t, 3> bg) {
  Image out;
  if (frames.empty()) return out;
  out.height = frames[0].height;
  for (const auto& f : frames) {
    if (f.height != out.height) throw Error(ErrorCode::kInvalidArgument, "filmstrip: frames of different heights");
    out.width += f.width;
  }
  out.width += gap * static_cast<int>(frames.size() - 1);
  out.rgb.assign(static_cast<size_t>(out.width) * static_cast<size_t>(out.height) * 3, 0);
  for (size_t i = 0; i < out.rgb.size(); i += 3)
    for (size_t c = 0; c < 3; ++c) out.rgb[i + c] = bg[c];
  int x0 = 0;
  for (const auto& f : frames) {
    for (int y = 0; y < f.height; ++y)
      std::copy_n(f.rgb.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(y) * static_cast<size_t>(f.width) * 3),
                  static_cast<size_t>(f.width) * 3,
                  out.rgb.begin() + static_cast<std::ptrdiff_t>((static_cast<size_t>(y) * static_cast<size_t>(out.width) + static_cast<size_t>(x0)) * 3));
    x0 += f.width + gap;
  }
  return out;
}

namespace {
void append_bytes(void* ctx, void* data, int size) {
  static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<size_t>(size));
}
}  // namespace

std::string encode_png(const Image& img) {
  if (img.width <= 0 || img.height <= 0 || img.rgb.size() != static_cast<size_t>(img.width) * static_cast<size_t>(img.height) * 3)
    throw Error(ErrorCode::kExportFailed, "PNG: image buffer does not match its size");
  std::string out;
  if (!stbi_write_png_to_func(append_bytes, &out, img.width, img.height, 3, img.rgb.data(), img.width * 3))
    throw Error(ErrorCode::kExportFailed, "PNG: encoding failed");
  return out;
}

Vec3 patch_color(int i) {
  const double h = std::fmod(0.61803398875 * (i + 1), 1.0) * 6.0;
  const double s = 0.55, v = 0.95;
  const int k = static_cast<int>(h);
  const double fr = h - k, p = v * (1 - s), q = v * (1 - s * fr), t = v * (1 - s * (1 - fr));
  switch (k % 6) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

}  // namespace polymorph::exporter
