#include "service_error.h"

namespace polymorph::server {

std::string_view service_code_name(ServiceCode code) {
  switch (code) {
    case ServiceCode::kNotFound: return "not_found";
    case ServiceCode::kConflict: return "conflict";
    case ServiceCode::kUnauthorized: return "unauthorized";
    case ServiceCode::kMethodNotAllowed: return "method_not_allowed";
    case ServiceCode::kOverloaded: return "overloaded";
    case ServiceCode::kTimeout: return "timeout";
    case ServiceCode::kUnavailable: return "unavailable";
  }
  return "unknown";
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
    case ErrorCode::kInternal:
    case ErrorCode::kIoError:
    case ErrorCode::kExportFailed:
      return 500;
    default:
      return 422;  // well-formed input that cannot be morphed (topology, net, mapping)
  }
}

int http_status_for(ServiceCode code) {
  switch (code) {
    case ServiceCode::kNotFound: return 404;
    case ServiceCode::kConflict: return 409;
    case ServiceCode::kUnauthorized: return 401;
    case ServiceCode::kMethodNotAllowed: return 405;
    case ServiceCode::kOverloaded: return 503;
    case ServiceCode::kTimeout: return 408;
    case ServiceCode::kUnavailable: return 503;
  }
  return 500;
}

namespace {
nlohmann::json body(std::string_view code, const char* message, const nlohmann::json& details) {
  return {{"code", std::string(code)}, {"message", std::string(message)}, {"details", details.is_object() ? details : nlohmann::json::object()}};
}
}  // namespace

nlohmann::json error_body(const Error& e) { return body(error_code_name(e.code()), e.what(), e.details()); }
nlohmann::json error_body(const ServiceError& e) { return body(service_code_name(e.code()), e.what(), e.details()); }

}  // namespace polymorph::server
