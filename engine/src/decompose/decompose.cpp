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

namespace {

/// Genus-1 completion that cuts the handle first (features::complete_torus_net), then routes the
/// rest of the net inside the cut disk; an added chain that cannot be routed is forbidden and the
/// net completed again.
Decomposition decompose_torus(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec, const NetOptions& o) {
  const std::vector<Vertex> fa = resolve_features(spec, a, 'a');
  const std::vector<Vertex> fb = resolve_features(spec, b, 'b');
  features::CompletionOptions copt;
  for (int attempt = 0;; ++attempt) {
    features::TorusNet tn = features::complete_torus_net(a, fa, b, fb, copt);
    FeatureSpec full;
    full.options = o;
    for (size_t i = 0; i < tn.fa.size(); ++i) {
      FeaturePair fp;
      fp.a.vertex = tn.fa[i].idx();
      fp.b.vertex = tn.fb[i].idx();
      full.features.push_back(fp);
    }
    for (size_t c = 0; c < tn.chains.size(); ++c)
      full.chains.push_back({tn.chains[c][0], tn.chains[c][1],
                             (c < tn.n_loop_chains ? "added[" + std::to_string(c) + "] (handle loop)" : "added[" + std::to_string(c) + "]")});
    try {
      NetSession session(tn.mesh_a, tn.mesh_b, full, o);
      for (size_t c = 0; c < tn.n_loop_chains; ++c) session.fix_chain(static_cast<int>(c), tn.loop_path_a[c], tn.loop_path_b[c]);
      session.set_target_rotation(tn.rotation, "handle_loops");
      session.route_all();
      Decomposition d = session.decomposition();
      for (Chain& c : d.chains) c.added = true;
      return d;
    } catch (const Error& e) {
      const auto& det = e.details();
      const bool retry = attempt < 8 && e.code() == ErrorCode::kRoutingFailed && det.contains("chain") &&
                         det["chain"].is_number_integer() && det["chain"].get<int>() >= static_cast<int>(tn.n_loop_chains) &&
                         det["chain"].get<size_t>() < tn.chains.size();
      if (!retry) throw;
      copt.forbidden.push_back(tn.chains[det["chain"].get<size_t>()]);
    }
  }
}

}  // namespace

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
    // Genus 1 without drawn chains: cut the handle with two loops first; when that fails, the
    // Voronoi triangulation below, and when both fail, an error with both reasons.
    std::string torus_error;
    if (spec.chains.empty() && mesh_genus(a) == 1 && mesh_genus(b) == 1 && spec.features.size() >= 7) {
      try {
        return decompose_torus(a, b, spec, o);
      } catch (const Error& e) {
        if (e.code() == ErrorCode::kCanceled) throw;
        torus_error = e.what();
      }
    }
    std::vector<std::array<int, 2>> forbidden;
    for (int attempt = 0;; ++attempt) {
      FeatureSpec full;
      try {
        full = features::complete_feature_spec(a, b, spec, forbidden);
      } catch (const Error& e) {
        if (torus_error.empty()) throw;
        throw Error(e.code(), "cannot complete the net on the torus: cutting the handle first failed (" + torus_error +
                                  "); the Voronoi triangulation failed too (" + e.what() + ")",
                    e.details());
      }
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
        if (!retry && !torus_error.empty())
          throw Error(e.code(), std::string(e.what()) + " (cutting the handle first had failed: " + torus_error + ")", e.details());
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
