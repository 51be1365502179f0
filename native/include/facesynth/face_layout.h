// What facesynth knows about the default 68-point layout (dlib / iBUG 300-W): mirror pairs, feature lines,
// and the geometry derived from it (virtual forehead points, face and skin masks).
//
//   0-16 jaw (subject's right to left), 17-21 / 22-26 brows, 27-30 nose bridge, 31-35 nostrils,
//   36-41 / 42-47 eyes, 48-59 outer lips, 60-67 inner lips.
#pragma once

#include <facesynth/points.h>

#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace facesynth {

constexpr int kDlibPointCount = 68;

// The parts of the face a performance's gain is set for: a gain of 0 holds the part at its neutral, 2 doubles its
// motion. Points: jaw 0-16, brows 17-26, eyes 36-47, mouth 48-67 (the nose, 27-35, moves with the strength
// alone); ARKit shapes (arkit_basis.h) by name: jaw*, brow*, eye*, and mouth*, cheek*, nose*, tongueOut.
enum class FaceGroup { jaw, brows, eyes, mouth, none };

struct FaceGroupGains {
  double jaw = 1.0, brows = 1.0, eyes = 1.0, mouth = 1.0;

  double operator[](FaceGroup group) const;
  bool all_one() const;
};

constexpr double kMaxFaceGroupGain = 10.0;

// The group of a 68-layout point (FaceGroup::none for the nose).
FaceGroup dlib68_group(int point);

// "jaw", "brows", "eyes", "mouth".
const char* face_group_name(FaceGroup group);

// The gain of the group named `name` ("jaw", "brows", "eyes", "mouth") in `gains`; InvalidArgument naming an
// unknown group.
double& face_group_gain(FaceGroupGains& gains, const std::string& name);

// Parses "brows=1.5,mouth=0.8" (groups not named keep 1); InvalidArgument naming the unknown group, the
// malformed pair or a gain outside [0, 10].
FaceGroupGains parse_face_group_gains(const std::string& text);

// InvalidArgument naming the first gain outside [0, 10].
void check_face_group_gains(const FaceGroupGains& gains);

// Point index pairs (i, j) that swap when the face is mirrored left-right (self-symmetric points omitted).
std::vector<std::pair<int, int>> dlib68_symmetric_pairs();

// A name for each of the 68 points, for tools that show them (the Blender add-on names its empties
// `FP.48.mouth_corner_l`): the part, then `l` / `r` for the image's left and right (the viewer's, as the face
// is seen in the photo), then where on the part. 68 strings, in point order.
std::vector<std::string> dlib68_point_names();

// The 68 layout's contours (jaw, brows, nose bridge, nostrils, eyes, lips) as index chains.
std::vector<std::vector<int>> dlib68_feature_lines();

// Virtual forehead points for a 68-point face: the landmarks stop at the brows, yet the forehead carries the
// deepest wrinkles, so the warp needs to know where the forehead goes. The points are placed in a frame
// defined by the eyes only (eye centres E_l, E_r; d = |E_r - E_l|; up = the eye axis turned away from the
// mouth), in one row 1.1 d above the eye midpoint (below a typical hairline, well above raised brows at about
// 0.6 d) at -1.2 d .. +1.2 d across. They follow head motion but not the brows: between the brows (which move)
// and these points (which hold) the warp stretches or compresses the forehead skin, as the frontalis does,
// instead of sliding the hairline. Returns 7 by 2.
Points forehead_points(const Points& face68);

// The distance between the two eyes' centres (the means of points 36-41 and 42-47) of a 68-point face: the
// scale tracking, retargeting and prototype picking measure shapes in.
double eye_distance(const Points& face68);

// InvalidArgument unless `points` are 68 finite points (the ibug68 layout); `what` names them in the message.
void check_dlib68_face(const Points& points, const std::string& what);

// How open the eyes are: the smaller of the two eyes' aspect ratios (Soukupová and Čech, 2016: the eyelids'
// two gaps over the eye's width; about 0.3 open, under 0.2 shut). 68 layout only.
double eye_opening(const Points& face68);

// Eyes open, not mid-blink: eye_opening at least this fraction of the median over a set or a clip.
constexpr double kOpenEyesFraction = 0.75;

// How open the mouth is: the inner lips' mean gap (61-67, 62-66, 63-65) in eye distances (closed: under 0.05;
// talking: 0.1-0.3). 68 layout only.
double inner_lip_gap(const Points& face68);

// A closed mouth: inner_lip_gap under this.
constexpr double kClosedMouthGap = 0.05;

// Face mask (H by W, CV_8U, 255 inside): the convex hull of the landmarks plus, for the 68 layout, the
// virtual forehead points; for other layouts the hull is extended upward by 40% of its height (a forehead
// margin). Empty hull (fewer than 3 points) gives an empty mask.
cv::Mat face_mask(const Points& points, cv::Size size);

// Skin mask: the face mask without the eyes and the inner mouth (68 layout only; other layouts: the face
// mask). Colour statistics are taken here, so an open mouth or closed eyes do not skew them.
cv::Mat skin_mask(const Points& points, cv::Size size);

// Where evaluation measures the finest band (evaluation.h ImageScores::finest_band_ratio): the convex hull
// of the points less, for the 68 layout, the eyes and the inner mouth, eroded by 3 px (H by W, CV_8U, 255
// inside). The hull leaves out the forehead, whose hair line differs between photos.
cv::Mat finest_band_mask(const Points& points, cv::Size size);

// The points plus, for the 68 layout, the virtual forehead points appended (others unchanged).
Points with_forehead_points(const Points& points);

// The left-right head turn (yaw) a 68-point face shows, in degrees (positive: the nose towards the image's
// right), from where the nose tip (30) sits between the jaw's ends (0, 16): for a head of half-width R whose
// nose tip stands d in front of the jaw's ends, r = (x_30 - x_0) / (x_16 - x_0) = 1/2 + (d / 2R) tan(yaw),
// with d / R = 0.8 (adult faces). A rough estimate (±5° on frontal photos) — enough to tell a turned head
// from a frontal one, which a 2-D warp cannot align (the silhouette and the far cheek change in depth).
// Other layouts: NaN.
double head_turn_degrees(const Points& points);

}  // namespace facesynth
