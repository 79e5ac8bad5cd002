// polymorph: command-line front end. Parses arguments, calls the engine, prints JSON.

#include <algorithm>
#include <iostream>

#include "command.h"
#include "polymorph/core/error.h"

namespace polymorph::cli {

std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}

Args::Args(const std::vector<std::string>& args, const std::vector<std::string>& value_flags,
           const std::vector<std::string>& bool_flags) {
  auto contains = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
    } else if (contains(value_flags, a)) {
      if (i + 1 >= args.size()) throw UsageError{"option " + a + " needs a value"};
      values_.emplace_back(a, args[++i]);
    } else if (contains(bool_flags, a)) {
      values_.emplace_back(a, "1");
    } else if (a.size() > 1 && a[0] == '-' && !(a.size() > 1 && (std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.'))) {
      throw UsageError{"unknown option " + a};
    } else {
      positional_.push_back(a);
    }
  }
}

bool Args::has(const std::string& flag) const {
  return std::any_of(values_.begin(), values_.end(), [&](const auto& p) { return p.first == flag; });
}

std::string Args::get(const std::string& flag, const std::string& def) const {
  for (auto it = values_.rbegin(); it != values_.rend(); ++it)
    if (it->first == flag) return it->second;
  return def;
}

}  // namespace polymorph::cli

namespace {
void print_help() {
  auto& cmds = polymorph::cli::registry();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::cout << "polymorph: morph between two closed triangle meshes of different connectivity\n\n"
               "usage: polymorph <command> [options]\n\ncommands:\n";
  for (const auto& c : cmds) std::cout << "  " << c.name << std::string(12 - std::min<size_t>(11, c.name.size()), ' ') << c.summary << '\n';
  std::cout << "\n`polymorph <command> --help` explains a command.\n"
               "exit codes: 0 ok, 1 internal error, 2 bad input or unusable mesh\n";
}
}  // namespace

int main(int argc, char** argv) {
  using namespace polymorph::cli;
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    print_help();
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "--version") {
    std::cout << "polymorph 0.1.0\n";
    return 0;
  }
  auto& cmds = registry();
  auto it = std::find_if(cmds.begin(), cmds.end(), [&](const Command& c) { return c.name == args[0]; });
  if (it == cmds.end()) {
    std::cerr << "polymorph: unknown command '" << args[0] << "' (see polymorph --help)\n";
    return 2;
  }
  std::vector<std::string> rest(args.begin() + 1, args.end());
  if (std::find(rest.begin(), rest.end(), "--help") != rest.end() ||
      std::find(rest.begin(), rest.end(), "-h") != rest.end()) {
    std::cout << it->usage;
    return 0;
  }
  try {
    return it->run(rest);
  } catch (const UsageError& e) {
    std::cerr << "polymorph " << it->name << ": " << e.message << "\n\n" << it->usage;
    return 2;
  } catch (const polymorph::Error& e) {
    std::cerr << "polymorph " << it->name << ": error [" << polymorph::error_code_name(e.code()) << "]: " << e.what() << '\n';
    return polymorph::is_input_error(e.code()) ? 2 : 1;
  } catch (const std::exception& e) {
    std::cerr << "polymorph " << it->name << ": internal error: " << e.what() << '\n';
    return 1;
  }
}
