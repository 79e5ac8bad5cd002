#pragma once
// Internal: assembles a glTF 2.0 JSON document and its one binary buffer into GLB bytes.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::exporter::detail {

class GlbBuilder {
 public:
  GlbBuilder();
  nlohmann::json& doc() { return doc_; }

  /// Float vectors (VEC2/VEC3/VEC4 from rows of `comps` floats); min/max written when asked.
  int add_floats(const std::vector<float>& data, int comps, bool vertex_attribute, bool min_max);
  int add_indices(const std::vector<std::uint32_t>& idx);
  /// Raw bytes in a buffer view (images); returns the view id.
  int add_view(const std::string& bytes);
  /// The GLB container.
  std::string finish();

 private:
  int push_view(const void* data, size_t bytes, int target);
  nlohmann::json doc_;
  std::string bin_;
};

}  // namespace polymorph::exporter::detail
