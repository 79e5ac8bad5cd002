// Local edits of a routed net (paper, section 7): only the chains an edit touches are re-routed,
// and decomposition() reuses every patch whose chains did not change.

#include <algorithm>

#include "polymorph/decompose/net_session.h"

namespace polymorph {

namespace {
[[noreturn]] void bad(const std::string& msg) { throw Error(ErrorCode::kInvalidFeatures, msg); }
}  // namespace

std::vector<int> NetSession::chains_at(int feature) const {
  std::vector<int> out;
  for (size_t c = 0; c < chain_alive_.size(); ++c)
    if (chain_alive_[c] && spec_chain_touches(c, feature)) out.push_back(static_cast<int>(c));
  return out;
}

void NetSession::check_feature(int i, const char* what) const {
  if (i < 0 || static_cast<size_t>(i) >= feature_alive_.size() || !feature_alive_[static_cast<size_t>(i)])
    bad(std::string(what) + ": feature " + std::to_string(i) + " does not exist");
}

void NetSession::after_edit() {
  target_ = a_->rotation();
  have_target_ = true;
}

int NetSession::add_chain(int from, int to) {
  POLYMORPH_CHECK(have_target_, "edit before route_all()");
  check_feature(from, "add_chain");
  check_feature(to, "add_chain");
  if (from == to) bad("add_chain: chain from feature " + std::to_string(from) + " to itself");
  for (int c : chains_at(from))
    if (spec_chain_touches(static_cast<size_t>(c), to))
      bad("add_chain: features " + std::to_string(from) + " and " + std::to_string(to) + " are already joined by chain " +
          std::to_string(c));
  const int c = a_->add_chain(from, to);
  b_->add_chain(from, to);
  chain_alive_.push_back(1);
  chain_version_.push_back(0);
  origin_.push_back("added chain " + std::to_string(c));
  est_len_.push_back(0);
  // A decides where the chain leaves its features (shortest free path); B follows A's order.
  try {
    route_on(*a_, c, nullptr);
    Rotation t = a_->rotation();
    route_on(*b_, c, &t);
  } catch (...) {
    if (a_->routed(c)) a_->unroute(c);
    chain_alive_[static_cast<size_t>(c)] = 0;
    throw;
  }
  after_edit();
  return c;
}

void NetSession::remove_chain(int c) {
  POLYMORPH_CHECK(have_target_, "edit before route_all()");
  if (c < 0 || static_cast<size_t>(c) >= chain_alive_.size() || !chain_alive_[static_cast<size_t>(c)])
    bad("remove_chain: chain " + std::to_string(c) + " does not exist");
  const auto [f, t] = a_->chain_ends(c);
  for (int x : {f, t})
    if (chains_at(x).size() <= 2)
      bad("remove_chain: removing chain " + std::to_string(c) + " would leave feature " + std::to_string(x) +
          " on fewer than two chains (delete the feature instead)");
  a_->unroute(c);
  b_->unroute(c);
  chain_alive_[static_cast<size_t>(c)] = 0;
  after_edit();
}

int NetSession::split_chain(int c, char side, Vertex v) {
  POLYMORPH_CHECK(have_target_, "edit before route_all()");
  if (c < 0 || static_cast<size_t>(c) >= chain_alive_.size() || !chain_alive_[static_cast<size_t>(c)])
    bad("split_chain: chain " + std::to_string(c) + " does not exist");
  MeshNet& on = side == 'a' ? *a_ : *b_;
  MeshNet& other = side == 'a' ? *b_ : *a_;
  const auto& p = on.path(c);
  const auto it = std::find(p.begin() + 1, p.end() - 1, v);
  if (it == p.end() - 1)
    bad("split_chain: vertex " + std::to_string(v.idx()) + " of mesh " + on.name() + " is not an inner vertex of chain " +
        std::to_string(c));
  // Relative arc length of v on this mesh.
  double acc = 0;
  for (auto q = p.begin(); q != it; ++q) acc += (on.mesh().position(*(q + 1)) - on.mesh().position(*q)).norm();
  const double frac = acc / on.path_length(c);
  const size_t k_on = static_cast<size_t>(it - p.begin());
  const size_t k_other = other.vertex_at_arclength(c, frac);
  const auto [from, to] = on.chain_ends(c);
  const int c2 = a_->add_chain(to, to);  // ends fixed below
  b_->add_chain(to, to);
  chain_alive_.push_back(1);
  chain_version_.push_back(0);
  origin_.push_back("split of chain " + std::to_string(c));
  est_len_.push_back(0);
  int feature = -1;
  for (MeshNet* net : {a_.get(), b_.get()}) {
    const size_t k = net == &on ? k_on : k_other;
    const std::vector<Vertex> path = net->path(c);
    net->unroute(c);
    feature = net->add_feature(path[k]);
    net->set_chain_ends(c, from, feature);
    net->set_chain_ends(c2, feature, to);
    net->embed(c, std::vector<Vertex>(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(k + 1)));
    net->embed(c2, std::vector<Vertex>(path.begin() + static_cast<std::ptrdiff_t>(k), path.end()));
  }
  feature_alive_.push_back(1);
  ++chain_version_[static_cast<size_t>(c)];
  after_edit();
  return feature;
}

void NetSession::move_feature(int i, char side, Vertex v) {
  POLYMORPH_CHECK(have_target_, "edit before route_all()");
  check_feature(i, "move_feature");
  MeshNet& net = side == 'a' ? *a_ : *b_;
  if (!v.is_valid() || static_cast<size_t>(v.idx()) >= net.mesh().n_vertices())
    bad("move_feature: vertex " + std::to_string(v.idx()) + " is out of range on mesh " + net.name());
  if (v == net.features()[static_cast<size_t>(i)]) return;
  if (net.vertex_mark(v) != -1)
    bad("move_feature: vertex " + std::to_string(v.idx()) + " of mesh " + net.name() + " is on the net (" +
        (net.vertex_mark(v) == -2 ? std::string("a feature") : "chain " + std::to_string(net.vertex_mark(v))) + ")");
  const std::vector<int> cs = chains_at(i);
  const Vertex old = net.features()[static_cast<size_t>(i)];
  std::vector<std::vector<Vertex>> old_paths;
  for (int c : cs) {
    old_paths.push_back(net.path(c));
    net.unroute(c);
  }
  net.move_feature(i, v);
  const Rotation target = target_;
  try {
    for (int c : cs) route_on(net, c, &target);
  } catch (...) {
    for (int c : cs)
      if (net.routed(c)) net.unroute(c);
    net.move_feature(i, old);
    for (size_t k = 0; k < cs.size(); ++k) net.embed(cs[k], old_paths[k]);
    throw;
  }
  for (int c : cs) ++chain_version_[static_cast<size_t>(c)];
  after_edit();
}

void NetSession::delete_feature(int i) {
  POLYMORPH_CHECK(have_target_, "edit before route_all()");
  check_feature(i, "delete_feature");
  const std::vector<int> cs = chains_at(i);
  for (int c : cs) {
    const auto [f, t] = a_->chain_ends(c);
    const int other = f == i ? t : f;
    size_t left = 0;
    for (int d : chains_at(other)) left += std::find(cs.begin(), cs.end(), d) == cs.end();
    if (left < 2)
      bad("delete_feature: deleting feature " + std::to_string(i) + " would leave feature " + std::to_string(other) +
          " on fewer than two chains");
  }
  for (int c : cs) {
    a_->unroute(c);
    b_->unroute(c);
    chain_alive_[static_cast<size_t>(c)] = 0;
  }
  a_->remove_feature(i);
  b_->remove_feature(i);
  feature_alive_[static_cast<size_t>(i)] = 0;
  after_edit();
}

FeatureSpec NetSession::current_spec() const {
  FeatureSpec s;
  std::vector<int> fid(feature_alive_.size(), -1);
  for (size_t i = 0; i < feature_alive_.size(); ++i)
    if (feature_alive_[i]) {
      fid[i] = static_cast<int>(s.features.size());
      s.features.push_back({FeatureSide{a_->features()[i].idx(), std::nullopt}, FeatureSide{b_->features()[i].idx(), std::nullopt}});
    }
  for (size_t c = 0; c < chain_alive_.size(); ++c)
    if (chain_alive_[c]) {
      const auto [f, t] = a_->chain_ends(static_cast<int>(c));
      s.chains.push_back({fid[static_cast<size_t>(f)], fid[static_cast<size_t>(t)], "chains[" + std::to_string(s.chains.size()) + "]"});
    }
  s.options = options_;
  return s;
}

}  // namespace polymorph
