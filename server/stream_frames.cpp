#include "stream_frames.h"

#include <cstdint>

namespace polymorph::server {

namespace {

void put_u16(std::string& s, size_t at, uint16_t v) {
  s[at] = static_cast<char>(v & 0xff);
  s[at + 1] = static_cast<char>(v >> 8);
}
void put_u32(std::string& s, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) s[at + static_cast<size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xff);
}

}  // namespace

std::string encode_frame(int patch, int patches_total, int revision, const std::string& payload) {
  std::string f(kStreamFrameHeaderBytes, '\0');
  f[0] = 'P';
  f[1] = 'M';
  f[2] = 'P';
  f[3] = 'F';
  put_u16(f, 4, 1);
  put_u16(f, 6, 1);
  put_u32(f, 8, static_cast<uint32_t>(patch));
  put_u32(f, 12, static_cast<uint32_t>(patches_total));
  put_u32(f, 16, static_cast<uint32_t>(revision));
  put_u32(f, 20, static_cast<uint32_t>(payload.size()));
  f += payload;
  return f;
}

bool same_payload(const StreamFrame& a, const StreamFrame& b) {
  return a.patches == b.patches && a.bytes->size() == b.bytes->size() &&
         a.bytes->compare(kStreamFrameHeaderBytes, std::string::npos, *b.bytes, kStreamFrameHeaderBytes, std::string::npos) == 0;
}

nlohmann::json patch_event(const StreamFrame& frame, int patches_total, int revision, bool replay) {
  return {{"type", "patch"},         {"patch", frame.patches.front()}, {"patches", frame.patches},
          {"patches_total", patches_total}, {"revision", revision},     {"bytes", frame.bytes->size()},
          {"replay", replay}};
}

std::string event_text(const nlohmann::json& event) {
  return event.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace polymorph::server
