// facesynth command-line tool. Exit codes: 0 success, 2 usage error, 1 any other error (one line on stderr
// naming the file and the problem).
#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/errors.h>
#include <facesynth/evaluation.h>
#include <facesynth/face_layout.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/model.h>
#include <facesynth/model_file.h>
#include <facesynth/points.h>
#include <facesynth/prototype_set.h>
#include <facesynth/steerable_pyramid.h>
#include <facesynth/synthesis.h>
#include <facesynth/uv_analysis.h>
#include <facesynth/uv_prototype_set.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <opencv2/imgproc.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;
using namespace facesynth;

namespace {

constexpr const char* kUsage = R"(usage: facesynth <command> [options]

commands:
  landmarks IMAGE... [-o DIR | --in-place] [--shape-predictor FILE]
      dlib 68-point detection; writes <stem>.pts into DIR, beside each image with --in-place,
      or prints the .pts text to stdout.
  align PROTOTYPE_DIR -o DIR [--neutral STEM] [--no-equalize]
      aligns every prototype to the neutral face; writes DIR/aligned/<stem>.png, DIR/motion/<stem>.png
      (motion field: hue = direction, brightness = magnitude), DIR/face_mask.png, DIR/<stem>.pts and
      DIR/montage.png (rows: the prototypes, aligned to the neutral, their motion).
  analyze PROTOTYPE_DIR -o MODEL [--neutral STEM] [--regions auto|N] [--grid G] [--levels L]
          [--orientations K] [--json]
      the offline stage: alignment, segmentation, pyramid layers and statistics, saved as MODEL.
      A UV prototype set (prototypes.json with "kind": "uv_map": maps in a mesh's UV space, see
      native/include/facesynth/uv_prototype_set.h) is analysed without alignment (uv_analysis.h).
  synthesize MODEL --points TARGET.pts -o OUT [--method multilayer|blendshape] [DETAIL OPTIONS]
          [--bits 8|16|32] [--no-post-warp] [--json]
      the expression at TARGET's points (image coordinates), in the neutral's size (a UV model: TARGET is
      a JSON array of the feature vertices' [x, y, z] and OUT the map; its detail defaults are
      --blended-levels 1 --restored-levels 1); OUT's format from its
      extension: .png (8-bit; 16-bit for 16-bit or float prototypes), .tif (16-bit; float for float
      prototypes), .exr (float); --bits overrides.
  evaluate PROTOTYPE_DIR -o REPORT_DIR [--neutral STEM] [DETAIL OPTIONS] [--json]
      leave-one-out: each non-neutral prototype synthesised from the others by both methods; writes
      report.json, report.md, report.html (offline: table, charts, montages), <stem>.png montages and figures.png.
    DETAIL OPTIONS (synthesis.h; defaults shown): [--threshold 0.65] [--candidate-weight 0]
          [--selection-smoothing 2] [--blended-levels 3] [--restored-levels 2] [--restore-limit 2]
          [--rim-fraction 0.07 (photos; float maps 0)]
      --blended-levels 0 --restored-levels 0: the paper's tile choice at every level (default: mid levels
      blended and energy-restored); --rim-fraction 0: no face rim taken from the neutral.
  info MODEL [--regions-image OUT.png] [--json]
      sizes, prototypes, regions and memory of a model; optionally its region map over the neutral.
  pyramid IMAGE -o DIR [--levels L] [--orientations K]
      steerable pyramid of IMAGE's luminance; writes every band (contrast-stretched) and the
      reconstruction error.
  version
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Minimal argument reader: positionals, `--flag`, and `--option VALUE` / `-o VALUE`.
struct Arguments {
  std::vector<std::string> positional;
  std::map<std::string, std::string> options;
  std::vector<std::string> flags;

  Arguments(int argc, char** argv, int first, const std::vector<std::string>& valued,
            const std::vector<std::string>& boolean) {
    for (int i = first; i < argc; ++i) {
      const std::string word = argv[i];
      if (word.size() > 1 && word[0] == '-') {
        if (std::find(valued.begin(), valued.end(), word) != valued.end()) {
          if (i + 1 >= argc) throw UsageError(word + " needs a value");
          options[word] = argv[++i];
        } else if (std::find(boolean.begin(), boolean.end(), word) != boolean.end()) {
          flags.push_back(word);
        } else {
          throw UsageError("unknown option " + word);
        }
      } else {
        positional.push_back(word);
      }
    }
  }
  bool has(const std::string& flag) const { return std::find(flags.begin(), flags.end(), flag) != flags.end(); }
  std::optional<std::string> get(const std::string& option) const {
    auto found = options.find(option);
    return found == options.end() ? std::nullopt : std::optional<std::string>(found->second);
  }
  int get_int(const std::string& option, int fallback) const {
    return get_number(option, fallback, "a whole number", [](const std::string& t, size_t* used) { return std::stoi(t, used); });
  }
  double get_double(const std::string& option, double fallback) const {
    return get_number(option, fallback, "a number", [](const std::string& t, size_t* used) { return std::stod(t, used); });
  }

 private:
  // Parses the whole value of `option` with `parse` (std::stoi / std::stod); a usage error otherwise.
  template <typename T, typename Parse>
  T get_number(const std::string& option, T fallback, const char* kind, Parse parse) const {
    const auto text = get(option);
    if (!text) return fallback;
    try {
      size_t used = 0;
      const T value = parse(*text, &used);
      if (used != text->size()) throw std::invalid_argument("trailing text");
      return value;
    } catch (const std::exception&) {
      throw UsageError(option + " takes " + kind + ", got '" + *text + "'");
    }
  }
};

fs::path output_folder(const Arguments& args) {
  const auto out = args.get("-o");
  if (!out) throw UsageError("-o DIR is required");
  fs::create_directories(*out);
  return *out;
}

int run_landmarks(const Arguments& args) {
  if (args.positional.empty()) throw UsageError("landmarks needs at least one IMAGE");
  const auto out = args.get("-o");
  if (out && args.has("--in-place")) throw UsageError("-o and --in-place exclude each other");
  if (out) fs::create_directories(*out);
  const LandmarkDetector detector(args.get("--shape-predictor").value_or(default_shape_predictor_path().string()));
  for (const fs::path image_path : args.positional) {
    const Points points = detector.detect(read_image(image_path).pixels, image_path.string());
    fs::path target = image_path;
    target.replace_extension(".pts");
    if (out) target = fs::path(*out) / target.filename();
    if (out || args.has("--in-place")) {
      write_pts(target, points);
      std::cerr << image_path.string() << " -> " << target.string() << "\n";
    } else {
      if (args.positional.size() > 1) std::cout << "# " << image_path.string() << "\n";
      std::cout << format_pts(points);
    }
  }
  return 0;
}

// Motion field as colour: hue = direction, value = magnitude relative to `full_scale` pixels.
cv::Mat motion_image(const cv::Mat& motion, double full_scale) {
  cv::Mat hsv(motion.size(), CV_32FC3);
  for (int y = 0; y < motion.rows; ++y)
    for (int x = 0; x < motion.cols; ++x) {
      const cv::Vec2f m = motion.at<cv::Vec2f>(y, x);
      float angle = std::atan2(m[1], m[0]) * 180.0f / float(CV_PI);
      if (angle < 0) angle += 360.0f;
      hsv.at<cv::Vec3f>(y, x) = {angle, 1.0f, std::min(1.0f, float(std::hypot(m[0], m[1]) / full_scale))};
    }
  cv::Mat rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  return rgb;
}

// Rows of thumbnails 240 pixels high, side by side (images of differing sizes keep their aspect).
cv::Mat montage(const std::vector<std::vector<cv::Mat>>& rows) {
  constexpr int kHeight = 240;
  std::vector<cv::Mat> stacked;
  for (const auto& row : rows) {
    std::vector<cv::Mat> cells;
    for (const cv::Mat& image : row) {
      cv::Mat cell;
      cv::resize(image, cell, cv::Size(std::max(1, image.cols * kHeight / image.rows), kHeight), 0, 0, cv::INTER_AREA);
      cells.push_back(cell);
    }
    cv::Mat joined;
    cv::hconcat(cells, joined);
    stacked.push_back(joined);
  }
  int width = 0;
  for (const cv::Mat& row : stacked) width = std::max(width, row.cols);
  for (cv::Mat& row : stacked)
    if (row.cols < width) cv::copyMakeBorder(row, row, 0, 0, 0, width - row.cols, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::Mat result;
  cv::vconcat(stacked, result);
  return result;
}

int run_align(const Arguments& args) {
  if (args.positional.size() != 1) throw UsageError("align needs exactly one PROTOTYPE_DIR");
  const fs::path out = output_folder(args);
  PrototypeSetOptions options;
  options.neutral = args.get("--neutral");
  const PrototypeSet set = load_prototype_set(args.positional[0], options);
  const Prototype& neutral = set.neutral();
  AlignmentOptions alignment;
  alignment.equalize_colours = !args.has("--no-equalize");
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

cv::Mat stretched(const cv::Mat& band) {
  double low, high;
  cv::minMaxLoc(band, &low, &high);
  const double range = std::max(std::abs(low), std::abs(high));
  cv::Mat shown;
  band.convertTo(shown, CV_32F, range > 0 ? 0.5 / range : 0.0, 0.5);
  return shown;
}

int run_pyramid(const Arguments& args) {
  if (args.positional.size() != 1) throw UsageError("pyramid needs exactly one IMAGE");
  const int levels = args.get_int("--levels", 3), orientations = args.get_int("--orientations", 4);
  const fs::path out = output_folder(args);
  const cv::Mat gray = luminance(read_image(args.positional[0]).pixels);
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

// A progress bar on a terminal, one line per stage otherwise (logs, pipes).
ProgressCallback progress_printer() {
  const bool terminal = ::isatty(STDERR_FILENO);
  auto last_stage = std::make_shared<std::string>();
  return [terminal, last_stage](double fraction, const std::string& stage) {
    if (terminal) {
      const int filled = static_cast<int>(fraction * 30 + 0.5);
      std::cerr << "\r[" << std::string(size_t(filled), '#') << std::string(size_t(30 - filled), ' ') << "] "
                << static_cast<int>(fraction * 100 + 0.5) << "% " << stage << "      " << (fraction >= 1 ? "\n" : "")
                << std::flush;
    } else if (stage != *last_stage) {
      std::cerr << "facesynth: " << stage << " (" << static_cast<int>(fraction * 100 + 0.5) << "%)\n";
    }
    *last_stage = stage;
  };
}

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
            << "prototypes " << summary["prototypes"].size() << " (neutral " << summary["neutral"].get<std::string>()
            << ")\n"
            << "pyramid " << summary["levels"] << " levels x " << summary["orientations"] << " orientations, grid "
            << summary["grid"] << "\n"
            << "regions " << summary["regions"] << " (mean within-region correlation "
            << summary["mean_within_region_correlation"].get<double>() << ")\n"
            << "memory " << summary["resident_bytes"].get<long long>() / 1e6 << " MB resident = "
            << summary["memory_ratio"].get<double>() << " x the 8-bit prototype bytes\n";
}

int run_analyze(const Arguments& args) {
  if (args.positional.size() != 1) throw UsageError("analyze needs exactly one PROTOTYPE_DIR");
  const auto out = args.get("-o");
  if (!out) throw UsageError("-o MODEL is required");
  AnalysisOptions options;
  options.levels = args.get_int("--levels", options.levels);
  options.orientations = args.get_int("--orientations", options.orientations);
  options.segmentation.grid = args.get_int("--grid", options.segmentation.grid);
  const std::string regions = args.get("--regions").value_or("auto");
  if (regions != "auto") options.segmentation.regions = args.get_int("--regions", 0);
  PrototypeSetOptions set_options;
  set_options.neutral = args.get("--neutral");
  check_destination(*out);  // before minutes of analysis, not after
  // A folder whose prototypes.json says "kind": "uv_map" holds maps in a mesh's UV space (uv_prototype_set.h).
  const Model model = is_uv_prototype_set(args.positional[0])
                          ? analyze_uv_maps(load_uv_prototype_set(args.positional[0]), options, progress_printer())
                          : analyze(load_prototype_set(args.positional[0], set_options), options, progress_printer());
  save_model(model, *out);
  print_summary(model_summary(model), args.has("--json"));
  return 0;
}

// The sample depth for OUT: --bits when given, else the finest the format holds up to the prototypes' own
// (EXR float; TIFF float for float prototypes, else 16-bit; PNG 16-bit for 16-bit or float prototypes).
int output_depth(const fs::path& target, int source_depth, const Arguments& args) {
  std::string extension = target.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (args.get("--bits")) {
    const int bits = args.get_int("--bits", 8);
    if (bits != 8 && bits != 16 && bits != 32) throw UsageError("--bits is 8, 16 or 32");
    return bits == 8 ? CV_8U : bits == 16 ? CV_16U : CV_32F;
  }
  if (extension == ".exr") return CV_32F;
  if (extension == ".tif" || extension == ".tiff") return source_depth == CV_32F ? CV_32F : CV_16U;
  if (extension == ".png") return source_depth == CV_8U ? CV_8U : CV_16U;
  return CV_8U;
}

// The detail-synthesis options synthesize and evaluate share (synthesis.h).
void read_detail_options(const Arguments& args, SynthesisOptions& options) {
  options.threshold = args.get_double("--threshold", options.threshold);
  options.candidate_weight = args.get_double("--candidate-weight", options.candidate_weight);
  options.selection_smoothing = args.get_int("--selection-smoothing", options.selection_smoothing);
  options.blended_levels = args.get_int("--blended-levels", options.blended_levels);
  options.restored_levels = args.get_int("--restored-levels", options.restored_levels);
  options.restore_limit = args.get_double("--restore-limit", options.restore_limit);
}

// --rim-fraction: the synthesizer's face rim (synthesis.h, step 3); unset: its default for the model.
std::optional<double> read_rim_fraction(const Arguments& args) {
  if (!args.get("--rim-fraction")) return std::nullopt;
  return args.get_double("--rim-fraction", kPhotoRimFraction);
}

// A UV model's target: a JSON array of N [x, y, z] (the feature vertices' positions, the mesh's local frame).
Eigen::MatrixXd read_positions_json(const fs::path& path) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(read_file(path, 64u << 20));
  } catch (const nlohmann::json::exception& failure) {
    throw FileError(path, std::string("not valid JSON: ") + failure.what());
  }
  if (!json.is_array()) throw FileError(path, "must be a JSON array of [x, y, z], one per feature vertex");
  Eigen::MatrixXd points(Eigen::Index(json.size()), 3);
  for (size_t i = 0; i < json.size(); ++i) {
    if (!json[i].is_array() || json[i].size() != 3 || !json[i][0].is_number() || !json[i][1].is_number() ||
        !json[i][2].is_number())
      throw FileError(path, "entry " + std::to_string(i) + " must be [x, y, z]");
    for (int d = 0; d < 3; ++d) points(Eigen::Index(i), d) = json[i][size_t(d)].get<double>();
  }
  return points;
}

int run_synthesize(const Arguments& args) {
  if (args.positional.size() != 1) throw UsageError("synthesize needs exactly one MODEL");
  const auto points_path = args.get("--points");
  const auto out = args.get("-o");
  if (!points_path || !out) throw UsageError("--points TARGET.pts and -o OUT are required");
  const std::string method = args.get("--method").value_or("multilayer");
  if (method != "multilayer" && method != "blendshape")
    throw UsageError("--method is multilayer or blendshape, got '" + method + "'");
  check_destination(*out);
  const auto model = std::make_shared<const Model>(load_model(args.positional[0]));
  SynthesisOptions options = recommended_synthesis_options(*model);  // the detail defaults of the model's kind
  if (method == "blendshape") options.method = SynthesisMethod::blendshape;
  read_detail_options(args, options);
  options.post_warp = !args.has("--no-post-warp");
  // Photos: an iBUG .pts; UV maps: a JSON array of the feature vertices' [x, y, z].
  const Eigen::MatrixXd points =
      model->kind == ModelKind::uv_map ? read_positions_json(*points_path) : Eigen::MatrixXd(read_pts(*points_path));
  if (points.rows() != model->neutral_points.rows())
    throw InvalidArgument(*points_path + ": has " + std::to_string(points.rows()) + " points, the model has " +
                          std::to_string(model->neutral_points.rows()));
  const Synthesizer synthesizer(model, kDefaultFeatherCells, read_rim_fraction(args));
  cv::Mat image;
  synthesizer.synthesize(points, options, image);
  const fs::path target(*out);
  write_image(target, image, output_depth(target, model->source_depth, args));
  if (args.has("--json")) {
    const Eigen::MatrixXd w = synthesizer.weights(points, options);
    nlohmann::json weights = nlohmann::json::array();
    for (Eigen::Index r = 0; r < w.rows(); ++r) {
      nlohmann::json region = nlohmann::json::array();
      for (Eigen::Index i = 0; i < w.cols(); ++i) region.push_back(w(r, i));
      weights.push_back(region);
    }
    std::cout << nlohmann::json{{"output", target.string()}, {"method", method}, {"region_weights", weights}}.dump(2)
              << "\n";
  }
  return 0;
}

int run_evaluate(const Arguments& args) {
  if (args.positional.size() != 1) throw UsageError("evaluate needs exactly one PROTOTYPE_DIR");
  const auto out = args.get("-o");
  if (!out) throw UsageError("-o REPORT_DIR is required");
  PrototypeSetOptions set_options;
  set_options.neutral = args.get("--neutral");
  const PrototypeSet set = load_prototype_set(args.positional[0], set_options);
  EvaluationOptions options;
  read_detail_options(args, options.synthesis);
  options.rim_fraction = read_rim_fraction(args);
  const auto results = evaluate_leave_one_out(set, options, progress_printer());
  write_evaluation_report(results, *out);
  if (args.has("--json")) std::cout << read_file(fs::path(*out) / "report.json", 1 << 24);
  else std::cout << read_file(fs::path(*out) / "report.md", 1 << 24);
  return 0;
}

int run_info(const Arguments& args) {
  if (args.positional.size() != 1) throw UsageError("info needs exactly one MODEL");
  const Model model = load_model(args.positional[0]);
  if (const auto image = args.get("--regions-image")) {
    cv::Mat neutral;
    model.neutral_image.convertTo(neutral, CV_32F);
    write_image(*image, region_map_image(model.segmentation, neutral));
  }
  print_summary(model_summary(model), args.has("--json"));
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help") {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  try {
    if (command == "landmarks") return run_landmarks(Arguments(argc, argv, 2, {"-o", "--shape-predictor"}, {"--in-place"}));
    if (command == "align") return run_align(Arguments(argc, argv, 2, {"-o", "--neutral"}, {"--no-equalize"}));
    if (command == "analyze")
      return run_analyze(Arguments(argc, argv, 2, {"-o", "--neutral", "--regions", "--grid", "--levels", "--orientations"},
                                   {"--json"}));
    if (command == "synthesize")
      return run_synthesize(Arguments(argc, argv, 2, {"-o", "--points", "--method", "--threshold", "--candidate-weight", "--bits",
                                                      "--selection-smoothing", "--blended-levels", "--restored-levels", "--restore-limit",
                                                      "--rim-fraction"},
                                      {"--no-post-warp", "--json"}));
    if (command == "evaluate")
      return run_evaluate(Arguments(argc, argv, 2, {"-o", "--neutral", "--threshold", "--candidate-weight", "--blended-levels",
                                                    "--selection-smoothing", "--restored-levels", "--restore-limit", "--rim-fraction"},
                                      {"--json"}));
    if (command == "info") return run_info(Arguments(argc, argv, 2, {"--regions-image"}, {"--json"}));
    if (command == "pyramid") return run_pyramid(Arguments(argc, argv, 2, {"-o", "--levels", "--orientations"}, {}));
    if (command == "version" || command == "--version") {
      std::cout << "facesynth " << FACESYNTH_VERSION << "\n";
      return 0;
    }
    throw UsageError("unknown command '" + command + "'");
  } catch (const UsageError& error) {
    std::cerr << "facesynth: " << error.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& error) {
    std::cerr << "facesynth: " << error.what() << "\n";
    return 1;
  }
}
