// Each command of the facesynth tool: its options (bound to a CommandLine) and what runs it.
#pragma once

#include "command_line.h"

namespace facesynth::cli {

Command landmarks_command(CLI::App& app, CommandLine& args);  // photo_commands.cpp
Command align_command(CLI::App& app, CommandLine& args);
Command pyramid_command(CLI::App& app, CommandLine& args);
Command analyze_command(CLI::App& app, CommandLine& args);  // model_commands.cpp
Command synthesize_command(CLI::App& app, CommandLine& args);
Command evaluate_command(CLI::App& app, CommandLine& args);
Command info_command(CLI::App& app, CommandLine& args);
Command track_command(CLI::App& app, CommandLine& args);  // performance_commands.cpp
Command retarget_command(CLI::App& app, CommandLine& args);
Command animate_command(CLI::App& app, CommandLine& args);
Command prototypes_command(CLI::App& app, CommandLine& args);
Command arkit_command(CLI::App& app, CommandLine& args);

}  // namespace facesynth::cli
