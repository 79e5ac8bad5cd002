#pragma once
// A tiny software rasterizer for previews and filmstrips (no GPU, no window): orthographic
// camera, z-buffer, flat Lambert shading, one color per face. Output as PNG bytes.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::exporter {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  ///< row-major, 3 bytes per pixel, top row first
};

struct Camera {
  Vec3 center = Vec3::Zero();     ///< looked-at point
  double radius = 1.0;            ///< half the visible extent (fits a sphere of this radius)
  Vec3 direction = Vec3(-1, -0.6, -1.4);  ///< viewing direction (camera -> center)
  Vec3 up = Vec3(0, 1, 0);
};

struct RenderOptions {
  int width = 320, height = 320;
  Camera camera{};
  Vec3 light = Vec3(-0.4, 0.8, 0.6);  ///< direction towards the light
  std::array<std::uint8_t, 3> background{255, 255, 255};
};

/// A camera that fits every given point set (e.g. the first and last frame).
Camera fit_camera(const std::vector<std::vector<Vec3>>& point_sets, const Vec3& direction = Vec3(-1, -0.6, -1.4));

/// Renders triangles with per-face RGB colors in [0, 1] (empty: light grey).
Image render(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces,
             const std::vector<Vec3>& face_colors, const RenderOptions& opt = {});

/// Images side by side (same height), separated by `gap` background pixels.
Image filmstrip(const std::vector<Image>& frames, int gap = 8, std::array<std::uint8_t, 3> background = {255, 255, 255});

/// PNG bytes of an image. \throw Error kExportFailed.
std::string encode_png(const Image& image);

/// A distinct color for patch i (golden-angle hues).
Vec3 patch_color(int i);

}  // namespace polymorph::exporter
