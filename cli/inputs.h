#pragma once
// What several subcommands read the same way: mesh files and feature files (a file that cannot be
// read is bad input, exit 2, naming it) and integer flags with a range.

#include <string>

#include <nlohmann/json.hpp>

#include "command.h"
#include "polymorph/io/load.h"

namespace polymorph::cli {

/// The mesh file for input `which` ("A" or "B"). \throw Error naming the input (kInvalidArgument
/// when it cannot be read).
io::LoadedMesh load_input(const std::string& path, const char* which);

/// The feature file as JSON. \throw Error kInvalidFeatures when it cannot be read or is not JSON.
nlohmann::json load_feature_json(const std::string& path);

/// The integer value of `flag` in [lo, hi]. \throw UsageError naming the flag and the range.
int int_flag(const Args& args, const std::string& flag, int lo, int hi);

}  // namespace polymorph::cli
