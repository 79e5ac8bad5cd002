#include "polymorph/morph/trajectory.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "polymorph/core/error.h"
#include "polymorph/core/parallel.h"

namespace polymorph::morph {
namespace {

int at_or(const std::vector<int>& v, size_t i, int def = -1) { return i < v.size() ? v[i] : def; }

// Vertex -> incident faces, compressed rows.
struct VertexFaces {
  std::vector<size_t> offsets;
  std::vector<int> faces;
  std::span<const int> of(size_t v) const { return {faces.data() + offsets[v], offsets[v + 1] - offsets[v]}; }
};

VertexFaces vertex_faces(const MergedMesh& m) {
  VertexFaces vf;
  const size_t n = m.n_vertices();
  vf.offsets.assign(n + 1, 0);
  for (const auto& f : m.faces)
    for (int v : f) ++vf.offsets[static_cast<size_t>(v) + 1];
  std::partial_sum(vf.offsets.begin(), vf.offsets.end(), vf.offsets.begin());
  vf.faces.resize(vf.offsets[n]);
  std::vector<size_t> fill(vf.offsets.begin(), vf.offsets.end() - 1);
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (int v : m.faces[f]) vf.faces[fill[static_cast<size_t>(v)]++] = static_cast<int>(f);
  return vf;
}

double edge_length(const MergedMesh& m, int i, int j) {
  const auto a = static_cast<size_t>(i), b = static_cast<size_t>(j);
  return 0.5 * ((m.pos_a[a] - m.pos_a[b]).norm() + (m.pos_b[a] - m.pos_b[b]).norm());
}

void check_mesh(const MergedMesh& m) {
  const size_t n = m.n_vertices();
  auto need = [&](size_t got, const char* name, bool optional) {
    if (got != n && !(optional && got == 0))
      throw Error(ErrorCode::kInvalidArgument, std::string("merged mesh: ") + name + " has " + std::to_string(got) +
                                                   " entries for " + std::to_string(n) + " vertices");
  };
  need(m.pos_b.size(), "pos_b", false);
  need(m.feature.size(), "feature", true);
  need(m.chain.size(), "chain", true);
  need(m.chain_t.size(), "chain_t", true);
  need(m.patch.size(), "patch", true);
  if (!m.face_patch.empty() && m.face_patch.size() != m.faces.size())
    throw Error(ErrorCode::kInvalidArgument, "merged mesh: face_patch has " + std::to_string(m.face_patch.size()) +
                                                 " entries for " + std::to_string(m.faces.size()) + " faces");
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (int v : m.faces[f])
      if (v < 0 || static_cast<size_t>(v) >= n)
        throw Error(ErrorCode::kInvalidArgument,
                    "merged mesh: face " + std::to_string(f) + " uses vertex " + std::to_string(v) + " out of range");
}

struct Row {
  std::vector<std::pair<int, double>> entries;
};

void normalize(Row& r) {
  double s = 0;
  for (auto& e : r.entries) s += e.second;
  if (s > 0)
    for (auto& e : r.entries) e.second /= s;
  else
    r.entries.clear();
}

// Finds the feature vertex adjacent to `v` (through a face) nearest to it, excluding `not_this`.
int nearest_adjacent_feature(const MergedMesh& m, const VertexFaces& vf, int v, int not_this) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int f : vf.of(static_cast<size_t>(v)))
    for (int u : m.faces[static_cast<size_t>(f)]) {
      if (u == v || at_or(m.feature, static_cast<size_t>(u)) < 0) continue;
      const int feat = m.feature[static_cast<size_t>(u)];
      if (feat == not_this) continue;
      const double d = edge_length(m, u, v);
      if (d < best_d) {
        best_d = d;
        best = feat;
      }
    }
  return best;
}

void chain_weights(const MergedMesh& m, const std::vector<int>& feature_vertex, std::vector<Row>& rows) {
  const size_t n = m.n_vertices();
  if (m.chain.empty()) return;
  int n_chains = 0;
  for (size_t v = 0; v < n; ++v) n_chains = std::max(n_chains, m.chain[v] + 1);
  std::vector<std::vector<int>> members(static_cast<size_t>(n_chains));
  VertexFaces vf;
  for (size_t v = 0; v < n; ++v)
    if (m.chain[v] >= 0 && at_or(m.feature, v) < 0) members[static_cast<size_t>(m.chain[v])].push_back(static_cast<int>(v));
  for (int c = 0; c < n_chains; ++c) {
    auto& vs = members[static_cast<size_t>(c)];
    if (vs.empty()) continue;
    if (!m.chain_t.empty())
      std::stable_sort(vs.begin(), vs.end(), [&](int x, int y) {
        return m.chain_t[static_cast<size_t>(x)] < m.chain_t[static_cast<size_t>(y)];
      });
    int from = -1, to = -1;
    if (static_cast<size_t>(c) < m.chain_ends.size()) {
      from = m.chain_ends[static_cast<size_t>(c)][0];
      to = m.chain_ends[static_cast<size_t>(c)][1];
    } else {
      if (vf.offsets.empty()) vf = vertex_faces(m);  // only for chains without recorded ends
      from = nearest_adjacent_feature(m, vf, vs.front(), -1);
      to = nearest_adjacent_feature(m, vf, vs.back(), from);
    }
    auto fv = [&](int f) {
      return f >= 0 && static_cast<size_t>(f) < feature_vertex.size() ? feature_vertex[static_cast<size_t>(f)] : -1;
    };
    const int vfrom = fv(from), vto = fv(to);
    // Arc length along from -> members -> to.
    std::vector<double> s(vs.size(), 0.0);
    double acc = 0;
    int prev = vfrom >= 0 ? vfrom : vs.front();
    for (size_t i = 0; i < vs.size(); ++i) {
      acc += edge_length(m, prev, vs[i]);
      s[i] = acc;
      prev = vs[i];
    }
    const double total = acc + (vto >= 0 ? edge_length(m, prev, vto) : 0.0);
    for (size_t i = 0; i < vs.size(); ++i) {
      Row& r = rows[static_cast<size_t>(vs[i])];
      r.entries.clear();
      const double w_to = total > 0 ? s[i] / total : 0.5;
      if (vfrom >= 0) r.entries.emplace_back(from, 1.0 - w_to);
      if (vto >= 0) r.entries.emplace_back(to, w_to);
      if (vfrom >= 0 && vto >= 0 && from == to) {  // a loop chain: one feature at both ends
        r.entries.clear();
        r.entries.emplace_back(from, 1.0);
      }
      normalize(r);
    }
  }
}

// Falloff weight 1 / (a + d)^b.
double falloff(double a, double b, double d) { return std::pow(1.0 / (a + d), b); }

// The interior weights of one patch: its features (in the order met among the patch's
// vertices), its interior vertices, and per (feature, interior vertex) the falloff weight, or
// kUnreached when the feature cannot reach the vertex inside the patch. Normalized in place.
constexpr double kUnreached = -1.0;
struct PatchWeights {
  std::vector<int> features;
  std::vector<int> interior;  // merged vertices
  std::vector<double> w;      // w[k * interior.size() + j]
  double at(size_t k, size_t j) const { return w[k * interior.size() + j]; }
};

// Faces per patch, compressed rows (in face order).
struct PatchFaces {
  std::vector<size_t> offsets;
  std::vector<int> faces;
  std::span<const int> of(int p) const {
    return {faces.data() + offsets[static_cast<size_t>(p)], offsets[static_cast<size_t>(p) + 1] - offsets[static_cast<size_t>(p)]};
  }
};

PatchFaces patch_faces(const MergedMesh& m, int n_patches) {
  PatchFaces pf;
  pf.offsets.assign(static_cast<size_t>(n_patches) + 1, 0);
  for (int p : m.face_patch)
    if (p >= 0) ++pf.offsets[static_cast<size_t>(p) + 1];
  std::partial_sum(pf.offsets.begin(), pf.offsets.end(), pf.offsets.begin());
  pf.faces.resize(pf.offsets.back());
  std::vector<size_t> fill(pf.offsets.begin(), pf.offsets.end() - 1);
  for (size_t f = 0; f < m.faces.size(); ++f)
    if (m.face_patch[f] >= 0) pf.faces[fill[static_cast<size_t>(m.face_patch[f])]++] = static_cast<int>(f);
  return pf;
}

// Per-thread buffers, reused from patch to patch.
struct PatchScratch {
  std::vector<int> local, verts, mark, order, rank;
  std::vector<size_t> adj_off, fill;
  std::vector<int> adj_to;
  std::vector<double> adj_len, dist;
  struct Arc {
    double len;
    int to;
  };
  std::vector<std::uint32_t> g_off;  // renumbered graph: arcs of u at g_arc[g_off[u] .. g_off[u + 1])
  std::vector<Arc> g_arc;
  std::vector<std::pair<double, int>> heap;
};

// What every patch's job reads and writes. Patches write only their own PatchWeights and the
// owner entries of their own interior vertices (and `assigned` only when run in order).
struct InteriorJob {
  const MergedMesh& m;
  double a, b;  // falloff
  const PatchFaces& pf;
  bool tagged;                                // every interior vertex has its patch
  std::vector<char>& assigned;                // untagged: interior vertex weighted by an earlier patch
  std::vector<std::pair<int, int>>& owner;    // (patch, column) of each interior vertex
  std::vector<PatchWeights>& out;
};

// The patch's vertices, numbered locally in order of first use (sc.verts; sc.local the inverse).
void gather_patch_vertices(const MergedMesh& m, std::span<const int> fs, PatchScratch& sc) {
  const size_t n = m.n_vertices();
  if (sc.local.size() != n) sc.local.assign(n, -1);
  sc.verts.clear();
  for (int f : fs)
    for (int v : m.faces[static_cast<size_t>(f)])
      if (sc.local[static_cast<size_t>(v)] < 0) {
        sc.local[static_cast<size_t>(v)] = static_cast<int>(sc.verts.size());
        sc.verts.push_back(v);
      }
}

// Interior vertices of this patch.
void collect_interior(const InteriorJob& job, int p, const PatchScratch& sc, PatchWeights& pw) {
  const MergedMesh& m = job.m;
  for (int vi : sc.verts) {
    const auto v = static_cast<size_t>(vi);
    if (at_or(m.feature, v) >= 0 || at_or(m.chain, v) >= 0) continue;
    const int pv = at_or(m.patch, v);
    if (pv >= 0 && pv != p) continue;
    if (!job.tagged) {
      if (job.assigned[v]) continue;
      job.assigned[v] = 1;
    }
    job.owner[v] = {p, static_cast<int>(pw.interior.size())};
    pw.interior.push_back(static_cast<int>(v));
  }
}

// Local adjacency from the patch's face edges: both directions of each face edge, an edge
// shared by two faces of the patch kept once. Returns the number of arcs.
size_t build_local_adjacency(const MergedMesh& m, std::span<const int> fs, PatchScratch& sc) {
  const size_t nl = sc.verts.size();
  const std::vector<int>& local = sc.local;
  sc.adj_off.assign(nl + 1, 0);
  for (int f : fs) {
    const auto& t = m.faces[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      ++sc.adj_off[static_cast<size_t>(local[static_cast<size_t>(t[static_cast<size_t>(k)])]) + 1];
      ++sc.adj_off[static_cast<size_t>(local[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])]) + 1];
    }
  }
  std::partial_sum(sc.adj_off.begin(), sc.adj_off.end(), sc.adj_off.begin());
  sc.adj_to.resize(sc.adj_off[nl]);
  sc.adj_len.resize(sc.adj_off[nl]);
  sc.fill.assign(sc.adj_off.begin(), sc.adj_off.end() - 1);
  for (int f : fs) {
    const auto& t = m.faces[static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) {
      const int i = t[static_cast<size_t>(k)], j = t[static_cast<size_t>((k + 1) % 3)];
      const double len = edge_length(m, i, j);
      const auto li = static_cast<size_t>(local[static_cast<size_t>(i)]), lj = static_cast<size_t>(local[static_cast<size_t>(j)]);
      sc.adj_to[sc.fill[li]] = static_cast<int>(lj);
      sc.adj_len[sc.fill[li]++] = len;
      sc.adj_to[sc.fill[lj]] = static_cast<int>(li);
      sc.adj_len[sc.fill[lj]++] = len;
    }
  }
  // Drop repeated neighbours (same length both times: |x_i - x_j| = |x_j - x_i|).
  sc.mark.assign(nl, -1);
  size_t w_at = 0;
  for (size_t u = 0; u < nl; ++u) {
    const size_t b0 = sc.adj_off[u], e0 = sc.adj_off[u + 1];
    sc.adj_off[u] = w_at;
    for (size_t k = b0; k < e0; ++k) {
      const int w = sc.adj_to[k];
      if (sc.mark[static_cast<size_t>(w)] == static_cast<int>(u)) continue;
      sc.mark[static_cast<size_t>(w)] = static_cast<int>(u);
      sc.adj_to[w_at] = w;
      sc.adj_len[w_at++] = sc.adj_len[k];
    }
  }
  sc.adj_off[nl] = w_at;
  return w_at;
}

// Renumber the patch's vertices in breadth-first order, so that the Dijkstra fronts below
// touch neighbouring memory (sc.rank: old local index -> new), into the graph sc.g_off / g_arc.
void renumber_breadth_first(const MergedMesh& m, size_t arcs, PatchScratch& sc) {
  const size_t nl = sc.verts.size();
  sc.order.clear();
  sc.rank.assign(nl, -1);
  // Starting from the first feature, so its Dijkstra front below follows the new order.
  size_t first_feature = 0;
  while (first_feature < nl && at_or(m.feature, static_cast<size_t>(sc.verts[first_feature])) < 0) ++first_feature;
  if (first_feature == nl) first_feature = 0;
  for (size_t t0 = 0; t0 < nl; ++t0) {
    const size_t s0 = t0 == 0 ? first_feature : (t0 <= first_feature ? t0 - 1 : t0);
    if (sc.rank[s0] >= 0) continue;
    sc.rank[s0] = static_cast<int>(sc.order.size());
    sc.order.push_back(static_cast<int>(s0));
    for (size_t h = sc.order.size() - 1; h < sc.order.size(); ++h) {
      const auto u = static_cast<size_t>(sc.order[h]);
      for (size_t k = sc.adj_off[u]; k < sc.adj_off[u + 1]; ++k) {
        const auto w = static_cast<size_t>(sc.adj_to[k]);
        if (sc.rank[w] >= 0) continue;
        sc.rank[w] = static_cast<int>(sc.order.size());
        sc.order.push_back(static_cast<int>(w));
      }
    }
  }
  sc.g_off.resize(nl + 1);
  sc.g_arc.resize(arcs);
  sc.g_off[0] = 0;
  for (size_t u = 0; u < nl; ++u) {
    const auto old = static_cast<size_t>(sc.order[u]);
    std::uint32_t at = sc.g_off[u];
    for (size_t k = sc.adj_off[old]; k < sc.adj_off[old + 1]; ++k, ++at) {
      sc.g_arc[at] = {sc.adj_len[k], sc.rank[static_cast<size_t>(sc.adj_to[k])]};
    }
    sc.g_off[u + 1] = at;
  }
}

// Dijkstra from renumbered vertex src over sc.g_arc into sc.dist (exact: the distances do not
// depend on the queue).
void distances_from(int src, PatchScratch& sc) {
  std::vector<double>& dist = sc.dist;
  auto& heap = sc.heap;
  const auto later = [](const std::pair<double, int>& x, const std::pair<double, int>& y) { return x > y; };
  dist.assign(sc.verts.size(), std::numeric_limits<double>::infinity());
  heap.clear();
  dist[static_cast<size_t>(src)] = 0;
  heap.emplace_back(0.0, src);
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), later);
    const auto [d, u] = heap.back();
    heap.pop_back();
    if (d > dist[static_cast<size_t>(u)]) continue;
    const auto* arc = sc.g_arc.data() + sc.g_off[static_cast<size_t>(u)];
    const auto* arc_end = sc.g_arc.data() + sc.g_off[static_cast<size_t>(u) + 1];
    for (; arc != arc_end; ++arc) {
      const int w = arc->to;
      const double nd = d + arc->len;
      if (nd < dist[static_cast<size_t>(w)]) {
        dist[static_cast<size_t>(w)] = nd;
        heap.emplace_back(nd, w);
        std::push_heap(heap.begin(), heap.end(), later);
      }
    }
  }
}

// One row of falloff weights per feature of the patch (in the order met among its vertices).
void feature_falloffs(const InteriorJob& job, PatchScratch& sc, PatchWeights& pw) {
  const size_t ni = pw.interior.size();
  for (size_t l = 0; l < sc.verts.size(); ++l) {
    const int feat = at_or(job.m.feature, static_cast<size_t>(sc.verts[l]));
    if (feat < 0) continue;
    distances_from(sc.rank[l], sc);
    pw.features.push_back(feat);
    const size_t base = pw.w.size();
    pw.w.resize(base + ni);
    for (size_t j = 0; j < ni; ++j) {
      const double d = sc.dist[static_cast<size_t>(sc.rank[static_cast<size_t>(sc.local[static_cast<size_t>(pw.interior[j])])])];
      pw.w[base + j] = std::isfinite(d) ? falloff(job.a, job.b, d) : kUnreached;
    }
  }
}

// Normalize each interior vertex's weights (sum in feature order); none when they sum to 0.
void normalize_columns(PatchWeights& pw) {
  const size_t ni = pw.interior.size();
  const size_t nf = pw.features.size();
  for (size_t j = 0; j < ni; ++j) {
    double sum = 0;
    for (size_t k = 0; k < nf; ++k)
      if (pw.w[k * ni + j] != kUnreached) sum += pw.w[k * ni + j];
    for (size_t k = 0; k < nf; ++k) {
      double& x = pw.w[k * ni + j];
      if (x != kUnreached) x = sum > 0 ? x / sum : kUnreached;
    }
  }
}

void weigh_patch(const InteriorJob& job, int p, PatchScratch& sc) {
  const auto fs = job.pf.of(p);
  gather_patch_vertices(job.m, fs, sc);
  PatchWeights& pw = job.out[static_cast<size_t>(p)];
  collect_interior(job, p, sc, pw);
  if (!pw.interior.empty()) {
    const size_t arcs = build_local_adjacency(job.m, fs, sc);
    renumber_breadth_first(job.m, arcs, sc);
    feature_falloffs(job, sc, pw);
    normalize_columns(pw);
  }
  for (int v : sc.verts) sc.local[static_cast<size_t>(v)] = -1;
}

// Interior vertices of each patch get the falloff weights of the patch's features by their
// geodesic (edge-path) distance inside the patch. Patches are independent: with every interior
// vertex tagged by its patch they run on up to `threads` threads. owner[v] = (patch, column) of
// each interior vertex v, else (-1, -1).
std::vector<PatchWeights> interior_weights(const MergedMesh& m, double a, double b, int threads,
                                           std::vector<std::pair<int, int>>& owner) {
  const size_t n = m.n_vertices();
  owner.assign(n, {-1, -1});
  if (m.face_patch.empty()) return {};
  int n_patches = 0;
  for (int p : m.face_patch) n_patches = std::max(n_patches, p + 1);
  const PatchFaces pf = patch_faces(m, n_patches);

  // A vertex off the net without a patch tag goes to the first patch that has it, so the
  // patches then depend on their order: run them in order on one thread.
  bool tagged = m.patch.size() == n;
  for (size_t v = 0; v < n && tagged; ++v)
    if (at_or(m.feature, v) < 0 && at_or(m.chain, v) < 0 && m.patch[v] < 0) tagged = false;

  std::vector<char> assigned(n, 0);
  std::vector<PatchWeights> out(static_cast<size_t>(n_patches));
  const InteriorJob job{m, a, b, pf, tagged, assigned, owner, out};
  const int n_threads = tagged && n_patches > 1 ? threads : 1;
  std::vector<int> order(static_cast<size_t>(n_patches));
  std::iota(order.begin(), order.end(), 0);
  // Largest patches first, taken by whichever thread is free.
  if (n_threads > 1)
    std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return pf.of(x).size() > pf.of(y).size(); });
  parallel::for_each_index_with<PatchScratch>(order.size(), n_threads, [&](size_t i, PatchScratch& sc) {
    weigh_patch(job, order[i], sc);
  });
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
bool Trajectories::uniform_timing(double tol) const {
  for (size_t v = 1; v < start.size(); ++v)
    if (std::abs(start[v] - start[0]) > tol || std::abs(end[v] - end[0]) > tol) return false;
  return true;
}

double Trajectories::parameter(size_t v, double time) const {
  const double s = start[v], e = end[v];
  const double u = e > s ? (time - s) / (e - s) : (time >= e ? 1.0 : 0.0);
  return easing(std::clamp(u, 0.0, 1.0));
}

Vec3 Trajectories::point(size_t v, double t) const {
  if (t <= 0.0) return p0[v];
  if (t >= 1.0) return p3[v];
  const double r = 1.0 - t;
  return r * r * r * p0[v] + 3.0 * r * r * t * p1[v] + 3.0 * r * t * t * p2[v] + t * t * t * p3[v];
}

std::vector<Vec3> Trajectories::positions(double time) const {
  std::vector<Vec3> out(size());
  for (size_t v = 0; v < size(); ++v) out[v] = position(v, time);
  return out;
}

Trajectories straight_trajectories(const MergedMesh& m) {
  if (m.pos_b.size() != m.pos_a.size())
    throw Error(ErrorCode::kInvalidArgument, "merged mesh: pos_b has " + std::to_string(m.pos_b.size()) +
                                                 " entries for " + std::to_string(m.pos_a.size()) + " vertices");
  Trajectories t;
  const size_t n = m.n_vertices();
  t.p0 = m.pos_a;
  t.p3 = m.pos_b;
  t.p1.resize(n);
  t.p2.resize(n);
  for (size_t v = 0; v < n; ++v) {
    t.p1[v] = (2.0 * m.pos_a[v] + m.pos_b[v]) / 3.0;
    t.p2[v] = (m.pos_a[v] + 2.0 * m.pos_b[v]) / 3.0;
  }
  t.start.assign(n, 0.0);
  t.end.assign(n, 1.0);
  return t;
}

TrajectoryWeights compute_trajectory_weights(const MergedMesh& m, const WeightOptions& opt) {
  check_mesh(m);
  if (!(opt.b > 0.0) || !std::isfinite(opt.b))
    throw Error(ErrorCode::kInvalidTrajectory, "falloff b = " + std::to_string(opt.b) + " must be positive");
  const size_t n = m.n_vertices();
  TrajectoryWeights w;
  int n_features = 0;
  for (size_t v = 0; v < m.feature.size(); ++v) n_features = std::max(n_features, m.feature[v] + 1);
  for (const auto& ce : m.chain_ends) n_features = std::max({n_features, ce[0] + 1, ce[1] + 1});
  w.feature_vertex.assign(static_cast<size_t>(n_features), -1);
  for (size_t v = 0; v < m.feature.size(); ++v)
    if (m.feature[v] >= 0) {
      auto& slot = w.feature_vertex[static_cast<size_t>(m.feature[v])];
      if (slot >= 0)
        throw Error(ErrorCode::kInvalidArgument, "merged mesh: feature " + std::to_string(m.feature[v]) +
                                                     " sits on vertices " + std::to_string(slot) + " and " +
                                                     std::to_string(v));
      slot = static_cast<int>(v);
    }

  double a = opt.a;
  if (!(a > 0.0)) {
    double sum = 0;
    size_t cnt = 0;
    for (const auto& f : m.faces)
      for (int k = 0; k < 3; ++k) {
        sum += edge_length(m, f[static_cast<size_t>(k)], f[static_cast<size_t>((k + 1) % 3)]);
        ++cnt;
      }
    a = cnt ? sum / static_cast<double>(cnt) : 1.0;
    if (!(a > 0.0)) a = 1.0;
  }
  w.falloff_a = a;

  // Rows of the feature and chain vertices (the few on the net); interior vertices take
  // theirs from their patch.
  std::vector<Row> rows(n);
  for (size_t v = 0; v < m.feature.size(); ++v)
    if (m.feature[v] >= 0) rows[v].entries.emplace_back(m.feature[v], 1.0);
  chain_weights(m, w.feature_vertex, rows);
  std::vector<std::pair<int, int>> owner;
  const std::vector<PatchWeights> patches = interior_weights(m, a, opt.b, opt.threads, owner);

  auto row_size = [&](size_t v) {
    if (owner[v].first < 0) return rows[v].entries.size();
    const PatchWeights& pw = patches[static_cast<size_t>(owner[v].first)];
    size_t c = 0;
    for (size_t k = 0; k < pw.features.size(); ++k) c += pw.at(k, static_cast<size_t>(owner[v].second)) != kUnreached;
    return c;
  };
  w.offsets.resize(n + 1);
  w.offsets[0] = 0;
  for (size_t v = 0; v < n; ++v) w.offsets[v + 1] = w.offsets[v] + row_size(v);
  w.features.resize(w.offsets[n]);
  w.weights.resize(w.offsets[n]);
  for (size_t v = 0; v < n; ++v) {
    size_t at = w.offsets[v];
    if (owner[v].first < 0) {
      for (const auto& [f, x] : rows[v].entries) {
        w.features[at] = f;
        w.weights[at++] = x;
      }
      continue;
    }
    const PatchWeights& pw = patches[static_cast<size_t>(owner[v].first)];
    for (size_t k = 0; k < pw.features.size(); ++k) {
      const double x = pw.at(k, static_cast<size_t>(owner[v].second));
      if (x == kUnreached) continue;
      w.features[at] = pw.features[k];
      w.weights[at++] = x;
    }
  }
  return w;
}

Trajectories compute_trajectories(const MergedMesh& m, const TrajectoryWeights& w, const TrajectorySettings& s) {
  const size_t n = m.n_vertices();
  if (w.n_vertices() != n || m.pos_b.size() != n)
    throw Error(ErrorCode::kInvalidArgument, "trajectory weights are for " + std::to_string(w.n_vertices()) +
                                                 " vertices, the merged mesh has " + std::to_string(n));
  const size_t nf = w.feature_vertex.size();
  // Per-feature tangent deviations (offset blend) or tangents (absolute blend), and windows.
  std::vector<Vec3> fa(nf), fb(nf);
  std::vector<double> fs(nf, 0.0), fe(nf, 1.0);
  std::vector<char> seen(nf, 0);
  for (size_t f = 0; f < nf; ++f) {
    const int v = w.feature_vertex[f];
    const Vec3 d = v >= 0 ? Vec3(m.pos_b[static_cast<size_t>(v)] - m.pos_a[static_cast<size_t>(v)]) : Vec3::Zero();
    fa[f] = fb[f] = s.blend == TangentBlend::kOffset ? Vec3::Zero() : d;
  }
  for (size_t i = 0; i < s.features.size(); ++i) {
    const FeatureTrajectory& ft = s.features[i];
    const std::string path = "trajectories[" + std::to_string(i) + "]";
    if (ft.feature < 0 || static_cast<size_t>(ft.feature) >= nf || w.feature_vertex[static_cast<size_t>(ft.feature)] < 0)
      throw Error(ErrorCode::kInvalidTrajectory,
                  path + ".feature: feature " + std::to_string(ft.feature) + " is not in the merged mesh (" +
                      std::to_string(nf) + " features)");
    const auto f = static_cast<size_t>(ft.feature);
    if (seen[f])
      throw Error(ErrorCode::kInvalidTrajectory, path + ".feature: feature " + std::to_string(ft.feature) + " has two entries");
    seen[f] = 1;
    if (!(ft.start >= 0.0 && ft.end <= 1.0 && ft.start < ft.end))
      throw Error(ErrorCode::kInvalidTrajectory, path + ": window [" + std::to_string(ft.start) + ", " +
                                                     std::to_string(ft.end) + "] of feature " +
                                                     std::to_string(ft.feature) + " must satisfy 0 <= start < end <= 1");
    const auto v = static_cast<size_t>(w.feature_vertex[f]);
    const Vec3 d = m.pos_b[v] - m.pos_a[v];
    const Vec3 ta = ft.tangent_a.value_or(d), tb = ft.tangent_b.value_or(d);
    if (!ta.allFinite() || !tb.allFinite())
      throw Error(ErrorCode::kInvalidTrajectory, path + ": tangents of feature " + std::to_string(ft.feature) + " must be finite");
    fa[f] = s.blend == TangentBlend::kOffset ? Vec3(ta - d) : ta;
    fb[f] = s.blend == TangentBlend::kOffset ? Vec3(tb - d) : tb;
    fs[f] = ft.start;
    fe[f] = ft.end;
  }

  Trajectories t;
  t.easing = s.easing;
  t.p0 = m.pos_a;
  t.p3 = m.pos_b;
  t.p1.resize(n);
  t.p2.resize(n);
  t.start.resize(n);
  t.end.resize(n);
  for (size_t v = 0; v < n; ++v) {
    const Vec3 d = m.pos_b[v] - m.pos_a[v];
    const size_t b = w.offsets[v], e = w.offsets[v + 1];
    Vec3 ta, tb;
    double st = 0.0, en = 1.0;
    if (b == e) {
      ta = tb = d;
    } else {
      Vec3 sa = Vec3::Zero(), sb = Vec3::Zero();
      st = en = 0.0;
      for (size_t k = b; k < e; ++k) {
        const auto f = static_cast<size_t>(w.features[k]);
        const double wk = w.weights[k];
        sa += wk * fa[f];
        sb += wk * fb[f];
        st += wk * fs[f];
        en += wk * fe[f];
      }
      if (s.blend == TangentBlend::kOffset) {
        ta = d + sa;
        tb = d + sb;
      } else {
        ta = sa;
        tb = sb;
      }
    }
    t.p1[v] = m.pos_a[v] + ta / 3.0;
    t.p2[v] = m.pos_b[v] - tb / 3.0;
    // Blending rounds: snap to the ends (and to the windows the features share) so default
    // windows stay exactly [0, 1] and uniform timing stays uniform.
    st = std::clamp(st, 0.0, 1.0);
    en = std::clamp(en, 0.0, 1.0);
    if (st < 1e-12) st = 0.0;
    if (en > 1.0 - 1e-12) en = 1.0;
    t.start[v] = st;
    t.end[v] = en > st ? en : std::min(1.0, st + 1e-12);
  }
  return t;
}

Trajectories compute_trajectories(const MergedMesh& m, const TrajectorySettings& s, const WeightOptions& opt) {
  return compute_trajectories(m, compute_trajectory_weights(m, opt), s);
}

}  // namespace polymorph::morph
