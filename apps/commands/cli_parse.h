// Shared argument parsing of the subcommands: help goes to stdout (exit 0), a bad argument gives
// one line "skysweep <command>: error: ... (see --help)" on stderr and exit code 2.
#pragma once

#include <CLI/CLI.hpp>
#include <iostream>

namespace skysweep::apps {

// Returns -1 when the command should go on, otherwise the exit code.
inline int ParseCommandLine(CLI::App& app, int argc, char** argv, const char* command) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e, std::cout, std::cerr);
  } catch (const CLI::ParseError& e) {
    std::cerr << "skysweep " << command << ": error: " << e.what() << " (see --help)\n";
    return 2;
  }
  return -1;
}

}  // namespace skysweep::apps
