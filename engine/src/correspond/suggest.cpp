// Suggested feature pairs (correspond/suggest.h): input checks, farthest-point sampling on A,
// partners from the correspondence model, and the answer document.

#include "polymorph/correspond/suggest.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <set>

#include "correspondence.h"

namespace polymorph::correspond {

std::string_view alignment_method_name(AlignmentMethod m) {
  switch (m) {
    case AlignmentMethod::kPairs: return "pairs";
    case AlignmentMethod::kPrincipalAxes: return "principal_axes_icp";
  }
  return "pairs";
}

namespace {

constexpr size_t kTorusCompletionMinimum = 7;  // features/net_completion.h: the smallest torus triangulation

void check_meshes(const SurfaceMesh& a, const SurfaceMesh& b) {
  for (auto [m, name] : {std::pair<const SurfaceMesh*, const char*>{&a, "A"}, {&b, "B"}})
    if (m->empty()) throw Error(ErrorCode::kEmptyMesh, std::string("mesh ") + name + " has no faces", {{"mesh", name}});
}

int genus_of(const SurfaceMesh& m) {
  size_t used = 0;
  for (size_t v = 0; v < m.n_vertices(); ++v) used += m.is_isolated(Vertex(static_cast<int>(v))) ? 0 : 1;
  const long chi = static_cast<long>(used) - static_cast<long>(m.n_edges()) + static_cast<long>(m.n_faces());
  return static_cast<int>(std::max(0L, (2 - chi) / 2));
}

// Edge-path distances from a growing set of sources (incremental Dijkstra: each new source only
// visits the vertices it brings closer).
class GrowingDistance {
 public:
  explicit GrowingDistance(const SurfaceMesh& m) : m_(m), d_(m.n_vertices(), std::numeric_limits<double>::infinity()) {}
  void add(Vertex s) {
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
    d_[static_cast<size_t>(s.idx())] = 0.0;
    q.emplace(0.0, s.idx());
    while (!q.empty()) {
      const auto [d, v] = q.top();
      q.pop();
      if (d > d_[static_cast<size_t>(v)]) continue;
      for (Halfedge h : m_.outgoing(Vertex(v))) {
        const Vertex w = m_.to_vertex(h);
        const double nd = d + (m_.position(w) - m_.position(Vertex(v))).norm();
        if (nd < d_[static_cast<size_t>(w.idx())]) {
          d_[static_cast<size_t>(w.idx())] = nd;
          q.emplace(nd, w.idx());
        }
      }
    }
  }
  double operator[](size_t v) const { return d_[v]; }

 private:
  const SurfaceMesh& m_;
  std::vector<double> d_;
};

// A free vertex of B near a taken one: the closest to p among its neighbours and theirs.
Vertex free_near(const SurfaceMesh& b, Vertex taken, const Vec3& p, const std::set<int>& used) {
  Vertex best;
  double bd = std::numeric_limits<double>::infinity();
  for (Vertex w : b.neighbors(taken)) {
    for (Vertex x : b.neighbors(w)) {
      if (used.count(x.idx())) continue;
      const double d = (b.position(x) - p).squaredNorm();
      if (d < bd) bd = d, best = x;
    }
    if (used.count(w.idx())) continue;
    const double d = (b.position(w) - p).squaredNorm();
    if (d < bd) bd = d, best = w;
  }
  return best;
}

struct Resolved {
  std::vector<Vertex> fa, fb;
};

Resolved resolve(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec) {
  check_meshes(a, b);
  return {resolve_features(spec, a, 'a'), resolve_features(spec, b, 'b')};
}

}  // namespace

SuggestResult suggest_pairs(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec, const SuggestOptions& options) {
  if (options.count < 1 || options.count > kMaxSuggestions)
    throw Error(ErrorCode::kInvalidArgument,
                "count " + std::to_string(options.count) + " is out of range (1.." + std::to_string(kMaxSuggestions) + ")",
                {{"field", "count"}, {"min", 1}, {"max", kMaxSuggestions}});
  const Resolved r = resolve(a, b, spec);
  SuggestResult out;
  out.genus = genus_of(a);
  const CorrespondenceModel model(a, b, r.fa, r.fb, options);
  out.alignment = model.alignment();

  std::set<int> used_a, used_b;
  for (Vertex v : r.fa) used_a.insert(v.idx());
  for (Vertex v : r.fb) used_b.insert(v.idx());
  GrowingDistance dist(a);
  for (Vertex v : r.fa) dist.add(v);
  std::vector<char> tried(a.n_vertices(), 0);
  for (size_t v = 0; v < a.n_vertices(); ++v) tried[v] = a.is_isolated(Vertex(static_cast<int>(v))) || used_a.count(static_cast<int>(v));
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : a.positions()) centre += p;
  centre /= static_cast<double>(a.n_vertices());
  while (static_cast<int>(out.suggestions.size()) < options.count) {
    // Farthest from every feature and earlier suggestion; vertices no source reaches (all of
    // them when nothing was picked) first, the one farthest from A's centre among them.
    int pick = -1;
    double far = -1.0;
    bool far_unreached = false;
    for (size_t v = 0; v < a.n_vertices(); ++v) {
      if (tried[v]) continue;
      const bool unreached = !std::isfinite(dist[v]);
      const double key = unreached ? (a.positions()[v] - centre).norm() : dist[v];
      if ((unreached && !far_unreached) || (unreached == far_unreached && key > far)) {
        far = key;
        far_unreached = unreached;
        pick = static_cast<int>(v);
      }
    }
    if (pick < 0) break;
    const Vertex va(pick);
    tried[static_cast<size_t>(pick)] = 1;
    dist.add(va);
    Partner p = model.partner(va);
    if (!p.vertex.is_valid()) continue;
    if (used_b.count(p.vertex.idx())) {
      p.vertex = free_near(b, p.vertex, p.surface_point, used_b);
      if (!p.vertex.is_valid()) continue;
      p.confidence *= 0.5;  // the closest vertex belongs to another pair
    }
    used_a.insert(pick);
    used_b.insert(p.vertex.idx());
    out.suggestions.push_back({va, p.vertex, a.position(va), b.position(p.vertex), p.confidence});
  }
  if (static_cast<int>(out.suggestions.size()) < options.count)
    out.warnings.push_back("only " + std::to_string(out.suggestions.size()) + " of " + std::to_string(options.count) +
                           " pairs could be suggested (every other vertex of A is taken)");
  const size_t total = spec.features.size() + out.suggestions.size();
  if (out.genus == 1 && total < kTorusCompletionMinimum)
    out.warnings.push_back("mesh A has genus 1: net completion needs at least " + std::to_string(kTorusCompletionMinimum) +
                           " pairs spread round the handle (about 20 is safe); there are " + std::to_string(total));
  return out;
}

std::vector<Partner> map_to_b(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec, const std::vector<Vertex>& vertices,
                              const SuggestOptions& options, Alignment* alignment) {
  const Resolved r = resolve(a, b, spec);
  for (size_t i = 0; i < vertices.size(); ++i)
    if (!vertices[i].is_valid() || static_cast<size_t>(vertices[i].idx()) >= a.n_vertices())
      throw Error(ErrorCode::kIndexOutOfRange,
                  "vertices[" + std::to_string(i) + "]: vertex " + std::to_string(vertices[i].idx()) + " is out of range (mesh A has " +
                      std::to_string(a.n_vertices()) + " vertices)",
                  {{"field", "vertices[" + std::to_string(i) + "]"}});
  const CorrespondenceModel model(a, b, r.fa, r.fb, options);
  if (alignment) *alignment = model.alignment();
  std::vector<Partner> out;
  out.reserve(vertices.size());
  for (Vertex v : vertices) out.push_back(model.partner(v));
  return out;
}

namespace {

nlohmann::json rows(const Eigen::Matrix3d& r) {
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) out.push_back({r(i, 0), r(i, 1), r(i, 2)});
  return out;
}

}  // namespace

nlohmann::json to_json(const Alignment& al) {
  nlohmann::json alts = nlohmann::json::array();
  for (const Pose& p : al.alternatives)
    alts.push_back({{"rotation", rows(p.rotation)},
                    {"translation", {p.translation.x(), p.translation.y(), p.translation.z()}},
                    {"scale", p.scale},
                    {"rotation_degrees", p.rotation_degrees},
                    {"fit", p.fit}});
  return {{"method", std::string(alignment_method_name(al.method))},
          {"rms", al.rms},
          {"scale", al.scale},
          {"rotation", rows(al.rotation)},
          {"translation", {al.translation.x(), al.translation.y(), al.translation.z()}},
          {"rotation_degrees", al.rotation_degrees},
          {"pairs", al.pairs},
          {"candidates", al.candidates},
          {"fit", al.fit},
          {"nonrigid", {{"rounds", al.nonrigid_rounds}, {"rms", al.nonrigid_rms}}},
          {"alternatives", alts}};
}

nlohmann::json suggestion_document(const nlohmann::json& feature_doc, const SuggestResult& result) {
  nlohmann::json doc = feature_doc.is_object() ? feature_doc : nlohmann::json::object();
  if (!doc.contains("features") || !doc["features"].is_array()) doc["features"] = nlohmann::json::array();
  auto point = [](const Vec3& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); };
  nlohmann::json list = nlohmann::json::array();
  for (const Suggestion& s : result.suggestions) {
    const size_t index = doc["features"].size();
    doc["features"].push_back({{"a", s.a.idx()}, {"b", s.b.idx()}});
    list.push_back({{"feature", index},
                    {"a", {{"vertex", s.a.idx()}, {"point", point(s.point_a)}}},
                    {"b", {{"vertex", s.b.idx()}, {"point", point(s.point_b)}}},
                    {"confidence", s.confidence}});
  }
  doc["suggestions"] = list;
  doc["alignment"] = to_json(result.alignment);
  if (!result.warnings.empty()) doc["alignment"]["warnings"] = result.warnings;
  return doc;
}

nlohmann::json suggest(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& feature_doc, const SuggestOptions& options) {
  const FeatureSpec spec = parse_features(feature_doc);
  return suggestion_document(feature_doc, suggest_pairs(a, b, spec, options));
}

}  // namespace polymorph::correspond
