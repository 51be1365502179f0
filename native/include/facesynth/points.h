// Feature point sets: the type every module passes around, and the iBUG / 300-W `.pts` text format.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace facesynth {

// N by 2 feature point positions (x, y) in pixel coordinates: x to the right, y down, (0, 0) the centre of the
// top-left pixel (the convention of the .pts files dlib writes and of cv::remap).
using Points = Eigen::Matrix<double, Eigen::Dynamic, 2>;

// Largest point count a .pts file may declare; bounds the allocation before anything is read.
constexpr int kMaxPointCount = 100000;

// Parses the text of an iBUG .pts file:
//   version: 1
//   n_points: N
//   {
//   x y      (N lines)
//   }
// Blank lines and CRLF line ends are accepted; anything else (missing header, wrong count, non-finite
// coordinates, trailing text) throws FileError naming `source` and the line.
Points parse_pts(std::string_view text, const std::filesystem::path& source);

// Reads and parses a .pts file (FileError when missing, unreadable or malformed).
Points read_pts(const std::filesystem::path& path);

// The .pts text for `points` (coordinates with enough digits to round-trip a double).
std::string format_pts(const Points& points);

// Writes `points` as a .pts file atomically (a temporary beside it, then rename).
void write_pts(const std::filesystem::path& path, const Points& points);

// The points of the left-right mirrored image (x -> image_width - 1 - x), with each symmetric pair (i, j)
// swapped so index i still names the same anatomical point. Throws InvalidArgument for indices out of range.
Points mirror_points(const Points& points, int image_width, const std::vector<std::pair<int, int>>& symmetric_pairs);

// Throws InvalidArgument unless every coordinate is finite; `what` names the point set in the message.
// points: N by D (image points N by 2, a mesh's feature vertices N by 3).
void check_finite(const Eigen::Ref<const Eigen::MatrixXd>& points, const std::string& what);

// How far beyond a frame's edge a point may lie, as a fraction of the frame's size: a chin or a forehead can
// leave the frame; farther is a typo (or an empty dragged away), not a face.
constexpr double kOutsideFrameTolerance = 0.5;

// Throws InvalidArgument naming the first point (and `what`) that lies more than kOutsideFrameTolerance of
// the frame's size beyond one of its edges. points: N by 2 image points, finite; frame: the image's size.
void check_near_frame(const Eigen::Ref<const Eigen::MatrixXd>& points, int frame_width, int frame_height,
                      const std::string& what);

}  // namespace facesynth
