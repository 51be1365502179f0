#include <facesynth/option_table.h>

#include <cmath>

#include "number_text.h"

namespace facesynth {
namespace {

using detail::shortest_text;

std::string choice_list(const OptionDescription& field) {
  std::string list;
  for (size_t i = 0; i < field.choices.size(); ++i)
    list += (i == 0 ? "'" : i + 1 == field.choices.size() ? " or '" : ", '") + field.choices[i].name + "'";
  return list;
}

}  // namespace

std::string range_text(double low, double high) {
  return std::isinf(high) ? ">= " + shortest_text(low) : "in [" + shortest_text(low) + ", " + shortest_text(high) + "]";
}

void throw_unknown_option(const std::string& what, const std::string& name, const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& known : names) list += (list.empty() ? "" : ", ") + known;
  throw InvalidArgument("no " + what + " option '" + name + "' (the options: " + list + ")");
}

std::string OptionDescription::text(double value) const {
  switch (type) {
    case OptionType::boolean:
      if (!choices.empty()) return choices.at(value != 0 ? 0 : 1).name;
      return value != 0 ? "true" : "false";
    case OptionType::choice: return choices.at(size_t(value)).name;
    case OptionType::integer:
      if (!choices.empty() && value == low) return choices[0].name;
      return shortest_text(value);
    default: return shortest_text(value);
  }
}

std::string OptionDescription::problem(double value) const {
  if (type == OptionType::choice) {
    if (value == std::floor(value) && value >= 0 && value < double(choices.size())) return "";
    return name + " must be " + choice_list(*this) + ", got " + shortest_text(value);
  }
  if (type == OptionType::boolean) return value == 0 || value == 1 ? "" : name + " must be true or false";
  const std::string kind = type == OptionType::integer ? "an integer " : "";
  const bool whole = type != OptionType::integer || value == std::floor(value);
  if (!(std::isfinite(value) && value >= low && value <= high && whole))
    return name + " must be " + kind + range_text(low, high) + ", got " + shortest_text(value);
  return "";
}

double OptionDescription::parse(const std::string& text) const {
  if (type == OptionType::choice) {
    for (size_t i = 0; i < choices.size(); ++i)
      if (choices[i].name == text) return double(i);
    throw InvalidArgument(name + " must be " + choice_list(*this) + ", got '" + text + "'");
  }
  if (type == OptionType::boolean) {
    if (text == "true" || text == "1" || (!choices.empty() && text == choices[0].name)) return 1;
    if (text == "false" || text == "0" || (!choices.empty() && text == choices[1].name)) return 0;
    throw InvalidArgument(name + " must be " + (choices.empty() ? "true or false" : choice_list(*this)) + ", got '" +
                          text + "'");
  }
  if (type == OptionType::integer && !choices.empty() && text == choices[0].name) return low;
  double value = 0;  // whatever the locale: Blender may run under any LC_NUMERIC
  const char* end = detail::parse_double(text.data(), text.data() + text.size(), value);
  if (end != text.data() + text.size() || !std::isfinite(value))
    throw InvalidArgument(name + " takes a number, got '" + text + "'");
  if (const std::string why = problem(value); !why.empty()) throw InvalidArgument(why);
  return value;
}

}  // namespace facesynth
