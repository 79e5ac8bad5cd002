#pragma once
// The binary frames of a job stream (proto/stream-frames.md): a fixed-size envelope around one
// Draco payload, and the `patch` event that announces each frame.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace polymorph::server {

/// Bytes of the envelope before the Draco payload: magic "PMPF", version, kind, patch,
/// patches_total, revision, payload size (proto/stream-frames.md).
inline constexpr size_t kStreamFrameHeaderBytes = 24;

/// A binary stream frame: the envelope of proto/stream-frames.md around one Draco payload.
std::string encode_frame(int patch, int patches_total, int revision, const std::string& payload);

/// One binary frame of a stream: a Draco payload of one patch or of a batch of patches.
struct StreamFrame {
  std::vector<int> patches;                  ///< in patch order; patches.front() is the envelope's `patch`
  std::shared_ptr<const std::string> bytes;  ///< envelope + payload
};

/// Same patches and same payload (the envelopes may differ: revision).
bool same_payload(const StreamFrame& a, const StreamFrame& b);

/// The `patch` event announcing a binary frame (stream-event.schema.json#/$defs/Patch).
nlohmann::json patch_event(const StreamFrame& frame, int patches_total, int revision, bool replay);

/// A stream event as the text of one WebSocket message.
std::string event_text(const nlohmann::json& event);

}  // namespace polymorph::server
