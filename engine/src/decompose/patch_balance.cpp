// Patches whose area shares differ between the two meshes (see decompose.h).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "polymorph/decompose/decompose.h"

namespace polymorph {

namespace {

std::string percent(double share) {
  char buf[32];
  std::snprintf(buf, sizeof buf, share < 0.1 ? "%.1f%%" : "%.0f%%", 100.0 * share);
  return buf;
}

}  // namespace

std::vector<std::string> patch_area_warnings(const Decomposition& d, double ratio) {
  const size_t n = d.patches.size();
  if (n < 2) return {};
  std::vector<double> area_a(n, 0.0), area_b(n, 0.0);
  double total_a = 0, total_b = 0;
  for (size_t p = 0; p < n; ++p) {
    for (Face f : d.patches[p].faces_a) area_a[p] += d.mesh_a.face_area(f);
    for (Face f : d.patches[p].faces_b) area_b[p] += d.mesh_b.face_area(f);
    total_a += area_a[p];
    total_b += area_b[p];
  }
  if (!(total_a > 0) || !(total_b > 0)) return {};
  struct Off {
    size_t patch;
    double sa, sb, factor;
  };
  std::vector<Off> off;
  for (size_t p = 0; p < n; ++p) {
    const double sa = area_a[p] / total_a, sb = area_b[p] / total_b;
    if (std::max(sa, sb) < 0.01) continue;
    const double factor = std::min(sa, sb) > 0 ? std::max(sa, sb) / std::min(sa, sb) : 1e9;
    if (factor > ratio) off.push_back({p, sa, sb, factor});
  }
  if (off.empty()) return {};
  std::sort(off.begin(), off.end(), [](const Off& x, const Off& y) { return x.factor > y.factor; });
  std::string msg = off.size() == 1 ? "a patch covers shares of A's and B's areas that differ more than " + std::to_string(static_cast<int>(ratio)) + " times: "
                                    : std::to_string(off.size()) + " of " + std::to_string(n) +
                                          " patches cover shares of A's and B's areas that differ more than " + std::to_string(static_cast<int>(ratio)) + " times: ";
  for (size_t k = 0; k < off.size() && k < 3; ++k) {
    const Off& o = off[k];
    std::string corners;
    for (const PatchSide& s : d.patches[o.patch].sides) {
      const Chain& c = d.chains[static_cast<size_t>(s.chain)];
      if (!corners.empty()) corners += ", ";
      corners += std::to_string(s.reversed ? c.to : c.from);
    }
    char factor[32];
    std::snprintf(factor, sizeof factor, "%.1f", o.factor);
    msg += (k ? "; patch " : "patch ") + std::to_string(o.patch) + " (features " + corners + ") covers " + percent(o.sa) + " of A and " +
           percent(o.sb) + " of B (" + factor + "x)";
  }
  if (off.size() > 3) msg += "; and " + std::to_string(off.size() - 3) + " more";
  msg += off.size() == 1 ? ". The morph stretches it, and the merged mesh grows; features at corresponding places on A and B keep patches alike"
                         : ". The morph stretches them, and the merged mesh grows; features at corresponding places on A and B keep patches alike";
  return {msg};
}

}  // namespace polymorph
