#include "synthesis_options_binding.h"

#include <cmath>

namespace facesynth::python {

py::object option_value(const SynthesisOptionField& field, double value) {
  switch (field.type) {
    case OptionType::real:
      return py::float_(value);
    case OptionType::integer:
      return py::int_(int(value));
    case OptionType::boolean:
      return py::bool_(value != 0);
    case OptionType::choice:
      return py::str(field.text(value));
  }
  return py::none();
}

void apply_synthesis_keywords(const py::kwargs& keywords, SynthesisOptions& options) {
  for (const auto& [key, value] : keywords) {
    const SynthesisOptionField& field = synthesis_option_field(py::str(key));
    if (value.is_none()) continue;
    double number = 0;
    if (field.type == OptionType::choice) {
      number = field.parse(py::str(value));  // a name; anything else is refused by its text
    } else if (field.type == OptionType::boolean) {
      if (!py::isinstance<py::bool_>(value)) throw InvalidArgument(field.name + " must be True or False");
      number = value.cast<bool>() ? 1 : 0;
    } else {
      const bool integral = py::isinstance<py::int_>(value) && !py::isinstance<py::bool_>(value);
      if (!(integral || (field.type == OptionType::real && py::isinstance<py::float_>(value))))
        throw InvalidArgument(field.name + (field.type == OptionType::integer ? " takes an int" : " takes a number") +
                              ", got " + std::string(py::repr(value)));
      number = value.cast<double>();
    }
    set_synthesis_option(options, field.name, number);
  }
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
  for (const SynthesisOptionField& field : synthesis_option_fields()) {
    doc += "  " + field.name + " = " + field.text(field.default_value()) + ": " + field.help;
    for (const OptionChoice& choice : field.choices) doc += "; '" + choice.name + "': " + choice.help;
    if (!field.varies.empty()) doc += " (" + field.varies + ")";
    doc += "\n";
  }
  return doc + "Releases the GIL; safe to call from several threads on one model.";
}

void bind_synthesis_options(py::module_& m) {
  m.def(
      "synthesis_options",
      [] {
        py::list rows;
        for (const SynthesisOptionField& field : synthesis_option_fields()) {
          static const char* const kTypes[] = {"float", "int", "bool", "choice"};
          py::dict row;
          row["name"] = field.name;
          row["label"] = field.label;
          row["help"] = field.help;
          row["type"] = kTypes[int(field.type)];
          const bool ranged = field.type == OptionType::real || field.type == OptionType::integer;
          row["min"] = ranged ? option_value(field, field.low) : py::none();
          row["max"] = ranged && !std::isinf(field.high) ? option_value(field, field.high) : py::none();
          row["default"] = option_value(field, field.default_value());
          py::list choices;
          for (const OptionChoice& choice : field.choices)
            choices.append(py::dict(py::arg("name") = choice.name, py::arg("label") = choice.label,
                                    py::arg("help") = choice.help));
          row["choices"] = choices;
          row["varies"] = field.varies;
          rows.append(row);
        }
        return rows;
      },
      "The options Model.synthesize takes, one dict each: name, label, help, type ('float', 'int', 'bool' or\n"
      "'choice'), min and max (None: unbounded or not a number), default, choices (name, label, help) and\n"
      "varies (how the default differs by model, or ''). The one definition: synthesis_options.h.");
}

}  // namespace facesynth::python
