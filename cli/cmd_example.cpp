// polymorph example igloo-house DIR: the paper's first example (its Figs. 2-3 and 11), rebuilt.
// Writes a closed igloo (dome + entrance tunnel) and a closed house (box + gabled roof) as OBJ,
// a feature file with a 10-patch net (a pentagonal bipyramid: top, floor and five wall features)
// and S-shaped trajectories with staggered timing, the morph as .glb and a filmstrip PNG.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "command.h"
#include "polymorph/export/gltf.h"
#include "polymorph/export/render.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/morph.h"
#include "polymorph/pipeline/outputs.h"

namespace polymorph::cli {
namespace {

// Both shapes are unions of convex pieces that contain the center c, hence star-shaped from c:
// each is the image of a sphere mesh under p -> c + r(p) p with r the boundary distance along p.
const Vec3 kCenter(0.0, 0.05, 0.0);

// Exit distance of the ray c + s d (|d| = 1) from a convex set given as half-spaces n.x <= h.
double exit_halfspaces(const Vec3& d, const std::vector<std::pair<Vec3, double>>& planes) {
  double s = std::numeric_limits<double>::infinity();
  for (const auto& [n, h] : planes) {
    const double nd = n.dot(d);
    if (nd > 1e-12) s = std::min(s, (h - n.dot(kCenter)) / nd);
  }
  return s;
}

// House: box [-1, 1] x [0, 1.2] x [-0.9, 0.9] under a gabled roof with its ridge along z at y = 2.
double house_radius(const Vec3& d) {
  const double slope = 0.8;  // roof rises 0.8 over the half width 1
  const Vec3 roof_l = Vec3(-slope, 1.0, 0).normalized(), roof_r = Vec3(slope, 1.0, 0).normalized();
  return exit_halfspaces(d, {{Vec3(1, 0, 0), 1.0}, {Vec3(-1, 0, 0), 1.0}, {Vec3(0, -1, 0), 0.0},
                             {Vec3(0, 0, 1), 0.9}, {Vec3(0, 0, -1), 0.9},
                             {roof_l, roof_l.dot(Vec3(0, 2.0, 0))}, {roof_r, roof_r.dot(Vec3(0, 2.0, 0))}});
}

// Igloo: a dome of radius 0.9 on the floor plus a tunnel (half-cylinder of radius 0.42 along +z).
double igloo_radius(const Vec3& d) {
  // dome: |c + s d| <= R, y >= 0
  auto sphere_exit = [&](const Vec3& center, double R) {
    const Vec3 o = kCenter - center;
    const double b = o.dot(d), c = o.squaredNorm() - R * R;
    const double disc = b * b - c;
    return disc < 0 ? 0.0 : -b + std::sqrt(disc);
  };
  double dome = sphere_exit(Vec3::Zero(), 0.9);
  if (d.y() < -1e-12) dome = std::min(dome, -kCenter.y() / d.y());
  // tunnel: x^2 + y^2 <= r^2, y >= 0, -0.2 <= z <= 1.45
  const double r = 0.42;
  double tunnel = std::numeric_limits<double>::infinity();
  const double a2 = d.x() * d.x() + d.y() * d.y();
  if (a2 > 1e-12) {
    const double b = kCenter.x() * d.x() + kCenter.y() * d.y();
    const double c = kCenter.x() * kCenter.x() + kCenter.y() * kCenter.y() - r * r;
    tunnel = (-b + std::sqrt(b * b - a2 * c)) / a2;
  }
  if (d.y() < -1e-12) tunnel = std::min(tunnel, -kCenter.y() / d.y());
  if (d.z() > 1e-12) tunnel = std::min(tunnel, (1.45 - kCenter.z()) / d.z());
  if (d.z() < -1e-12) tunnel = std::min(tunnel, (-0.2 - kCenter.z()) / d.z());
  return std::max(dome, tunnel);
}

// Unit sphere: `levels` midpoint subdivisions of an octahedron rotated by `rot`.
io::MeshData sphere(int levels, const Eigen::Matrix3d& rot) {
  io::MeshData d;
  d.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  d.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mids;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mids.find(key);
      if (it != mids.end()) return it->second;
      d.positions.push_back((d.positions[static_cast<size_t>(a)] + d.positions[static_cast<size_t>(b)]).normalized());
      const int id = static_cast<int>(d.positions.size() - 1);
      mids[key] = id;
      return id;
    };
    std::vector<std::array<int, 3>> tris;
    for (auto t : d.triangles) {
      const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
      tris.push_back({t[0], ab, ca});
      tris.push_back({ab, t[1], bc});
      tris.push_back({ca, bc, t[2]});
      tris.push_back({ab, bc, ca});
    }
    d.triangles = std::move(tris);
  }
  for (auto& p : d.positions) p = rot * p;
  return d;
}

io::MeshData shape(int levels, const Eigen::Matrix3d& rot, double (*radius)(const Vec3&)) {
  io::MeshData d = sphere(levels, rot);
  for (auto& p : d.positions) p = kCenter + radius(p) * p;
  return d;
}

std::vector<Vec3> feature_directions() {
  std::vector<Vec3> dirs = {Vec3(0, 1, 0), Vec3(0, -1, 0)};  // top, floor
  for (int k = 0; k < 5; ++k) {
    const double az = 2 * M_PI * k / 5 + 0.3, el = 0.35;
    dirs.emplace_back(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  }
  return dirs;
}

nlohmann::json feature_file() {
  nlohmann::json features = nlohmann::json::array();
  for (const Vec3& d : feature_directions()) {
    const Vec3 a = kCenter + igloo_radius(d) * d, b = kCenter + house_radius(d) * d;
    features.push_back({{"a", {a.x(), a.y(), a.z()}}, {"b", {b.x(), b.y(), b.z()}}});
  }
  nlohmann::json chains = nlohmann::json::array();
  for (int k = 0; k < 5; ++k) {
    chains.push_back({0, 2 + k});  // top to every wall feature
    chains.push_back({1, 2 + k});  // floor to every wall feature
  }
  nlohmann::json trajectories = nlohmann::json::array();
  // The top rises first and late (an S-shaped path, as the paper's Fig. 11), the walls move early.
  trajectories.push_back({{"feature", 0}, {"tangent_a", {0.9, 1.2, 0.0}}, {"tangent_b", {-0.9, 1.2, 0.0}}, {"start", 0.25}, {"end", 1.0}});
  for (int k = 0; k < 5; ++k) trajectories.push_back({{"feature", 2 + k}, {"start", 0.0}, {"end", 0.75}});
  return {{"features", features},
          {"chains", chains},
          {"loops", {{2, 3, 4, 5, 6}}},
          {"trajectories", trajectories},
          {"options", {{"easing", "smoothstep"}}}};
}

void write_file(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw Error(ErrorCode::kIoError, "cannot write " + p.string());
}

int run_example(const std::vector<std::string>& argv) {
  Args args(argv, {"--frames", "--levels-a", "--levels-b"});
  if (args.positional().size() != 2 || args.positional()[0] != "igloo-house")
    throw UsageError{"expected: example igloo-house DIR"};
  const std::filesystem::path dir = args.positional()[1];
  std::filesystem::create_directories(dir);
  const int frames = std::stoi(args.get("--frames", "5"));
  if (frames < 2 || frames > 32) throw UsageError{"--frames must be 2..32"};
  const Eigen::Matrix3d rot_b = (Eigen::AngleAxisd(0.35, Vec3(0.3, 1, 0.2).normalized())).toRotationMatrix();
  const io::MeshData igloo = shape(std::stoi(args.get("--levels-a", "3")), Eigen::Matrix3d::Identity(), igloo_radius);
  const io::MeshData house = shape(std::stoi(args.get("--levels-b", "3")), rot_b, house_radius);
  write_file(dir / "igloo.obj", exporter::write_obj(igloo.positions, igloo.triangles));
  write_file(dir / "house.obj", exporter::write_obj(house.positions, house.triangles));
  const nlohmann::json fj = feature_file();
  write_file(dir / "features.json", fj.dump(2) + "\n");

  // The morph, from the files just written (as `polymorph morph` would read them).
  const io::LoadedMesh a = io::load_mesh_file((dir / "igloo.obj").string());
  const io::LoadedMesh b = io::load_mesh_file((dir / "house.obj").string());
  pipeline::MorphRequest req = pipeline::parse_morph_request(fj);
  req.pipeline.align.method = AlignMethod::kNone;  // the paper's maps, as they are
  req.output.fallback_keyframes = 24;
  const pipeline::Morph m = pipeline::run(a.mesh, b.mesh, req);
  write_file(dir / "igloo_house.glb", pipeline::write_glb(m).bytes);
  const MergedMesh& merged = m.merged;
  const morph::Trajectories& tr = m.trajectories;

  std::vector<std::vector<Vec3>> shots;
  for (int i = 0; i < frames; ++i) shots.push_back(tr.positions(static_cast<double>(i) / (frames - 1)));
  std::vector<Vec3> colors;
  for (int p : merged.face_patch) colors.push_back(exporter::patch_color(p));
  exporter::RenderOptions ro;
  ro.width = ro.height = 240;
  ro.camera = exporter::fit_camera(shots, Vec3(-0.9, -0.55, -1.3));
  std::vector<exporter::Image> images;
  for (const auto& s : shots) images.push_back(exporter::render(s, merged.faces, colors, ro));
  write_file(dir / "filmstrip.png", exporter::encode_png(exporter::filmstrip(images)));

  nlohmann::json stats = {{"igloo_triangles", igloo.triangles.size()},
                          {"house_triangles", house.triangles.size()},
                          {"features", req.spec.features.size()},
                          {"patches", m.decomposition.patches.size()},
                          {"merged_vertices", merged.n_vertices()},
                          {"merged_faces", merged.n_faces()},
                          {"files", {"igloo.obj", "house.obj", "features.json", "igloo_house.glb", "filmstrip.png"}}};
  std::cout << stats.dump() << '\n';
  return 0;
}

}  // namespace

POLYMORPH_REGISTER_COMMAND(example, "example", "write a worked example (igloo-house: the paper's first morph)",
                           "usage: polymorph example igloo-house DIR [--frames N] [--levels-a L] [--levels-b L]\n\n"
                           "Writes DIR/igloo.obj (dome + entrance tunnel) and DIR/house.obj (box + gabled roof),\n"
                           "DIR/features.json (7 features, 15 chains: 10 patches, S-shaped trajectory of the top,\n"
                           "walls moving first), runs the morph and writes DIR/igloo_house.glb and a filmstrip of N\n"
                           "frames (default 5) as DIR/filmstrip.png. Prints a JSON summary.\n",
                           run_example);

}  // namespace polymorph::cli
