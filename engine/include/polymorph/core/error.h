#pragma once
// Error codes and the one exception type the engine throws across its API.

#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace polymorph {

/// Stable error codes. Every code has a snake_case name (error_code_name) that the CLI prints
/// and the server returns as `error.code`. Add a code here *and* in the switch in error.cpp.
/// The server's own codes (not found, unauthorized, overloaded, ...) and the HTTP status of
/// every code live in server/service_error.h.
enum class ErrorCode {
  // generic
  kInvalidArgument,
  kInternal,
  kCanceled,
  kLimitExceeded,
  // io
  kIoError,
  kUnsupportedFormat,
  kParseError,
  kExternalUri,
  kIndexOutOfRange,
  kUnsupportedPrimitive,
  // mesh validation
  kEmptyMesh,
  kNonFiniteCoordinate,
  kDegenerateFace,
  kOpenBoundary,
  kNonManifoldEdge,
  kNonManifoldVertex,
  kInconsistentOrientation,
  kMultipleComponents,
  kNotHomeomorphic,
  // feature nets
  kInvalidFeatures,
  kRoutingFailed,
  kInconsistentNet,
  kPatchNotDisk,
  // mapping / overlay
  kMappingFailed,
  kOverlayFailed,
  // trajectories / export
  kInvalidTrajectory,
  kExportFailed,
};

/// snake_case name of a code, e.g. "open_boundary".
std::string_view error_code_name(ErrorCode code);

/// True when the code means the input was bad (CLI exit 2, HTTP 4xx); false for internal errors.
bool is_input_error(ErrorCode code);

/// The exception every engine function throws for bad input or failure.
/// `what()` is the human message; it names the element (face 12, feature 3, chains[2][1]).
class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message, nlohmann::json details = nlohmann::json::object())
      : std::runtime_error(message), code_(code), details_(std::move(details)) {}
  ErrorCode code() const { return code_; }
  const nlohmann::json& details() const { return details_; }

 private:
  ErrorCode code_;
  nlohmann::json details_;
};

/// Internal invariant check: throws kInternal with file:line when `cond` is false.
#define POLYMORPH_CHECK(cond, msg)                                                          \
  do {                                                                                      \
    if (!(cond))                                                                            \
      throw ::polymorph::Error(::polymorph::ErrorCode::kInternal,                           \
                               std::string(__FILE__) + ":" + std::to_string(__LINE__) +     \
                                   ": check failed: " #cond ": " + std::string(msg));       \
  } while (0)

}  // namespace polymorph
