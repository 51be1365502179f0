#include <facesynth/errors.h>
#include <facesynth/model.h>
#include <facesynth/synthesis_options.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

namespace facesynth {
namespace {

constexpr double kUnbounded = std::numeric_limits<double>::infinity();

std::vector<SynthesisOptionField> synthesis_rows() {
  using O = SynthesisOptions;
  return {
      {"method", "Method", "Multi-layer (the paper's) or blend shape (Zhang et al.'s, the baseline)",
       OptionType::choice, 0, 1,
       {{"multilayer", "Multi-layer", "Coarse band blended, detail matched per cell: keeps wrinkles and pores"},
        {"blendshape", "Blend shape", "Every band blended: smoother"}},
       "",
       [](const O& o) { return double(o.method); },
       [](O& o, double v) { o.method = SynthesisMethod(int(v)); }},
      {"threshold", "Threshold τ",
       "Maximum-effect enhancement (§4.5): a region whose dominant prototype weighs more takes its detail from it",
       OptionType::real, 0, 1, {}, "",
       [](const O& o) { return o.threshold; }, [](O& o, double v) { o.threshold = v; }},
      {"candidate_weight", "Candidate weight",
       "Only prototypes whose region weight is at least this fraction of the region's largest take part in the "
       "σ match (0: all)",
       OptionType::real, 0, 1, {}, "",
       [](const O& o) { return o.candidate_weight; }, [](O& o, double v) { o.candidate_weight = v; }},
      {"selection_smoothing", "Selection smoothing",
       "Cells around each cell whose σ distances are averaged before the pick (0: per cell, as the paper)",
       OptionType::integer, 0, 16, {}, "",
       [](const O& o) { return double(o.selection_smoothing); },
       [](O& o, double v) { o.selection_smoothing = int(v); }},
      {"blended_levels", "Blended levels",
       "Coarsest band levels blended by the region weights like the lowpass instead of picked (0 with "
       "restored_levels 0: the paper's tile choice at every level; more than the model has: all)",
       OptionType::integer, 0, 16, {}, "1 for UV maps",
       [](const O& o) { return double(o.blended_levels); }, [](O& o, double v) { o.blended_levels = int(v); }},
      {"restored_levels", "Restored levels",
       "Of the blended levels, the finest this many get their energy restored (more: all)",
       OptionType::integer, 0, 16, {}, "1 for UV maps",
       [](const O& o) { return double(o.restored_levels); }, [](O& o, double v) { o.restored_levels = int(v); }},
      {"restore_limit", "Restore limit", "Largest energy gain of a restored level", OptionType::real, 1, kUnbounded,
       {}, "", [](const O& o) { return o.restore_limit; }, [](O& o, double v) { o.restore_limit = v; }},
      {"rim_fraction", "Rim fraction",
       "The face's rim taken from the outside's source, as a fraction of the face's size (0: no rim)",
       OptionType::real, 0, 0.5, {}, "0 for float maps",
       [](const O& o) { return o.rim_fraction.value_or(kPhotoRimFraction); },
       [](O& o, double v) { o.rim_fraction = v; }},
      {"outside", "Outside", "Who gives the outside of the face and its rim", OptionType::choice, 0, 1,
       {{"neutral", "Neutral", "The neutral: no ghost of two silhouettes on the way between prototypes"},
        {"dominant", "Dominant",
         "The prototype that dominates the whole face: it comes back whole at its own points, but reaching it "
         "dissolves one head outline into another"}},
       "",
       [](const O& o) { return double(o.outside); }, [](O& o, double v) { o.outside = OutsideSource(int(v)); }},
      {"post_warp", "Post-warp",
       "Warp the result to the points (false: the expression's texture in the neutral's geometry, paper Fig. 7)",
       OptionType::boolean, 0, 1, {}, "",
       [](const O& o) { return o.post_warp ? 1.0 : 0.0; }, [](O& o, double v) { o.post_warp = v != 0; }},
  };
}

}  // namespace

SynthesisOptions recommended_synthesis_options(const Model& model) {
  SynthesisOptions options;
  if (model.kind == ModelKind::uv_map) options.blended_levels = 1, options.restored_levels = 1;
  options.rim_fraction = model.source_depth == CV_32F ? 0.0 : kPhotoRimFraction;
  return options;
}

const OptionTable<SynthesisOptions>& synthesis_option_fields() {
  static const OptionTable<SynthesisOptions> table{"synthesis", synthesis_rows()};
  return table;
}

const SynthesisOptionField& synthesis_option_field(const std::string& name) {
  return option_field(synthesis_option_fields(), name);
}

void set_synthesis_option(SynthesisOptions& options, const std::string& name, double value) {
  set_option(synthesis_option_fields(), options, name, value);
}

void check_synthesis_options(const SynthesisOptions& options) {
  check_options(synthesis_option_fields(), options);
  if (!(options.weight_floor >= 0 && options.weight_floor < 1))
    throw InvalidArgument("synthesis: weight_floor must be in [0, 1)");
}

}  // namespace facesynth
