#pragma once
// The feature net as an abstract graph: connectivity, planarity and its embedding (Boost's
// Boyer-Myrvold test), 3-connectivity, and the faces a rotation system defines.

#include <optional>
#include <utility>
#include <vector>

#include "polymorph/features/routing.h"

namespace polymorph {

struct NetGraph {
  int n_features = 0;
  std::vector<std::pair<int, int>> chains;  ///< (from, to) per chain

  std::vector<int> degrees() const;
  /// Component id of every feature (features on no chain are their own component).
  std::vector<int> components(int* count = nullptr) const;
  /// True when removing any two features leaves the rest connected (and >= 4 features).
  bool is_three_connected() const;
  /// A planar embedding as a rotation (orientation arbitrary), or nullopt when not planar.
  std::optional<Rotation> planar_rotation() const;
  /// Tail feature of a dart (the feature it leaves).
  int tail(int dart) const {
    const auto& c = chains[static_cast<size_t>(dart_chain(dart))];
    return dart_reversed(dart) ? c.second : c.first;
  }
  int head(int dart) const { return tail(dart ^ 1); }
  /// Faces of the embedding given by `rot`: each a cycle of darts with the face on the left
  /// (after dart d into feature v comes the dart clockwise-next to d's reverse at v).
  /// Every dart of a chain in `rot` is in exactly one face.
  std::vector<std::vector<int>> faces(const Rotation& rot) const;
};

/// Every feature's list reversed (the mirror embedding).
Rotation mirrored(const Rotation& rot);

}  // namespace polymorph
