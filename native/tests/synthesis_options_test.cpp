#include <facesynth/errors.h>
#include <facesynth/synthesis_options.h>

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace facesynth {
namespace {

TEST(SynthesisOptionFields, HaveTheRowsTheAddOnAndTheCliRelyOn) {
  std::set<std::string> names;
  for (const SynthesisOptionField& field : synthesis_option_fields()) names.insert(field.name);
  EXPECT_TRUE(names.count("rim_fraction") && names.count("method") && names.count("post_warp"));
}

TEST(SynthesisOptionFields, RefuseValuesOutsideTheirRangeWithTheLimit) {
  const SynthesisOptionField& threshold = synthesis_option_field("threshold");
  EXPECT_EQ(threshold.problem(2), "threshold must be in [0, 1], got 2");
  EXPECT_NE(threshold.problem(std::nan("")), "");
  EXPECT_EQ(synthesis_option_field("blended_levels").problem(1.5), "blended_levels must be an integer in [0, 16], got 1.5");
  EXPECT_EQ(synthesis_option_field("restore_limit").problem(INFINITY), "restore_limit must be >= 1, got inf");
  EXPECT_EQ(synthesis_option_field("method").parse("blendshape"), 1.0);
  EXPECT_EQ(synthesis_option_field("outside").text(1), "dominant");
  EXPECT_EQ(synthesis_option_field("post_warp").parse("false"), 0.0);
  EXPECT_THROW(synthesis_option_field("method").parse("magic"), InvalidArgument);
  EXPECT_THROW(synthesis_option_field("threshold").parse("0.5x"), InvalidArgument);
  EXPECT_THROW(synthesis_option_field("treshold"), InvalidArgument);
  SynthesisOptions options;
  EXPECT_THROW(set_synthesis_option(options, "rim_fraction", 0.6), InvalidArgument);
  EXPECT_NO_THROW(check_synthesis_options(options));
  options.restored_levels = -1;
  EXPECT_THROW(check_synthesis_options(options), InvalidArgument);
  options.restored_levels = 2, options.weight_floor = 1;
  EXPECT_THROW(check_synthesis_options(options), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
