#pragma once
// Base color textures of the inputs, for the morph's glTF: which image a glTF's material uses and
// its bytes when the file embeds it (GLB binary chunk, bufferView or `data:` URI). Files on disk
// (an image URI beside a .gltf) are the caller's to read: the engine does no file I/O.

#include <optional>
#include <string>
#include <string_view>

#include "polymorph/export/gltf.h"

namespace polymorph::exporter {

/// The base color texture of the first primitive (meshes in order) whose material has one.
struct GltfTexture {
  int image = -1;     ///< index into the file's images
  std::string name;   ///< the image's name, else its URI, else "image N" (as io::MeshData::texture_name)
  TextureImage data;  ///< embedded bytes and MIME type; empty when the image is a separate file
  std::string uri;    ///< the image's URI when it is a separate file (relative to the glTF's folder)
  std::string problem;  ///< why neither data nor uri is set (the image sits in a separate .bin buffer)
};

/// Finds the base color texture of a .glb (`binary`) or .gltf (JSON) file's bytes. nullopt when no
/// material of a primitive has one. The MIME type comes from the image's `mimeType`, else from the
/// bytes' signature. \throw Error kParseError (malformed container, JSON, base64 or bufferView
/// range, naming the element), kUnsupportedFormat (an embedded image that is neither PNG nor JPEG).
std::optional<GltfTexture> find_base_color_texture(std::string_view bytes, bool binary);

/// "image/png" or "image/jpeg" from the bytes' signature; empty for anything else.
std::string sniff_image_mime(std::string_view bytes);

}  // namespace polymorph::exporter
