#pragma once
// Pieces shared by genus-0 (net_completion.cpp) and genus-1 (torus_completion.cpp) net
// completion: feature triangulations as index triples, their closedness check, and planar
// graphs (Boyer-Myrvold test and face traversal).

#include <array>
#include <string>
#include <vector>

namespace polymorph::features::completion_detail {

using Tri = std::array<int, 3>;
using Pair = std::array<int, 2>;

inline Pair undirected(int i, int j) { return i < j ? Pair{i, j} : Pair{j, i}; }

/// True when `tris` is a closed oriented 2-manifold triangulation on `n` vertices of Euler
/// characteristic 2 - 2 genus, without repeated edges between the same two vertices beyond the
/// two triangles sharing it. Fills `why` otherwise.
bool is_closed_triangulation(const std::vector<Tri>& tris, int n, int genus, std::string* why);

/// Whether the graph on `n` vertices with these edges is planar.
bool planar(int n, const std::vector<Pair>& edges);

/// Faces of a planar graph's embedding (each a vertex cycle; orientation is Boost's).
std::vector<std::vector<int>> planar_faces(int n, const std::vector<Pair>& edges);

}  // namespace polymorph::features::completion_detail
