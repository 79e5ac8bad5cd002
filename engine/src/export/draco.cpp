#include "polymorph/export/draco.h"

#include <cstring>
#include <memory>

#include <draco/compression/config/compression_shared.h>
#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>

#include "polymorph/core/error.h"

namespace polymorph::exporter {
namespace {

constexpr int kFormatVersion = 1;

struct AttrSpec {
  std::string name;
  draco::GeometryAttribute::Type type;
  int comps;
  int bits;  // 0: not quantized (integers)
  std::vector<float> values;  // per local vertex, comps each
  std::vector<std::uint32_t> ints;
};

void put_u16(std::string& s, std::uint16_t v) { s.append(reinterpret_cast<const char*>(&v), 2); }
void put_u32(std::string& s, std::uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }

}  // namespace

DracoPatch encode_draco_patch(const MergedMesh& m, const morph::Trajectories& tr, int patch, const DracoPatchOptions& opt,
                              const morph::MorphAttributes* at) {
  const size_t n = m.n_vertices();
  if (tr.size() != n || tr.start.size() != n)
    throw Error(ErrorCode::kInvalidArgument, "Draco export: trajectories for " + std::to_string(tr.size()) +
                                                 " vertices, merged mesh has " + std::to_string(n));
  if (m.face_patch.size() != m.faces.size())
    throw Error(ErrorCode::kInvalidArgument, "Draco export: the merged mesh has no face_patch for its faces");
  if (at && at->faces.size() != m.faces.size())
    throw Error(ErrorCode::kInvalidArgument, "Draco export: attributes do not match the merged faces");
  for (int bits : {opt.position_bits, opt.timing_bits, opt.normal_bits, opt.uv_bits, opt.color_bits})
    if (bits < 1 || bits > 30)
      throw Error(ErrorCode::kInvalidArgument, "Draco export: quantization bits " + std::to_string(bits) + " outside 1..30");
  const auto& faces_out = at ? at->faces : m.faces;
  const size_t n_out = at ? at->size() : n;
  auto merged_of = [&](size_t o) { return at ? static_cast<size_t>(at->vertex[o]) : o; };

  std::vector<int> local(n_out, -1);
  std::vector<size_t> verts;  // output vertex of each local vertex
  std::vector<std::array<int, 3>> faces;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    if (m.face_patch[f] != patch) continue;
    std::array<int, 3> lf{};
    for (int k = 0; k < 3; ++k) {
      const auto o = static_cast<size_t>(faces_out[f][static_cast<size_t>(k)]);
      if (o >= n_out) throw Error(ErrorCode::kInvalidArgument, "Draco export: face " + std::to_string(f) + " out of range");
      if (local[o] < 0) {
        local[o] = static_cast<int>(verts.size());
        verts.push_back(o);
      }
      lf[static_cast<size_t>(k)] = local[o];
    }
    faces.push_back(lf);
  }
  if (faces.empty()) throw Error(ErrorCode::kInvalidArgument, "Draco export: patch " + std::to_string(patch) + " has no faces");
  const size_t nl = verts.size();

  std::vector<AttrSpec> specs;
  auto vec3_attr = [&](const std::string& name, draco::GeometryAttribute::Type type, int bits, auto&& get) {
    AttrSpec s{name, type, 3, bits, {}, {}};
    s.values.reserve(nl * 3);
    for (size_t o : verts) {
      const Vec3 v = get(o);
      for (int c = 0; c < 3; ++c) s.values.push_back(static_cast<float>(v[c]));
    }
    specs.push_back(std::move(s));
  };
  vec3_attr("position_a", draco::GeometryAttribute::POSITION, opt.position_bits, [&](size_t o) { return tr.p0[merged_of(o)]; });
  vec3_attr("control_1", draco::GeometryAttribute::GENERIC, opt.position_bits, [&](size_t o) { return tr.p1[merged_of(o)]; });
  vec3_attr("control_2", draco::GeometryAttribute::GENERIC, opt.position_bits, [&](size_t o) { return tr.p2[merged_of(o)]; });
  vec3_attr("position_b", draco::GeometryAttribute::GENERIC, opt.position_bits, [&](size_t o) { return tr.p3[merged_of(o)]; });
  {
    AttrSpec s{"timing", draco::GeometryAttribute::GENERIC, 2, opt.timing_bits, {}, {}};
    for (size_t o : verts) {
      s.values.push_back(static_cast<float>(tr.start[merged_of(o)]));
      s.values.push_back(static_cast<float>(tr.end[merged_of(o)]));
    }
    specs.push_back(std::move(s));
  }
  if (at && at->has_normals()) {
    vec3_attr("normal_a", draco::GeometryAttribute::NORMAL, opt.normal_bits, [&](size_t o) { return at->normal_a[o]; });
    vec3_attr("normal_b", draco::GeometryAttribute::NORMAL, opt.normal_bits, [&](size_t o) { return at->normal_b[o]; });
  }
  if (at && at->has_uvs()) {
    for (int side = 0; side < 2; ++side) {
      AttrSpec s{side ? "uv_b" : "uv_a", draco::GeometryAttribute::TEX_COORD, 2, opt.uv_bits, {}, {}};
      for (size_t o : verts) {
        const Vec2 uv = side ? at->uv_b[o] : at->uv_a[o];
        s.values.push_back(static_cast<float>(uv[0]));
        s.values.push_back(static_cast<float>(uv[1]));
      }
      specs.push_back(std::move(s));
    }
  }
  if (at && at->has_colors()) {
    for (int side = 0; side < 2; ++side) {
      AttrSpec s{side ? "color_b" : "color_a", draco::GeometryAttribute::COLOR, 4, opt.color_bits, {}, {}};
      for (size_t o : verts) {
        const Vec4 c = side ? at->color_b[o] : at->color_a[o];
        for (int k = 0; k < 4; ++k) s.values.push_back(static_cast<float>(c[k]));
      }
      specs.push_back(std::move(s));
    }
  }
  if (opt.vertex_ids) {
    AttrSpec s{"vertex_id", draco::GeometryAttribute::GENERIC, 1, 0, {}, {}};
    for (size_t o : verts) s.ints.push_back(static_cast<std::uint32_t>(merged_of(o)));
    specs.push_back(std::move(s));
  }

  draco::Mesh dm;
  dm.set_num_points(static_cast<draco::PointIndex::ValueType>(nl));
  for (const auto& f : faces)
    dm.AddFace({draco::PointIndex(static_cast<std::uint32_t>(f[0])), draco::PointIndex(static_cast<std::uint32_t>(f[1])),
                draco::PointIndex(static_cast<std::uint32_t>(f[2]))});
  DracoPatch out;
  out.patch = patch;
  out.vertices = nl;
  out.faces = faces.size();
  out.raw_bytes = faces.size() * 3 * sizeof(std::uint32_t);
  nlohmann::json ids = nlohmann::json::object(), quant = nlohmann::json::object();
  std::vector<std::pair<int, int>> quantize;  // attribute id, bits
  for (const auto& s : specs) {
    draco::GeometryAttribute ga;
    const bool is_int = s.bits == 0;
    ga.Init(s.type, nullptr, static_cast<std::uint8_t>(s.comps), is_int ? draco::DT_UINT32 : draco::DT_FLOAT32, false,
            static_cast<std::int64_t>((is_int ? sizeof(std::uint32_t) : sizeof(float)) * static_cast<size_t>(s.comps)), 0);
    const int id = dm.AddAttribute(ga, true, static_cast<std::uint32_t>(nl));
    if (id < 0) throw Error(ErrorCode::kExportFailed, "Draco export: cannot add attribute " + s.name);
    draco::PointAttribute* pa = dm.attribute(id);
    for (size_t i = 0; i < nl; ++i) {
      const draco::AttributeValueIndex avi(static_cast<std::uint32_t>(i));
      if (is_int) pa->SetAttributeValue(avi, &s.ints[i]);
      else pa->SetAttributeValue(avi, &s.values[i * static_cast<size_t>(s.comps)]);
    }
    auto md = std::make_unique<draco::AttributeMetadata>();
    md->AddEntryString("name", s.name);
    dm.AddAttributeMetadata(id, std::move(md));
    ids[s.name] = pa->unique_id();
    if (!is_int) {
      quantize.emplace_back(id, s.bits);
      quant[s.name] = s.bits;
    }
    out.raw_bytes += nl * static_cast<size_t>(s.comps) * 4;
  }
  {
    auto* gm = dm.metadata();
    POLYMORPH_CHECK(gm != nullptr, "Draco geometry metadata");
    gm->AddEntryString("generator", "polymorph");
    gm->AddEntryInt("polymorph_format", kFormatVersion);
    gm->AddEntryInt("patch", patch);
  }
  draco::ExpertEncoder enc(dm);
  for (auto [id, bits] : quantize) enc.SetAttributeQuantization(id, bits);
  enc.SetSpeedOptions(opt.encoding_speed, opt.decoding_speed);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buf;
  const draco::Status st = enc.EncodeToBuffer(&buf);
  if (!st.ok()) throw Error(ErrorCode::kExportFailed, "Draco export: patch " + std::to_string(patch) + ": " + st.error_msg_string());
  out.bytes.assign(buf.data(), buf.size());
  out.header = {{"patch", patch},
                {"format", kFormatVersion},
                {"vertices", nl},
                {"faces", faces.size()},
                {"attributes", ids},
                {"quantization", quant}};
  return out;
}

std::vector<DracoPatch> encode_draco_patches(const MergedMesh& m, const morph::Trajectories& tr,
                                             const DracoPatchOptions& opt, const morph::MorphAttributes* at) {
  int n_patches = 0;
  for (int p : m.face_patch) n_patches = std::max(n_patches, p + 1);
  std::vector<char> has(static_cast<size_t>(n_patches), 0);
  for (int p : m.face_patch)
    if (p >= 0) has[static_cast<size_t>(p)] = 1;
  std::vector<DracoPatch> out;
  for (int p = 0; p < n_patches; ++p)
    if (has[static_cast<size_t>(p)]) out.push_back(encode_draco_patch(m, tr, p, opt, at));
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
  std::string s;
  for (const auto& p : patches) s += stream_frame(p, static_cast<std::uint32_t>(patches.size()), revision);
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
  if (format != kFormatVersion)
    throw Error(ErrorCode::kParseError, "Draco patch: format " + std::to_string(format) + " (this build reads " +
                                            std::to_string(kFormatVersion) + ")");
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
  return out;
}

}  // namespace polymorph::exporter
