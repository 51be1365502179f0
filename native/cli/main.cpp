// facesynth command-line tool. Exit codes: 0 success, 2 usage error, 1 any other error (one line on stderr
// naming the file and the problem). Each command is in photo_commands.cpp or model_commands.cpp.
#include <facesynth/model.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "commands.h"

using namespace facesynth::cli;

namespace {

// Parses the command line into `args`; an exit code when it is a request for help or a usage error.
std::optional<int> parse(CLI::App& app, const std::vector<Command>& commands, int argc, char** argv) {
  std::vector<std::string> names;
  for (const Command& command : commands) names.push_back(command.app->get_name());
  names.push_back("version");
  if (argc >= 2 && argv[1][0] != '-' && std::find(names.begin(), names.end(), argv[1]) == names.end()) {
    const auto near = closest(argv[1], names);
    std::cerr << "facesynth: unknown command '" << argv[1] << "'" << (near ? " (did you mean " + *near + "?)" : "")
              << "; see 'facesynth --help'\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& request) {
    return app.exit(request);
  } catch (const CLI::CallForAllHelp& request) {
    return app.exit(request);
  } catch (const CLI::CallForVersion& request) {
    return app.exit(request);
  } catch (const CLI::ParseError& error) {
    std::string message = error.what();
    if (message == "A subcommand is required") message = "a command is required";
    std::cerr << "facesynth: " << message << "; see 'facesynth "
              << (argc >= 2 && argv[1][0] != '-' ? std::string(argv[1]) + " " : "") << "--help'\n";
    return 2;
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine args;
  CLI::App app(
      "facesynth: detail-preserving facial expression synthesis from a few example photos (the paper's "
      "multi-layer method), and from maps in a mesh's UV space.",
      "facesynth");
  app.require_subcommand(1, 1);
  app.set_version_flag("--version", std::string("facesynth ") + FACESYNTH_VERSION, "Print the version and exit");
  app.footer(
      "'facesynth COMMAND --help' shows a command's options. Exit codes: 0 success, 2 usage error, 1 any "
      "other error (one line on stderr naming the file and the problem).");
  const std::vector<Command> commands = {
      landmarks_command(app, args),  align_command(app, args),     analyze_command(app, args),
      synthesize_command(app, args), evaluate_command(app, args),  info_command(app, args),
      pyramid_command(app, args),    track_command(app, args),     retarget_command(app, args),
      animate_command(app, args),    prototypes_command(app, args), arkit_command(app, args)};
  const CLI::App* version = add_command(app, "version", "print the version", "Also: facesynth --version.");
  if (const std::optional<int> exit_code = parse(app, commands, argc, argv)) return *exit_code;
  try {
    for (CLI::App* sub : app.get_subcommands()) {
      const std::vector<std::string> extra = sub->remaining();
      if (!extra.empty()) throw UsageError(unexpected(*sub, extra.front()));
    }
    if (!args.input.empty()) args.inputs = {args.input};
    for (const Command& command : commands)
      if (*command.app) return command.run(args);
    if (*version) {
      std::cout << "facesynth " << FACESYNTH_VERSION << "\n";
      return 0;
    }
    throw UsageError("a command is required");
  } catch (const UsageError& error) {
    std::cerr << "facesynth: " << error.what() << "\n";
    return 2;
  } catch (const std::exception& error) {
    std::cerr << "facesynth: " << error.what() << "\n";
    return 1;
  }
}
