#include "command_line.h"

#include <facesynth/landmark_detector.h>

#include <facesynth/errors.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <unistd.h>

namespace facesynth::cli {

namespace fs = std::filesystem;

CLI::Validator in_range(double low, double high) {
  const std::string limit = range_text(low, high);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double value = 0;
        if (!CLI::detail::lexical_cast(text, value) || !std::isfinite(value))
          return "takes a number, got '" + text + "'";
        if (value < low || value > high) return "must be " + limit + ", got " + text;
        return "";
      },
      limit);
}

void add_option_flag(CLI::App& command, const OptionDescription& field, const std::string& default_text,
                     const std::string& group, std::map<std::string, std::string>& given) {
  std::string flag = field.name;
  std::replace(flag.begin(), flag.end(), '_', '-');
  if (field.type == OptionType::boolean && field.choices.empty()) {
    command
        .add_flag_callback(
            "--no-" + flag, [&given, name = field.name] { given[name] = "false"; },
            field.label + " off (on by default): " + field.help)
        ->group(group);
    return;
  }
  std::string help = field.help, type_name;
  if (field.type == OptionType::choice || field.type == OptionType::boolean) {  // its words
    for (const OptionChoice& choice : field.choices) {
      help += "; " + choice.name + ": " + choice.help;
      type_name += (type_name.empty() ? "{" : ",") + choice.name;
    }
    type_name += "}";
  } else {
    type_name =
        std::string(field.type == OptionType::integer ? "INT" : "FLOAT") + " " + range_text(field.low, field.high);
    if (!field.choices.empty()) {  // an integer's word for low
      help += "; " + field.choices[0].name + " (" + std::to_string(int(field.low)) + "): " + field.choices[0].help;
      type_name = field.choices[0].name + "|" + type_name;
    }
  }
  help += " (default " + default_text + (field.varies.empty() ? "" : ", " + field.varies) + ")";
  command.add_option("--" + flag, given[field.name], help)
      ->type_name(type_name)
      ->check(CLI::Validator(
          [&field](std::string& text) -> std::string {
            try {
              field.parse(text);
              return "";
            } catch (const InvalidArgument& problem) {  // the flag already names the option
              const std::string why = problem.what();
              return why.rfind(field.name + " ", 0) == 0 ? why.substr(field.name.size() + 1) : why;
            }
          },
          ""))
      ->group(group);
}

CLI::App* add_command(CLI::App& app, const char* name, const char* summary, const char* details) {
  CLI::App* command = app.add_subcommand(name, summary);
  command->footer(details);
  command->allow_extras();  // reported by `unexpected`, with the closest option
  return command;
}

void add_one_input(CLI::App& command, CommandLine& args, const char* name, const char* what) {
  command.add_option(name, args.input, what)->required();  // a surplus one stays in remaining(): reported
}

void add_input_and_output(CLI::App& command, CommandLine& args, const char* name, const char* what,
                          const char* output) {
  add_one_input(command, args, name, what);
  command.add_option("-o", args.out, output)->required();
}

void add_neutral(CLI::App& command, CommandLine& args) {
  command.add_option("--neutral", args.neutral, "The neutral prototype's stem (default: the first in sorted order)");
}

void add_no_equalize(CLI::App& command, CommandLine& args) {
  command.add_flag("--no-equalize", args.no_equalize, "Keep each prototype's colours (no equalisation to the neutral)");
}

void add_json(CLI::App& command, CommandLine& args, const char* what) { command.add_flag("--json", args.json, what); }

void add_shape_predictor(CLI::App& command, CommandLine& args) {
  command.add_option("--shape-predictor", args.shape_predictor,
                     "dlib's 68-point model file (default: " + default_shape_predictor_path().string() + ")");
}

LandmarkDetector landmark_detector(const CommandLine& args) {
  return LandmarkDetector(args.shape_predictor.value_or(default_shape_predictor_path().string()));
}

fs::path output_folder(const CommandLine& args) {
  fs::create_directories(*args.out);
  return *args.out;
}

std::optional<std::string> closest(const std::string& word, const std::vector<std::string>& names) {
  std::optional<std::string> best;
  size_t best_distance = std::max<size_t>(2, word.size() / 3) + 1;
  for (const std::string& name : names) {
    std::vector<size_t> row(name.size() + 1);
    for (size_t j = 0; j <= name.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= word.size(); ++i) {
      size_t diagonal = row[0];
      row[0] = i;
      for (size_t j = 1; j <= name.size(); ++j) {
        const size_t above = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (word[i - 1] == name[j - 1] ? 0 : 1)});
        diagonal = above;
      }
    }
    if (row[name.size()] < best_distance) best_distance = row[name.size()], best = name;
  }
  return best;
}

namespace {

std::vector<std::string> option_names(const CLI::App& command) {
  std::vector<std::string> names;
  for (const CLI::Option* option : command.get_options()) {
    for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
    for (const std::string& name : option->get_snames()) names.push_back("-" + name);
  }
  return names;
}

}  // namespace

std::string unexpected(const CLI::App& command, const std::string& word) {
  const std::string name = command.get_name();
  if (word.size() > 1 && word[0] == '-') {
    const auto near = closest(word.substr(0, word.find('=')), option_names(command));
    return "unknown option " + word + " for " + name + (near ? " (did you mean " + *near + "?)" : "") +
           "; see 'facesynth " + name + " --help'";
  }
  return "unexpected argument '" + word + "' for " + name + "; see 'facesynth " + name + " --help'";
}

ProgressCallback progress_printer() {
  const bool terminal = ::isatty(STDERR_FILENO);
  auto last_stage = std::make_shared<std::string>();
  return [terminal, last_stage](double fraction, const std::string& stage) {
    if (terminal) {
      const int filled = static_cast<int>(fraction * 30 + 0.5);
      std::cerr << "\r[" << std::string(size_t(filled), '#') << std::string(size_t(30 - filled), ' ') << "] "
                << static_cast<int>(fraction * 100 + 0.5) << "% " << stage << "      " << (fraction >= 1 ? "\n" : "")
                << std::flush;
    } else if (stage != *last_stage) {
      std::cerr << "facesynth: " << stage << " (" << static_cast<int>(fraction * 100 + 0.5) << "%)\n";
    }
    *last_stage = stage;
  };
}

}  // namespace facesynth::cli
