#pragma once
// Index-based halfedge mesh of triangles with typed handles and per-element attributes.
//
// Halfedges come in pairs: edge e owns halfedges 2e and 2e+1, so opposite(h) = h ^ 1.
// Faces are counter-clockwise seen from outside. A halfedge h of face f "owns the corner" of
// f at to_vertex(h): per-corner attributes (normal, UV, color) are stored per halfedge.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <typeinfo>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "polymorph/core/error.h"

namespace polymorph {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;

/// A thin typed index. Invalid handles have idx() == -1.
class Handle {
 public:
  constexpr Handle() = default;
  explicit constexpr Handle(int idx) : idx_(idx) {}
  constexpr int idx() const { return idx_; }
  constexpr bool is_valid() const { return idx_ >= 0; }
  constexpr auto operator<=>(const Handle&) const = default;

 protected:
  int idx_ = -1;
};

class Vertex : public Handle {
 public:
  using Handle::Handle;
  constexpr auto operator<=>(const Vertex&) const = default;
};
class Halfedge : public Handle {
 public:
  using Handle::Handle;
  constexpr auto operator<=>(const Halfedge&) const = default;
};
class Edge : public Handle {
 public:
  using Handle::Handle;
  constexpr auto operator<=>(const Edge&) const = default;
};
class Face : public Handle {
 public:
  using Handle::Handle;
  constexpr auto operator<=>(const Face&) const = default;
};

namespace detail {
class BasePropertyArray {
 public:
  explicit BasePropertyArray(std::string name) : name_(std::move(name)) {}
  virtual ~BasePropertyArray() = default;
  virtual void resize(size_t n) = 0;
  virtual std::unique_ptr<BasePropertyArray> clone() const = 0;
  virtual const std::type_info& type() const = 0;
  const std::string& name() const { return name_; }

 private:
  std::string name_;
};

template <class T>
class PropertyArray final : public BasePropertyArray {
 public:
  PropertyArray(std::string name, T def) : BasePropertyArray(std::move(name)), default_(std::move(def)) {}
  void resize(size_t n) override { data_.resize(n, default_); }
  std::unique_ptr<BasePropertyArray> clone() const override {
    return std::make_unique<PropertyArray<T>>(*this);
  }
  const std::type_info& type() const override { return typeid(T); }
  std::vector<T> data_;
  T default_;
};

/// A set of named arrays that all have the same length and grow together.
class PropertyContainer {
 public:
  PropertyContainer() = default;
  PropertyContainer(const PropertyContainer& o) { *this = o; }
  PropertyContainer& operator=(const PropertyContainer& o) {
    if (this == &o) return *this;
    arrays_.clear();
    for (const auto& a : o.arrays_) arrays_.push_back(a->clone());
    size_ = o.size_;
    return *this;
  }
  PropertyContainer(PropertyContainer&&) = default;
  PropertyContainer& operator=(PropertyContainer&&) = default;

  template <class T>
  std::vector<T>* add(const std::string& name, T def) {
    if (auto* existing = get<T>(name)) return existing;
    auto arr = std::make_unique<PropertyArray<T>>(name, std::move(def));
    arr->resize(size_);
    auto* data = &arr->data_;
    arrays_.push_back(std::move(arr));
    return data;
  }
  template <class T>
  std::vector<T>* get(const std::string& name) const {
    for (const auto& a : arrays_)
      if (a->name() == name && a->type() == typeid(T))
        return &static_cast<PropertyArray<T>*>(a.get())->data_;
    return nullptr;
  }
  void remove(const std::string& name) {
    std::erase_if(arrays_, [&](const auto& a) { return a->name() == name; });
  }
  void resize(size_t n) {
    size_ = n;
    for (auto& a : arrays_) a->resize(n);
  }
  size_t size() const { return size_; }

 private:
  std::vector<std::unique_ptr<BasePropertyArray>> arrays_;
  size_t size_ = 0;
};
}  // namespace detail

/// A typed view of a per-element attribute array; stays valid while the mesh grows.
template <class H, class T>
class Property {
 public:
  Property() = default;
  explicit Property(std::vector<T>* data) : data_(data) {}
  T& operator[](H h) { return (*data_)[static_cast<size_t>(h.idx())]; }
  const T& operator[](H h) const { return (*data_)[static_cast<size_t>(h.idx())]; }
  bool is_valid() const { return data_ != nullptr; }
  std::vector<T>& vector() { return *data_; }
  const std::vector<T>& vector() const { return *data_; }

 private:
  std::vector<T>* data_ = nullptr;
};
template <class T> using VertexProperty = Property<Vertex, T>;
template <class T> using HalfedgeProperty = Property<Halfedge, T>;
template <class T> using EdgeProperty = Property<Edge, T>;
template <class T> using FaceProperty = Property<Face, T>;

/// Closed or open oriented 2-manifold triangle mesh.
class SurfaceMesh {
 public:
  SurfaceMesh() = default;

  /// Builds a mesh from an indexed triangle list (#F by 3 vertex ids into `positions`).
  /// \throw Error kIndexOutOfRange, kDegenerateFace (repeated vertex in a face),
  ///        kNonManifoldEdge, kInconsistentOrientation, kNonManifoldVertex naming the face/vertex.
  static SurfaceMesh from_triangles(const std::vector<Vec3>& positions,
                                    const std::vector<std::array<int, 3>>& triangles);

  // --- sizes and iteration ---
  size_t n_vertices() const { return pos_.size(); }
  size_t n_halfedges() const { return he_to_.size(); }
  size_t n_edges() const { return he_to_.size() / 2; }
  size_t n_faces() const { return f_he_.size(); }
  bool empty() const { return n_faces() == 0; }

  // --- connectivity ---
  Vertex to_vertex(Halfedge h) const { return he_to_[idx(h)]; }
  Vertex from_vertex(Halfedge h) const { return to_vertex(opposite(h)); }
  Halfedge next(Halfedge h) const { return he_next_[idx(h)]; }
  Halfedge prev(Halfedge h) const { return he_prev_[idx(h)]; }
  static Halfedge opposite(Halfedge h) { return Halfedge(h.idx() ^ 1); }
  static Edge edge(Halfedge h) { return Edge(h.idx() >> 1); }
  static Halfedge halfedge(Edge e, int i) { return Halfedge((e.idx() << 1) + i); }
  Face face(Halfedge h) const { return he_face_[idx(h)]; }
  /// An outgoing halfedge of v; for a boundary vertex the one on the boundary (face invalid).
  Halfedge halfedge(Vertex v) const { return v_out_[idx(v)]; }
  Halfedge halfedge(Face f) const { return f_he_[idx(f)]; }
  bool is_boundary(Halfedge h) const { return !face(h).is_valid(); }
  bool is_boundary(Edge e) const {
    return is_boundary(halfedge(e, 0)) || is_boundary(halfedge(e, 1));
  }
  bool is_boundary(Vertex v) const {
    Halfedge h = halfedge(v);
    return !h.is_valid() || is_boundary(h);
  }
  bool is_isolated(Vertex v) const { return !halfedge(v).is_valid(); }
  /// Next outgoing halfedge counter-clockwise around from_vertex(h) (seen from outside).
  /// Invalid when h's face is a boundary (h is the last one around a boundary vertex).
  Halfedge ccw_rotated(Halfedge h) const {
    Halfedge p = prev(h);
    return is_boundary(h) ? Halfedge() : opposite(p);
  }
  /// Next outgoing halfedge clockwise around from_vertex(h).
  Halfedge cw_rotated(Halfedge h) const {
    Halfedge o = opposite(h);
    return is_boundary(o) ? Halfedge() : next(o);
  }
  /// Halfedge from `a` to `b`, or invalid when they are not adjacent.
  Halfedge find_halfedge(Vertex a, Vertex b) const;
  Edge find_edge(Vertex a, Vertex b) const {
    Halfedge h = find_halfedge(a, b);
    return h.is_valid() ? edge(h) : Edge();
  }
  /// Outgoing halfedges of v in counter-clockwise order, starting with halfedge(v).
  std::vector<Halfedge> outgoing(Vertex v) const;
  /// Neighbour vertices of v in counter-clockwise order.
  std::vector<Vertex> neighbors(Vertex v) const;
  size_t valence(Vertex v) const { return outgoing(v).size(); }
  /// The three vertices of f in counter-clockwise order, starting at to_vertex(halfedge(f)).
  std::array<Vertex, 3> vertices(Face f) const;
  /// The three halfedges of f, starting at halfedge(f).
  std::array<Halfedge, 3> halfedges(Face f) const;

  // --- geometry ---
  Vec3& position(Vertex v) { return pos_[idx(v)]; }
  const Vec3& position(Vertex v) const { return pos_[idx(v)]; }
  std::vector<Vec3>& positions() { return pos_; }
  const std::vector<Vec3>& positions() const { return pos_; }
  double edge_length(Edge e) const;
  double face_area(Face f) const;
  Vec3 face_normal(Face f) const;  ///< unit normal (zero for a degenerate face)
  double surface_area() const;

  // --- growth and local refinement ---
  Vertex add_vertex(const Vec3& p);
  /// Splits edge e at from + t (to - from) of halfedge(e, 0); both incident triangles are split.
  /// Per-corner attributes (normals, UVs, colors) are interpolated. Returns the new vertex m.
  /// Afterwards halfedge(e, 0) runs from its old from_vertex to m, and
  /// find_halfedge(m, old to_vertex) is the other half. Old halfedge/edge/face ids stay valid
  /// (the faces shrink); new elements get the next ids.
  Vertex split_edge(Edge e, double t);
  /// Inserts a vertex inside f at barycentric `bary` (w.r.t. vertices(f)), making 3 triangles;
  /// f keeps the corner sequence (v0, v1, m), the two new faces are (v1, v2, m) and (v2, v0, m).
  Vertex split_face(Face f, const Vec3& bary);

  // --- per-corner attributes (optional; stored on the halfedge that points to the corner) ---
  // Enable with enable_corner_*(); values are indexed by halfedge: corner_uvs()[h.idx()].
  bool has_corner_normals() const { return normals_on_; }
  bool has_corner_uvs() const { return uvs_on_; }
  bool has_corner_colors() const { return colors_on_; }
  void enable_corner_normals() { normals_on_ = true; corner_normal_.resize(n_halfedges(), Vec3::Zero()); }
  void enable_corner_uvs() { uvs_on_ = true; corner_uv_.resize(n_halfedges(), Vec2::Zero()); }
  void enable_corner_colors() { colors_on_ = true; corner_color_.resize(n_halfedges(), Vec4::Ones()); }
  std::vector<Vec3>& corner_normals() { return corner_normal_; }
  std::vector<Vec2>& corner_uvs() { return corner_uv_; }
  std::vector<Vec4>& corner_colors() { return corner_color_; }
  const std::vector<Vec3>& corner_normals() const { return corner_normal_; }
  const std::vector<Vec2>& corner_uvs() const { return corner_uv_; }
  const std::vector<Vec4>& corner_colors() const { return corner_color_; }

  // --- generic attributes that follow the mesh when it grows (default value for new elements) ---
  template <class T>
  VertexProperty<T> add_vertex_property(const std::string& name, T def = T()) {
    return VertexProperty<T>(vertex_props_.add<T>(name, std::move(def)));
  }
  template <class T>
  VertexProperty<T> get_vertex_property(const std::string& name) const {
    return VertexProperty<T>(vertex_props_.get<T>(name));
  }
  template <class T>
  HalfedgeProperty<T> add_halfedge_property(const std::string& name, T def = T()) {
    return HalfedgeProperty<T>(halfedge_props_.add<T>(name, std::move(def)));
  }
  template <class T>
  HalfedgeProperty<T> get_halfedge_property(const std::string& name) const {
    return HalfedgeProperty<T>(halfedge_props_.get<T>(name));
  }
  template <class T>
  EdgeProperty<T> add_edge_property(const std::string& name, T def = T()) {
    return EdgeProperty<T>(edge_props_.add<T>(name, std::move(def)));
  }
  template <class T>
  EdgeProperty<T> get_edge_property(const std::string& name) const {
    return EdgeProperty<T>(edge_props_.get<T>(name));
  }
  template <class T>
  FaceProperty<T> add_face_property(const std::string& name, T def = T()) {
    return FaceProperty<T>(face_props_.add<T>(name, std::move(def)));
  }
  template <class T>
  FaceProperty<T> get_face_property(const std::string& name) const {
    return FaceProperty<T>(face_props_.get<T>(name));
  }
  void remove_vertex_property(const std::string& n) { vertex_props_.remove(n); }
  void remove_halfedge_property(const std::string& n) { halfedge_props_.remove(n); }
  void remove_edge_property(const std::string& n) { edge_props_.remove(n); }
  void remove_face_property(const std::string& n) { face_props_.remove(n); }

  /// Checks every connectivity invariant (for tests); throws kInternal naming the first broken one.
  void check_integrity() const;

 private:
  static size_t idx(Handle h) { return static_cast<size_t>(h.idx()); }
  Halfedge new_edge(Vertex a, Vertex b);  // returns a->b
  Face new_face();
  void link_face(Face f, Halfedge h0, Halfedge h1, Halfedge h2);
  void grow_halfedges();
  // Steps of from_triangles once every face is linked.
  void link_boundary();            // boundary next/prev and outgoing halfedges
  void check_vertex_fans() const;  // \throw kNonManifoldVertex for a pinched vertex

  // Connectivity and built-in geometry.
  std::vector<Vec3> pos_;
  std::vector<Halfedge> v_out_;
  std::vector<Vertex> he_to_;
  std::vector<Halfedge> he_next_, he_prev_;
  std::vector<Face> he_face_;
  std::vector<Halfedge> f_he_;
  // Optional per-corner attributes (empty when absent, else n_halfedges() long).
  std::vector<Vec3> corner_normal_;
  std::vector<Vec2> corner_uv_;
  std::vector<Vec4> corner_color_;
  bool normals_on_ = false, uvs_on_ = false, colors_on_ = false;
  // User attributes.
  detail::PropertyContainer vertex_props_, halfedge_props_, edge_props_, face_props_;
};

}  // namespace polymorph
