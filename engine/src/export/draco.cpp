#include "polymorph/export/draco.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include <draco/compression/config/compression_shared.h>
#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>

#include "polymorph/core/error.h"
#include "polymorph/core/parallel.h"

namespace polymorph::exporter {
namespace {

// 1: control_1/control_2 absolute. 2: control_1_offset/control_2_offset from the straight line.
// 3: solved key shapes (key_offsets from the straight line, rotation), written only for them.
constexpr int kFormatVersion = 2;
constexpr int kKeyframeFormat = 3;

// What one value of an attribute belongs to. Values are stored once per merged vertex (or per
// output vertex, for attributes split at seams), and Draco maps points to them: a chain vertex
// that is a point in each patch of a batch, or a vertex split at a UV seam, then has one position
// (the patches and seams stay joined in Draco's connectivity, which it builds from the position
// values) and is coded once; only the attributes that differ there (patch_id, UV) have seams.
enum class ValueOf { kMergedVertex, kOutputVertex, kPoint };

struct AttrSpec {
  std::string name;
  draco::GeometryAttribute::Type type;
  int comps;
  int bits;  // 0: not quantized (integers)
  std::vector<float> values;  // per value (see `of`), comps each
  std::vector<std::uint32_t> ints;
  ValueOf of = ValueOf::kMergedVertex;
};

// Largest side of the box of a list of points.
double box_range(const std::vector<Vec3>& pts) {
  if (pts.empty()) return 0.0;
  Vec3 lo = pts[0], hi = pts[0];
  for (const Vec3& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).maxCoeff();
}

// Fewest bits (1..30) whose quantization step over `range` is at most `step`.
int bits_for_step(double range, double step) {
  if (!(range > 0.0) || !(step > 0.0)) return 1;
  const double levels = std::ceil(range / step);  // needs 2^bits - 1 >= levels
  int bits = 1;
  while (bits < 30 && std::ldexp(1.0, bits) - 1.0 < levels) ++bits;
  return bits;
}

void put_u16(std::string& s, std::uint16_t v) { s.append(reinterpret_cast<const char*>(&v), 2); }
void put_u32(std::string& s, std::uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }

}  // namespace

namespace {

// The inputs of one payload, with the map from output vertices (split at attribute seams) to
// merged vertices: the identity without attributes.
struct PayloadInput {
  const MergedMesh& m;
  const morph::Trajectories& tr;
  const std::vector<int>& patches;
  const DracoPatchOptions& opt;
  const morph::MorphAttributes* at;
  size_t n = 0;      // merged vertices
  size_t n_out = 0;  // output vertices
  const std::vector<std::array<int, 3>>& faces_out() const { return at ? at->faces : m.faces; }
  size_t merged_of(size_t o) const { return at ? static_cast<size_t>(at->vertex[o]) : o; }
};

void check_payload_input(const PayloadInput& in) {
  const MergedMesh& m = in.m;
  const morph::Trajectories& tr = in.tr;
  const DracoPatchOptions& opt = in.opt;
  if (in.patches.empty()) throw Error(ErrorCode::kInvalidArgument, "Draco export: a payload needs at least one patch");
  if (tr.size() != in.n || tr.start.size() != in.n)
    throw Error(ErrorCode::kInvalidArgument, "Draco export: trajectories for " + std::to_string(tr.size()) +
                                                 " vertices, merged mesh has " + std::to_string(in.n));
  if (m.face_patch.size() != m.faces.size())
    throw Error(ErrorCode::kInvalidArgument, "Draco export: the merged mesh has no face_patch for its faces");
  if (opt.keyframes && (opt.keyframes->count() < 2 || opt.keyframes->n_vertices() != in.n || opt.keyframes->rotation.size() != in.n))
    throw Error(ErrorCode::kInvalidArgument, "Draco export: " + std::to_string(opt.keyframes->count()) + " key shapes of " +
                                                 std::to_string(opt.keyframes->n_vertices()) + " vertices for " + std::to_string(in.n));
  if (in.at && in.at->faces.size() != m.faces.size())
    throw Error(ErrorCode::kInvalidArgument, "Draco export: attributes do not match the merged faces");
  for (int bits : {opt.position_bits, opt.timing_bits, opt.normal_bits, opt.uv_bits, opt.color_bits})
    if (bits < 1 || bits > 30)
      throw Error(ErrorCode::kInvalidArgument, "Draco export: quantization bits " + std::to_string(bits) + " outside 1..30");
}

// The points of a payload and which attribute value each takes.
struct PayloadLayout {
  std::vector<size_t> verts;              // output vertex of each local vertex (point)
  std::vector<std::uint32_t> vert_patch;  // patch of each local vertex
  std::vector<std::array<int, 3>> faces;  // over local vertices
  // Value indices: each point's merged vertex and output vertex, numbered in order of first use.
  std::vector<std::uint32_t> value_of_merged, value_of_output;
  std::vector<size_t> merged_values, output_values;  // output vertex of each value's first point
  size_t points() const { return verts.size(); }
};

// The faces of every patch over local vertices; a vertex shared by two patches is a point in
// each.
void gather_points(const PayloadInput& in, PayloadLayout& L) {
  const MergedMesh& m = in.m;
  const auto& faces_out = in.faces_out();
  const int patch = in.patches.front();
  std::vector<int> local(in.n_out, -1);
  for (int pp : in.patches) {
    if (pp != patch) std::fill(local.begin(), local.end(), -1);
    const size_t faces_before = L.faces.size();
    for (size_t f = 0; f < m.faces.size(); ++f) {
      if (m.face_patch[f] != pp) continue;
      std::array<int, 3> lf{};
      for (int k = 0; k < 3; ++k) {
        const auto o = static_cast<size_t>(faces_out[f][static_cast<size_t>(k)]);
        if (o >= in.n_out) throw Error(ErrorCode::kInvalidArgument, "Draco export: face " + std::to_string(f) + " out of range");
        if (local[o] < 0) {
          local[o] = static_cast<int>(L.verts.size());
          L.verts.push_back(o);
          L.vert_patch.push_back(static_cast<std::uint32_t>(pp));
        }
        lf[static_cast<size_t>(k)] = local[o];
      }
      L.faces.push_back(lf);
    }
    if (L.faces.size() == faces_before)
      throw Error(ErrorCode::kInvalidArgument, "Draco export: patch " + std::to_string(pp) + " has no faces");
  }
}

void number_values(const PayloadInput& in, PayloadLayout& L) {
  const size_t nl = L.points();
  L.value_of_merged.resize(nl);
  L.value_of_output.resize(nl);
  std::vector<int> seen_merged(in.n, -1), seen_output(in.n_out, -1);
  for (size_t i = 0; i < nl; ++i) {
    const size_t o = L.verts[i], v = in.merged_of(o);
    if (seen_merged[v] < 0) seen_merged[v] = static_cast<int>(L.merged_values.size()), L.merged_values.push_back(o);
    if (seen_output[o] < 0) seen_output[o] = static_cast<int>(L.output_values.size()), L.output_values.push_back(o);
    L.value_of_merged[i] = static_cast<std::uint32_t>(seen_merged[v]);
    L.value_of_output[i] = static_cast<std::uint32_t>(seen_output[o]);
  }
}

// A 3-component float attribute: get(o) for the first output vertex o of each value.
template <class Get>
AttrSpec vec3_spec(const std::string& name, draco::GeometryAttribute::Type type, int bits, ValueOf of,
                   const PayloadLayout& L, Get&& get) {
  AttrSpec s{name, type, 3, bits, {}, {}, of};
  const auto& outs = of == ValueOf::kMergedVertex ? L.merged_values : L.output_values;
  s.values.reserve(outs.size() * 3);
  for (size_t o : outs) {
    const Vec3 v = get(o);
    for (int c = 0; c < 3; ++c) s.values.push_back(static_cast<float>(v[c]));
  }
  return s;
}

// The trajectory attributes with their quantization: position_a, the control point offsets,
// position_b and timing, per merged vertex.
void add_trajectory_specs(const PayloadInput& in, const PayloadLayout& L, std::vector<AttrSpec>& specs) {
  const morph::Trajectories& tr = in.tr;
  const DracoPatchOptions& opt = in.opt;
  const size_t nm = L.merged_values.size();
  // Control points as offsets from the straight line (zero for the default trajectories, smooth
  // blends of tangents otherwise): far fewer bytes than absolute positions. Their quantization
  // step is at most position_a's, so a reader gets P1, P2 back within about one position step.
  std::vector<Vec3> p0(nm), p3(nm), off1(nm), off2(nm);
  for (size_t i = 0; i < nm; ++i) {
    const size_t v = in.merged_of(L.merged_values[i]);
    p0[i] = tr.p0[v];
    p3[i] = tr.p3[v];
    off1[i] = tr.p1[v] - (2.0 * p0[i] + p3[i]) / 3.0;
    off2[i] = tr.p2[v] - (p0[i] + 2.0 * p3[i]) / 3.0;
  }
  // One absolute step for the whole morph: position_bits over the merged mesh's box (A and B),
  // so a small patch needs fewer bits than a big one for the same precision.
  const double range = opt.position_range > 0.0 ? opt.position_range : std::max(box_range(tr.p0), box_range(tr.p3));
  const double step = range / (std::ldexp(1.0, opt.position_bits) - 1.0);
  const int bits_a = bits_for_step(box_range(p0), step), bits_b = bits_for_step(box_range(p3), step);
  specs.push_back(vec3_spec("position_a", draco::GeometryAttribute::POSITION, bits_a, ValueOf::kMergedVertex, L,
                            [&](size_t o) { return tr.p0[in.merged_of(o)]; }));
  {
    AttrSpec s1{"control_1_offset", draco::GeometryAttribute::GENERIC, 3, bits_for_step(box_range(off1), step), {}, {}};
    AttrSpec s2{"control_2_offset", draco::GeometryAttribute::GENERIC, 3, bits_for_step(box_range(off2), step), {}, {}};
    for (size_t i = 0; i < nm; ++i)
      for (int c = 0; c < 3; ++c) {
        s1.values.push_back(static_cast<float>(off1[i][c]));
        s2.values.push_back(static_cast<float>(off2[i][c]));
      }
    specs.push_back(std::move(s1));
    specs.push_back(std::move(s2));
  }
  specs.push_back(vec3_spec("position_b", draco::GeometryAttribute::GENERIC, bits_b, ValueOf::kMergedVertex, L,
                            [&](size_t o) { return tr.p3[in.merged_of(o)]; }));
  // Like positions, one absolute step: 1 / (2^timing_bits - 1) of the morph's duration, so the
  // usual narrow windows (start in [0, 0.25], say) need fewer bits for the same precision.
  // Draco quantizes both components over their larger range.
  AttrSpec s{"timing", draco::GeometryAttribute::GENERIC, 2, 0, {}, {}};
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (size_t o : L.merged_values) {
    const double t[2] = {tr.start[in.merged_of(o)], tr.end[in.merged_of(o)]};
    for (int c = 0; c < 2; ++c) {
      s.values.push_back(static_cast<float>(t[c]));
      lo[c] = std::min(lo[c], t[c]);
      hi[c] = std::max(hi[c], t[c]);
    }
  }
  s.bits = bits_for_step(std::max(hi[0] - lo[0], hi[1] - lo[1]), 1.0 / (std::ldexp(1.0, opt.timing_bits) - 1.0));
  specs.push_back(std::move(s));
}

// Format 3, solved key shapes: position_a and position_b (keys 0 and K-1), the inner keys as
// offsets from the straight line in one attribute of 3 (K - 2) components (quantized with the
// position step, like format 2's control offsets), and each vertex's rotation vector (normals).
void add_keyframe_specs(const PayloadInput& in, const PayloadLayout& L, std::vector<AttrSpec>& specs) {
  const morph::Keyframes& keys = *in.opt.keyframes;
  const morph::Trajectories& tr = in.tr;
  const DracoPatchOptions& opt = in.opt;
  const int K = keys.count();
  const size_t nm = L.merged_values.size();
  std::vector<Vec3> p0(nm), p3(nm);
  for (size_t i = 0; i < nm; ++i) {
    const size_t v = in.merged_of(L.merged_values[i]);
    p0[i] = tr.p0[v];
    p3[i] = tr.p3[v];
  }
  const double range = opt.position_range > 0.0 ? opt.position_range : std::max(box_range(tr.p0), box_range(tr.p3));
  const double step = range / (std::ldexp(1.0, opt.position_bits) - 1.0);
  specs.push_back(vec3_spec("position_a", draco::GeometryAttribute::POSITION, bits_for_step(box_range(p0), step),
                            ValueOf::kMergedVertex, L, [&](size_t o) { return tr.p0[in.merged_of(o)]; }));
  specs.push_back(vec3_spec("position_b", draco::GeometryAttribute::GENERIC, bits_for_step(box_range(p3), step),
                            ValueOf::kMergedVertex, L, [&](size_t o) { return tr.p3[in.merged_of(o)]; }));
  if (K > 2) {
    AttrSpec s{"key_offsets", draco::GeometryAttribute::GENERIC, 3 * (K - 2), 0, {}, {}};
    s.values.reserve(nm * static_cast<size_t>(s.comps));
    double lo = 1e300, hi = -1e300;
    for (size_t i = 0; i < nm; ++i) {
      const size_t v = in.merged_of(L.merged_values[i]);
      for (int k = 1; k + 1 < K; ++k) {
        const double t = keys.time(k);
        const Vec3 off = keys.keys[static_cast<size_t>(k)][v].cast<double>() - ((1.0 - t) * p0[i] + t * p3[i]);
        for (int c = 0; c < 3; ++c) {
          s.values.push_back(static_cast<float>(off[c]));
          lo = std::min(lo, off[c]);
          hi = std::max(hi, off[c]);
        }
      }
    }
    s.bits = bits_for_step(hi - lo, step);
    specs.push_back(std::move(s));
  }
  // Rotation vectors: a step of 2 pi / 4095 over their own range (normals need no more).
  AttrSpec r = vec3_spec("rotation", draco::GeometryAttribute::GENERIC, 1, ValueOf::kMergedVertex, L,
                         [&](size_t o) { return keys.rotation[in.merged_of(o)]; });
  double lo = 1e300, hi = -1e300;
  for (float x : r.values) lo = std::min(lo, static_cast<double>(x)), hi = std::max(hi, static_cast<double>(x));
  r.bits = bits_for_step(hi - lo, 2.0 * 3.14159265358979323846 / 4095.0);
  specs.push_back(std::move(r));
}

// Normals, UVs and colors of A and B (per output vertex), then the id attributes.
void add_surface_and_id_specs(const PayloadInput& in, const PayloadLayout& L, std::vector<AttrSpec>& specs) {
  const morph::MorphAttributes* at = in.at;
  const DracoPatchOptions& opt = in.opt;
  if (at && at->has_normals()) {
    specs.push_back(vec3_spec("normal_a", draco::GeometryAttribute::NORMAL, opt.normal_bits, ValueOf::kOutputVertex, L,
                              [&](size_t o) { return at->normal_a[o]; }));
    specs.push_back(vec3_spec("normal_b", draco::GeometryAttribute::NORMAL, opt.normal_bits, ValueOf::kOutputVertex, L,
                              [&](size_t o) { return at->normal_b[o]; }));
  }
  if (at && at->has_uvs()) {
    for (int side = 0; side < 2; ++side) {
      AttrSpec s{side ? "uv_b" : "uv_a", draco::GeometryAttribute::TEX_COORD, 2, opt.uv_bits, {}, {}, ValueOf::kOutputVertex};
      for (size_t o : L.output_values) {
        const Vec2 uv = side ? at->uv_b[o] : at->uv_a[o];
        s.values.push_back(static_cast<float>(uv[0]));
        s.values.push_back(static_cast<float>(uv[1]));
      }
      specs.push_back(std::move(s));
    }
  }
  if (at && at->has_colors()) {
    for (int side = 0; side < 2; ++side) {
      AttrSpec s{side ? "color_b" : "color_a", draco::GeometryAttribute::COLOR, 4, opt.color_bits, {}, {}, ValueOf::kOutputVertex};
      for (size_t o : L.output_values) {
        const Vec4 c = side ? at->color_b[o] : at->color_a[o];
        for (int k = 0; k < 4; ++k) s.values.push_back(static_cast<float>(c[k]));
      }
      specs.push_back(std::move(s));
    }
  }
  if (opt.vertex_ids) {
    AttrSpec s{"vertex_id", draco::GeometryAttribute::GENERIC, 1, 0, {}, {}};
    for (size_t o : L.merged_values) s.ints.push_back(static_cast<std::uint32_t>(in.merged_of(o)));
    specs.push_back(std::move(s));
  }
  if (in.patches.size() > 1) specs.push_back({"patch_id", draco::GeometryAttribute::GENERIC, 1, 0, {}, L.vert_patch, ValueOf::kPoint});
}

// What the encoder needs to know about the attributes once they are in the mesh.
struct EncoderSetup {
  std::vector<std::pair<int, int>> quantize;  // attribute id, bits
  int normal_b_id = -1, vertex_id_id = -1;
  nlohmann::json ids = nlohmann::json::object(), quant = nlohmann::json::object();
};

// Adds one attribute to the mesh: its values, the point -> value map and its name.
int add_attribute(draco::Mesh& dm, const AttrSpec& s, const PayloadLayout& L) {
  draco::GeometryAttribute ga;
  const bool is_int = s.bits == 0;
  ga.Init(s.type, nullptr, static_cast<std::uint8_t>(s.comps), is_int ? draco::DT_UINT32 : draco::DT_FLOAT32, false,
          static_cast<std::int64_t>((is_int ? sizeof(std::uint32_t) : sizeof(float)) * static_cast<size_t>(s.comps)), 0);
  const size_t n_values = is_int ? s.ints.size() : s.values.size() / static_cast<size_t>(s.comps);
  const int id = dm.AddAttribute(ga, s.of == ValueOf::kPoint, static_cast<std::uint32_t>(n_values));
  if (id < 0) throw Error(ErrorCode::kExportFailed, "Draco export: cannot add attribute " + s.name);
  draco::PointAttribute* pa = dm.attribute(id);
  for (size_t i = 0; i < n_values; ++i) {
    const draco::AttributeValueIndex avi(static_cast<std::uint32_t>(i));
    if (is_int) pa->SetAttributeValue(avi, &s.ints[i]);
    else pa->SetAttributeValue(avi, &s.values[i * static_cast<size_t>(s.comps)]);
  }
  if (s.of != ValueOf::kPoint) {
    const auto& value_of = s.of == ValueOf::kMergedVertex ? L.value_of_merged : L.value_of_output;
    for (size_t i = 0; i < L.points(); ++i)
      pa->SetPointMapEntry(draco::PointIndex(static_cast<std::uint32_t>(i)), draco::AttributeValueIndex(value_of[i]));
  }
  auto md = std::make_unique<draco::AttributeMetadata>();
  md->AddEntryString("name", s.name);
  dm.AddAttributeMetadata(id, std::move(md));
  return id;
}

// The Draco mesh of the payload: faces, every attribute, and the geometry metadata.
EncoderSetup fill_mesh(draco::Mesh& dm, const std::vector<AttrSpec>& specs, const PayloadLayout& L,
                       const std::vector<int>& patches, int keyframes, DracoPatch& out) {
  const size_t nl = L.points();
  dm.set_num_points(static_cast<draco::PointIndex::ValueType>(nl));
  for (const auto& f : L.faces)
    dm.AddFace({draco::PointIndex(static_cast<std::uint32_t>(f[0])), draco::PointIndex(static_cast<std::uint32_t>(f[1])),
                draco::PointIndex(static_cast<std::uint32_t>(f[2]))});
  out.raw_bytes = L.faces.size() * 3 * sizeof(std::uint32_t);
  EncoderSetup es;
  for (const auto& s : specs) {
    const int id = add_attribute(dm, s, L);
    if (s.name == "normal_b") es.normal_b_id = id;
    if (s.name == "vertex_id") es.vertex_id_id = id;
    es.ids[s.name] = dm.attribute(id)->unique_id();
    if (s.bits != 0) {
      es.quantize.emplace_back(id, s.bits);
      es.quant[s.name] = s.bits;
    }
    if (s.name != "patch_id") out.raw_bytes += nl * static_cast<size_t>(s.comps) * 4;  // batching's own data
  }
  auto* gm = dm.metadata();
  POLYMORPH_CHECK(gm != nullptr, "Draco geometry metadata");
  gm->AddEntryString("generator", "polymorph");
  gm->AddEntryInt("polymorph_format", keyframes > 0 ? kKeyframeFormat : kFormatVersion);
  if (keyframes > 0) gm->AddEntryInt("keyframes", keyframes);
  gm->AddEntryInt("patch", patches.front());
  if (patches.size() > 1) gm->AddEntryInt("patch_count", static_cast<int>(patches.size()));
  return es;
}

std::string encode_mesh(draco::Mesh& dm, const EncoderSetup& es, const DracoPatchOptions& opt, int patch) {
  draco::ExpertEncoder enc(dm);
  for (auto [id, bits] : es.quantize) enc.SetAttributeQuantization(id, bits);
  // Draco predicts a NORMAL attribute from the mesh's POSITION attribute (position_a): right for
  // normal_a; normal_b belongs to the shape at B, which that geometry does not predict, and the
  // parallelogram prediction does worse on octahedral normals than plain differences along the
  // traversal (igloo-house: 2% smaller payloads), so normal_b uses differences.
  if (es.normal_b_id >= 0) {
    const draco::Status ps = enc.SetAttributePredictionScheme(es.normal_b_id, draco::PREDICTION_DIFFERENCE);
    if (!ps.ok()) throw Error(ErrorCode::kExportFailed, "Draco export: normal_b prediction: " + ps.error_msg_string());
  }
  // vertex_id: merged indices of one patch are numbered together, so the difference to the
  // previous point in Draco's traversal is cheaper than a parallelogram guess.
  if (es.vertex_id_id >= 0) {
    const draco::Status ps = enc.SetAttributePredictionScheme(es.vertex_id_id, draco::PREDICTION_DIFFERENCE);
    if (!ps.ok()) throw Error(ErrorCode::kExportFailed, "Draco export: vertex_id prediction: " + ps.error_msg_string());
  }
  enc.SetSpeedOptions(opt.encoding_speed, opt.decoding_speed);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buf;
  const draco::Status st = enc.EncodeToBuffer(&buf);
  if (!st.ok()) throw Error(ErrorCode::kExportFailed, "Draco export: patch " + std::to_string(patch) + ": " + st.error_msg_string());
  return std::string(buf.data(), buf.size());
}

// One payload holding the faces of `patches` (their points kept apart: a chain vertex appears once
// per patch), with a "patch_id" attribute when there are several.
DracoPatch encode_payload(const MergedMesh& m, const morph::Trajectories& tr, const std::vector<int>& patches,
                          const DracoPatchOptions& opt, const morph::MorphAttributes* at) {
  const PayloadInput in{m, tr, patches, opt, at, m.n_vertices(), at ? at->size() : m.n_vertices()};
  check_payload_input(in);
  const int patch = patches.front();
  PayloadLayout L;
  gather_points(in, L);
  number_values(in, L);
  std::vector<AttrSpec> specs;
  const int keyframes = opt.keyframes ? opt.keyframes->count() : 0;
  if (keyframes > 0) add_keyframe_specs(in, L, specs);
  else add_trajectory_specs(in, L, specs);
  add_surface_and_id_specs(in, L, specs);

  draco::Mesh dm;
  DracoPatch out;
  out.patch = patch;
  out.patches = patches;
  out.vertices = L.points();
  out.faces = L.faces.size();
  const EncoderSetup es = fill_mesh(dm, specs, L, patches, keyframes, out);
  out.bytes = encode_mesh(dm, es, opt, patch);
  out.header = {{"patch", patch},
                {"patches", patches},
                {"format", keyframes > 0 ? kKeyframeFormat : kFormatVersion},
                {"vertices", L.points()},
                {"faces", L.faces.size()},
                {"attributes", es.ids},
                {"quantization", es.quant}};
  return out;
}

}  // namespace

DracoPatch encode_draco_patch(const MergedMesh& m, const morph::Trajectories& tr, int patch, const DracoPatchOptions& opt,
                              const morph::MorphAttributes* at) {
  return encode_payload(m, tr, {patch}, opt, at);
}

std::vector<std::vector<int>> DracoBatcher::add(int patch, size_t points) {
  std::vector<std::vector<int>> closed;
  if (!pending_.empty() && (batch_points_ == 0 || pending_points_ + points > batch_points_)) closed.push_back(finish());
  pending_.push_back(patch);
  pending_points_ += points;
  if (batch_points_ == 0 || pending_points_ >= batch_points_) closed.push_back(finish());
  return closed;
}

std::vector<int> DracoBatcher::finish() {
  std::vector<int> out = std::move(pending_);
  pending_.clear();
  pending_points_ = 0;
  return out;
}

size_t draco_patch_points(const MergedMesh& m, int patch) {
  std::vector<char> seen(m.n_vertices(), 0);
  size_t points = 0;
  for (size_t f = 0; f < m.faces.size() && f < m.face_patch.size(); ++f) {
    if (m.face_patch[f] != patch) continue;
    for (int v : m.faces[f])
      if (v >= 0 && static_cast<size_t>(v) < seen.size() && !seen[static_cast<size_t>(v)]) {
        seen[static_cast<size_t>(v)] = 1;
        ++points;
      }
  }
  return points;
}

DracoPatch encode_draco_batch(const MergedMesh& m, const morph::Trajectories& tr, const std::vector<int>& patches,
                              const DracoPatchOptions& opt, const morph::MorphAttributes* at) {
  return encode_payload(m, tr, patches, opt, at);
}

std::vector<DracoPatch> encode_draco_patches(const MergedMesh& m, const morph::Trajectories& tr,
                                             const DracoPatchOptions& opt, const morph::MorphAttributes* at) {
  int n_patches = 0;
  for (int p : m.face_patch) n_patches = std::max(n_patches, p + 1);
  // Points per patch (distinct merged vertices of its faces, as draco_patch_points), to batch
  // small patches: one sort of (patch, vertex) pairs instead of a pass per patch.
  std::vector<std::pair<int, int>> corners;
  corners.reserve(3 * m.faces.size());
  for (size_t f = 0; f < m.face_patch.size() && f < m.faces.size(); ++f)
    if (m.face_patch[f] >= 0)
      for (int v : m.faces[f])
        if (v >= 0 && static_cast<size_t>(v) < m.n_vertices()) corners.emplace_back(m.face_patch[f], v);
  std::sort(corners.begin(), corners.end());
  corners.erase(std::unique(corners.begin(), corners.end()), corners.end());
  std::vector<size_t> points(static_cast<size_t>(n_patches), 0);
  for (const auto& c : corners) ++points[static_cast<size_t>(c.first)];
  std::vector<std::vector<int>> batches;
  DracoBatcher batcher(opt.batch_points);
  for (int p = 0; p < n_patches; ++p) {
    const size_t q = points[static_cast<size_t>(p)];
    if (q == 0) continue;
    for (auto& b : batcher.add(p, q)) batches.push_back(std::move(b));
  }
  if (auto last = batcher.finish(); !last.empty()) batches.push_back(std::move(last));
  // Payloads are independent: encoded on up to opt.threads threads, biggest first for balance,
  // each into its own slot (the bytes do not depend on the thread count).
  std::vector<DracoPatch> out(batches.size());
  std::vector<size_t> order(batches.size());
  std::vector<size_t> batch_points(batches.size(), 0);
  for (size_t i = 0; i < batches.size(); ++i) {
    order[i] = i;
    for (int p : batches[i]) batch_points[i] += points[static_cast<size_t>(p)];
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return batch_points[x] > batch_points[y]; });
  parallel::for_each_index(order.size(), std::max(1, opt.threads),
                           [&](size_t i) { out[order[i]] = encode_payload(m, tr, batches[order[i]], opt, at); });
  return out;
}

std::string stream_frame(const DracoPatch& p, std::uint32_t patches_total, std::uint32_t revision) {
  std::string s;
  s.reserve(24 + p.bytes.size());
  s += "PMPF";
  put_u16(s, 1);  // version
  put_u16(s, 1);  // kind: Draco patch
  put_u32(s, static_cast<std::uint32_t>(p.patch));
  put_u32(s, patches_total);
  put_u32(s, revision);
  put_u32(s, static_cast<std::uint32_t>(p.bytes.size()));
  s += p.bytes;
  return s;
}

std::string stream_frames(const std::vector<DracoPatch>& patches, std::uint32_t revision) {
  std::uint32_t total = 0;
  for (const auto& p : patches) total += static_cast<std::uint32_t>(std::max<size_t>(1, p.patches.size()));
  std::string s;
  for (const auto& p : patches) s += stream_frame(p, total, revision);
  return s;
}

DecodedDracoPatch decode_draco_patch(std::string_view bytes) {
  draco::DecoderBuffer buf;
  buf.Init(bytes.data(), bytes.size());
  draco::Decoder dec;
  auto res = dec.DecodeMeshFromBuffer(&buf);
  if (!res.ok()) throw Error(ErrorCode::kParseError, "Draco patch: " + res.status().error_msg_string());
  std::unique_ptr<draco::Mesh> dm = std::move(res).value();
  DecodedDracoPatch out;
  out.points = dm->num_points();
  const draco::GeometryMetadata* gm = dm->GetMetadata();
  int format = 0;
  if (!gm || !gm->GetEntryInt("polymorph_format", &format) || !gm->GetEntryInt("patch", &out.patch))
    throw Error(ErrorCode::kParseError, "Draco patch: no polymorph metadata (format, patch)");
  int count = 1;
  gm->GetEntryInt("patch_count", &count);
  if (format < 1 || format > kKeyframeFormat)
    throw Error(ErrorCode::kParseError, "Draco patch: format " + std::to_string(format) + " (this build reads 1.." +
                                            std::to_string(kKeyframeFormat) + ")");
  out.format = format;
  if (format == kKeyframeFormat && (!gm->GetEntryInt("keyframes", &out.keyframes) || out.keyframes < 2))
    throw Error(ErrorCode::kParseError, "Draco patch: format 3 without a keyframes count >= 2");
  for (draco::FaceIndex f(0); f < dm->num_faces(); ++f) {
    const auto& face = dm->face(f);
    out.faces.push_back({static_cast<int>(face[0].value()), static_cast<int>(face[1].value()), static_cast<int>(face[2].value())});
  }
  for (int a = 0; a < dm->num_attributes(); ++a) {
    const draco::PointAttribute* pa = dm->attribute(a);
    const draco::AttributeMetadata* md = dm->GetAttributeMetadataByAttributeId(a);
    std::string name;
    if (!md || !md->GetEntryString("name", &name)) continue;
    const int comps = pa->num_components();
    std::vector<std::vector<float>> rows(out.points, std::vector<float>(static_cast<size_t>(comps)));
    for (draco::PointIndex i(0); i < static_cast<std::uint32_t>(out.points); ++i) {
      if (pa->data_type() == draco::DT_UINT32) {
        std::vector<std::uint32_t> v(static_cast<size_t>(comps));
        pa->GetMappedValue(i, v.data());
        for (int c = 0; c < comps; ++c) rows[i.value()][static_cast<size_t>(c)] = static_cast<float>(v[static_cast<size_t>(c)]);
      } else {
        pa->ConvertValue<float>(pa->mapped_index(i), static_cast<std::int8_t>(comps), rows[i.value()].data());
      }
    }
    out.attributes[name] = std::move(rows);
    out.unique_ids[name] = static_cast<int>(pa->unique_id());
  }
  if (count > 1) {
    if (!out.attributes.count("patch_id"))
      throw Error(ErrorCode::kParseError, "Draco patch: patch_count " + std::to_string(count) + " without patch_id");
    for (const auto& row : out.attributes.at("patch_id")) {
      const int p = static_cast<int>(row[0]);
      if (std::find(out.patches.begin(), out.patches.end(), p) == out.patches.end()) out.patches.push_back(p);
    }
    std::sort(out.patches.begin(), out.patches.end());
  } else {
    out.patches = {out.patch};
  }
  // Format 2: absolute control points from their offsets to the straight line.
  const auto& at = out.attributes;
  if (at.count("position_a") && at.count("position_b"))
    for (const auto& [name, offset, wa] : {std::tuple{"control_1", "control_1_offset", 2.0 / 3.0},
                                           std::tuple{"control_2", "control_2_offset", 1.0 / 3.0}}) {
      if (at.count(name) || !at.count(offset)) continue;
      const auto &pa = at.at("position_a"), &pb = at.at("position_b"), &o = at.at(offset);
      std::vector<std::vector<float>> rows(out.points, std::vector<float>(3));
      for (size_t i = 0; i < out.points; ++i)
        for (size_t c = 0; c < 3; ++c)
          rows[i][c] = static_cast<float>(o[i][c] + wa * pa[i][c] + (1.0 - wa) * pb[i][c]);
      out.attributes[name] = std::move(rows);
    }
  return out;
}

}  // namespace polymorph::exporter
