#include <facesynth/errors.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/neutral_choice.h>

#include <gtest/gtest.h>

#include "test_support.h"

namespace facesynth {
namespace {

// The 11 sample stills' dlib points and names, in sorted order.
const std::pair<std::vector<Points>, std::vector<std::string>>& sample_faces() {
  static const auto faces = [] {
    const LandmarkDetector detector;
    std::pair<std::vector<Points>, std::vector<std::string>> result;
    for (const auto& path : testing::sample_faces()) {
      result.first.push_back(detector.detect(read_image(path).pixels, path.stem().string()));
      result.second.push_back(path.stem().string());
    }
    return result;
  }();
  return faces;
}

TEST(ChooseNeutral, KeepsAFirstFileThatIsNeutral) {
  const auto& [faces, names] = sample_faces();
  const NeutralChoice choice = choose_neutral(faces, names);
  EXPECT_EQ(choice.index, 0u);
  EXPECT_EQ(choice.reason, "franck_01829: the first in sorted order, its mouth closed and both eyes open");
}

TEST(ChooseNeutral, PassesOverAFirstFileWithEyesHalfShutAndTheMouthOpen) {
  auto [faces, names] = sample_faces();
  // franck_03979 (eyes half shut, mouth open) sorting first, as a stock set's scrunched face does.
  const auto scrunched = std::find(names.begin(), names.end(), "franck_03979") - names.begin();
  std::rotate(faces.begin(), faces.begin() + scrunched, faces.begin() + scrunched + 1);
  std::rotate(names.begin(), names.begin() + scrunched, names.begin() + scrunched + 1);
  ASSERT_EQ(names.front(), "franck_03979");
  const NeutralChoice choice = choose_neutral(faces, names);
  EXPECT_EQ(names[choice.index], "franck_04035");  // closed mouth, eyes open, nearest the median of those
  EXPECT_EQ(choice.reason,
            "franck_04035: nearest the set's median shape among the faces with the mouth closed and both eyes open "
            "(the first in sorted order, franck_03979, has its eyes half shut and its mouth open)");
  EXPECT_EQ(neutral_reason(faces, names, choice.index), choice.reason);
  EXPECT_EQ(neutral_reason(faces, names, 0), "franck_03979: named in prototypes.json or by --neutral");
}

TEST(ChooseNeutral, RelaxesTheRulesWhenNoFaceMeetsThemAndTakesTheFirstOfOtherLayouts) {
  const auto& [faces, names] = sample_faces();
  std::vector<Points> open;
  std::vector<std::string> open_names;
  for (std::size_t i = 0; i < faces.size(); ++i)  // the talking stills alone: every mouth open
    if (names[i] != "franck_01829" && names[i] != "franck_04035") open.push_back(faces[i]), open_names.push_back(names[i]);
  const NeutralChoice choice = choose_neutral(open, open_names);
  EXPECT_NE(choice.reason.find("among the faces with both eyes open (none closes the mouth)"), std::string::npos)
      << choice.reason;
  const std::vector<Points> five = {faces[0].topRows(5), faces[1].topRows(5)};
  EXPECT_EQ(choose_neutral(five, {"b", "a"}).index, 0u);
  EXPECT_THROW(choose_neutral({}, {}), InvalidArgument);
  EXPECT_THROW(choose_neutral(five, {"a"}), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
