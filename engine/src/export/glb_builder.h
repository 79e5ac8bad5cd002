#pragma once
// Internal: assembles a glTF 2.0 JSON document and its one binary buffer into GLB bytes.
//
// Buffer views are declared first (size, and a function that fills rows of it) and written
// only in finish(), straight into the one output string at their final offsets, in chunks that
// run on up to `threads` threads. Views that need min/max are read once before the JSON is
// written (the JSON chunk comes first in a GLB and holds those bounds).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::exporter::detail {

class GlbBuilder {
 public:
  /// Writes rows [begin, end) of an accessor, `comps` floats per row, to dst (row `begin` first).
  using FloatRows = std::function<void(size_t begin, size_t end, float* dst)>;

  GlbBuilder();
  nlohmann::json& doc() { return doc_; }

  /// Float vectors (VEC2/VEC3/VEC4 from rows of `comps` floats); min/max written when asked.
  int add_floats(size_t count, int comps, bool vertex_attribute, bool min_max, FloatRows rows);
  int add_floats(const std::vector<float>& data, int comps, bool vertex_attribute, bool min_max);
  /// Triangle indices (unsigned int), from faces whose vertices are all >= 0.
  int add_indices(const std::vector<std::array<int, 3>>& faces);
  /// Raw bytes in a buffer view (images); returns the view id. The bytes are copied.
  int add_view(const std::string& bytes);
  /// The GLB container.
  std::string finish(int threads = 1);

 private:
  struct View {
    size_t rows = 0, row_bytes = 0;
    int target = 0;
    FloatRows floats;                                   // float views
    const std::vector<std::array<int, 3>>* faces = nullptr;  // index views
    std::string bytes;                                  // raw views
    size_t offset = 0;
    size_t size() const { return rows * row_bytes; }
    void write(size_t begin, size_t end, char* dst, std::vector<float>& scratch) const;
  };
  int push_view(View v);
  nlohmann::json doc_;
  std::vector<View> views_;
};

}  // namespace polymorph::exporter::detail
