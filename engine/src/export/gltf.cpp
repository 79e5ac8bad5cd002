#include "polymorph/export/gltf.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <sstream>

#include "glb_builder.h"
#include "polymorph/core/error.h"
#include "polymorph/core/parallel.h"

namespace polymorph::exporter {
namespace {

using detail::GlbBuilder;

// Merged meshes above this many vertices are exported on two threads.
constexpr size_t kParallelVertices = 50000;

Vec3 unit_or_up(const Vec3& n) {
  const double l = n.norm();
  return l > 1e-300 && std::isfinite(l) ? Vec3(n / l) : Vec3(0, 0, 1);
}

template <int N>
void put(float* dst, const Eigen::Matrix<double, N, 1>& v) {
  for (int c = 0; c < N; ++c) dst[c] = static_cast<float>(v[c]);
}

// Rows [b, e) of an accessor with N components per row: value(i) for each row i.
template <int N, class F>
GlbBuilder::FloatRows rows_of(F value) {
  return [value](size_t b, size_t e, float* dst) {
    for (size_t i = b; i < e; ++i, dst += N) put<N>(dst, value(i));
  };
}

int add_material(GlbBuilder& b, const std::string& name, const TextureImage& image, bool blend) {
  auto& doc = b.doc();
  nlohmann::json pbr = {{"metallicFactor", 0.0}, {"roughnessFactor", 0.8}};
  if (!image.empty()) {
    if (image.mime_type != "image/png" && image.mime_type != "image/jpeg")
      throw Error(ErrorCode::kInvalidArgument, "glTF export: texture of " + name + " has MIME type '" +
                                                   image.mime_type + "' (image/png or image/jpeg)");
    if (!doc.contains("images")) doc["images"] = nlohmann::json::array();
    if (!doc.contains("textures")) doc["textures"] = nlohmann::json::array();
    if (!doc.contains("samplers")) doc["samplers"] = nlohmann::json::array({{{"magFilter", 9729}, {"minFilter", 9987}}});
    const int view = b.add_view(image.bytes);
    doc["images"].push_back({{"bufferView", view}, {"mimeType", image.mime_type}, {"name", name}});
    doc["textures"].push_back({{"source", doc["images"].size() - 1}, {"sampler", 0}});
    pbr["baseColorTexture"] = {{"index", doc["textures"].size() - 1}};
  }
  if (!doc.contains("materials")) doc["materials"] = nlohmann::json::array();
  nlohmann::json mat = {{"name", name}, {"pbrMetallicRoughness", pbr}};
  if (blend) mat["alphaMode"] = "BLEND";
  doc["materials"].push_back(mat);
  return static_cast<int>(doc["materials"].size() - 1);
}

// One morph target. Per merged vertex v: the position delta (Bezier: control point - P0; key
// shape: the curve at the shape's parameter - P0) and the factor lambda with which linear
// attributes (normals, colors, UVs) move: attribute = A + lambda (B - A).
// Solved key shapes (morph/keyframes.h): the key's positions, lambda = the key's time for every
// vertex, and normals turned by each vertex's rotation (the straight blend would pass through
// zero when a part turns by pi).
struct Target {
  const std::vector<Vec3>* control = nullptr;  // Bezier: P1, P2 or P3
  double const_lambda = 0;                     // Bezier: k / 3; solved key: its time
  std::vector<double> lambda;                  // key shape: the curve parameter per merged vertex
  const std::vector<Eigen::Vector3f>* key = nullptr;  // solved key shape
  double lambda_at(size_t v) const { return control || key ? const_lambda : lambda[v]; }
  Vec3 delta(const morph::Trajectories& tr, size_t v) const {
    if (key) return (*key)[v].cast<double>() - tr.p0[v];
    return control ? Vec3((*control)[v] - tr.p0[v]) : Vec3(tr.point(v, lambda[v]) - tr.p0[v]);
  }
};

// What write_morph_glb works out before and while it writes: the output vertices and faces,
// the normals at A and B, the targets and the animation.
struct MorphExport {
  MorphExport(const MergedMesh& mesh, const morph::Trajectories& trajectories, const MorphGlbOptions& options)
      : m(mesh), tr(trajectories), opt(options), at(options.attributes), n(mesh.n_vertices()), faces(&mesh.faces) {}
  const MergedMesh& m;
  const morph::Trajectories& tr;
  const MorphGlbOptions& opt;
  const morph::MorphAttributes* at;
  const size_t n;  // merged vertices
  int threads = 1;
  // Output vertices (merged vertex of each: the identity without attributes) and faces.
  const std::vector<int>* ov = nullptr;
  const std::vector<std::array<int, 3>>* faces;
  size_t no = 0;
  // Normals at A and B (see prepare_normals).
  std::vector<Vec3> va, vb;
  const std::vector<Vec3>* src_na = nullptr;
  const std::vector<Vec3>* src_nb = nullptr;
  bool normals_per_output = false;
  bool colors = false, uvs = false, crossfade = false;
  // Targets and the animation (see make_targets).
  bool bezier = false;
  std::vector<Target> targets;
  std::vector<float> times, weights;

  size_t mv(size_t i) const { return ov ? static_cast<size_t>((*ov)[i]) : i; }
  Vec3 normal_a(size_t i) const { return unit_or_up((*src_na)[normals_per_output ? i : mv(i)]); }
  Vec3 normal_b(size_t i) const { return unit_or_up((*src_nb)[normals_per_output ? i : mv(i)]); }
};

void check_and_index(MorphExport& e) {
  const MergedMesh& m = e.m;
  const morph::Trajectories& tr = e.tr;
  const size_t n = e.n;
  if (n == 0 || m.faces.empty()) throw Error(ErrorCode::kInvalidArgument, "glTF export: the merged mesh is empty");
  if (tr.size() != n || m.pos_b.size() != n || tr.start.size() != n || tr.end.size() != n)
    throw Error(ErrorCode::kInvalidArgument, "glTF export: trajectories for " + std::to_string(tr.size()) +
                                                 " vertices, merged mesh has " + std::to_string(n));
  if (!(e.opt.duration > 0.0)) throw Error(ErrorCode::kInvalidArgument, "glTF export: duration must be positive");
  e.threads = n >= kParallelVertices ? std::max(e.opt.threads, 1) : 1;
  if (const morph::MorphAttributes* at = e.at) {
    if (at->faces.size() != m.faces.size())
      throw Error(ErrorCode::kInvalidArgument, "glTF export: attributes have " + std::to_string(at->faces.size()) +
                                                   " faces, merged mesh has " + std::to_string(m.faces.size()));
    for (int v : at->vertex)
      if (v < 0 || static_cast<size_t>(v) >= n)
        throw Error(ErrorCode::kInvalidArgument, "glTF export: attribute vertex refers to merged vertex " + std::to_string(v));
    e.ov = &at->vertex;
    e.faces = &at->faces;
  }
  e.no = e.ov ? e.ov->size() : n;
  for (size_t f = 0; f < e.faces->size(); ++f)
    for (int v : (*e.faces)[f])
      if (v < 0 || static_cast<size_t>(v) >= e.no)
        throw Error(ErrorCode::kInvalidArgument, "glTF export: face " + std::to_string(f) + " uses vertex " +
                                                     std::to_string(v) + " out of range");
}

// Normals at A and B: the attributes' per output vertex, or area-weighted vertex normals of
// the merged mesh per merged vertex (both sides at once). Unit length is taken when written.
void prepare_normals(MorphExport& e) {
  const morph::MorphAttributes* at = e.at;
  if (e.opt.normals) {
    if (at && at->has_normals()) {
      e.src_na = &at->normal_a;
      e.src_nb = &at->normal_b;
      e.normals_per_output = true;
    } else {
      parallel::both(
          e.threads, [&] { e.va = morph::vertex_normals(e.m.pos_a, e.m.faces); },
          [&] { e.vb = morph::vertex_normals(e.m.pos_b, e.m.faces); });
      e.src_na = &e.va;
      e.src_nb = &e.vb;
    }
  }
  e.colors = at && at->has_colors();
  e.uvs = at && at->has_uvs();
  e.crossfade = e.uvs && !at->same_texture;
}

// The morph targets and the weights animation: three Bezier control points when the timing is
// uniform (and no keyframes were asked for), else key shapes of the curves.
void make_targets(MorphExport& e) {
  const morph::Trajectories& tr = e.tr;
  const MorphGlbOptions& opt = e.opt;
  if (const morph::Keyframes* keys = opt.keyframes_solved) {
    e.bezier = false;
    const int K = keys->count();
    if (K < 2 || keys->n_vertices() != e.n || keys->rotation.size() != e.n)
      throw Error(ErrorCode::kInvalidArgument, "glTF export: " + std::to_string(K) + " key shapes of " +
                                                   std::to_string(keys->n_vertices()) + " vertices for " + std::to_string(e.n));
    for (int k = 1; k < K; ++k) {
      Target t;
      t.key = &keys->keys[static_cast<size_t>(k)];
      t.const_lambda = keys->time(k);
      e.targets.push_back(std::move(t));
    }
    for (int k = 0; k < K; ++k) {
      e.times.push_back(static_cast<float>(keys->time(k) * opt.duration));
      for (int j = 1; j < K; ++j) e.weights.push_back(j == k ? 1.0f : 0.0f);
    }
    return;
  }
  e.bezier = opt.keyframes <= 0 && tr.uniform_timing();
  const int K = opt.keyframes > 0 ? opt.keyframes : opt.fallback_keyframes;
  if (!e.bezier && K < 2) throw Error(ErrorCode::kInvalidArgument, "glTF export: keyframes must be >= 2 (got " + std::to_string(K) + ")");
  if (e.bezier) {
    const std::vector<Vec3>* cps[3] = {&tr.p1, &tr.p2, &tr.p3};
    for (int k = 0; k < 3; ++k) {
      Target t;
      t.control = cps[k];
      t.const_lambda = (k + 1) / 3.0;
      e.targets.push_back(std::move(t));
    }
    const int S = std::max(2, opt.samples);
    for (int i = 0; i < S; ++i) {
      const double time = static_cast<double>(i) / (S - 1);
      const double t = tr.parameter(0, time), r = 1.0 - t;
      e.times.push_back(static_cast<float>(time * opt.duration));
      e.weights.push_back(static_cast<float>(3.0 * r * r * t));
      e.weights.push_back(static_cast<float>(3.0 * r * t * t));
      e.weights.push_back(static_cast<float>(t * t * t));
    }
  } else {
    for (int k = 1; k < K; ++k) {
      const double time = static_cast<double>(k) / (K - 1);
      Target t;
      t.lambda.resize(e.n);
      for (size_t v = 0; v < e.n; ++v) t.lambda[v] = tr.parameter(v, time);
      e.targets.push_back(std::move(t));
    }
    for (int k = 0; k < K; ++k) {
      e.times.push_back(static_cast<float>(static_cast<double>(k) / (K - 1) * opt.duration));
      for (int j = 1; j < K; ++j) e.weights.push_back(j == k ? 1.0f : 0.0f);
    }
  }
}

// Accessors every primitive shares: positions, normals, their target deltas, the indices.
struct SharedAccessors {
  int pos = -1, nrm = -1, ind = -1;
  std::vector<int> t_pos, t_nrm;
};

SharedAccessors add_shared_accessors(const MorphExport& e, GlbBuilder& b) {
  SharedAccessors s;
  const size_t no = e.no;
  s.pos = b.add_floats(no, 3, true, true, rows_of<3>([&e](size_t i) { return e.tr.p0[e.mv(i)]; }));
  s.nrm = e.opt.normals ? b.add_floats(no, 3, true, false, rows_of<3>([&e](size_t i) { return e.normal_a(i); })) : -1;
  for (const Target& t : e.targets) {
    s.t_pos.push_back(b.add_floats(no, 3, true, true, rows_of<3>([&e, &t](size_t i) { return t.delta(e.tr, e.mv(i)); })));
    if (e.opt.normals && t.key)
      s.t_nrm.push_back(b.add_floats(no, 3, true, false, rows_of<3>([&e, &t](size_t i) {
                                       const Vec3 na = e.normal_a(i);
                                       return Vec3(morph::keyframe_normal(na, e.normal_b(i), e.opt.keyframes_solved->rotation[e.mv(i)],
                                                                          t.const_lambda) - na);
                                     })));
    else if (e.opt.normals)
      s.t_nrm.push_back(b.add_floats(no, 3, true, false, rows_of<3>([&e, &t](size_t i) {
                                       return Vec3(t.lambda_at(e.mv(i)) * (e.normal_b(i) - e.normal_a(i)));
                                     })));
  }
  s.ind = b.add_indices(*e.faces);
  return s;
}

// Per primitive: colors (rgb blend; alpha 1 on A, fading in on B when cross-fading) and UVs.
int add_color_base(const MorphExport& e, GlbBuilder& b, bool fade_in) {
  return b.add_floats(e.no, 4, true, false, rows_of<4>([&e, fade_in](size_t i) {
                        Vec4 c = e.colors ? e.at->color_a[i] : Vec4(1, 1, 1, 1);
                        c[3] = fade_in ? 0.0 : (e.colors ? e.at->color_a[i][3] : 1.0);
                        return c;
                      }));
}

int add_color_target(const MorphExport& e, GlbBuilder& b, const Target& t, bool fade_in) {
  return b.add_floats(e.no, 4, true, false, rows_of<4>([&e, &t, fade_in](size_t i) {
                        const double l = t.lambda_at(e.mv(i));
                        Vec4 d = e.colors ? Vec4(l * (e.at->color_b[i] - e.at->color_a[i])) : Vec4::Zero();
                        d[3] = fade_in ? l : (e.colors ? l * (e.at->color_b[i][3] - e.at->color_a[i][3]) : 0.0);
                        return d;
                      }));
}

nlohmann::json make_primitive(const MorphExport& e, GlbBuilder& b, const SharedAccessors& s, bool is_b) {
  const morph::MorphAttributes* at = e.at;
  nlohmann::json attrs = {{"POSITION", s.pos}};
  if (s.nrm >= 0) attrs["NORMAL"] = s.nrm;
  const bool fade_in = e.crossfade && is_b;
  const bool want_color = e.colors || fade_in;
  if (want_color) attrs["COLOR_0"] = add_color_base(e, b, fade_in);
  const std::vector<Vec2>* uv0 = e.uvs ? (is_b ? &at->uv_b : &at->uv_a) : nullptr;
  if (uv0) attrs["TEXCOORD_0"] = b.add_floats(e.no, 2, true, false, rows_of<2>([uv0](size_t i) { return (*uv0)[i]; }));
  nlohmann::json tjs = nlohmann::json::array();
  for (size_t k = 0; k < e.targets.size(); ++k) {
    nlohmann::json tj = {{"POSITION", s.t_pos[k]}};
    if (s.nrm >= 0) tj["NORMAL"] = s.t_nrm[k];
    if (want_color) tj["COLOR_0"] = add_color_target(e, b, e.targets[k], fade_in);
    if (e.uvs && !e.crossfade)  // one texture: UVs interpolate
      tj["TEXCOORD_0"] = b.add_floats(e.no, 2, true, false, rows_of<2>([&e, k](size_t i) {
                                        return Vec2(e.targets[k].lambda_at(e.mv(i)) * (e.at->uv_b[i] - e.at->uv_a[i]));
                                      }));
    tjs.push_back(tj);
  }
  const TextureImage& img = is_b ? e.opt.texture_b : e.opt.texture_a;
  const int mat = add_material(b, is_b ? "B" : (e.crossfade ? "A" : "morph"), e.uvs ? img : TextureImage{}, fade_in);
  return {{"attributes", attrs}, {"indices", s.ind}, {"material", mat}, {"mode", 4}, {"targets", tjs}};
}

// The mesh, node, scene and the weights animation.
void add_mesh_and_animation(const MorphExport& e, GlbBuilder& b, const nlohmann::json& prims) {
  auto& doc = b.doc();
  const MorphGlbOptions& opt = e.opt;
  nlohmann::json names = nlohmann::json::array();
  if (e.bezier) names = {"bezier_p1", "bezier_p2", "bezier_p3"};
  else
    for (size_t k = 1; k <= e.targets.size(); ++k) names.push_back("key_" + std::to_string(k));
  nlohmann::json extras = {{"targetNames", names},
                           {"polymorph", {{"mode", e.bezier ? "bezier" : "keyshapes"},
                                          {"duration", opt.duration},
                                          {"easing", e.tr.easing.to_string()},
                                          {"crossfade", e.crossfade}}}};
  doc["meshes"] = nlohmann::json::array(
      {{{"name", opt.name}, {"primitives", prims}, {"weights", std::vector<double>(e.targets.size(), 0.0)}, {"extras", extras}}});
  doc["nodes"] = nlohmann::json::array({{{"name", opt.name}, {"mesh", 0}}});
  doc["scenes"] = nlohmann::json::array({{{"nodes", {0}}}});
  doc["scene"] = 0;
  const int in = b.add_floats(e.times, 1, false, true);
  const int out = b.add_floats(e.weights, 1, false, false);
  doc["animations"] = nlohmann::json::array(
      {{{"name", "morph"},
        {"samplers", {{{"input", in}, {"output", out}, {"interpolation", "LINEAR"}}}},
        {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}}}});
}

}  // namespace

std::string write_morph_glb(const MergedMesh& m, const morph::Trajectories& tr, const MorphGlbOptions& opt,
                            MorphGlbInfo* info) {
  MorphExport e(m, tr, opt);
  check_and_index(e);
  prepare_normals(e);
  make_targets(e);
  GlbBuilder b;
  const SharedAccessors shared = add_shared_accessors(e, b);
  nlohmann::json prims = nlohmann::json::array();
  prims.push_back(make_primitive(e, b, shared, false));
  if (e.crossfade) prims.push_back(make_primitive(e, b, shared, true));
  add_mesh_and_animation(e, b, prims);
  if (info) {
    info->bezier = e.bezier;
    info->targets = static_cast<int>(e.targets.size());
    info->primitives = e.crossfade ? 2 : 1;
    info->vertices = e.no;
  }
  return b.finish(e.threads);
}

std::string write_morph_glb(const MergedMesh& m, const MorphGlbOptions& opt) {
  return write_morph_glb(m, morph::straight_trajectories(m), opt);
}

std::string write_static_glb(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces,
                             const std::string& name) {
  if (positions.empty() || faces.empty()) throw Error(ErrorCode::kInvalidArgument, "glTF export: empty mesh");
  for (size_t f = 0; f < faces.size(); ++f)
    for (int v : faces[f])
      if (v < 0 || static_cast<size_t>(v) >= positions.size())
        throw Error(ErrorCode::kInvalidArgument, "glTF export: face " + std::to_string(f) + " uses vertex " +
                                                     std::to_string(v) + " out of range");
  const auto normals = morph::vertex_normals(positions, faces);
  GlbBuilder b;
  auto& doc = b.doc();
  const size_t n = positions.size();
  const int pos = b.add_floats(n, 3, true, true, rows_of<3>([&](size_t i) { return positions[i]; }));
  const int nrm = b.add_floats(n, 3, true, false, rows_of<3>([&](size_t i) { return unit_or_up(normals[i]); }));
  const int ind = b.add_indices(faces);
  const int mat = add_material(b, name, TextureImage{}, false);
  nlohmann::json prim = {{"indices", ind}, {"material", mat}, {"mode", 4}};
  prim["attributes"] = {{"POSITION", pos}, {"NORMAL", nrm}};
  nlohmann::json mesh = {{"name", name}};
  mesh["primitives"] = nlohmann::json::array({prim});
  doc["meshes"] = nlohmann::json::array({mesh});
  doc["nodes"] = nlohmann::json::array({{{"name", name}, {"mesh", 0}}});
  doc["scenes"] = nlohmann::json::array({{{"nodes", {0}}}});
  doc["scene"] = 0;
  return b.finish();
}

std::string write_obj(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces) {
  std::ostringstream os;
  os.precision(9);
  os << "# polymorph frame: " << positions.size() << " vertices, " << faces.size() << " faces\n";
  for (const auto& p : positions) os << "v " << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
  for (const auto& f : faces) os << "f " << f[0] + 1 << ' ' << f[1] + 1 << ' ' << f[2] + 1 << '\n';
  return os.str();
}

}  // namespace polymorph::exporter
