#pragma once
// Errors of the service itself (polymorphd), apart from the engine's: an unknown id or path, a
// state that refuses the request, a missing token, a wrong method, a full queue, a timeout.
// Both kinds answer with the same JSON body {code, message, details}; http_status_for gives the
// status of either kind of code.

#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "polymorph/core/error.h"

namespace polymorph::server {

/// Stable service codes; each has a snake_case name (service_code_name), the `error.code` of
/// the response.
enum class ServiceCode {
  kNotFound,          ///< unknown id or path (404)
  kConflict,          ///< the resource is not in a state that allows this (409)
  kUnauthorized,      ///< missing or wrong bearer token (401)
  kMethodNotAllowed,  ///< route exists, method does not (405)
  kOverloaded,        ///< worker queue full, retry later (503)
  kTimeout,           ///< request or work took longer than allowed (408)
  kUnavailable,       ///< the database cannot be reached, retry later (503 with Retry-After)
};

/// snake_case name of a code, e.g. "not_found".
std::string_view service_code_name(ServiceCode code);

/// The exception the server throws for a service failure (the engine throws polymorph::Error).
class ServiceError : public std::runtime_error {
 public:
  ServiceError(ServiceCode code, const std::string& message, nlohmann::json details = nlohmann::json::object())
      : std::runtime_error(message), code_(code), details_(std::move(details)) {}
  ServiceCode code() const { return code_; }
  const nlohmann::json& details() const { return details_; }

 private:
  ServiceCode code_;
  nlohmann::json details_;
};

/// HTTP status that fits an engine code (400, 409, 413, 415, 422, 500).
int http_status_for(ErrorCode code);
/// HTTP status of a service code (401, 404, 405, 408, 409, 503).
int http_status_for(ServiceCode code);

/// {code, message, details} of an error, as responses and job records carry it.
nlohmann::json error_body(const Error& e);
nlohmann::json error_body(const ServiceError& e);

}  // namespace polymorph::server
