// One table per options struct (synthesis_options.h, face_tracking.h, retargeting.h): each user-facing member's
// name, label, help, range and default, written once. The CLI's flags, the Python module's keywords and
// docstrings, its stub and the Blender add-on's properties are all made from the tables.
#pragma once

#include <facesynth/errors.h>

#include <string>
#include <vector>

namespace facesynth {

// What a row's value is. Every value travels as a double: integers and booleans (0 or 1) exactly, a choice
// as the index of its name.
enum class OptionType { real, integer, boolean, choice };

struct OptionChoice {
  std::string name;   // the value as text: the module's and the CLI's spelling; the add-on's is upper case
  std::string label;  // a short title
  std::string help;
};

// One row, whatever struct it belongs to.
struct OptionDescription {
  std::string name;   // snake_case: the module's keyword and the add-on's property; the CLI's flag is
                      // --name-with-dashes (--no-name for a boolean that defaults to true and has no words)
  std::string label;  // a short title (the add-on's property name)
  std::string help;   // what it does
  OptionType type;
  double low, high;   // real and integer: the range, inclusive (high = infinity: no upper limit)
  // choice: the values, in index order. boolean: empty, or the CLI's two words for true and false
  // (--head-motion keep|remove), which the CLI and parse() take; the module and the add-on take a bool.
  // integer: empty, or one word for `low` (regions: 0 is "auto"), which the CLI and the module take too.
  std::vector<OptionChoice> choices;
  std::string varies;  // how the default differs by model (synthesis), or empty

  // The value as the user writes it: "0.65", "3" (or an integer's word for low), "true" (or a boolean's word),
  // "dominant".
  std::string text(double value) const;
  // Why `value` is not one this option takes ("threshold must be in [0, 1], got 2"), or empty.
  std::string problem(double value) const;
  // `text` as a value (a number, true/false or a boolean's word, or a choice's name); InvalidArgument naming
  // the option and what it takes otherwise.
  double parse(const std::string& text) const;
};

// A row of the table of `Options`: its description and how to read and write its member.
template <typename Options>
struct OptionField : OptionDescription {
  double (*get)(const Options&);
  void (*set)(Options&, double);

  double default_value() const { return get(Options{}); }
};

// A range in the words every message and help text uses: "in [0, 1]", or ">= 1" when high is infinite.
std::string range_text(double low, double high);

// The table of one options struct: its rows, in the order help and panels list them, and the word its
// messages start with ("tracking: beta must be >= 0, got -1").
template <typename Options>
struct OptionTable {
  std::string what;  // "synthesis", "tracking", ...
  std::vector<OptionField<Options>> rows;

  auto begin() const { return rows.begin(); }
  auto end() const { return rows.end(); }
};

// InvalidArgument("no <what> option 'name' (the options: ...)").
[[noreturn]] void throw_unknown_option(const std::string& what, const std::string& name,
                                       const std::vector<std::string>& names);

// The row of `table` called `name`; InvalidArgument listing the names otherwise.
template <typename Options>
const OptionField<Options>& option_field(const OptionTable<Options>& table, const std::string& name) {
  std::vector<std::string> names;
  for (const OptionField<Options>& field : table) {
    if (field.name == name) return field;
    names.push_back(field.name);
  }
  throw_unknown_option(table.what, name, names);
}

// InvalidArgument("<what>: " + the problem) unless the row `name` takes `value`.
template <typename Options>
void check_option(const OptionTable<Options>& table, const std::string& name, double value) {
  if (const std::string why = option_field(table, name).problem(value); !why.empty())
    throw InvalidArgument(table.what + ": " + why);
}

// options.name = value after check_option.
template <typename Options>
void set_option(const OptionTable<Options>& table, Options& options, const std::string& name, double value) {
  check_option(table, name, value);
  option_field(table, name).set(options, value);
}

// InvalidArgument("<what>: " + problem) for the first row whose member is out of its range.
template <typename Options>
void check_options(const OptionTable<Options>& table, const Options& options) {
  for (const OptionField<Options>& field : table)
    if (const std::string why = field.problem(field.get(options)); !why.empty())
      throw InvalidArgument(table.what + ": " + why);
}

}  // namespace facesynth
