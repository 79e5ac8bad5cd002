#pragma once
// Error codes and the one exception type the engine throws across its API.

#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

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
/// `details` is a JSON object naming what is wrong ({"face": 12}, {"field": "chains[3][1]"}); only
/// the files that build or read details need <nlohmann/json.hpp>, so this header forward-declares it.
class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message);
  Error(ErrorCode code, const std::string& message, nlohmann::json details);
  ErrorCode code() const { return code_; }
  /// The details object ({} when none were given).
  const nlohmann::json& details() const;

 private:
  ErrorCode code_;
  std::shared_ptr<const nlohmann::json> details_;  ///< shared: exceptions are copied when thrown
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
