// The commands on models: analyze, synthesize, evaluate, info.
#include <facesynth/errors.h>
#include <facesynth/evaluation.h>
#include <facesynth/evaluation_report.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/video_evaluation.h>
#include <facesynth/video_evaluation_report.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/model.h>
#include <facesynth/model_file.h>
#include <facesynth/points.h>
#include <facesynth/prototype_set.h>
#include <facesynth/synthesis.h>
#include <facesynth/uv_analysis.h>
#include <facesynth/uv_prototype_set.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.h"

namespace facesynth::cli {
namespace {

namespace fs = std::filesystem;

nlohmann::json model_summary(const Model& model) {
  nlohmann::json prototypes = nlohmann::json::array();
  for (const ModelPrototype& p : model.prototypes) prototypes.push_back(p.name);
  nlohmann::json regions = nlohmann::json::array();
  for (const auto& points : model.segmentation.region_points) regions.push_back(points);
  return {{"kind", model.kind == ModelKind::uv_map ? "uv_map" : "photo"},
          {"description", model.description()},
          {"width", model.image_size.width},
          {"height", model.image_size.height},
          {"channels", model.channels},
          {"points", model.point_count()},
          {"prototypes", prototypes},
          {"neutral", model.prototypes[size_t(model.neutral_index)].name},
          {"neutral_reason", model.neutral_reason()},
          {"levels", model.layout.levels},
          {"orientations", model.layout.orientations},
          {"grid", model.grid},
          {"regions", model.segmentation.region_count},
          {"region_points", regions},
          {"mean_within_region_correlation", model.segmentation.mean_within_correlation},
          {"resident_bytes", model.resident_bytes()},
          {"prototype_bytes", model.prototype_bytes},
          {"memory_ratio", double(model.resident_bytes()) / double(std::max<long long>(1, model.prototype_bytes))}};
}

void print_summary(const nlohmann::json& summary, bool json) {
  if (json) {
    std::cout << summary.dump(2) << "\n";
    return;
  }
  std::cout << summary["description"].get<std::string>() << " (" << summary["kind"].get<std::string>() << "), size "
            << summary["width"] << " x " << summary["height"] << ", " << summary["channels"] << " channel(s), "
            << summary["points"] << " points\n"
            << "prototypes " << summary["prototypes"].size() << " (neutral "
            << summary["neutral_reason"].get<std::string>() << ")\n"
            << "pyramid " << summary["levels"] << " levels x " << summary["orientations"] << " orientations, grid "
            << summary["grid"] << "\n"
            << "regions " << summary["regions"] << " (mean within-region correlation "
            << summary["mean_within_region_correlation"].get<double>() << ")\n"
            << "memory " << summary["resident_bytes"].get<long long>() / 1e6
            << " MB resident = " << summary["memory_ratio"].get<double>() << " x the 8-bit prototype bytes\n";
}

int run_analyze(const CommandLine& args) {
  const auto& out = args.out;
  AnalysisOptions options;
  args.analysis.apply(options);
  options.alignment.equalize_colours = !args.no_equalize;
  PrototypeSetOptions set_options;
  set_options.neutral = args.neutral;
  check_destination(*out);  // before minutes of analysis, not after
  // A folder whose prototypes.json says "kind": "uv_map" holds maps in a mesh's UV space (uv_prototype_set.h).
  Model model;
  if (is_uv_prototype_set(args.inputs[0])) {
    model = analyze_uv_maps(load_uv_prototype_set(args.inputs[0]), options, progress_printer());
  } else {
    const PrototypeSet set = load_prototype_set(args.inputs[0], set_options);
    for (const HeadTurn& turn : large_head_turns(set))
      std::cerr << "facesynth: warning: " << turn.name << "'s head is turned about "
                << std::lround(std::abs(turn.degrees)) << "° " << (turn.degrees > 0 ? "right" : "left")
                << " of the neutral's (more than " << std::lround(kLargeHeadTurnDegrees)
                << "°): a 2-D warp cannot turn it back, so its silhouette, "
                << "ears and hair outline will not align\n";
    model = analyze(set, options, progress_printer());
  }
  save_model(model, *out);
  print_summary(model_summary(model), args.json);
  return 0;
}

// The sample depth for OUT: --bits when given, else the finest the format holds up to the prototypes' own
// (EXR float; TIFF float for float prototypes, else 16-bit; PNG 16-bit for 16-bit or float prototypes).
int output_depth(const fs::path& target, int source_depth, const CommandLine& args) {
  std::string extension = target.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  if (args.bits) return *args.bits == "8" ? CV_8U : *args.bits == "16" ? CV_16U : CV_32F;  // checked when read
  if (extension == ".exr") return CV_32F;
  if (extension == ".tif" || extension == ".tiff") return source_depth == CV_32F ? CV_32F : CV_16U;
  if (extension == ".png") return source_depth == CV_8U ? CV_8U : CV_16U;
  return CV_8U;
}

int run_synthesize(const CommandLine& args) {
  const auto& points_path = args.points;
  const auto& out = args.out;
  check_destination(*out);
  const auto model = std::make_shared<const Model>(load_model(args.inputs[0]));
  SynthesisOptions options = recommended_synthesis_options(*model);  // the detail defaults of the model's kind
  args.detail.apply(options);
  // Photos: an iBUG .pts; UV maps: a JSON array of the feature vertices' [x, y, z].
  const Eigen::MatrixXd points =
      model->kind == ModelKind::uv_map ? read_feature_positions(*points_path) : Eigen::MatrixXd(read_pts(*points_path));
  if (points.rows() != model->neutral_points.rows())
    throw InvalidArgument(*points_path + ": has " + std::to_string(points.rows()) + " points, the model has " +
                          std::to_string(model->neutral_points.rows()));
  if (model->kind != ModelKind::uv_map)
    check_near_frame(points, model->image_size.width, model->image_size.height, *points_path);
  const Synthesizer synthesizer(model);
  cv::Mat image;
  synthesizer.synthesize(points, options, image);
  const fs::path target(*out);
  write_image(target, image, output_depth(target, model->source_depth, args));
  if (args.json) {
    const Eigen::MatrixXd w = synthesizer.weights(points, options);
    nlohmann::json weights = nlohmann::json::array();
    for (Eigen::Index r = 0; r < w.rows(); ++r) {
      nlohmann::json region = nlohmann::json::array();
      for (Eigen::Index i = 0; i < w.cols(); ++i) region.push_back(w(r, i));
      weights.push_back(region);
    }
    std::cout << nlohmann::json{{"output", target.string()},
                                {"method", synthesis_option_field("method").text(double(options.method))},
                                {"region_weights", weights}}
                     .dump(2)
              << "\n";
  }
  return 0;
}

int run_evaluate(const CommandLine& args) {
  const auto& out = args.out;
  PrototypeSetOptions set_options;
  set_options.neutral = args.neutral;
  const PrototypeSet set = load_prototype_set(args.inputs[0], set_options);
  EvaluationOptions options;
  options.analysis.alignment.equalize_colours = !args.no_equalize;
  args.detail.apply(options.synthesis);
  if (args.video) {  // on the same person's clip (video_evaluation.h)
    if (args.in_sample) throw UsageError("--in-sample and --video are two different evaluations: give one");
    VideoEvaluationOptions video_options;
    video_options.evaluation = options;
    args.video_evaluation.apply(video_options);
    const LandmarkDetector detector = landmark_detector(args);
    const VideoEvaluation evaluation = evaluate_on_video(set, *args.video, detector, video_options,
                                                         fs::path(*out) / "side_by_side.mp4", progress_printer());
    write_video_evaluation_report(evaluation, *out);
    std::cout << read_file(fs::path(*out) / (args.json ? "report.json" : "report.md"), 1 << 26);
    return 0;
  }
  const auto results = args.in_sample ? evaluate_in_sample(set, options, progress_printer())
                                      : evaluate_leave_one_out(set, options, progress_printer());
  write_evaluation_report(results, *out, args.in_sample);
  if (args.json) std::cout << read_file(fs::path(*out) / "report.json", 1 << 24);
  else std::cout << read_file(fs::path(*out) / "report.md", 1 << 24);
  return 0;
}

int run_info(const CommandLine& args) {
  const Model model = load_model(args.inputs[0]);
  if (const auto& image = args.regions_image) {
    cv::Mat neutral;
    model.neutral_image.convertTo(neutral, CV_32F);
    write_image(*image, region_map_image(model.segmentation, neutral));
  }
  print_summary(model_summary(model), args.json);
  return 0;
}

}  // namespace

Command analyze_command(CLI::App& app, CommandLine& args) {
  CLI::App* command =
      add_command(app, "analyze", "the offline stage: prototype set -> model file",
                  "Alignment, segmentation, pyramid layers and statistics, saved as MODEL. A UV prototype "
                  "set (prototypes.json with \"kind\": \"uv_map\": maps in a mesh's UV space, "
                  "native/include/facesynth/uv_prototype_set.h) is analysed without alignment "
                  "(uv_analysis.h).");
  add_input_and_output(*command, args, "PROTOTYPE_DIR",
                       "A prototype set: photos with .pts files, or a UV prototype set", "The model file to write");
  add_neutral(*command, args);
  args.analysis.add_to(*command);
  add_no_equalize(*command, args);
  add_json(*command, args, "Print the model's summary as JSON");
  return {command, run_analyze};
}

Command synthesize_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(app, "synthesize", "the expression at new feature points, from a model",
                                  "The expression at TARGET's points (image coordinates), in the neutral's size; for a "
                                  "UV model TARGET is a JSON array of the feature vertices' [x, y, z] and OUT the map. "
                                  "OUT's format from its extension: .png (8-bit; 16-bit for 16-bit or float "
                                  "prototypes), .tif (16-bit; float for float prototypes), .exr (float); --bits "
                                  "overrides.");
  add_input_and_output(*command, args, "MODEL", "A model file (analyze)", "The image (or map) to write");
  command->add_option("--points", args.points, "TARGET.pts (photos) or TARGET.json (UV maps)")->required();
  args.detail.add_to(*command);
  command->add_option("--bits", args.bits, "Sample depth: 8, 16 or 32 (float)")
      ->check(CLI::IsMember({"8", "16", "32"}));
  add_json(*command, args, "Print the output and the region weights as JSON");
  return {command, run_synthesize};
}

Command evaluate_command(CLI::App& app, CommandLine& args) {
  CLI::App* command =
      add_command(app, "evaluate", "leave-one-out (or in-sample) evaluation of both methods on a prototype set",
                  "Each non-neutral prototype synthesised from the others by both methods; writes "
                  "report.json, report.md, report.html (offline: table, charts, montages), <stem>.png "
                  "montages and figures.png.");
  add_input_and_output(*command, args, "PROTOTYPE_DIR", "A prototype set of at least 3 photos", "The report folder");
  add_neutral(*command, args);
  command->add_flag("--in-sample", args.in_sample,
                    "One model of the whole set, each prototype at its own points "
                    "(what the model reproduces; ideally itself) instead of leave-one-out");
  add_no_equalize(*command, args);
  command->add_option("--video", args.video,
                      "Evaluate on this clip of the same person instead: every N-th frame re-synthesised at its "
                      "tracked points and scored against itself (report and side_by_side.mp4)");
  args.video_evaluation.add_to(*command);
  add_shape_predictor(*command, args);                    // with --video
  args.detail.add_to(*command, {"method", "post_warp"});  // both methods are scored, post-warped
  add_json(*command, args, "Print report.json instead of report.md");
  return {command, run_evaluate};
}

Command info_command(CLI::App& app, CommandLine& args) {
  CLI::App* command = add_command(app, "info", "sizes, prototypes, regions and memory of a model",
                                  "Optionally writes the model's region map over the neutral.");
  add_one_input(*command, args, "MODEL", "A model file (analyze)");
  command->add_option("--regions-image", args.regions_image, "OUT.png: the region map over the neutral");
  add_json(*command, args, "Print the summary as JSON");
  return {command, run_info};
}

}  // namespace facesynth::cli
