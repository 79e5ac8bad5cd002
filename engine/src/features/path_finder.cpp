#include "polymorph/features/path_finder.h"

#include <algorithm>
#include <limits>
#include <queue>

#include <nlohmann/json.hpp>

namespace polymorph {

PathFinder::PathFinder(const SurfaceMesh& mesh) : pos_(mesh.positions()) {
  const size_t nv = mesh.n_vertices();
  offset_.assign(nv + 1, 0);
  for (size_t h = 0; h < mesh.n_halfedges(); ++h)
    ++offset_[static_cast<size_t>(mesh.from_vertex(Halfedge(static_cast<int>(h))).idx()) + 1];
  for (size_t i = 0; i < nv; ++i) offset_[i + 1] += offset_[i];
  adj_.resize(mesh.n_halfedges());
  weight_.resize(mesh.n_halfedges());
  std::vector<int> fill(offset_.begin(), offset_.end() - 1);
  for (size_t h = 0; h < mesh.n_halfedges(); ++h) {
    const Halfedge he(static_cast<int>(h));
    const int a = mesh.from_vertex(he).idx(), b = mesh.to_vertex(he).idx();
    const size_t slot = static_cast<size_t>(fill[static_cast<size_t>(a)]++);
    adj_[slot] = b;
    weight_[slot] = (pos_[static_cast<size_t>(a)] - pos_[static_cast<size_t>(b)]).norm();
  }
  dist_.resize(nv);
  parent_.resize(nv);
  stamp_.assign(nv, 0);
  closed_.assign(nv, 0);
}

PathResult PathFinder::shortest_path(int from, int to, const std::vector<std::uint8_t>* blocked) const {
  const int nv = static_cast<int>(pos_.size());
  for (int id : {from, to})
    if (id < 0 || id >= nv)
      throw Error(ErrorCode::kIndexOutOfRange,
                  "vertex " + std::to_string(id) + " is out of range (the mesh has " + std::to_string(nv) + " vertices)",
                  {{"vertex", id}});
  std::lock_guard<std::mutex> lock(mutex_);
  PathResult res;
  if (from == to) {
    res.vertices = {Vertex(from)};
    return res;
  }
  if (++query_ == 0) {  // stamp wrapped: reset
    std::fill(stamp_.begin(), stamp_.end(), 0);
    std::fill(closed_.begin(), closed_.end(), 0);
    query_ = 1;
  }
  const std::uint32_t q = query_;
  const Vec3 goal = pos_[static_cast<size_t>(to)];
  auto h = [&](int v) { return (pos_[static_cast<size_t>(v)] - goal).norm(); };
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  auto seen = [&](int v) { return stamp_[static_cast<size_t>(v)] == q; };
  stamp_[static_cast<size_t>(from)] = q;
  dist_[static_cast<size_t>(from)] = 0;
  parent_[static_cast<size_t>(from)] = -1;
  open.push({h(from), from});
  bool reached = false;
  while (!open.empty()) {
    const auto [f, v] = open.top();
    open.pop();
    const size_t vi = static_cast<size_t>(v);
    if (closed_[vi] == q) continue;
    closed_[vi] = q;
    if (v == to) {
      reached = true;
      break;
    }
    const double dv = dist_[vi];
    for (int k = offset_[vi]; k < offset_[vi + 1]; ++k) {
      const int w = adj_[static_cast<size_t>(k)];
      const size_t wi = static_cast<size_t>(w);
      if (blocked && w != to && (*blocked)[wi]) continue;
      if (closed_[wi] == q) continue;
      const double nd = dv + weight_[static_cast<size_t>(k)];
      if (!seen(w) || nd < dist_[wi]) {
        stamp_[wi] = q;
        dist_[wi] = nd;
        parent_[wi] = v;
        open.push({nd + h(w), w});
      }
    }
  }
  if (!reached) return res;
  res.length = dist_[static_cast<size_t>(to)];
  for (int v = to; v != -1; v = parent_[static_cast<size_t>(v)]) res.vertices.push_back(Vertex(v));
  std::reverse(res.vertices.begin(), res.vertices.end());
  return res;
}

}  // namespace polymorph
