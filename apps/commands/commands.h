// Subcommands of the skysweep CLI. Each parses its own arguments (CLI11), fills an options struct
// and calls one library function; it returns the process exit code. argv[0] is the subcommand name.
#pragma once

namespace skysweep::apps {

int RunInfoCommand(int argc, char** argv);
int RunImportCommand(int argc, char** argv);
int RunDepthCommand(int argc, char** argv);
int RunSynthCommand(int argc, char** argv);
int RunDetectCommand(int argc, char** argv);  // its detector comes from the LibTorch module
// Training and evaluation run in the LibTorch module (skysweep/pipeline/detector_module.h).
int RunTrainCommand(int argc, char** argv);
int RunEvalDetectCommand(int argc, char** argv);
int RunPlotPrCommand(int argc, char** argv);  // torch-free: PR curves of eval-detect in one plot
int RunRunCommand(int argc, char** argv);
int RunChangeCommand(int argc, char** argv);  // torch-free: change detection of a run folder

}  // namespace skysweep::apps
