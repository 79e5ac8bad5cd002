// Alignment of the chain parameters of A and B before mapping: a chain vertex of A and one of B
// with nearby parameters get one common parameter, so that they are one point on the polygon
// side in both patches beside the chain (the overlay merges border vertices by parameter).

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "polymorph/param/align.h"
#include "polymorph/param/map_patches.h"

namespace polymorph {
namespace {

/// Mean gap to the neighbouring parameters of path vertex i.
double spacing(const std::vector<double>& t, size_t i) {
  return 0.5 * (t[i + 1] - t[i - 1]);
}

/// Re-spreads the parameters strictly between two anchors (indices lo < hi, whose new values
/// are already in `out`) proportionally to their old values. \return false when rounding would
/// not keep them strictly increasing.
bool respread(const std::vector<double>& old, std::vector<double>& out, size_t lo, size_t hi) {
  const double o0 = old[lo], o1 = old[hi], n0 = out[lo], n1 = out[hi];
  for (size_t i = lo + 1; i < hi; ++i) out[i] = n0 + (old[i] - o0) / (o1 - o0) * (n1 - n0);
  for (size_t i = lo; i < hi; ++i)
    if (!(out[i] < out[i + 1])) return false;
  return true;
}

}  // namespace

ChainAlignStats align_chain_parameters(MappingPlan& plan, const AlignOptions& opt) {
  ChainAlignStats st;
  if (opt.method == AlignMethod::kNone || !(opt.rho_chain > 0)) return st;
  for (ChainParam& cp : plan.chains) {
    const size_t nk = cp.knots.size();
    if (nk < 2 || cp.knot_index_a.size() != nk || cp.knot_index_b.size() != nk) continue;
    st.vertices_a += static_cast<int>(cp.t_a.size()) - static_cast<int>(nk);
    st.vertices_b += static_cast<int>(cp.t_b.size()) - static_cast<int>(nk);
    std::vector<double> ta = cp.t_a, tb = cp.t_b;
    int matched = 0;
    bool ok = true;
    for (size_t k = 0; k + 1 < nk && ok; ++k) {
      const size_t i0 = static_cast<size_t>(cp.knot_index_a[k]), i1 = static_cast<size_t>(cp.knot_index_a[k + 1]);
      const size_t j0 = static_cast<size_t>(cp.knot_index_b[k]), j1 = static_cast<size_t>(cp.knot_index_b[k + 1]);
      // Candidate pairs (path vertex of A, of B) inside this knot gap, closest first; merged
      // greedily while the pairs stay in the same order along the chain on both meshes.
      std::vector<std::tuple<double, size_t, size_t>> cand;
      for (size_t i = i0 + 1, j = j0 + 1; i < i1; ++i) {
        while (j < j1 && cp.t_b[j] < cp.t_a[i]) ++j;
        for (size_t jj : {j - 1, j})
          if (jj > j0 && jj < j1) {
            const double d = std::abs(cp.t_a[i] - cp.t_b[jj]);
            if (d < opt.rho_chain * std::min(spacing(cp.t_a, i), spacing(cp.t_b, jj))) cand.emplace_back(d, i, jj);
          }
      }
      std::sort(cand.begin(), cand.end());
      std::map<size_t, size_t> pairs;  // A index -> B index
      for (const auto& [d, i, j] : cand) {
        auto next = pairs.lower_bound(i);
        if (next != pairs.end() && (next->first == i || next->second <= j)) continue;
        if (next != pairs.begin() && std::prev(next)->second >= j) continue;
        pairs.emplace(i, j);
      }
      // Common parameter: the mean of the two; the others are re-spread between the anchors.
      size_t pa = i0, pb = j0;
      for (const auto& [i, j] : pairs) {
        const double t = 0.5 * (cp.t_a[i] + cp.t_b[j]);
        ta[i] = t;
        tb[j] = t;
        ok = ok && respread(cp.t_a, ta, pa, i) && respread(cp.t_b, tb, pb, j);
        pa = i;
        pb = j;
      }
      ok = ok && respread(cp.t_a, ta, pa, i1) && respread(cp.t_b, tb, pb, j1);
      matched += static_cast<int>(pairs.size());
    }
    if (!ok) continue;  // rounding broke the order: this chain keeps its parameters
    cp.t_a = std::move(ta);
    cp.t_b = std::move(tb);
    st.matched += matched;
  }
  return st;
}

}  // namespace polymorph
