// Compiles tinygltf's implementation once, with the configuration of tinygltf_config.h.
// Built with -w (engine/CMakeLists.txt): the third-party header is not warning-clean.
#define TINYGLTF_IMPLEMENTATION
#include "tinygltf_config.h"
