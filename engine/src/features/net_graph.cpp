#include "polymorph/features/net_graph.h"

#include <algorithm>
#include <numeric>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boyer_myrvold_planar_test.hpp>
#include <boost/graph/graph_traits.hpp>
#include <boost/property_map/property_map.hpp>

namespace polymorph {

std::vector<int> NetGraph::degrees() const {
  std::vector<int> d(static_cast<size_t>(n_features), 0);
  for (auto [a, b] : chains) {
    ++d[static_cast<size_t>(a)];
    ++d[static_cast<size_t>(b)];
  }
  return d;
}

std::vector<int> NetGraph::components(int* count) const {
  std::vector<int> parent(static_cast<size_t>(n_features));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x) x = parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    return x;
  };
  for (auto [a, b] : chains) parent[static_cast<size_t>(find(a))] = find(b);
  std::vector<int> id(static_cast<size_t>(n_features), -1), comp(static_cast<size_t>(n_features));
  int n = 0;
  for (int v = 0; v < n_features; ++v) {
    const int r = find(v);
    if (id[static_cast<size_t>(r)] < 0) id[static_cast<size_t>(r)] = n++;
    comp[static_cast<size_t>(v)] = id[static_cast<size_t>(r)];
  }
  if (count) *count = n;
  return comp;
}

bool NetGraph::is_three_connected() const {
  if (n_features < 4) return false;
  const size_t n = static_cast<size_t>(n_features);
  std::vector<std::vector<int>> adj(n);
  for (auto [a, b] : chains) {
    adj[static_cast<size_t>(a)].push_back(b);
    adj[static_cast<size_t>(b)].push_back(a);
  }
  // Connected after removing every pair {x, y}: O(V^2 (V + E)), fine for nets of a few hundred.
  std::vector<int> seen(n, -1);
  int stamp = 0;
  for (int x = 0; x < n_features; ++x)
    for (int y = x; y < n_features; ++y) {
      ++stamp;
      int start = 0;
      while (start == x || start == y) ++start;
      std::vector<int> stack{start};
      seen[static_cast<size_t>(start)] = stamp;
      int reached = 1;
      while (!stack.empty()) {
        const int v = stack.back();
        stack.pop_back();
        for (int w : adj[static_cast<size_t>(v)])
          if (w != x && w != y && seen[static_cast<size_t>(w)] != stamp) {
            seen[static_cast<size_t>(w)] = stamp;
            ++reached;
            stack.push_back(w);
          }
      }
      if (reached != n_features - (x == y ? 1 : 2)) return false;
    }
  return true;
}

std::optional<Rotation> NetGraph::planar_rotation() const {
  using Graph = boost::adjacency_list<boost::vecS, boost::vecS, boost::undirectedS,
                                      boost::property<boost::vertex_index_t, int>,
                                      boost::property<boost::edge_index_t, int>>;
  Graph g(static_cast<size_t>(n_features));
  for (size_t c = 0; c < chains.size(); ++c)
    boost::add_edge(static_cast<size_t>(chains[c].first), static_cast<size_t>(chains[c].second),
                    static_cast<int>(c), g);
  using EdgeD = boost::graph_traits<Graph>::edge_descriptor;
  std::vector<std::vector<EdgeD>> emb(static_cast<size_t>(n_features));
  auto emb_map = boost::make_iterator_property_map(emb.begin(), boost::get(boost::vertex_index, g));
  if (!boost::boyer_myrvold_planarity_test(boost::boyer_myrvold_params::graph = g,
                                           boost::boyer_myrvold_params::embedding = emb_map))
    return std::nullopt;
  auto eidx = boost::get(boost::edge_index, g);
  Rotation rot(static_cast<size_t>(n_features));
  for (int v = 0; v < n_features; ++v)
    for (const EdgeD& e : emb[static_cast<size_t>(v)]) {
      const int c = boost::get(eidx, e);
      rot[static_cast<size_t>(v)].push_back(dart_of(c, chains[static_cast<size_t>(c)].first != v));
    }
  return rot;
}

std::vector<std::vector<int>> NetGraph::faces(const Rotation& rot) const {
  // Position of every dart in its tail's rotation.
  std::vector<std::pair<int, int>> where(chains.size() * 2, {-1, -1});
  for (size_t v = 0; v < rot.size(); ++v)
    for (size_t k = 0; k < rot[v].size(); ++k) where[static_cast<size_t>(rot[v][k])] = {static_cast<int>(v), static_cast<int>(k)};
  std::vector<char> used(chains.size() * 2, 0);
  std::vector<std::vector<int>> out;
  for (size_t d0 = 0; d0 < used.size(); ++d0) {
    if (used[d0] || where[d0].first < 0 || where[d0 ^ 1].first < 0) continue;
    std::vector<int> face;
    int d = static_cast<int>(d0);
    while (!used[static_cast<size_t>(d)]) {
      used[static_cast<size_t>(d)] = 1;
      face.push_back(d);
      const int r = d ^ 1;  // leaves the head of d
      const auto [v, k] = where[static_cast<size_t>(r)];
      const auto& rv = rot[static_cast<size_t>(v)];
      d = rv[(static_cast<size_t>(k) + rv.size() - 1) % rv.size()];
    }
    out.push_back(std::move(face));
  }
  return out;
}

Rotation mirrored(const Rotation& rot) {
  Rotation r = rot;
  for (auto& v : r) std::reverse(v.begin(), v.end());
  return r;
}

}  // namespace polymorph
