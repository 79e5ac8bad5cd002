#include "polymorph/decompose/decompose.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "polymorph/features/net_graph.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/features/routing.h"
#include "polymorph/decompose/net_session.h"
#include "polymorph/features/net_completion.h"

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
  if (options.complete_net) {
    // Complete the net, route it; when an added chain cannot be routed on one of the meshes,
    // forbid that pair and complete again (its quad gets the other diagonal).
    NetOptions o = options;
    o.complete_net = false;
    std::vector<std::array<int, 2>> forbidden;
    for (int attempt = 0;; ++attempt) {
      const FeatureSpec full = features::complete_feature_spec(a, b, spec, forbidden);
      try {
        Decomposition d = decompose(a, b, full, o);
        for (size_t i = 0; i < d.chains.size() && i < full.chains.size(); ++i)
          d.chains[i].added = full.chains[i].origin.rfind("added", 0) == 0;
        return d;
      } catch (const Error& e) {
        const auto& det = e.details();
        const bool retry = attempt < 8 && e.code() == ErrorCode::kRoutingFailed && det.contains("chain") &&
                           det["chain"].is_number_integer() &&
                           det["chain"].get<int>() >= static_cast<int>(spec.chains.size()) &&
                           det["chain"].get<size_t>() < full.chains.size();
        if (!retry) throw;
        const ChainSpec& bad = full.chains[det["chain"].get<size_t>()];
        forbidden.push_back({bad.from, bad.to});
      }
    }
  }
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
  j["chains"] = nlohmann::json::array();
  for (const Chain& c : d.chains)
    j["chains"].push_back({{"from", c.from}, {"to", c.to}, {"added", c.added},
                           {"vertices_a", c.path_a.size()}, {"vertices_b", c.path_b.size()}});
  j["face_patch_a"] = d.face_patch_a;
  j["face_patch_b"] = d.face_patch_b;
  j["warnings"] = d.warnings;
  return j;
}

}  // namespace polymorph
