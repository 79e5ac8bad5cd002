#pragma once
// Subcommand registry: each cli/cmd_<name>.cpp registers one command at static-init time.

#include <functional>
#include <string>
#include <vector>

namespace polymorph::cli {

struct Command {
  std::string name;
  std::string summary;  ///< one line for `polymorph --help`
  std::string usage;    ///< full text for `polymorph <name> --help`
  /// Runs with the arguments after the command name. Returns the exit code; may throw
  /// polymorph::Error (input errors exit 2, others 1) or UsageError (exit 2 with usage).
  std::function<int(const std::vector<std::string>& args)> run;
};

struct UsageError {
  std::string message;
};

std::vector<Command>& registry();

struct Registrar {
  explicit Registrar(Command c) { registry().push_back(std::move(c)); }
};

#define POLYMORPH_REGISTER_COMMAND(id, ...) \
  static ::polymorph::cli::Registrar polymorph_cli_registrar_##id(::polymorph::cli::Command{__VA_ARGS__})

/// Small argument helper: flags "--name value" and "--flag", positionals in order.
class Args {
 public:
  explicit Args(const std::vector<std::string>& args, const std::vector<std::string>& value_flags,
                const std::vector<std::string>& bool_flags = {});
  const std::vector<std::string>& positional() const { return positional_; }
  bool has(const std::string& flag) const;
  std::string get(const std::string& flag, const std::string& def = "") const;
  bool help() const { return help_; }

 private:
  std::vector<std::string> positional_;
  std::vector<std::pair<std::string, std::string>> values_;
  bool help_ = false;
};

}  // namespace polymorph::cli
