#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>

#include <set>
#include <string>

#include "test_support.h"

namespace facesynth {
namespace {

// A plausible frontal 68-point face: the sample's detected points are not needed for geometry tests.
Points synthetic_face() {
  Points p(68, 2);
  for (int i = 0; i <= 16; ++i) p.row(i) << 100 + 12.5 * i, 200 + 60 * std::sin(CV_PI * i / 16);  // jaw
  for (int i = 0; i < 5; ++i) p.row(17 + i) << 115 + 15 * i, 110 - 5 * std::sin(CV_PI * i / 4);   // brows
  for (int i = 0; i < 5; ++i) p.row(22 + i) << 225 + 15 * i, 110 - 5 * std::sin(CV_PI * i / 4);
  for (int i = 0; i < 4; ++i) p.row(27 + i) << 200, 130 + 15 * i;                                  // nose
  for (int i = 0; i < 5; ++i) p.row(31 + i) << 180 + 10 * i, 190 + (i == 2 ? 5 : 0);
  for (int eye = 0; eye < 2; ++eye) {
    const double cx = eye == 0 ? 150 : 250;
    for (int i = 0; i < 6; ++i)
      p.row(36 + 6 * eye + i) << cx + 18 * std::cos(CV_PI * i / 3 + CV_PI), 135 + 6 * std::sin(CV_PI * i / 3 + CV_PI);
  }
  for (int i = 0; i < 12; ++i) p.row(48 + i) << 200 + 35 * std::cos(CV_PI * (1 + i / 6.0)), 235 + 12 * std::sin(CV_PI * (1 + i / 6.0));
  for (int i = 0; i < 8; ++i) p.row(60 + i) << 200 + 25 * std::cos(CV_PI * (1 + i / 4.0)), 235 + 4 * std::sin(CV_PI * (1 + i / 4.0));
  return p;
}

TEST(Dlib68Layout, SymmetricPairsAreADisjointInvolution) {
  std::set<int> seen;
  for (const auto& [i, j] : dlib68_symmetric_pairs()) {
    EXPECT_NE(i, j);
    EXPECT_TRUE(seen.insert(i).second);
    EXPECT_TRUE(seen.insert(j).second);
    EXPECT_LT(std::max(i, j), 68);
  }
  // Self-symmetric points: chin, nose bridge and tip, lip centres.
  for (int centre : {8, 27, 28, 29, 30, 33, 51, 57, 62, 66}) EXPECT_FALSE(seen.count(centre)) << centre;
  EXPECT_EQ(seen.size(), 58u);
  // The synthetic face is left-right symmetric about x = 200, so mirroring maps each point onto its pair.
  const Points face = synthetic_face();
  for (const auto& [i, j] : dlib68_symmetric_pairs()) {
    EXPECT_NEAR(400 - face(i, 0), face(j, 0), 1e-6) << i << "," << j;
    EXPECT_NEAR(face(i, 1), face(j, 1), 1e-6) << i << "," << j;
  }
}

TEST(Dlib68Layout, PointNamesAreUniqueAndMirrorAcrossTheSymmetricPairs) {
  const std::vector<std::string> names = dlib68_point_names();
  ASSERT_EQ(names.size(), size_t(kDlibPointCount));
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  EXPECT_EQ(names[48], "mouth_corner_l");
  EXPECT_EQ(names[8], "chin");
  EXPECT_EQ(names[30], "nose_tip");
  // A pair's names differ only in _l_ / _r_ (or a trailing _l / _r), except the jaw's numbered points.
  auto mirrored = [](std::string name) {
    for (size_t i = 0; i + 1 < name.size(); ++i)
      if (name[i] == '_' && (name[i + 1] == 'l' || name[i + 1] == 'r') && (i + 2 == name.size() || name[i + 2] == '_')) {
        name[i + 1] = name[i + 1] == 'l' ? 'r' : 'l';
        return name;
      }
    return name;
  };
  for (const auto& [i, j] : dlib68_symmetric_pairs())
    if (i > 16) EXPECT_EQ(mirrored(names[size_t(i)]), names[size_t(j)]) << i << " " << j;
}

TEST(ForeheadPoints, SitAboveTheBrowsAndFollowTheHeadButNotTheBrows) {
  const Points face = synthetic_face();
  const Points forehead = forehead_points(face);
  ASSERT_EQ(forehead.rows(), 7);
  const double highest_brow = face.middleRows(17, 10).col(1).minCoeff();
  EXPECT_LT(forehead.col(1).maxCoeff(), highest_brow - 30);
  Similarity head;
  head << 0.8 * std::cos(0.3), -0.8 * std::sin(0.3), 40, 0.8 * std::sin(0.3), 0.8 * std::cos(0.3), -25;
  EXPECT_LT((forehead_points(apply_similarity(head, face)) - apply_similarity(head, forehead)).cwiseAbs().maxCoeff(), 1e-9);
  Points raised = face;
  raised.middleRows(17, 10).col(1).array() -= 20;
  EXPECT_LT((forehead_points(raised) - forehead).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(with_forehead_points(face).rows(), 75);
  EXPECT_EQ(with_forehead_points(face.topRows(30)).rows(), 30);
}

TEST(FaceMask, CoversLandmarksAndForeheadButNotTheCorners) {
  const Points face = synthetic_face();
  const cv::Mat mask = face_mask(face, {400, 320});
  for (Eigen::Index i = 0; i < face.rows(); ++i)
    EXPECT_GT(mask.at<unsigned char>(cvRound(face(i, 1)), cvRound(face(i, 0))), 0) << i;
  EXPECT_GT(mask.at<unsigned char>(70, 200), 0);  // forehead, above the brows
  EXPECT_EQ(mask.at<unsigned char>(5, 5), 0);
  const cv::Mat skin = skin_mask(face, {400, 320});
  EXPECT_EQ(skin.at<unsigned char>(235, 200), 0);  // inner mouth
  EXPECT_EQ(skin.at<unsigned char>(135, 150), 0);  // eye
  EXPECT_GT(skin.at<unsigned char>(200, 140), 0);  // cheek
  // Other layouts: the hull raised by 40% of its height.
  const cv::Mat other = face_mask(face.topRows(17), {400, 320});
  EXPECT_GT(other.at<unsigned char>(200, 200), 0);
}

}  // namespace
}  // namespace facesynth

namespace facesynth {
namespace {

TEST(HeadTurn, ReadsAFrontalFaceAsZeroAndATurnedOneWithItsSignAndSize) {
  const Points frontal = synthetic_face();
  EXPECT_NEAR(head_turn_degrees(frontal), 0.0, 1.0);
  // A head turned by 30° (seen from above: jaw ends at ±R, nose tip 0.8 R in front), projected.
  const double radius = 100, yaw = 30 * CV_PI / 180;
  Points turned = frontal;
  const double centre = 0.5 * (frontal(0, 0) + frontal(16, 0));
  turned(0, 0) = centre - radius * std::cos(yaw), turned(16, 0) = centre + radius * std::cos(yaw);
  turned(30, 0) = centre + 0.8 * radius * std::sin(yaw);
  EXPECT_NEAR(head_turn_degrees(turned), 30.0, 0.5);
  Points mirrored = turned;
  mirrored.col(0) = 2 * centre - turned.col(0).array();
  mirrored.row(0).swap(mirrored.row(16));  // the jaw's ends swap sides in a mirror image
  EXPECT_NEAR(head_turn_degrees(mirrored), -30.0, 0.5);
  EXPECT_TRUE(std::isnan(head_turn_degrees(Points(frontal.topRows(40)))));  // not the 68 layout
}

TEST(FaceGroupGains, ParseNamedGroupsAndRefuseOthers) {
  const FaceGroupGains gains = parse_face_group_gains("brows=1.5,mouth=0");
  EXPECT_EQ(gains.brows, 1.5);
  EXPECT_EQ(gains.mouth, 0.0);
  EXPECT_EQ(gains.jaw, 1.0);
  EXPECT_EQ(gains[dlib68_group(19)], 1.5);
  EXPECT_EQ(gains[dlib68_group(30)], 1.0);  // the nose: no gain of its own
  EXPECT_EQ(dlib68_group(8), FaceGroup::jaw);
  EXPECT_EQ(dlib68_group(40), FaceGroup::eyes);
  EXPECT_EQ(dlib68_group(60), FaceGroup::mouth);
  EXPECT_TRUE(parse_face_group_gains("").all_one());
  EXPECT_THROW(parse_face_group_gains("cheeks=2"), InvalidArgument);
  EXPECT_THROW(parse_face_group_gains("eyes"), InvalidArgument);
  EXPECT_THROW(parse_face_group_gains("eyes=2x"), InvalidArgument);
  EXPECT_THROW(parse_face_group_gains("eyes=11"), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
