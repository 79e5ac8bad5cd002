#include "polymorph/core/error.h"

#include <nlohmann/json.hpp>

namespace polymorph {

Error::Error(ErrorCode code, const std::string& message) : Error(code, message, nlohmann::json::object()) {}

Error::Error(ErrorCode code, const std::string& message, nlohmann::json details)
    : std::runtime_error(message), code_(code), details_(std::make_shared<const nlohmann::json>(std::move(details))) {}

const nlohmann::json& Error::details() const { return *details_; }

std::string_view error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return "invalid_argument";
    case ErrorCode::kInternal: return "internal";
    case ErrorCode::kCanceled: return "canceled";
    case ErrorCode::kLimitExceeded: return "limit_exceeded";
    case ErrorCode::kIoError: return "io_error";
    case ErrorCode::kUnsupportedFormat: return "unsupported_format";
    case ErrorCode::kParseError: return "parse_error";
    case ErrorCode::kExternalUri: return "external_uri";
    case ErrorCode::kIndexOutOfRange: return "index_out_of_range";
    case ErrorCode::kUnsupportedPrimitive: return "unsupported_primitive";
    case ErrorCode::kEmptyMesh: return "empty_mesh";
    case ErrorCode::kNonFiniteCoordinate: return "non_finite_coordinate";
    case ErrorCode::kDegenerateFace: return "degenerate_face";
    case ErrorCode::kOpenBoundary: return "open_boundary";
    case ErrorCode::kNonManifoldEdge: return "non_manifold_edge";
    case ErrorCode::kNonManifoldVertex: return "non_manifold_vertex";
    case ErrorCode::kInconsistentOrientation: return "inconsistent_orientation";
    case ErrorCode::kMultipleComponents: return "multiple_components";
    case ErrorCode::kNotHomeomorphic: return "not_homeomorphic";
    case ErrorCode::kInvalidFeatures: return "invalid_features";
    case ErrorCode::kRoutingFailed: return "routing_failed";
    case ErrorCode::kInconsistentNet: return "inconsistent_net";
    case ErrorCode::kPatchNotDisk: return "patch_not_disk";
    case ErrorCode::kMappingFailed: return "mapping_failed";
    case ErrorCode::kOverlayFailed: return "overlay_failed";
    case ErrorCode::kInvalidTrajectory: return "invalid_trajectory";
    case ErrorCode::kExportFailed: return "export_failed";
  }
  return "unknown";
}

bool is_input_error(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInternal:
    case ErrorCode::kIoError:
    case ErrorCode::kExportFailed:
    case ErrorCode::kCanceled:
      return false;
    default:
      return true;
  }
}

}  // namespace polymorph
