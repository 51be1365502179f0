#include <facesynth/alignment.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>

#include <optional>

#include "bindings.h"

namespace facesynth::python {

void bind_files_and_alignment(py::module_& m) {
  m.def(
      "read_image",
      [](const std::filesystem::path& path) {
        ImageFile file;
        {
          py::gil_scoped_release release;
          file = read_image(path);
        }
        return to_array(file.pixels, false);
      },
      py::arg("path"),
      "Reads PNG/JPEG/TIFF/EXR as float32 (H, W, C), RGB order; 8/16-bit scaled to [0, 1], float unchanged.");
  m.def(
      "write_image",
      [](const std::filesystem::path& path, const FloatArray& image, std::optional<int> bits) {
        const cv::Mat view = image_view(image, "image");
        if (bits && *bits != 8 && *bits != 16 && *bits != 32) throw InvalidArgument("bits must be 8, 16 or 32");
        const int depth = !bits ? default_depth_for(path) : *bits == 8 ? CV_8U : *bits == 16 ? CV_16U : CV_32F;
        py::gil_scoped_release release;
        write_image(path, view, depth);
      },
      py::arg("path"), py::arg("image"), py::arg("bits") = py::none(),
      "Writes an image atomically; format from the extension (.png, .jpg, .tif, .exr). bits: 8, 16 or 32\n"
      "(float); default 32 for .exr, else 8.");
  m.def(
      "read_pts", [](const std::filesystem::path& path) { return to_array(read_pts(path)); }, py::arg("path"),
      "Reads an iBUG .pts file as an (N, 2) float64 array.");
  m.def(
      "write_pts",
      [](const std::filesystem::path& path, const DoubleArray& points) {
        write_pts(path, points_from(points, "points"));
      },
      py::arg("path"), py::arg("points"), "Writes (N, 2) points as an iBUG .pts file, atomically.");
  m.def(
      "detect_landmarks",
      [](const FloatArray& image, std::optional<std::filesystem::path> shape_predictor) {
        const cv::Mat view = image_view(image, "image");
        Points points;
        {
          py::gil_scoped_release release;
          const LandmarkDetector detector(shape_predictor.value_or(default_shape_predictor_path()));
          points = detector.detect(view, "image");
        }
        return to_array(points);
      },
      py::arg("image"), py::arg("shape_predictor") = py::none(),
      "dlib 68-point landmarks of the single face in `image` (float (H, W[, C]) in [0, 1]); (68, 2) array.\n"
      "ValueError when no face or several faces are found.");
  m.def(
      "align",
      [](const FloatArray& image, const DoubleArray& points, const FloatArray& neutral_image,
         const DoubleArray& neutral_points, bool equalize) {
        const cv::Mat source = image_view(image, "image"), neutral = image_view(neutral_image, "neutral_image");
        const Points p = points_from(points, "points"), q = points_from(neutral_points, "neutral_points");
        AlignmentOptions options;
        options.equalize_colours = equalize;
        AlignedPrototype aligned;
        {
          py::gil_scoped_release release;
          aligned = align_to_neutral(source, p, neutral, q, options);
        }
        py::dict result;
        result["image"] = to_array(aligned.image, image.ndim() == 2);
        result["motion"] = to_array(aligned.motion, false);
        result["points"] = to_array(aligned.points);
        return result;
      },
      py::arg("image"), py::arg("points"), py::arg("neutral_image"), py::arg("neutral_points"),
      py::arg("equalize") = true,
      "Aligns a prototype to the neutral face (head motion removed, TPS warp, colours matched).\n"
      "Returns {'image': neutral-sized image, 'motion': (H, W, 2) motion field, 'points': head-free points}.");
}

}  // namespace facesynth::python
