// The commands on photos themselves: landmarks, align, pyramid.
#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/points.h>
#include <facesynth/prototype_set.h>
#include <facesynth/steerable_pyramid.h>

#include <filesystem>
#include <iostream>

#include "commands.h"
#include "images.h"

namespace facesynth::cli {
namespace {

namespace fs = std::filesystem;

int run_landmarks(const CommandLine& args) {
  const auto& out = args.out;
  if (out) fs::create_directories(*out);
  const LandmarkDetector detector = landmark_detector(args);
  for (const fs::path image_path : args.inputs) {
    const Points points = detector.detect(read_image(image_path).pixels, image_path.string());
    fs::path target = image_path;
    target.replace_extension(".pts");
    if (out) target = fs::path(*out) / target.filename();
    if (out || args.in_place) {
      write_pts(target, points);
      std::cerr << image_path.string() << " -> " << target.string() << "\n";
    } else {
      if (args.inputs.size() > 1) std::cout << "# " << image_path.string() << "\n";
      std::cout << format_pts(points);
    }
  }
  return 0;
}

int run_align(const CommandLine& args) {
  const fs::path out = output_folder(args);
  PrototypeSetOptions options;
  options.neutral = args.neutral;
  const PrototypeSet set = load_prototype_set(args.inputs[0], options);
  const Prototype& neutral = set.neutral();
  AlignmentOptions alignment;
  alignment.equalize_colours = !args.no_equalize;
  fs::create_directories(out / "aligned");
  fs::create_directories(out / "motion");
  const double face_size = neutral.points.col(0).maxCoeff() - neutral.points.col(0).minCoeff();
  std::vector<std::vector<cv::Mat>> rows(3);
  for (const Prototype& prototype : set.prototypes) {
    const AlignedPrototype aligned =
        align_to_neutral(prototype.image, prototype.points, neutral.image, neutral.points, alignment);
    const cv::Mat motion = motion_image(aligned.motion, 0.1 * face_size);
    write_image(out / "aligned" / (prototype.name + ".png"), aligned.image);
    write_image(out / "motion" / (prototype.name + ".png"), motion);
    rows[0].push_back(as_rgb(prototype.image));
    rows[1].push_back(as_rgb(aligned.image));
    rows[2].push_back(motion);
    write_pts(out / (prototype.name + ".pts"), prototype.points);
    std::cerr << "aligned " << prototype.name << (prototype.points_detected ? " (points by dlib)" : "") << "\n";
  }
  cv::Mat mask;
  face_mask(neutral.points, neutral.image.size()).convertTo(mask, CV_32F, 1.0 / 255);
  write_image(out / "face_mask.png", mask);
  write_image(out / "montage.png", montage(rows));
  std::cout << out.string() << "\n";
  return 0;
}

int run_pyramid(const CommandLine& args) {
  AnalysisOptions analysis;  // the pyramid analyze would build
  args.analysis.apply(analysis);
  const int levels = analysis.levels, orientations = analysis.orientations;
  const fs::path out = output_folder(args);
  const cv::Mat gray = luminance(read_image(args.inputs[0]).pixels);
  const SteerablePyramid pyramid(gray, levels, orientations);
  const PyramidLayout& layout = pyramid.layout();
  for (int k = 0; k < layout.orientations; ++k)
    write_image(out / ("highpass_o" + std::to_string(k) + ".png"), stretched(pyramid.highpass_band(k)));
  for (int j = 0; j < layout.levels; ++j)
    for (int k = 0; k < layout.orientations; ++k)
      write_image(out / ("band_l" + std::to_string(j) + "_o" + std::to_string(k) + ".png"),
                  stretched(pyramid.band(j, k)));
  write_image(out / "lowpass.png", pyramid.lowpass());
  const cv::Mat reconstructed = pyramid.reconstruct();
  std::cout << "max reconstruction error: " << cv::norm(reconstructed, gray, cv::NORM_INF) << "\n";
  return 0;
}

}  // namespace

Command landmarks_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(app, "landmarks", "dlib 68-point feature points of face images",
                                  "Writes <stem>.pts into DIR, beside each image with --in-place, or prints the .pts "
                                  "text to stdout.");
  command->add_option("IMAGE", args.inputs, "Images with one face each")->required();
  CLI::Option* out = command->add_option("-o", args.out, "Folder for the .pts files");
  command->add_flag("--in-place", args.in_place, "Write each .pts beside its image")->excludes(out);
  add_shape_predictor(*command, args);
  return {command, run_landmarks};
}

Command align_command(CLI::App& app, CommandLine& args) {
  CLI::App* command =
      add_command(app, "align", "align every prototype to the neutral face (feature-based warp)",
                  "Writes DIR/aligned/<stem>.png, DIR/motion/<stem>.png (motion field: hue = direction, "
                  "brightness = magnitude), DIR/face_mask.png, DIR/<stem>.pts and DIR/montage.png (rows: "
                  "the prototypes, aligned to the neutral, their motion).");
  add_input_and_output(*command, args, "PROTOTYPE_DIR", "A folder of photos of one face with their .pts files",
                       "Output folder");
  add_neutral(*command, args);
  add_no_equalize(*command, args);
  return {command, run_align};
}

Command pyramid_command(CLI::App& app, CommandLine& args) {
  CLI::App* command =
      add_command(app, "pyramid", "steerable pyramid of an image's luminance",
                  "Writes every band (contrast-stretched), the lowpass and prints the reconstruction error.");
  add_input_and_output(*command, args, "IMAGE", "An image", "Output folder");
  args.analysis.add_to(*command, {"grid", "regions"});  // levels and orientations: a pyramid has no regions
  return {command, run_pyramid};
}

}  // namespace facesynth::cli
