// The command-line parse every CLI11 tool of the project does (header-only, CLI11 from
// libcli11-dev).
#pragma once

#include <CLI/CLI.hpp>
#include <optional>

namespace triton {

// Parses argv into `app`. nullopt: go on. Otherwise the tool's exit status, its message
// already printed by CLI11: --help's (0), or 2 for bad usage.
inline std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  return std::nullopt;
}

}  // namespace triton
