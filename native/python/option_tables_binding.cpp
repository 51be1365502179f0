#include "option_tables_binding.h"

#include <cmath>

namespace facesynth::python {

py::object option_value(const OptionDescription& field, double value) {
  switch (field.type) {
    case OptionType::real:
      return py::float_(value);
    case OptionType::integer:
      if (!field.choices.empty() && value == field.low) return py::str(field.choices[0].name);  // regions: "auto"
      return py::int_(int(value));
    case OptionType::boolean:
      return py::bool_(value != 0);
    case OptionType::choice:
      return py::str(field.text(value));
  }
  return py::none();
}

double keyword_number(const OptionDescription& field, const py::handle& value) {
  if (field.type == OptionType::choice) return field.parse(py::str(value));  // a name; anything else is refused
  if (field.type == OptionType::boolean) {
    if (!py::isinstance<py::bool_>(value)) throw InvalidArgument(field.name + " must be True or False");
    return value.cast<bool>() ? 1 : 0;
  }
  if (field.type == OptionType::integer && !field.choices.empty() && py::isinstance<py::str>(value)) {
    if (py::str(value).cast<std::string>() == field.choices[0].name) return field.low;
    throw InvalidArgument(field.name + " takes an int or '" + field.choices[0].name + "', got " +
                          std::string(py::repr(value)));
  }
  const bool integral = py::isinstance<py::int_>(value) && !py::isinstance<py::bool_>(value);
  if (!(integral || (field.type == OptionType::real && py::isinstance<py::float_>(value))))
    throw InvalidArgument(field.name + (field.type == OptionType::integer ? " takes an int" : " takes a number") +
                          ", got " + std::string(py::repr(value)));
  return value.cast<double>();
}

py::dict option_row(const OptionDescription& field, double default_value) {
  static const char* const kTypes[] = {"float", "int", "bool", "choice"};
  py::dict row;
  row["name"] = field.name;
  row["label"] = field.label;
  row["help"] = field.help;
  row["type"] = kTypes[int(field.type)];
  const bool ranged = field.type == OptionType::real || field.type == OptionType::integer;
  const auto number = [&](double value) -> py::object {  // the range as numbers, whatever word low has
    return field.type == OptionType::integer ? py::object(py::int_(int(value))) : py::object(py::float_(value));
  };
  row["min"] = ranged ? number(field.low) : py::none();
  row["max"] = ranged && !std::isinf(field.high) ? number(field.high) : py::none();
  row["default"] = option_value(field, default_value);
  py::list choices;
  for (const OptionChoice& choice : field.choices)
    choices.append(py::dict(py::arg("name") = choice.name, py::arg("label") = choice.label,
                            py::arg("help") = choice.help));
  row["choices"] = choices;
  row["varies"] = field.varies;
  return row;
}

std::string option_doc_line(const OptionDescription& field, double default_value) {
  // The module's spelling of the default: a bool as Python writes it, whatever the CLI's words.
  const std::string value = field.type == OptionType::boolean ? (default_value != 0 ? "True" : "False")
                                                              : field.text(default_value);
  std::string line = "  " + field.name + " = " + value + ": " + field.help;
  if (field.type == OptionType::choice)
    for (const OptionChoice& choice : field.choices) line += "; '" + choice.name + "': " + choice.help;
  if (field.type == OptionType::integer && !field.choices.empty())  // regions: 'auto' or a count
    line += "; '" + field.choices[0].name + "' (or " + std::to_string(int(field.low)) + "): " + field.choices[0].help;
  if (!field.varies.empty()) line += " (" + field.varies + ")";
  return line + "\n";
}

std::string synthesize_docstring() {
  std::string doc =
      "The expression at `points`: float32 (H, W, C). Points: (N, 2) image coordinates for photo models,\n"
      "(N, 3) feature-vertex positions (the mesh's local frame) for UV models (kind 'uv_map').\n"
      "out: optional preallocated C-contiguous float32 (H, W, C) array, written in place and returned.\n"
      "layout: 'hwc' (default) gives (H, W, C) top row first, values as the prototypes hold them; 'blender'\n"
      "gives (H, W, 4) as a Blender image's pixels: rows bottom to top, RGB (grey repeated), alpha 1, and\n"
      "scene-linear (8/16-bit photos sRGB-decoded; float prototypes unchanged), ready for foreach_set\n"
      "(a UV model's signed offsets as they are: a Displace modifier reads them with its texture's\n"
      "use_clamp off).\n"
      "Keyword options (synthesis_options(); native/include/facesynth/synthesis_options.h), unset or None:\n"
      "the model's default (Model.recommended_options):\n";
  doc += option_doc_lines(synthesis_option_fields());
  return doc + "Releases the GIL; safe to call from several threads on one model.";
}

void bind_option_tables(py::module_& m) {
  const char* const kRowsDoc =
      " one dict each: name, label, help, type ('float', 'int', 'bool' or 'choice'), min and max (None:\n"
      "unbounded or not a number), default, choices (name, label, help; for a bool, the CLI's words for True and\n"
      "False, if any) and varies (how the default differs by model, or '').";
  m.def("synthesis_options", [] { return option_rows(synthesis_option_fields()); },
        (std::string("The options Model.synthesize takes (the one definition: synthesis_options.h),") + kRowsDoc).c_str());
  m.def("tracking_options", [] { return option_rows(tracking_option_fields()); },
        (std::string("The options track() takes (the one definition: face_tracking.h),") + kRowsDoc).c_str());
  m.def("analysis_options", [] { return option_rows(analysis_option_fields()); },
        (std::string("The options Model.analyze takes (the one definition: model.h),") + kRowsDoc).c_str());
  m.def("prototype_pick_options", [] { return option_rows(prototype_pick_option_fields()); },
        (std::string("The options pick_prototypes() takes (the one definition: prototype_picking.h),") + kRowsDoc)
            .c_str());
  m.def("video_evaluation_options", [] { return option_rows(video_evaluation_option_fields()); },
        (std::string("The options evaluate_video() takes besides the synthesis options (video_evaluation.h),") +
         kRowsDoc).c_str());
  m.def("arkit_solve_options", [] { return option_rows(arkit_solve_option_fields()); },
        (std::string("The options arkit_take() takes (the one definition: arkit_solver.h),") + kRowsDoc).c_str());
  m.def("retarget_options", [] { return option_rows(retarget_option_fields()); },
        (std::string("The options retarget() and retarget_take() take (the one definition: retargeting.h),") +
         kRowsDoc).c_str());
}

}  // namespace facesynth::python
