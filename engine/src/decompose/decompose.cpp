#include "polymorph/decompose/decompose.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "polymorph/features/net_graph.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/features/routing.h"
#include "polymorph/decompose/net_session.h"

namespace polymorph {

int mesh_genus(const SurfaceMesh& m) {
  const long chi = static_cast<long>(m.n_vertices()) - static_cast<long>(m.n_edges()) + static_cast<long>(m.n_faces());
  return static_cast<int>((2 - chi) / 2);
}

Decomposition decompose(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec) {
  return decompose(a, b, spec, spec.options);
}

Decomposition decompose(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                        const NetOptions& options) {
  NetSession nb(a, b, spec, options);
  nb.route_all();
  return nb.decomposition();
}

nlohmann::json summary_json(const Decomposition& d) {
  nlohmann::json j;
  j["patches"] = nlohmann::json::array();
  for (const Patch& p : d.patches) {
    nlohmann::json chains = nlohmann::json::array(), rev = nlohmann::json::array();
    for (const PatchSide& s : p.sides) {
      chains.push_back(s.chain);
      rev.push_back(s.reversed);
    }
    j["patches"].push_back({{"chains", chains}, {"reversed", rev}, {"faces_a", p.faces_a.size()}, {"faces_b", p.faces_b.size()}});
  }
  j["face_patch_a"] = d.face_patch_a;
  j["face_patch_b"] = d.face_patch_b;
  j["warnings"] = d.warnings;
  return j;
}

}  // namespace polymorph
