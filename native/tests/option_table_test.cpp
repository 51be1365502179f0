#include <facesynth/arkit_solver.h>
#include <facesynth/errors.h>
#include <facesynth/face_tracking.h>
#include <facesynth/model.h>
#include <facesynth/option_table.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/retargeting.h>
#include <facesynth/synthesis_options.h>
#include <facesynth/video_evaluation.h>

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace facesynth {
namespace {

// Every row of a table: a unique name, a label and help, a default in its own range, and another allowed
// value, written and read back, changes that row's member alone.
template <typename Options>
void check_table(const OptionTable<Options>& table) {
  EXPECT_FALSE(table.what.empty()) << "a table without the word its messages start with";
  std::set<std::string> names;
  for (const OptionField<Options>& field : table) {
    EXPECT_TRUE(names.insert(field.name).second) << field.name << " twice";
    EXPECT_FALSE(field.label.empty() || field.help.empty()) << field.name;
    EXPECT_EQ(field.problem(field.default_value()), "") << field.name << ": its default is out of its range";
    if (field.type == OptionType::boolean) EXPECT_TRUE(field.choices.empty() || field.choices.size() == 2) << field.name;
    const double other = field.type == OptionType::real ? (std::isinf(field.high) ? field.low + 1 : field.high)
                                                        : field.default_value() == field.high ? field.low : field.high;
    Options options;
    set_option(table, options, field.name, other);
    EXPECT_EQ(field.get(options), other) << field.name;
    EXPECT_EQ(field.parse(field.text(other)), other) << field.name << ": its text does not read back";
    for (const OptionField<Options>& rest : table)
      if (rest.name != field.name) EXPECT_EQ(rest.get(options), rest.default_value()) << field.name << " wrote " << rest.name;
  }
}

TEST(OptionTables, EachRowReadsAndWritesItsOwnMember) {
  check_table(synthesis_option_fields());
  check_table(tracking_option_fields());
  check_table(retarget_option_fields());
  check_table(analysis_option_fields());
  check_table(prototype_pick_option_fields());
  check_table(video_evaluation_option_fields());
  check_table(arkit_solve_option_fields());
}

TEST(OptionTables, ABooleanWithWordsTakesThemAndTrueOrFalse) {
  const OptionField<RetargetOptions>& head = option_field(retarget_option_fields(), "head_motion");
  EXPECT_EQ(head.parse("keep"), 1.0);
  EXPECT_EQ(head.parse("remove"), 0.0);
  EXPECT_EQ(head.parse("false"), 0.0);
  EXPECT_EQ(head.text(0), "remove");
  try {
    head.parse("off");
    ADD_FAILURE() << "'off' was taken";
  } catch (const InvalidArgument& problem) {
    EXPECT_STREQ(problem.what(), "head_motion must be 'keep' or 'remove', got 'off'");
  }
  EXPECT_EQ(option_field(tracking_option_fields(), "smoothing").parse("none"), 0.0);
}

TEST(OptionTables, AnIntegerWithAWordTakesItForItsLowestValue) {
  const OptionField<AnalysisOptions>& regions = option_field(analysis_option_fields(), "regions");
  EXPECT_EQ(regions.parse("auto"), 0.0);
  EXPECT_EQ(regions.parse("12"), 12.0);
  EXPECT_EQ(regions.text(0), "auto");
  EXPECT_EQ(regions.text(12), "12");
  EXPECT_EQ(regions.text(regions.default_value()), "auto");
  AnalysisOptions options;
  set_option(analysis_option_fields(), options, "regions", 12);
  EXPECT_EQ(options.segmentation.regions, std::optional<int>(12));
  set_option(analysis_option_fields(), options, "regions", 0);
  EXPECT_FALSE(options.segmentation.regions.has_value());  // auto: normalized cuts' criterion
  EXPECT_THROW(regions.parse("lots"), InvalidArgument);
}

TEST(OptionTables, ChecksNameTheTableAndTheLimit) {
  TrackingOptions tracking;
  tracking.one_euro.beta = -1;
  try {
    check_tracking_options(tracking);
    ADD_FAILURE() << "a negative beta passed";
  } catch (const InvalidArgument& problem) {
    EXPECT_STREQ(problem.what(), "tracking: beta must be >= 0, got -1");
  }
  tracking = {};
  tracking.one_euro.derivative_cutoff = 0;  // not a row, still checked
  EXPECT_THROW(check_tracking_options(tracking), InvalidArgument);
  RetargetOptions retargeting;
  EXPECT_THROW(set_option(retarget_option_fields(), retargeting, "strength", 11), InvalidArgument);
  try {
    option_field(retarget_option_fields(), "strenght");
    ADD_FAILURE() << "a misspelt name was found";
  } catch (const InvalidArgument& problem) {
    EXPECT_STREQ(problem.what(), "no retargeting option 'strenght' (the options: head_motion, strength)");
  }
}

TEST(OptionTables, NumbersReadTheSameInAnyLocale) {
  // parse() reads "0.5" as the C locale does, whatever LC_NUMERIC a host (Blender) set.
  const OptionField<TrackingOptions>& lost = option_field(tracking_option_fields(), "lost_below");
  EXPECT_EQ(lost.parse("0.5"), 0.5);
  EXPECT_THROW(lost.parse("0,5"), InvalidArgument);
  EXPECT_THROW(lost.parse(" 0.5"), InvalidArgument);
  EXPECT_THROW(lost.parse(""), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
