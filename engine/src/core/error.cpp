#include "polymorph/core/error.h"

namespace polymorph {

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
    case ErrorCode::kNotFound: return "not_found";
    case ErrorCode::kConflict: return "conflict";
    case ErrorCode::kUnauthorized: return "unauthorized";
    case ErrorCode::kMethodNotAllowed: return "method_not_allowed";
    case ErrorCode::kOverloaded: return "overloaded";
    case ErrorCode::kTimeout: return "timeout";
  }
  return "unknown";
}

bool is_input_error(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInternal:
    case ErrorCode::kIoError:
    case ErrorCode::kExportFailed:
    case ErrorCode::kCanceled:
    case ErrorCode::kOverloaded:
    case ErrorCode::kTimeout:
      return false;
    default:
      return true;
  }
}

int http_status_for(ErrorCode code) {
  switch (code) {
    case ErrorCode::kUnsupportedFormat: return 415;
    case ErrorCode::kLimitExceeded: return 413;
    case ErrorCode::kParseError:
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kExternalUri:
    case ErrorCode::kInvalidFeatures:
    case ErrorCode::kInvalidTrajectory:
      return 400;
    case ErrorCode::kCanceled: return 409;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kConflict: return 409;
    case ErrorCode::kUnauthorized: return 401;
    case ErrorCode::kMethodNotAllowed: return 405;
    case ErrorCode::kOverloaded: return 503;
    case ErrorCode::kTimeout: return 408;
    case ErrorCode::kInternal:
    case ErrorCode::kIoError:
    case ErrorCode::kExportFailed:
      return 500;
    default:
      return 422;  // well-formed input that cannot be morphed (topology, net, mapping)
  }
}

}  // namespace polymorph
