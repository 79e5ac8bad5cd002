#pragma once
// The one place that configures tiny_gltf.h: every TU that includes it must see the same macros.
// Images are never decoded (we keep only their names), external images are never read, and
// Draco primitives are decoded by gltf.cpp itself with bounds checks (tinygltf 2.7's own Draco
// path indexes buffer views and accessors without checking them).

#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>
