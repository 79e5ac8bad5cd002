#include "polymorph/morph/self_intersection.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "polymorph/core/error.h"

namespace polymorph::morph {
namespace {

struct Box {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void add(const Box& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  bool overlaps(const Box& b) const { return (lo.array() <= b.hi.array()).all() && (b.lo.array() <= hi.array()).all(); }
};

struct Node {
  Box box;
  int left = -1, right = -1;  // children, or -1 for a leaf
  int begin = 0, end = 0;     // leaf range into the face order
};

class Bvh {
 public:
  Bvh(const std::vector<Box>& boxes) : boxes_(boxes), order_(boxes.size()) {
    std::iota(order_.begin(), order_.end(), 0);
    centers_.resize(boxes.size());
    for (size_t i = 0; i < boxes.size(); ++i) centers_[i] = 0.5 * (boxes[i].lo + boxes[i].hi);
    if (!boxes.empty()) build(0, static_cast<int>(boxes.size()));
  }
  template <class F>
  void query(const Box& q, F&& visit) const {
    if (nodes_.empty()) return;
    std::vector<int> stack{0};
    while (!stack.empty()) {
      const Node& n = nodes_[static_cast<size_t>(stack.back())];
      stack.pop_back();
      if (!n.box.overlaps(q)) continue;
      if (n.left < 0) {
        for (int i = n.begin; i < n.end; ++i)
          if (boxes_[static_cast<size_t>(order_[static_cast<size_t>(i)])].overlaps(q)) visit(order_[static_cast<size_t>(i)]);
      } else {
        stack.push_back(n.left);
        stack.push_back(n.right);
      }
    }
  }

 private:
  int build(int begin, int end) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    Box box;
    for (int i = begin; i < end; ++i) box.add(boxes_[static_cast<size_t>(order_[static_cast<size_t>(i)])]);
    nodes_[static_cast<size_t>(id)].box = box;
    if (end - begin <= 4) {
      nodes_[static_cast<size_t>(id)].begin = begin;
      nodes_[static_cast<size_t>(id)].end = end;
      return id;
    }
    Eigen::Index axis;
    (box.hi - box.lo).maxCoeff(&axis);
    const int mid = (begin + end) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](int a, int b) { return centers_[static_cast<size_t>(a)][axis] < centers_[static_cast<size_t>(b)][axis]; });
    const int l = build(begin, mid);
    const int r = build(mid, end);
    nodes_[static_cast<size_t>(id)].left = l;
    nodes_[static_cast<size_t>(id)].right = r;
    return id;
  }
  const std::vector<Box>& boxes_;
  std::vector<int> order_;
  std::vector<Vec3> centers_;
  std::vector<Node> nodes_;
};

// Segment p->q against triangle (a, b, c) (Moller-Trumbore); writes the hit point.
bool segment_hits_triangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* hit) {
  const Vec3 d = q - p, e1 = b - a, e2 = c - a;
  const Vec3 h = d.cross(e2);
  const double det = e1.dot(h);
  const double scale = e1.norm() * e2.norm() * d.norm();
  if (std::abs(det) <= 1e-12 * scale) return false;  // parallel (coplanar contact is not counted)
  const double inv = 1.0 / det;
  const Vec3 s = p - a;
  const double u = inv * s.dot(h);
  if (u < 0.0 || u > 1.0) return false;
  const Vec3 qv = s.cross(e1);
  const double v = inv * d.dot(qv);
  if (v < 0.0 || u + v > 1.0) return false;
  const double t = inv * e2.dot(qv);
  if (t < 0.0 || t > 1.0) return false;
  *hit = p + t * d;
  return true;
}

bool triangles_intersect(const std::array<Vec3, 3>& t, const std::array<Vec3, 3>& s, Vec3* hit) {
  for (int k = 0; k < 3; ++k)
    if (segment_hits_triangle(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)], s[0], s[1], s[2], hit)) return true;
  for (int k = 0; k < 3; ++k)
    if (segment_hits_triangle(s[static_cast<size_t>(k)], s[static_cast<size_t>((k + 1) % 3)], t[0], t[1], t[2], hit)) return true;
  return false;
}

}  // namespace

SelfIntersectionResult find_self_intersections(const std::vector<Vec3>& pos, const std::vector<std::array<int, 3>>& faces,
                                               const SelfIntersectionOptions& opt) {
  SelfIntersectionResult res;
  std::vector<Box> boxes(faces.size());
  for (size_t f = 0; f < faces.size(); ++f)
    for (int v : faces[f]) {
      if (v < 0 || static_cast<size_t>(v) >= pos.size())
        throw Error(ErrorCode::kInvalidArgument, "self-intersection check: face " + std::to_string(f) + " uses vertex " + std::to_string(v));
      boxes[f].lo = boxes[f].lo.cwiseMin(pos[static_cast<size_t>(v)]);
      boxes[f].hi = boxes[f].hi.cwiseMax(pos[static_cast<size_t>(v)]);
    }
  const Bvh bvh(boxes);
  for (size_t f = 0; f < faces.size() && !res.truncated; ++f) {
    const auto& tf = faces[f];
    const std::array<Vec3, 3> a{pos[static_cast<size_t>(tf[0])], pos[static_cast<size_t>(tf[1])], pos[static_cast<size_t>(tf[2])]};
    bvh.query(boxes[f], [&](int g) {
      if (static_cast<size_t>(g) <= f || res.truncated) return;
      const auto& tg = faces[static_cast<size_t>(g)];
      for (int x : tf)
        for (int y : tg)
          if (x == y) return;  // adjacent
      const std::array<Vec3, 3> b{pos[static_cast<size_t>(tg[0])], pos[static_cast<size_t>(tg[1])], pos[static_cast<size_t>(tg[2])]};
      Vec3 hit;
      if (!triangles_intersect(a, b, &hit)) return;
      ++res.pairs;
      if (res.examples.size() < opt.max_examples) {
        res.examples.emplace_back(static_cast<int>(f), g);
        res.points.push_back(hit);
      }
      if (res.pairs >= opt.max_pairs) res.truncated = true;
    });
  }
  return res;
}

std::vector<SelfIntersectionResult> check_self_intersections(const Trajectories& tr, const std::vector<std::array<int, 3>>& faces,
                                                             int samples, const SelfIntersectionOptions& opt) {
  if (samples < 2) throw Error(ErrorCode::kInvalidArgument, "self-intersection check needs at least 2 sample times, got " + std::to_string(samples));
  std::vector<SelfIntersectionResult> out;
  for (int k = 0; k < samples; ++k) {
    const double time = static_cast<double>(k) / (samples - 1);
    auto r = find_self_intersections(tr.positions(time), faces, opt);
    r.time = time;
    out.push_back(std::move(r));
  }
  return out;
}

nlohmann::json self_intersections_json(const std::vector<SelfIntersectionResult>& results) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& r : results) {
    nlohmann::json ex = nlohmann::json::array();
    for (size_t i = 0; i < r.examples.size(); ++i)
      ex.push_back({{"faces", {r.examples[i].first, r.examples[i].second}},
                    {"point", {r.points[i].x(), r.points[i].y(), r.points[i].z()}}});
    arr.push_back({{"time", r.time}, {"intersecting_pairs", r.pairs}, {"truncated", r.truncated}, {"examples", ex}});
  }
  return arr;
}

}  // namespace polymorph::morph
