// Overlay of two triangulations of one polygon: synthetic pairs with every degenerate case the
// overlay handles explicitly, checked against brute-force counts.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "fixtures.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/overlay/predicates.h"

using namespace polymorph;
using overlay::orient2d;

namespace {

// The brute-force counts below use the unsnapped coordinates, so most cases run unsnapped.
const OverlayOptions kExact{0};

PatchMap polygon_map(int n, bool reverse_odd_sides = false) {
  PatchMap map;
  map.patch = 7;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    map.corners.emplace_back(std::cos(a), std::sin(a));
    PolygonSide s;
    s.chain = 10 + k;
    s.reversed = reverse_odd_sides && (k % 2 == 1);
    map.sides.push_back(s);
  }
  return map;
}

// The diamond (regular 4-gon) with exact corners, so grid points are exact dyadic numbers.
PatchMap diamond_map() {
  PatchMap map;
  map.patch = 3;
  map.corners = {Vec2(1, 0), Vec2(0, 1), Vec2(-1, 0), Vec2(0, -1)};
  for (int k = 0; k < 4; ++k) map.sides.push_back(PolygonSide{k, false, 0.0, 1.0});
  return map;
}

double side_start_t(const PolygonSide& s) { return s.reversed ? s.t1 : s.t0; }

// Chain parameter of position x in (0,1) along side s.
double t_at(const PolygonSide& s, double x) { return s.reversed ? s.t1 - x * (s.t1 - s.t0) : s.t0 + x * (s.t1 - s.t0); }

struct Builder {
  const PatchMap& map;
  MappedPatchSide side;

  // Boundary: corner k then the points at positions xs[k] (increasing, in (0,1)) on side k.
  Builder(const PatchMap& m, const std::vector<std::vector<double>>& xs) : map(m) {
    for (size_t k = 0; k < map.corners.size(); ++k) {
      add_boundary(static_cast<int>(k), side_start_t(map.sides[k]));
      for (double x : xs[k]) add_boundary(static_cast<int>(k), t_at(map.sides[k], x));
    }
  }
  void add_boundary(int k, double t) {
    const int id = static_cast<int>(side.uv.size());
    side.uv.push_back(side_point(map, k, t));
    side.boundary.push_back(id);
    side.boundary_side.push_back(k);
    side.boundary_chain_t.push_back(t);
  }
  int add_point(const Vec2& p) {
    side.uv.push_back(p);
    return static_cast<int>(side.uv.size() - 1);
  }
  // Fan from an interior centre.
  void fan(const Vec2& centre) {
    const int c = add_point(centre);
    const size_t nb = side.boundary.size();
    for (size_t k = 0; k < nb; ++k) side.triangles.push_back({c, side.boundary[k], side.boundary[(k + 1) % nb]});
  }
  // Splits the triangle strictly containing p; returns false when p is on an edge.
  bool insert(const Vec2& p) {
    for (size_t f = 0; f < side.triangles.size(); ++f) {
      auto t = side.triangles[f];
      const Vec2 &a = side.uv[static_cast<size_t>(t[0])], &b = side.uv[static_cast<size_t>(t[1])], &c = side.uv[static_cast<size_t>(t[2])];
      const int o0 = orient2d(a, b, p), o1 = orient2d(b, c, p), o2 = orient2d(c, a, p);
      if (o0 >= 0 && o1 >= 0 && o2 >= 0) {
        if (o0 == 0 || o1 == 0 || o2 == 0) return false;
        const int v = add_point(p);
        side.triangles[f] = {t[0], t[1], v};
        side.triangles.push_back({t[1], t[2], v});
        side.triangles.push_back({t[2], t[0], v});
        return true;
      }
    }
    return false;
  }
  bool is_boundary(int v) const {
    return std::find(side.boundary.begin(), side.boundary.end(), v) != side.boundary.end();
  }
  // Random edge flips that keep every triangle positive.
  void flips(std::mt19937& rng, int count) {
    for (int it = 0; it < count; ++it) {
      std::uniform_int_distribution<size_t> pick(0, side.triangles.size() - 1);
      const size_t f = pick(rng);
      const int k = static_cast<int>(rng() % 3);
      auto t1 = side.triangles[f];
      const int u = t1[static_cast<size_t>(k)], w = t1[static_cast<size_t>((k + 1) % 3)], x = t1[static_cast<size_t>((k + 2) % 3)];
      for (size_t g = 0; g < side.triangles.size(); ++g) {
        auto t2 = side.triangles[g];
        for (int j = 0; j < 3; ++j) {
          if (t2[static_cast<size_t>(j)] != w || t2[static_cast<size_t>((j + 1) % 3)] != u) continue;
          const int y = t2[static_cast<size_t>((j + 2) % 3)];
          if (is_boundary(x) && is_boundary(y)) continue;
          const Vec2 &U = side.uv[static_cast<size_t>(u)], &W = side.uv[static_cast<size_t>(w)], &X = side.uv[static_cast<size_t>(x)],
                     &Y = side.uv[static_cast<size_t>(y)];
          if (orient2d(U, Y, X) > 0 && orient2d(Y, W, X) > 0) {
            side.triangles[f] = {u, y, x};
            side.triangles[g] = {y, w, x};
          }
        }
      }
    }
  }
  MappedPatchSide done() {
    for (size_t i = 0; i < side.uv.size(); ++i) side.vertices.emplace_back(static_cast<int>(i));
    for (size_t f = 0; f < side.triangles.size(); ++f) side.faces.emplace_back(static_cast<int>(f));
    return side;
  }
};

// Axis-aligned grid (in the diamond's own coordinates u, v) with n cells per side; diagonal
// direction `flip`.
MappedPatchSide diamond_grid(const PatchMap& map, int n, bool flip) {
  auto at = [](double u, double v) { return Vec2(1 - u - v, u - v); };
  std::vector<std::vector<int>> id(static_cast<size_t>(n) + 1, std::vector<int>(static_cast<size_t>(n) + 1, -1));
  MappedPatchSide s;
  // Boundary loop CCW: side 0 (v = 0, u up), side 1 (u = 1, v up), side 2 (v = 1, u down), side 3 (u = 0, v down).
  auto add = [&](int i, int j, int side, double t) {
    id[static_cast<size_t>(i)][static_cast<size_t>(j)] = static_cast<int>(s.uv.size());
    s.uv.push_back(at(static_cast<double>(i) / n, static_cast<double>(j) / n));
    s.boundary.push_back(id[static_cast<size_t>(i)][static_cast<size_t>(j)]);
    s.boundary_side.push_back(side);
    s.boundary_chain_t.push_back(t);
  };
  for (int i = 0; i < n; ++i) add(i, 0, 0, static_cast<double>(i) / n);
  for (int j = 0; j < n; ++j) add(n, j, 1, static_cast<double>(j) / n);
  for (int i = n; i > 0; --i) add(i, n, 2, 1.0 - static_cast<double>(i) / n);
  for (int j = n; j > 0; --j) add(0, j, 3, 1.0 - static_cast<double>(j) / n);
  for (int i = 1; i < n; ++i)
    for (int j = 1; j < n; ++j) {
      id[static_cast<size_t>(i)][static_cast<size_t>(j)] = static_cast<int>(s.uv.size());
      s.uv.push_back(at(static_cast<double>(i) / n, static_cast<double>(j) / n));
    }
  // Orientation: (u, v) -> (1-u-v, u-v) has determinant -1*-1 - (-1*1) = 2 > 0.
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = id[static_cast<size_t>(i)][static_cast<size_t>(j)], b = id[static_cast<size_t>(i) + 1][static_cast<size_t>(j)];
      const int c = id[static_cast<size_t>(i) + 1][static_cast<size_t>(j) + 1], d = id[static_cast<size_t>(i)][static_cast<size_t>(j) + 1];
      if (flip) {
        s.triangles.push_back({a, b, d});
        s.triangles.push_back({b, c, d});
      } else {
        s.triangles.push_back({a, b, c});
        s.triangles.push_back({a, c, d});
      }
    }
  (void)map;
  for (size_t i = 0; i < s.uv.size(); ++i) s.vertices.emplace_back(static_cast<int>(i));
  for (size_t f = 0; f < s.triangles.size(); ++f) s.faces.emplace_back(static_cast<int>(f));
  return s;
}

// Interior edges (in two triangles): polygon-side edges are handled symbolically, their
// snapped points are not exactly collinear, so a floating-point brute force must skip them.
std::vector<std::array<int, 2>> interior_edges(const MappedPatchSide& s) {
  std::map<std::pair<int, int>, int> e;
  for (const auto& t : s.triangles)
    for (int k = 0; k < 3; ++k) {
      int a = t[static_cast<size_t>(k)], b = t[static_cast<size_t>((k + 1) % 3)];
      if (a > b) std::swap(a, b);
      ++e[{a, b}];
    }
  std::vector<std::array<int, 2>> out;
  for (auto [ab, n] : e)
    if (n == 2) out.push_back({ab.first, ab.second});
  return out;
}

bool strictly_inside_segment(const Vec2& a, const Vec2& b, const Vec2& p) {
  if (orient2d(a, b, p) != 0) return false;
  const int ax = a.x() != b.x() ? 0 : 1;
  return p[ax] > std::min(a[ax], b[ax]) && p[ax] < std::max(a[ax], b[ax]);
}

struct Brute {
  int crossings = 0, a_on_b = 0, b_on_a = 0, identical = 0;
};

Brute brute_force(const PatchMap& map) {
  Brute r;
  const auto ea = interior_edges(map.a), eb = interior_edges(map.b);
  for (const auto& x : ea)
    for (const auto& y : eb) {
      const Vec2 &a0 = map.a.uv[static_cast<size_t>(x[0])], &a1 = map.a.uv[static_cast<size_t>(x[1])];
      const Vec2 &b0 = map.b.uv[static_cast<size_t>(y[0])], &b1 = map.b.uv[static_cast<size_t>(y[1])];
      if (orient2d(a0, a1, b0) * orient2d(a0, a1, b1) < 0 && orient2d(b0, b1, a0) * orient2d(b0, b1, a1) < 0) ++r.crossings;
    }
  for (const auto& p : map.a.uv) {
    for (const auto& q : map.b.uv)
      if (p == q) ++r.identical;
    for (const auto& y : eb)
      if (strictly_inside_segment(map.b.uv[static_cast<size_t>(y[0])], map.b.uv[static_cast<size_t>(y[1])], p)) ++r.a_on_b;
  }
  for (const auto& p : map.b.uv)
    for (const auto& x : ea)
      if (strictly_inside_segment(map.a.uv[static_cast<size_t>(x[0])], map.a.uv[static_cast<size_t>(x[1])], p)) ++r.b_on_a;
  return r;
}

double polygon_area(const PatchMap& map) {
  double a = 0;
  for (size_t k = 0; k < map.corners.size(); ++k) {
    const Vec2& p = map.corners[k];
    const Vec2& q = map.corners[(k + 1) % map.corners.size()];
    a += 0.5 * (p.x() * q.y() - p.y() * q.x());
  }
  return a;
}

// Every property of a correct overlay that can be checked without trusting the overlay.
void check_overlay(const PatchMap& map, const PlanarOverlay& ov, bool check_orientation = true) {
  const Brute br = brute_force(map);
  EXPECT_EQ(ov.stats.crossings, br.crossings);
  int a_on_b = 0, b_on_a = 0, border_a_on_b = 0, border_b_on_a = 0;
  for (const auto& v : ov.vertices) {
    const bool border = v.side >= 0;
    if (v.origin == MergedOrigin::kVertexAOnEdgeB) ++(border ? border_a_on_b : a_on_b);
    if (v.origin == MergedOrigin::kVertexBOnEdgeA) ++(border ? border_b_on_a : b_on_a);
  }
  EXPECT_EQ(a_on_b, br.a_on_b);
  EXPECT_EQ(b_on_a, br.b_on_a);
  EXPECT_EQ(ov.stats.a_on_b_edges, a_on_b + border_a_on_b);
  EXPECT_EQ(ov.stats.b_on_a_edges, b_on_a + border_b_on_a);
  size_t shared_border = 0;
  for (const auto& v : ov.vertices) shared_border += (v.side >= 0 && v.a >= 0 && v.b >= 0) ? 1 : 0;
  EXPECT_EQ(static_cast<size_t>(border_a_on_b), map.a.boundary.size() - shared_border);
  EXPECT_EQ(static_cast<size_t>(border_b_on_a), map.b.boundary.size() - shared_border);
  EXPECT_EQ(ov.stats.identical_vertices, br.identical);
  const size_t expected_vertices = map.a.uv.size() + map.b.uv.size() - static_cast<size_t>(br.identical) + static_cast<size_t>(br.crossings);
  EXPECT_EQ(ov.vertices.size(), expected_vertices);

  // Every input vertex appears once.
  std::vector<int> seen_a(map.a.uv.size(), 0), seen_b(map.b.uv.size(), 0);
  for (const auto& v : ov.vertices) {
    if (v.a >= 0) ++seen_a[static_cast<size_t>(v.a)];
    if (v.b >= 0) ++seen_b[static_cast<size_t>(v.b)];
  }
  for (int c : seen_a) EXPECT_EQ(c, 1);
  for (int c : seen_b) EXPECT_EQ(c, 1);

  // Positive triangles covering the polygon exactly once: area sum, manifold edges, Euler = 1.
  double area = 0;
  int bad = 0;
  std::map<std::pair<int, int>, int> directed;
  std::vector<char> used(ov.vertices.size(), 0);
  for (const auto& t : ov.triangles) {
    const Vec2 &a = ov.vertices[static_cast<size_t>(t[0])].uv, &b = ov.vertices[static_cast<size_t>(t[1])].uv,
               &c = ov.vertices[static_cast<size_t>(t[2])].uv;
    if (orient2d(a, b, c) <= 0) ++bad;
    area += overlay::orient2d_value(a, b, c) / 2;
    for (int k = 0; k < 3; ++k) {
      ++directed[{t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]}];
      used[static_cast<size_t>(t[static_cast<size_t>(k)])] = 1;
    }
  }
  if (check_orientation) {
    EXPECT_EQ(bad, 0) << "inverted or zero-area overlay triangles";
  }
  EXPECT_NEAR(area, polygon_area(map), 1e-12 * polygon_area(map));
  size_t undirected = 0, border = 0;
  for (const auto& [e, n] : directed) {
    EXPECT_EQ(n, 1) << "directed edge used twice";
    if (!directed.count({e.second, e.first})) ++border;
    if (e.first < e.second || !directed.count({e.second, e.first})) ++undirected;
  }
  for (char u : used) EXPECT_TRUE(u);
  EXPECT_EQ(static_cast<long>(ov.vertices.size()) - static_cast<long>(undirected) + static_cast<long>(ov.triangles.size()), 1);
  EXPECT_EQ(border, map.a.boundary.size() + map.b.boundary.size() - [&] {
    size_t same = 0;
    for (const auto& v : ov.vertices) same += (v.side >= 0 && v.a >= 0 && v.b >= 0) ? 1 : 0;
    return same;
  }());

  // Barycentric locations reproduce the point on both inputs.
  for (const auto& v : ov.vertices) {
    ASSERT_GE(v.a_tri, 0);
    ASSERT_GE(v.b_tri, 0);
    const auto& ta = map.a.triangles[static_cast<size_t>(v.a_tri)];
    const auto& tb = map.b.triangles[static_cast<size_t>(v.b_tri)];
    Vec2 pa = Vec2::Zero(), pb = Vec2::Zero();
    for (int k = 0; k < 3; ++k) {
      pa += v.a_bary[k] * map.a.uv[static_cast<size_t>(ta[static_cast<size_t>(k)])];
      pb += v.b_bary[k] * map.b.uv[static_cast<size_t>(tb[static_cast<size_t>(k)])];
    }
    EXPECT_LT((pa - v.uv).norm(), 1e-12);
    EXPECT_LT((pb - v.uv).norm(), 1e-12);
    EXPECT_NEAR(v.a_bary.sum(), 1.0, 1e-12);
    EXPECT_GE(v.a_bary.minCoeff(), 0.0);
    EXPECT_GE(v.b_bary.minCoeff(), 0.0);
  }
}

Vec2 random_inside(const PatchMap& map, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  for (;;) {
    Vec2 p(u(rng), u(rng));
    bool in = true;
    for (size_t k = 0; k < map.corners.size() && in; ++k)
      if (orient2d(map.corners[k], map.corners[(k + 1) % map.corners.size()], p) <= 0 ||
          std::abs(overlay::orient2d_value(map.corners[k], map.corners[(k + 1) % map.corners.size()], p)) < 1e-3)
        in = false;
    if (in) return p;
  }
}

MappedPatchSide random_side(const PatchMap& map, const std::vector<std::vector<double>>& xs, std::mt19937& rng, int n_points,
                            const Vec2& centre) {
  Builder b(map, xs);
  b.fan(centre);
  for (int i = 0; i < n_points; ++i) b.insert(random_inside(map, rng));
  b.flips(rng, 3 * n_points);
  return b.done();
}

std::vector<std::vector<double>> random_sides(int n, std::mt19937& rng, int max_per_side, const std::vector<std::vector<double>>* share) {
  std::uniform_real_distribution<double> u(0.02, 0.98);
  std::vector<std::vector<double>> xs(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const int cnt = static_cast<int>(rng() % static_cast<unsigned>(max_per_side + 1));
    for (int i = 0; i < cnt; ++i) xs[static_cast<size_t>(k)].push_back(u(rng));
    if (share)  // take some of the other mesh's parameters exactly: identical border vertices
      for (double x : (*share)[static_cast<size_t>(k)])
        if (rng() % 2) xs[static_cast<size_t>(k)].push_back(x);
    std::sort(xs[static_cast<size_t>(k)].begin(), xs[static_cast<size_t>(k)].end());
    xs[static_cast<size_t>(k)].erase(std::unique(xs[static_cast<size_t>(k)].begin(), xs[static_cast<size_t>(k)].end()), xs[static_cast<size_t>(k)].end());
  }
  return xs;
}

}  // namespace

TEST(Predicates, OrientationIsExactNearCollinear) {
  const Vec2 p(0.5, 0.5), q(12, 12), r(24, 24);
  EXPECT_EQ(orient2d(p, q, r), 0);
  EXPECT_EQ(orient2d(p, q, Vec2(24, std::nextafter(24.0, 25.0))), 1);
  EXPECT_EQ(orient2d(p, q, Vec2(24, std::nextafter(24.0, 23.0))), -1);
  // Shewchuk's classic failure of the naive formula: points near (0.5, 0.5) on a line of slope 1.
  int wrong_naive = 0;
  for (int i = 0; i < 64; ++i) {
    const Vec2 x(0.5 + i * 0x1p-53, 0.5);
    const int exact = orient2d(x, q, r);
    // x is below the line y = x (right of q -> r) when its x grows: clockwise.
    EXPECT_EQ(exact, i == 0 ? 0 : -1) << i;
    const double naive = overlay::orient2d_value(x, q, r);
    if ((naive > 0) != (exact > 0)) ++wrong_naive;
  }
  (void)wrong_naive;
  EXPECT_EQ(orient2d(Vec2(0, 0), Vec2(1, 0), Vec2(0, 1)), 1);
  EXPECT_EQ(orient2d(Vec2(0, 0), Vec2(0, 1), Vec2(1, 0)), -1);
}

TEST(Overlay, IdenticalInputsGiveTheSameTriangulation) {
  for (int n : {3, 4, 6}) {
    std::mt19937 rng(static_cast<unsigned>(100 + n));
    PatchMap map = polygon_map(n, true);
    const auto xs = random_sides(n, rng, 4, nullptr);
    map.a = random_side(map, xs, rng, 25, Vec2(0.01, -0.02));
    map.b = map.a;
    const PlanarOverlay ov = overlay_patch(map, kExact);
    check_overlay(map, ov);
    EXPECT_EQ(ov.stats.crossings, 0);
    EXPECT_EQ(ov.vertices.size(), map.a.uv.size());
    std::set<std::array<int, 3>> want, got;
    auto canon = [](std::array<int, 3> t) {
      std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
      return t;
    };
    for (const auto& t : map.a.triangles) want.insert(canon(t));
    for (const auto& t : ov.triangles) got.insert(canon({ov.vertices[static_cast<size_t>(t[0])].a, ov.vertices[static_cast<size_t>(t[1])].a,
                                                          ov.vertices[static_cast<size_t>(t[2])].a}));
    EXPECT_EQ(want, got);
    for (const auto& v : ov.vertices) EXPECT_EQ(v.origin, MergedOrigin::kVertexAB);
  }
}

TEST(Overlay, RandomTriangulationsOfTrianglesSquaresAndHexagons) {
  for (int n : {3, 4, 6}) {
    for (unsigned seed = 0; seed < 25; ++seed) {
      std::mt19937 rng(seed * 31 + static_cast<unsigned>(n));
      PatchMap map = polygon_map(n, seed % 2 == 1);
      const auto xa = random_sides(n, rng, 4, nullptr);
      const auto xb = random_sides(n, rng, 4, &xa);
      map.a = random_side(map, xa, rng, 10 + static_cast<int>(seed), random_inside(map, rng));
      map.b = random_side(map, xb, rng, 5 + 2 * static_cast<int>(seed), random_inside(map, rng));
      SCOPED_TRACE("n=" + std::to_string(n) + " seed=" + std::to_string(seed));
      const PlanarOverlay ov = overlay_patch(map, kExact);
      check_overlay(map, ov);
      if (seed > 3) {
        EXPECT_GT(ov.stats.crossings, 0);
      }
    }
  }
}

TEST(Overlay, SnappedInputStaysValid) {
  for (unsigned seed = 0; seed < 10; ++seed) {
    std::mt19937 rng(seed + 1000);
    PatchMap map = polygon_map(5);
    const auto xa = random_sides(5, rng, 3, nullptr);
    const auto xb = random_sides(5, rng, 3, &xa);
    map.a = random_side(map, xa, rng, 30, random_inside(map, rng));
    map.b = random_side(map, xb, rng, 30, random_inside(map, rng));
    // A copy of A's interior points off by round-off: snapping makes them identical to A's.
    PatchMap noisy = map;
    noisy.b = map.a;
    for (size_t v = 0; v < noisy.b.uv.size(); ++v)
      if (std::find(noisy.b.boundary.begin(), noisy.b.boundary.end(), static_cast<int>(v)) == noisy.b.boundary.end())
        noisy.b.uv[v] += Vec2(1e-17 * static_cast<double>(v % 3), -1e-17 * static_cast<double>(v % 2));
    for (const PatchMap* m : {&map, &noisy}) {
      const PlanarOverlay ov = overlay_patch(*m);
      EXPECT_EQ(ov.stats.snap_bits, 32);
      double area = 0;
      for (const auto& t : ov.triangles) {
        const Vec2 &a = ov.vertices[static_cast<size_t>(t[0])].uv, &b = ov.vertices[static_cast<size_t>(t[1])].uv,
                   &c = ov.vertices[static_cast<size_t>(t[2])].uv;
        EXPECT_GT(orient2d(a, b, c), 0);
        area += overlay::orient2d_value(a, b, c) / 2;
      }
      EXPECT_NEAR(area, polygon_area(*m), 1e-9);  // the corners moved onto the grid
    }
    const PlanarOverlay ov = overlay_patch(noisy);
    EXPECT_EQ(ov.stats.crossings, 0);
    EXPECT_EQ(ov.vertices.size(), noisy.a.uv.size());
  }
}

TEST(Overlay, SameCentreIsOneVertex) {
  std::mt19937 rng(5);
  PatchMap map = polygon_map(5);
  const auto xa = random_sides(5, rng, 3, nullptr);
  const auto xb = random_sides(5, rng, 3, nullptr);
  Builder a(map, xa), b(map, xb);
  a.fan(Vec2(0, 0));
  b.fan(Vec2(0, 0));
  map.a = a.done();
  map.b = b.done();
  const PlanarOverlay ov = overlay_patch(map, kExact);
  check_overlay(map, ov);
  EXPECT_EQ(ov.stats.identical_vertices, 5 + 1);  // corners and the centre
  // All fan edges of both meshes meet at the centre: they overlap only when they share a direction.
}

TEST(Overlay, VertexOnEdgeAndCollinearOverlaps) {
  // Grids of 4 and 8 cells: every A grid line is a B grid line (collinear overlapping edges),
  // every A vertex is a B vertex, and B's vertices lie on A's edges; with the diagonals flipped
  // the diagonals cross.
  const PatchMap base = diamond_map();
  for (bool flip : {false, true}) {
    PatchMap map = base;
    map.a = diamond_grid(map, 4, false);
    map.b = diamond_grid(map, 8, flip);
    const PlanarOverlay ov = overlay_patch(map, kExact);
    SCOPED_TRACE(flip ? "flipped diagonals" : "parallel diagonals");
    check_overlay(map, ov);
    EXPECT_GT(ov.stats.overlapping_pieces, 0);
    EXPECT_GT(ov.stats.b_on_a_edges, 0);
    EXPECT_EQ(ov.stats.identical_vertices, 25);
    if (flip) {
      EXPECT_GT(ov.stats.crossings, 0);
    } else {
      EXPECT_EQ(ov.stats.crossings, 0);
    }
  }
  // Grids of 3 and 5 cells: borders interleave, no shared interior line.
  PatchMap map = base;
  map.a = diamond_grid(map, 3, false);
  map.b = diamond_grid(map, 5, true);
  check_overlay(map, overlay_patch(map, kExact));
}

TEST(Overlay, VertexExactlyOnAnEdgeOfTheOther) {
  PatchMap map = diamond_map();
  // A: the diagonal from corner 0 (1,0) to corner 2 (-1,0) splits the diamond.
  Builder a(map, {{}, {}, {}, {}});
  a.side.triangles = {{0, 1, 2}, {0, 2, 3}};
  map.a = a.done();
  // B: a fan around (0.25, 0), which lies exactly on A's diagonal, plus (-0.5, 0) on it too.
  Builder b(map, {{0.5}, {}, {}, {}});
  b.fan(Vec2(0.25, 0));
  ASSERT_TRUE(b.insert(Vec2(-0.5, 0.25)));
  map.b = b.done();
  const PlanarOverlay ov = overlay_patch(map, kExact);
  check_overlay(map, ov);
  EXPECT_EQ(ov.stats.b_on_a_edges, 2);  // the centre, and B's side point on A's border edge
  int on_edge = 0;
  for (const auto& v : ov.vertices) on_edge += (v.origin == MergedOrigin::kVertexBOnEdgeA && v.side < 0) ? 1 : 0;
  EXPECT_EQ(on_edge, 1);
  EXPECT_GT(ov.stats.overlapping_pieces, 0);  // B's fan edges along A's diagonal
}

TEST(Overlay, BoundaryParametersMergeByValue) {
  PatchMap map = polygon_map(3);
  Builder a(map, {{0.25, 0.5}, {0.3}, {}});
  Builder b(map, {{0.5, 0.75}, {}, {0.6}});
  a.fan(Vec2(0.05, 0.02));
  b.fan(Vec2(-0.03, 0.01));
  map.a = a.done();
  map.b = b.done();
  const PlanarOverlay ov = overlay_patch(map, kExact);
  check_overlay(map, ov);
  int on_border = 0, shared = 0;
  for (const auto& v : ov.vertices) {
    if (v.side < 0) continue;
    ++on_border;
    if (v.a >= 0 && v.b >= 0) ++shared;
  }
  EXPECT_EQ(on_border, 3 + 5);  // corners, A's 3, B's 3, one shared (0.5)
  EXPECT_EQ(shared, 3 + 1);
}

TEST(Overlay, RejectsBrokenInput) {
  PatchMap map = polygon_map(4);
  Builder a(map, {{}, {}, {}, {}});
  a.fan(Vec2(0, 0));
  map.a = a.done();
  map.b = map.a;
  PatchMap inverted = map;
  std::swap(inverted.b.triangles[0][0], inverted.b.triangles[0][1]);
  try {
    overlay_patch(inverted, kExact);
    FAIL() << "an inverted triangle was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kOverlayFailed);
    EXPECT_NE(std::string(e.what()).find("patch 7 mesh B"), std::string::npos) << e.what();
  }
  PatchMap off_side = map;
  off_side.a.uv[1] += Vec2(0.1, 0.1);
  EXPECT_THROW(overlay_patch(off_side, kExact), Error);
  PatchMap wrong_order = map;
  std::swap(wrong_order.a.boundary[1], wrong_order.a.boundary[2]);
  EXPECT_THROW(overlay_patch(wrong_order, kExact), Error);
}

TEST(Overlay, NearDegenerateSliversAndAlmostCollinearEdges) {
  // B's interior points sit within 1e-13 of A's edges (either side, or exactly on them), and
  // B repeats A's interior points moved by one ulp: slivers far below the mapping's accuracy.
  for (unsigned seed = 0; seed < 12; ++seed) {
    std::mt19937 rng(seed + 77);
    PatchMap map = polygon_map(4 + static_cast<int>(seed % 3));
    const int n = static_cast<int>(map.corners.size());
    const auto xa = random_sides(n, rng, 3, nullptr);
    map.a = random_side(map, xa, rng, 20, random_inside(map, rng));
    Builder b(map, random_sides(n, rng, 3, &xa));
    b.fan(random_inside(map, rng));
    std::uniform_real_distribution<double> u(0.1, 0.9);
    const auto edges = interior_edges(map.a);
    for (size_t k = 0; k < edges.size(); k += 2) {
      const Vec2& p = map.a.uv[static_cast<size_t>(edges[k][0])];
      const Vec2& q = map.a.uv[static_cast<size_t>(edges[k][1])];
      const Vec2 d = q - p;
      const Vec2 nrm = Vec2(-d.y(), d.x()).normalized();
      const double off = (k % 3 == 0) ? 0.0 : ((k % 3 == 1) ? 1e-13 : -1e-13);
      b.insert(p + u(rng) * d + off * nrm);
    }
    for (size_t v = 0; v < map.a.uv.size(); v += 3)
      if (std::find(map.a.boundary.begin(), map.a.boundary.end(), static_cast<int>(v)) == map.a.boundary.end())
        b.insert(Vec2(std::nextafter(map.a.uv[v].x(), 2.0), map.a.uv[v].y()));
    map.b = b.done();
    SCOPED_TRACE("seed=" + std::to_string(seed));
    // Unsnapped: the combinatorics are exact (brute-force counts), but cells one ulp wide
    // collapse when their constructed crossings are rounded, so 2D orientation is not checked.
    const PlanarOverlay exact = overlay_patch(map, kExact);
    check_overlay(map, exact, false);
    // The default (snapped) overlay merges the slivers and stays valid.
    const PlanarOverlay snapped = overlay_patch(map);
    EXPECT_LE(snapped.vertices.size(), exact.vertices.size());
    for (const auto& t : snapped.triangles)
      EXPECT_GT(orient2d(snapped.vertices[static_cast<size_t>(t[0])].uv, snapped.vertices[static_cast<size_t>(t[1])].uv,
                         snapped.vertices[static_cast<size_t>(t[2])].uv),
                0);
  }
}
