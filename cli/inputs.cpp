// Inputs shared by the subcommands (inputs.h).

#include "inputs.h"

#include <cstdlib>

namespace polymorph::cli {

io::LoadedMesh load_input(const std::string& path, const char* which) {
  try {
    return io::load_mesh_file(path);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kIoError) throw Error(ErrorCode::kInvalidArgument, std::string("mesh ") + which + ": " + e.what());
    throw Error(e.code(), std::string("mesh ") + which + " (" + path + "): " + e.what(), e.details());
  }
}

nlohmann::json load_feature_json(const std::string& path) {
  std::string text;
  try {
    text = io::read_file(path);
  } catch (const Error& e) {
    throw Error(ErrorCode::kInvalidFeatures, std::string("feature file: ") + e.what());
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidFeatures, path + ": not valid JSON: " + e.what());
  }
}

int int_flag(const Args& args, const std::string& flag, int lo, int hi) {
  const std::string t = args.get(flag);
  char* end = nullptr;
  const long n = std::strtol(t.c_str(), &end, 10);
  if (end == t.c_str() || *end != '\0' || n < lo || n > hi)
    throw UsageError{flag + " expects " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '" + t + "'"};
  return static_cast<int>(n);
}

}  // namespace polymorph::cli
