// The options of online synthesis (synthesis.h), and the one table that describes the user-facing ones
// (option_table.h): their names, labels, help, ranges and defaults. The Python module's keywords and its stub,
// the CLI's flags and the Blender add-on's properties are all made from synthesis_option_fields(); adding an
// option is its member below and its row in synthesis_options.cpp.
#pragma once

#include <facesynth/option_table.h>
#include <facesynth/region_weights.h>

#include <optional>
#include <string>
#include <vector>

namespace facesynth {

struct Model;

enum class SynthesisMethod { multilayer, blendshape };

// Who gives the outside of the face and its rim (synthesis.h step 3): always the neutral, or the prototype
// that dominates the whole face when one does.
enum class OutsideSource { neutral, dominant };

// The rim of a photo's face taken from the outside's source, of the face's size (√ of its mask's area).
constexpr double kPhotoRimFraction = 0.07;

struct SynthesisOptions {
  SynthesisMethod method = SynthesisMethod::multilayer;
  double threshold = 0.65;           // maximum-effect enhancement (§4.5)
  double candidate_weight = 0.0;     // σ-match candidates: prototypes with w_i >= this times the largest w
  int selection_smoothing = 2;       // σ distances averaged over cells this close (0: per cell, the paper)
  int blended_levels = 3;            // coarsest band levels blended like the lowpass (paper: 0)
  int restored_levels = 2;           // of those, the finest this many energy-restored (step 4b)
  double restore_limit = 2.0;        // largest gain of the energy restoration
  std::optional<double> rim_fraction;  // step 3's rim; unset: kPhotoRimFraction, 0 for float maps
  OutsideSource outside = OutsideSource::neutral;
  bool post_warp = true;             // false: the expression texture in the neutral geometry (paper Fig. 7)
  // Internal tuning, not in the table (no caller has needed to change them):
  double threshold_softness = 0.05;   // the §4.5 switch ramps over [threshold - s, threshold + s]
  double selection_softness = 0.005;  // softmin temperature of the σ match (relative σ distance)
  double weight_floor = 0.02;         // soft threshold of the region weights (step 2), in [0, 1)
  bool compensate_post_warp = true;   // multilayer: the finest layer scaled by what the post-warp's
                                      // resampling takes of the finest band there (post_warp_gain.h)
  RegionWeightOptions weights;
};

// The defaults for a model: SynthesisOptions{} but blended_levels 1 and restored_levels 1 for UV maps, and
// rim_fraction 0 for float maps (a displacement in UV space has no silhouette against a background). Why
// UV maps blend fewer levels: docs/design-notes.md, "Synthesis".
SynthesisOptions recommended_synthesis_options(const Model& model);

// One user-facing member of SynthesisOptions.
using SynthesisOptionField = OptionField<SynthesisOptions>;

// The rows, in the order help and panels list them.
const OptionTable<SynthesisOptions>& synthesis_option_fields();
// The row called `name`; InvalidArgument listing the names otherwise.
const SynthesisOptionField& synthesis_option_field(const std::string& name);
// options.name = value after field.problem(value) is empty; InvalidArgument("synthesis: " + that problem) otherwise.
void set_synthesis_option(SynthesisOptions& options, const std::string& name, double value);
// InvalidArgument("synthesis: " + problem) for the first member out of its range, also weight_floor.
void check_synthesis_options(const SynthesisOptions& options);

}  // namespace facesynth
