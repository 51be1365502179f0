// The options tables (option_table.h: synthesis_options.h, face_tracking.h, retargeting.h, model.h's analysis,
// prototype_picking.h, video_evaluation.h) in Python:
// keywords in, rows and values out, docstrings listing them.
#pragma once

#include <facesynth/arkit_solver.h>
#include <facesynth/face_tracking.h>
#include <facesynth/model.h>
#include <facesynth/option_table.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/retargeting.h>
#include <facesynth/synthesis_options.h>
#include <facesynth/video_evaluation.h>

#include <string>
#include <vector>

#include "bindings.h"

namespace facesynth::python {

// A row's value as Python has it: float, int, bool or the choice's name.
py::object option_value(const OptionDescription& field, double value);
// A keyword's Python value as the row's number: a float or an int (real), an int (integer), a bool, or a
// choice's name. ValueError naming the option and what it takes.
double keyword_number(const OptionDescription& field, const py::handle& value);
// One row as the module's *_options() functions list it: name, label, help, type, min, max, default, choices,
// varies.
py::dict option_row(const OptionDescription& field, double default_value);
// "  name = default: help; 'choice': help (varies)\n" for the docstrings.
std::string option_doc_line(const OptionDescription& field, double default_value);

// Each keyword onto `options`: a row's name with a value of its type, or None (left as it is). ValueError
// naming the option and what it takes; an unknown keyword lists the table's names.
template <typename Options>
void apply_keywords(const OptionTable<Options>& table, const py::kwargs& keywords, Options& options) {
  for (const auto& [key, value] : keywords) {
    const OptionField<Options>& field = option_field(table, py::str(key));
    if (!value.is_none()) set_option(table, options, field.name, keyword_number(field, value));
  }
}

template <typename Options>
py::list option_rows(const OptionTable<Options>& table) {
  py::list rows;
  for (const OptionField<Options>& field : table) rows.append(option_row(field, field.default_value()));
  return rows;
}

template <typename Options>
std::string option_doc_lines(const OptionTable<Options>& table) {
  std::string doc;
  for (const OptionField<Options>& field : table) doc += option_doc_line(field, field.default_value());
  return doc;
}

// Model.synthesize's docstring, its keywords listed from the table.
std::string synthesize_docstring();

}  // namespace facesynth::python
