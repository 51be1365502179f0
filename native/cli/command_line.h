// The command line's own parts, shared by every command: what was read (CommandLine), the flags several
// commands take, the options tables as flags (option_table.h), suggestions for a mistyped
// name, and the progress bar.
#pragma once

#include <facesynth/landmark_detector.h>
#include <facesynth/model.h>
#include <facesynth/arkit_solver.h>
#include <facesynth/face_tracking.h>
#include <facesynth/option_table.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/retargeting.h>
#include <facesynth/synthesis_options.h>
#include <facesynth/video_evaluation.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace facesynth::cli {

// A mistake in the command line (exit code 2), as opposed to a failure doing the work (exit code 1).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A value in [low, high] (high infinite: at least low), stated in the user's terms when it is not.
CLI::Validator in_range(double low, double high = std::numeric_limits<double>::infinity());

// One table row (option_table.h) as a flag of `command` in `group`, its text stored in `given`: --name VALUE
// (a choice's or a worded boolean's words), or --no-name for a plain boolean that defaults to true.
// default_text: the row's default as the user writes it.
void add_option_flag(CLI::App& command, const OptionDescription& field, const std::string& default_text,
                     const std::string& group, std::map<std::string, std::string>& given);

// An options table as flags, one per row. Unset: the caller's defaults (the synthesis options': the model's,
// recommended_synthesis_options).
template <typename Options>
struct OptionFlags {
  const OptionTable<Options>& (*table)();
  std::string group;  // the --help section
  std::map<std::string, std::string> given;  // option name -> its value as typed (map nodes: stable for CLI11)

  // Every row but those `left_out` as a flag of `command`.
  void add_to(CLI::App& command, const std::vector<std::string>& left_out = {}) {
    for (const OptionField<Options>& field : table())
      if (std::find(left_out.begin(), left_out.end(), field.name) == left_out.end())
        add_option_flag(command, field, field.text(field.default_value()), group, given);
  }
  // The options given, over `options`.
  void apply(Options& options) const {
    for (const auto& [name, text] : given)
      if (!text.empty()) set_option(table(), options, name, option_field(table(), name).parse(text));
  }
};

// Every command's options, as read.
struct CommandLine {
  std::vector<std::string> inputs;  // the positional arguments
  std::string input;                // the positional of the commands that take one (copied into inputs)
  std::optional<std::string> out, neutral, shape_predictor, points, regions_image, bits;
  bool in_place = false, no_equalize = false, json = false, in_sample = false;
  OptionFlags<SynthesisOptions> detail{synthesis_option_fields, "Synthesis options (synthesis_options.h)"};
  OptionFlags<TrackingOptions> tracking{tracking_option_fields, "Tracking options (face_tracking.h)"};
  OptionFlags<RetargetOptions> retargeting{retarget_option_fields, "Retargeting options (retargeting.h)"};
  OptionFlags<ArkitSolveOptions> arkit_solving{arkit_solve_option_fields, "ARKit fit options (arkit_solver.h)"};
  OptionFlags<AnalysisOptions> analysis{analysis_option_fields, "Analysis options (model.h)"};
  OptionFlags<PrototypePickOptions> picking{prototype_pick_option_fields, "Picking options (prototype_picking.h)"};
  OptionFlags<VideoEvaluationOptions> video_evaluation{video_evaluation_option_fields,
                                                       "With --video (video_evaluation.h)"};
  std::optional<std::string> to;  // retarget
  std::optional<int> actor_neutral_frame;
  std::optional<double> fps;  // arkit
  std::optional<std::string> gains;  // retarget
  std::string second_input;  // animate: RIG_TRACK.json after MODEL
  std::optional<int> neutral_frame;
  std::optional<std::string> track;
  std::optional<std::string> video;  // evaluate --video
  std::optional<std::string> frames, audio;
};

// A command: its CLI11 subcommand and what runs it.
struct Command {
  CLI::App* app;
  int (*run)(const CommandLine& args);
};

// A subcommand of `app` whose unknown words are left for `unexpected` (which suggests the closest option).
CLI::App* add_command(CLI::App& app, const char* name, const char* summary, const char* details);
// The flags several commands take, bound to `args`.
void add_one_input(CLI::App& command, CommandLine& args, const char* name, const char* what);
// The one input and the required -o of most commands.
void add_input_and_output(CLI::App& command, CommandLine& args, const char* name, const char* what, const char* output);
void add_neutral(CLI::App& command, CommandLine& args);
void add_no_equalize(CLI::App& command, CommandLine& args);
void add_json(CLI::App& command, CommandLine& args, const char* what);
// --shape-predictor FILE: dlib's 68-point model, for the commands that find feature points.
void add_shape_predictor(CLI::App& command, CommandLine& args);
// The detector of that model (dlib's default one without the flag).
LandmarkDetector landmark_detector(const CommandLine& args);

// The output folder, created.
std::filesystem::path output_folder(const CommandLine& args);

// The closest of `names` to `word` (edit distance), when it is close enough to be what was meant.
std::optional<std::string> closest(const std::string& word, const std::vector<std::string>& names);
// A word the command has no place for, in the user's terms: an unknown option and the closest valid one, or
// a surplus argument.
std::string unexpected(const CLI::App& command, const std::string& word);

// A progress bar on a terminal, one line per stage otherwise (logs, pipes).
ProgressCallback progress_printer();

}  // namespace facesynth::cli
