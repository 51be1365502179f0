#include <facesynth/arkit_take.h>
#include <facesynth/errors.h>

#include <gtest/gtest.h>

#include <random>

namespace facesynth {
namespace {

ArkitTake random_take(int rows, int rate, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ArkitTake take;
  take.timecode_rate = rate;
  for (int r = 0; r < rows; ++r) {
    ArkitTakeRow row;
    row.time = 3600 * 13 + 5.0 + r / double(rate);  // a time of day, as the phone writes it
    for (int k = 0; k < kArkitShapeCount; ++k) row.weights[k] = unit(random);
    row.head = Eigen::Vector3d(unit(random), unit(random), unit(random)) * 0.2;
    take.rows.push_back(row);
  }
  return take;
}

std::string header_line(const std::string& text) { return text.substr(0, text.find('\n')); }

TEST(ArkitTake, WritesLiveLinkFacesHeaderAndTimecodes) {
  const std::string text = format_arkit_take(random_take(70, 60, 1));
  EXPECT_EQ(header_line(text).substr(0, 46), "Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookD");
  EXPECT_NE(header_line(text).find(",TongueOut,HeadYaw,HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,"
                                   "RightEyeYaw,RightEyePitch,RightEyeRoll"),
            std::string::npos);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 71);
  EXPECT_NE(text.find("\n13:00:05:00.000,61,"), std::string::npos);
  EXPECT_NE(text.find("\n13:00:05:59.000,61,"), std::string::npos);
  EXPECT_NE(text.find("\n13:00:06:09.000,61,"), std::string::npos);
}

TEST(ArkitTake, ReadsBackWhatItWrote) {
  const ArkitTake take = random_take(130, 60, 2);
  const ArkitTake back = parse_arkit_take(format_arkit_take(take), "take.csv");
  EXPECT_EQ(back.timecode_rate, 60);  // inferred from the frame field
  ASSERT_EQ(back.rows.size(), take.rows.size());
  for (std::size_t r = 0; r < take.rows.size(); ++r) {
    EXPECT_NEAR(back.rows[r].time, take.rows[r].time, 1e-9);
    EXPECT_EQ(back.rows[r].weights, take.rows[r].weights);
    EXPECT_EQ(back.rows[r].head, take.rows[r].head);
  }
  EXPECT_EQ(format_arkit_take(back), format_arkit_take(take));
}

TEST(ArkitTake, ReadsColumnsInAnyOrderAndWithoutHead) {
  const std::string text =
      "timecode,jawOpen,EyeBlink_L,MOUTHSMILERIGHT\r\n"
      "00:00:01:28.500,0.5,0.25,0.125\r\n"
      "00:00:01:29.000,0.75,0,1\r\n";
  const ArkitTake take = parse_arkit_take(text, "other.csv");
  EXPECT_FALSE(take.has_head);
  EXPECT_EQ(take.timecode_rate, 30);
  ASSERT_EQ(take.rows.size(), 2u);
  EXPECT_EQ(take.rows[0].weights[arkit_shape_index("jawOpen")], 0.5);
  EXPECT_EQ(take.rows[0].weights[arkit_shape_index("eyeBlinkLeft")], 0.25);
  EXPECT_EQ(take.rows[1].weights[arkit_shape_index("mouthSmileRight")], 1.0);
  EXPECT_DOUBLE_EQ(take.rows[0].time, 1 + 28.5 / 30);
  EXPECT_EQ(take.rows[0].weights.sum(), 0.875);
}

TEST(ArkitTake, ResamplesSixtyFramesASecondToTwentyFourByInterpolation) {
  ArkitTake take;
  take.timecode_rate = 60;
  for (int r = 0; r <= 120; ++r) {
    ArkitTakeRow row;
    row.time = r / 60.0;
    row.weights[0] = r % 2;  // a 30 Hz flicker decimation would alias
    row.weights[1] = r / 120.0;
    take.rows.push_back(row);
  }
  const ArkitTake resampled = resample_arkit_take(take, 24);
  ASSERT_EQ(resampled.rows.size(), 49u);
  EXPECT_EQ(resampled.timecode_rate, 24);
  for (std::size_t n = 0; n < resampled.rows.size(); ++n) {
    EXPECT_NEAR(resampled.rows[n].time, n / 24.0, 1e-12);
    EXPECT_NEAR(resampled.rows[n].weights[1], n / 48.0, 1e-9);
  }
  EXPECT_NEAR(resampled.rows[1].weights[0], 0.5, 1e-9);  // 1/24 s = 2.5 rows: halfway between 0 and 1... of rows 2, 3
}

TEST(ArkitTake, GainsScaleEachGroupsShapesWithinTheirRange) {
  ArkitTake take = random_take(3, 30, 4);
  FaceGroupGains gains;
  gains.jaw = 0.0;
  gains.eyes = 3.0;
  const ArkitTake scaled = scale_arkit_take(take, gains);
  for (std::size_t r = 0; r < take.rows.size(); ++r)
    for (int k = 0; k < kArkitShapeCount; ++k) {
      const double expected = std::min(1.0, take.rows[r].weights[k] * gains[arkit_shape_group(k)]);
      EXPECT_EQ(scaled.rows[r].weights[k], expected) << arkit_basis().names[k];
    }
  EXPECT_EQ(arkit_shape_group(arkit_shape_index("jawOpen")), FaceGroup::jaw);
  EXPECT_EQ(arkit_shape_group(arkit_shape_index("cheekPuff")), FaceGroup::mouth);
  EXPECT_EQ(arkit_shape_group(arkit_shape_index("browInnerUp")), FaceGroup::brows);
  EXPECT_EQ(arkit_shape_group(arkit_shape_index("eyeWideLeft")), FaceGroup::eyes);
}

void expect_error(const std::string& text, const std::string& expected) {
  try {
    parse_arkit_take(text, "bad.csv");
    FAIL() << "no error for: " << text;
  } catch (const FileError& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
    EXPECT_EQ(std::string(error.what()).rfind("bad.csv: ", 0), 0u) << error.what();
  }
}

TEST(ArkitTake, NamesTheRowAndColumnOfBadInput) {
  expect_error("", "is empty");
  expect_error("Timecode,JawOpen\n", "no rows");
  expect_error("frame,x,y\n1,2,3\n", "row 1, column 1 (\"frame\"): not a Live Link Face column");
  expect_error("JawOpen\n0.5\n", "no Timecode column");
  expect_error("Timecode,BlendShapeCount\n00:00:00:00.000,61\n", "no ARKit shape column");
  expect_error("Timecode,JawOpen,jawopen\n", "column 3 (\"jawopen\"): the column appears twice");
  expect_error("Timecode,JawOpen\n00:00:00:00.000,0.5\n00:00:00:01.000,abc\n", "row 3, column 2 (JawOpen): \"abc\" is not a number");
  expect_error("Timecode,JawOpen\n00:00:00:00.000,nan\n", "is not finite");
  expect_error("Timecode,JawOpen\n00:00:00:02.000,0.5\n00:00:00:01.000,0.5\n", "row 3, column 1 (Timecode): 00:00:00:01.000 is not after");
  expect_error("Timecode,JawOpen\n00:00:00,0.5\n", "row 2: column 1: \"00:00:00\" is not a timecode");
  expect_error("Timecode,JawOpen\n00:00:00:00.000,0.5,1\n", "row 2: 3 cells, the header has 2");
  expect_error("Timecode,JawOpen\n00:00:00:130.000,0.5\n", "no timecode rate up to 120");
}

}  // namespace
}  // namespace facesynth
