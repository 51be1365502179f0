// The synthesis options table (synthesis_options.h) in Python: keywords in, values out.
#pragma once

#include <facesynth/synthesis_options.h>

#include <string>

#include "bindings.h"

namespace facesynth::python {

// Each keyword onto `options`: a row's name with a value of its type (a float, an int, a bool, a choice's
// name) or None (left as it is: the model's default). ValueError naming the option and what it takes.
void apply_synthesis_keywords(const py::kwargs& keywords, SynthesisOptions& options);

// A row's value as Python has it: float, int, bool or the choice's name.
py::object option_value(const SynthesisOptionField& field, double value);

// Model.synthesize's docstring, its keywords listed from the table.
std::string synthesize_docstring();

}  // namespace facesynth::python
