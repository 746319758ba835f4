// Subcommands of the skysweep CLI. Each parses its own arguments (CLI11), fills an options struct
// and calls one library function; it returns the process exit code. argv[0] is the subcommand name.
#pragma once

namespace skysweep::apps {

int RunInfoCommand(int argc, char** argv);
int RunImportCommand(int argc, char** argv);

}  // namespace skysweep::apps
