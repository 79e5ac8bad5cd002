#pragma once
// Small helpers of polymorphd: content hashes, random ids, times.

#include <cstdint>
#include <string>
#include <string_view>

namespace polymorph::server {

/// SHA-256 of bytes as 64 lowercase hex digits (the blob store's content address).
std::string sha256_hex(std::string_view bytes);

/// A random 128-bit id as 32 lowercase hex digits (from the OS random source).
std::string random_id();
/// True when s looks like an id made by random_id().
bool is_id(std::string_view s);

/// Now as RFC 3339 UTC with milliseconds: 2026-12-13T22:10:03.123Z.
std::string now_rfc3339();

/// Milliseconds on a steady clock (for durations).
double steady_ms();

}  // namespace polymorph::server
