// Prototype alignment (paper §3.1): remove global head motion, warp each prototype into the neutral face's
// geometry, record the per-pixel motion, and equalise colours to the neutral.
#pragma once

#include <facesynth/points.h>
#include <facesynth/warp.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace facesynth {

// A 2-D similarity x -> s R x + t, as the 2 by 3 matrix [s R | t].
using Similarity = Eigen::Matrix<double, 2, 3>;

// Least-squares similarity (Umeyama) taking `from` onto `to`: argmin Σ |s R from_i + t - to_i|^2.
// from, to: N by 2, N >= 2 distinct points (InvalidArgument otherwise).
Similarity fit_similarity(const Points& from, const Points& to);

// Applies a similarity to N by 2 points; the inverse similarity.
Points apply_similarity(const Similarity& transform, const Points& points);
Similarity invert_similarity(const Similarity& transform);

struct AlignmentOptions {
  WarpOptions warp;
  double merge_fraction = 0.02;     // point pairs closer than this fraction of the face's bounding-box
                                    // diagonal (on either face) are merged before warping (merge_close_points)
  double merge_stretch = 3.0;       // ... when their distance changes more than this many times
  int border_anchors_per_side = 6;  // frame border pinned to the head-motion similarity
  bool equalize_colours = true;
};

// Point pairs that nearly coincide on one side but not the other (a closed mouth's inner lips, 1 px apart,
// that open to 20 px in another expression; a blink) ask a smooth warp for a near-infinite stretch, which
// folds it. This merges every pair closer than `min_distance` pixels on one side whose distance changes by
// more than `max_stretch` times between the sides (groups merged transitively) into one pair: the mean
// target and the mean source. Close pairs that move together (lip corners in a smile) are kept.
//   target, source: N by 2; merged_target, merged_source (out): M by 2 (M <= N), in order of first appearance.
// Errors: InvalidArgument when the counts differ.
void merge_close_points(const Points& target, const Points& source, double min_distance, double max_stretch,
                        Points& merged_target, Points& merged_source);

// `count_per_side` points evenly spaced along each side of a width by height image, corners included
// (4 * count_per_side points by 2; count_per_side >= 2, InvalidArgument otherwise). Alignment pins them so the
// frame border follows the head-motion similarity rather than the face.
Points border_points(cv::Size size, int count_per_side);

// A per-channel tone curve (match_histograms below): knots x (increasing) to y, linear between them and slope
// 1 beyond the ends; no knots is the identity.
struct ToneCurve {
  std::vector<float> x, y;
};

struct AlignedPrototype {
  cv::Mat image;      // H by W by C (the neutral's size), CV_32F: the prototype in the neutral geometry
  cv::Mat motion;     // H by W, CV_32FC2: per neutral pixel, where its content sits in the head-motion-free
                      // prototype, minus its own position (pixels); the expression's motion field
  Points points;      // N by 2: the prototype's points with head motion removed (neutral frame)
  Similarity head_pose;  // prototype image -> neutral frame similarity that was removed
  std::vector<ToneCurve> tone_curves;  // C: the colour equalisation applied (identities when it is off). Why kept:
                                       // evaluation maps a held-out photo, in its own geometry, through them
};

// The geometric part of alignment, from the points alone (no pixels): the backward map into the prototype
// image, the head pose removed, and the head-motion-free points. align_to_neutral resamples with it;
// segmentation uses it for mirrored prototypes, whose images it never needs.
struct AlignmentWarp {
  cv::Mat map;           // H by W, CV_32FC2: prototype-image position of each neutral pixel
  Similarity head_pose;  // prototype image -> neutral frame
  Points points;         // N by 2: prototype points in the neutral frame
};
AlignmentWarp alignment_warp(const Points& points, const Points& neutral_points, cv::Size neutral_size,
                             const AlignmentOptions& options = {});
// The same into `warp`, reusing its map's buffer when it has this size (per-frame callers: a fresh 2048² map
// costs its page faults on every frame).
void alignment_warp(const Points& points, const Points& neutral_points, cv::Size neutral_size,
                    const AlignmentOptions& options, AlignmentWarp& warp);

// The post-warp to a target face's `points` (N by 2): for each pixel of a neutral_size frame, where to read
// in the neutral geometry. It is the exact inverse (BandedWarpMap::inverse) of alignment_warp(points,
// neutral_points, ...), the map that would align a prototype with these points to the neutral — so a
// prototype synthesised at its own points is read back from where alignment took it (why not a TPS fitted
// the other way: docs/design-notes.md, "Warping").
BandedWarpMap post_warp_bands(const Points& points, const Points& neutral_points, cv::Size neutral_size,
                              const AlignmentOptions& options);

// alignment_warp's map evaluated exactly (its spline after the fold guard) at `positions` of the neutral's
// frame: where they sit in the image of a face with `points`. It is the forward map that post_warp_bands
// inverts, so a mesh whose vertices move by it shows a texture in the neutral geometry where the post-warp
// would put it. positions: M by 2 in, M by 2 out.
Points alignment_warp_positions(const Points& points, const Points& neutral_points, cv::Size neutral_size,
                                const AlignmentOptions& options, const Points& positions);

// The motion field of an alignment warp: H by W, CV_32FC2, head_pose(map(x)) - x.
cv::Mat motion_field(const AlignmentWarp& warp);

// Aligns `image` (H' by W' by C, CV_32F, with feature points `points`, N by 2) to the neutral face
// (`neutral_image`, H by W by C, with `neutral_points`, N by 2): the similarity fit of the points removes head
// motion, then one TPS warp (landmarks, the virtual forehead points of the 68 layout, and the frame border
// pinned to the similarity) resamples the prototype once into the neutral geometry; last, its colours are
// matched to the neutral's on the skin (face mask without eyes and inner mouth; see face_layout.h), on the face
// only (apply_tone_curves_on_face). Where the warp reads past the prototype's frame (the neutral frame's edge
// under a head that sits nearer or lower), remap_image's boundary policy extends the prototype's edge.
AlignedPrototype align_to_neutral(const cv::Mat& image, const Points& points, const cv::Mat& neutral_image,
                                  const Points& neutral_points, const AlignmentOptions& options = {});

// Histogram matching: maps each channel of `image` through the monotone tone curve that makes its histogram
// inside `mask` equal the histogram of `reference` inside `reference_mask` (both H by W CV_8U, non-zero =
// inside). The curve is applied to the whole image so no edge appears at the mask border. image, reference:
// H by W by C (same C), CV_32F; image is modified in place. Masks with fewer than 16 pixels leave it unchanged.
void match_histograms(const cv::Mat& reference, const cv::Mat& reference_mask, const cv::Mat& mask,
                      cv::Mat& image);

// The curves match_histograms applies, one per channel (identities when a mask has fewer than 16 pixels).
std::vector<ToneCurve> fit_tone_curves(const cv::Mat& reference, const cv::Mat& reference_mask, const cv::Mat& image,
                                       const cv::Mat& mask);

// Maps each channel of `image` (H by W by C, CV_32F, C = curves.size()) through its curve, in place.
void apply_tone_curves(const std::vector<ToneCurve>& curves, cv::Mat& image);

// How far in from the face mask's border the equalisation fades (apply_tone_curves_on_face), of the face's size
// (√ of its mask's area): the band where synthesis takes the face's rim from the outside's source
// (kPhotoRimFraction, synthesis.h).
inline constexpr double kEqualisedFaceRamp = 0.07;

// apply_tone_curves on the face of `points` (N by 2) only: w curve(v) + (1 - w) v, with w = 1 on the face mask
// from kEqualisedFaceRamp inwards, falling (smoothstep) to 0 at its border and 0 beyond: the curves are fitted
// on skin and are a guess off it (docs/design-notes.md, "Alignment"). Alignment applies this in the neutral
// geometry, and evaluation to a held-out photo in its own. image: H by W by C, CV_32F, in place.
void apply_tone_curves_on_face(const std::vector<ToneCurve>& curves, const Points& points, cv::Mat& image);

}  // namespace facesynth
