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

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>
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

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// --- the command line (CLI11): options bound to these, checked as they are read -------------------------------

std::string number_text(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

// A value in [low, high] (high infinite: at least low), stated in the user's terms when it is not.
CLI::Validator in_range(double low, double high = std::numeric_limits<double>::infinity()) {
  const std::string limit = std::isinf(high) ? ">= " + number_text(low)
                                             : "in [" + number_text(low) + ", " + number_text(high) + "]";
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double value = 0;
        if (!CLI::detail::lexical_cast(text, value) || !std::isfinite(value)) return "takes a number, got '" + text + "'";
        if (value < low || value > high) return "must be " + limit + ", got " + text;
        return "";
      },
      limit);
}

// The synthesis options as flags, one per row of synthesis_option_fields() (synthesis_options.h): --name VALUE,
// or --no-name for a boolean that defaults to true. Unset: the model's default (recommended_synthesis_options).
struct DetailOptions {
  std::map<std::string, std::string> given;  // option name -> its value as typed (map nodes: stable for CLI11)

  void add_to(CLI::App& command, const std::vector<std::string>& left_out = {}) {
    for (const SynthesisOptionField& field : synthesis_option_fields()) {
      if (std::find(left_out.begin(), left_out.end(), field.name) != left_out.end()) continue;
      std::string flag = field.name;
      std::replace(flag.begin(), flag.end(), '_', '-');
      const std::string group = "Synthesis options (synthesis_options.h)";
      if (field.type == OptionType::boolean) {
        command.add_flag_callback("--no-" + flag, [this, &field] { given[field.name] = "false"; },
                                  field.label + " off (on by default): " + field.help)->group(group);
        continue;
      }
      std::string help = field.help, type_name;
      if (field.type == OptionType::choice) {
        for (const OptionChoice& choice : field.choices) {
          help += "; " + choice.name + ": " + choice.help;
          type_name += (type_name.empty() ? "{" : ",") + choice.name;
        }
        type_name += "}";
      } else {
        type_name = std::string(field.type == OptionType::integer ? "INT" : "FLOAT") + " " +
                    (std::isinf(field.high) ? ">= " + number_text(field.low)
                                            : "in [" + number_text(field.low) + ", " + number_text(field.high) + "]");
      }
      help += " (default " + field.text(field.default_value()) + (field.varies.empty() ? "" : ", " + field.varies) + ")";
      command.add_option("--" + flag, given[field.name], help)
          ->type_name(type_name)
          ->check(CLI::Validator(
              [&field](std::string& text) -> std::string {
                try {
                  field.parse(text);
                  return "";
                } catch (const InvalidArgument& problem) {  // the flag already names the option
                  const std::string why = problem.what();
                  return why.rfind(field.name + " ", 0) == 0 ? why.substr(field.name.size() + 1) : why;
                }
              },
              ""))
          ->group(group);
    }
  }
  // The options given, over `options` (the model's defaults).
  void apply(SynthesisOptions& options) const {
    for (const auto& [name, text] : given)
      if (!text.empty()) set_synthesis_option(options, name, synthesis_option_field(name).parse(text));
  }
};

// Every command's options, as read.
struct CommandLine {
  std::vector<std::string> inputs;  // the positional arguments
  std::optional<std::string> out, neutral, shape_predictor, points, regions_image, bits;
  std::string regions = "auto";
  std::optional<int> grid, levels, orientations;
  bool in_place = false, no_equalize = false, json = false, in_sample = false;
  DetailOptions detail;
};

fs::path output_folder(const CommandLine& args) {
  fs::create_directories(*args.out);
  return *args.out;
}

int run_landmarks(const CommandLine& args) {
  const auto& out = args.out;
  if (out) fs::create_directories(*out);
  const LandmarkDetector detector(args.shape_predictor.value_or(default_shape_predictor_path().string()));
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

cv::Mat stretched(const cv::Mat& band) {
  double low, high;
  cv::minMaxLoc(band, &low, &high);
  const double range = std::max(std::abs(low), std::abs(high));
  cv::Mat shown;
  band.convertTo(shown, CV_32F, range > 0 ? 0.5 / range : 0.0, 0.5);
  return shown;
}

int run_pyramid(const CommandLine& args) {
  const int levels = args.levels.value_or(3), orientations = args.orientations.value_or(4);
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

int run_analyze(const CommandLine& args) {
  const auto& out = args.out;
  AnalysisOptions options;
  options.levels = args.levels.value_or(options.levels);
  options.orientations = args.orientations.value_or(options.orientations);
  options.segmentation.grid = args.grid.value_or(options.segmentation.grid);
  if (args.regions != "auto") options.segmentation.regions = std::stoi(args.regions);  // checked when read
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
      std::cerr << "facesynth: warning: " << turn.name << "'s head is turned about " << std::lround(std::abs(turn.degrees))
                << "° " << (turn.degrees > 0 ? "right" : "left") << " of the neutral's (more than "
                << std::lround(kLargeHeadTurnDegrees) << "°): a 2-D warp cannot turn it back, so its silhouette, "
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
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (args.bits) return *args.bits == "8" ? CV_8U : *args.bits == "16" ? CV_16U : CV_32F;  // checked when read
  if (extension == ".exr") return CV_32F;
  if (extension == ".tif" || extension == ".tiff") return source_depth == CV_32F ? CV_32F : CV_16U;
  if (extension == ".png") return source_depth == CV_8U ? CV_8U : CV_16U;
  return CV_8U;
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

int run_synthesize(const CommandLine& args) {
  const auto& points_path = args.points;
  const auto& out = args.out;
  check_destination(*out);
  const auto model = std::make_shared<const Model>(load_model(args.inputs[0]));
  SynthesisOptions options = recommended_synthesis_options(*model);  // the detail defaults of the model's kind
  args.detail.apply(options);
  // Photos: an iBUG .pts; UV maps: a JSON array of the feature vertices' [x, y, z].
  const Eigen::MatrixXd points =
      model->kind == ModelKind::uv_map ? read_positions_json(*points_path) : Eigen::MatrixXd(read_pts(*points_path));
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
    std::cout << nlohmann::json{{"output", target.string()}, {"method", synthesis_option_field("method").text(double(options.method))}, {"region_weights", weights}}.dump(2)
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

namespace {

// The closest of `names` to `word` (edit distance), when it is close enough to be what was meant.
std::optional<std::string> closest(const std::string& word, const std::vector<std::string>& names) {
  std::optional<std::string> best;
  size_t best_distance = std::max<size_t>(2, word.size() / 3) + 1;
  for (const std::string& name : names) {
    std::vector<size_t> row(name.size() + 1);
    for (size_t j = 0; j <= name.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= word.size(); ++i) {
      size_t diagonal = row[0];
      row[0] = i;
      for (size_t j = 1; j <= name.size(); ++j) {
        const size_t above = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (word[i - 1] == name[j - 1] ? 0 : 1)});
        diagonal = above;
      }
    }
    if (row[name.size()] < best_distance) best_distance = row[name.size()], best = name;
  }
  return best;
}

std::vector<std::string> option_names(const CLI::App& command) {
  std::vector<std::string> names;
  for (const CLI::Option* option : command.get_options()) {
    for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
    for (const std::string& name : option->get_snames()) names.push_back("-" + name);
  }
  return names;
}

// A word the command has no place for, in the user's terms: an unknown option and the closest valid one, or
// a surplus argument.
std::string unexpected(const CLI::App& command, const std::string& word) {
  const std::string name = command.get_name();
  if (word.size() > 1 && word[0] == '-') {
    const auto near = closest(word.substr(0, word.find('=')), option_names(command));
    return "unknown option " + word + " for " + name + (near ? " (did you mean " + *near + "?)" : "") +
           "; see 'facesynth " + name + " --help'";
  }
  return "unexpected argument '" + word + "' for " + name + "; see 'facesynth " + name + " --help'";
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine args;
  CLI::App app("facesynth: detail-preserving facial expression synthesis from a few example photos (the paper's "
               "multi-layer method), and from maps in a mesh's UV space.",
               "facesynth");
  app.require_subcommand(1, 1);
  app.set_version_flag("--version", std::string("facesynth ") + FACESYNTH_VERSION, "Print the version and exit");
  app.footer("'facesynth COMMAND --help' shows a command's options. Exit codes: 0 success, 2 usage error, 1 any "
             "other error (one line on stderr naming the file and the problem).");
  const auto command = [&](const char* name, const char* summary, const char* details) {
    CLI::App* sub = app.add_subcommand(name, summary);
    sub->footer(details);
    sub->allow_extras();  // reported by `unexpected`, with the closest option
    return sub;
  };
  std::string one;  // the positional of the commands that take one (copied into args.inputs)
  const auto one_input = [&](CLI::App* sub, const char* name, const char* what) {
    sub->add_option(name, one, what)->required();  // a surplus one stays in remaining(): reported below
  };
  const auto neutral = [&](CLI::App* sub) {
    sub->add_option("--neutral", args.neutral, "The neutral prototype's stem (default: the first in sorted order)");
  };
  const auto json = [&](CLI::App* sub, const char* what) { sub->add_flag("--json", args.json, what); };

  CLI::App* landmarks = command("landmarks", "dlib 68-point feature points of face images",
                                "Writes <stem>.pts into DIR, beside each image with --in-place, or prints the .pts "
                                "text to stdout.");
  landmarks->add_option("IMAGE", args.inputs, "Images with one face each")->required();
  CLI::Option* landmarks_out = landmarks->add_option("-o", args.out, "Folder for the .pts files");
  landmarks->add_flag("--in-place", args.in_place, "Write each .pts beside its image")->excludes(landmarks_out);
  landmarks->add_option("--shape-predictor", args.shape_predictor,
                        "dlib's 68-point model file (default: " + default_shape_predictor_path().string() + ")");

  CLI::App* align = command("align", "align every prototype to the neutral face (feature-based warp)",
                            "Writes DIR/aligned/<stem>.png, DIR/motion/<stem>.png (motion field: hue = direction, "
                            "brightness = magnitude), DIR/face_mask.png, DIR/<stem>.pts and DIR/montage.png (rows: "
                            "the prototypes, aligned to the neutral, their motion).");
  one_input(align, "PROTOTYPE_DIR", "A folder of photos of one face with their .pts files");
  align->add_option("-o", args.out, "Output folder")->required();
  neutral(align);
  const auto no_equalize = [&](CLI::App* app) {
    app->add_flag("--no-equalize", args.no_equalize, "Keep each prototype's colours (no equalisation to the neutral)");
  };
  no_equalize(align);

  CLI::App* analyze = command("analyze", "the offline stage: prototype set -> model file",
                              "Alignment, segmentation, pyramid layers and statistics, saved as MODEL. A UV prototype "
                              "set (prototypes.json with \"kind\": \"uv_map\": maps in a mesh's UV space, "
                              "native/include/facesynth/uv_prototype_set.h) is analysed without alignment "
                              "(uv_analysis.h).");
  one_input(analyze, "PROTOTYPE_DIR", "A prototype set: photos with .pts files, or a UV prototype set");
  analyze->add_option("-o", args.out, "The model file to write")->required();
  neutral(analyze);
  analyze->add_option("--regions", args.regions, "Region count, or auto (normalized cuts' criterion)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            if (text == "auto") return "";
            int count = 0;
            return CLI::detail::lexical_cast(text, count) && count >= 1 ? "" : "is auto or a count >= 1, got '" + text + "'";
          },
          "auto|N"));
  analyze->add_option("--grid", args.grid, "Segmentation grid, cells per side (default 64)")->check(in_range(2, 1024));
  analyze->add_option("--levels", args.levels, "Steerable pyramid levels (default 3)")->check(in_range(1, 16));
  analyze->add_option("--orientations", args.orientations, "Orientations per level (default 4)")->check(in_range(1, 16));
  no_equalize(analyze);
  json(analyze, "Print the model's summary as JSON");

  CLI::App* synthesize = command("synthesize", "the expression at new feature points, from a model",
                                 "The expression at TARGET's points (image coordinates), in the neutral's size; for a "
                                 "UV model TARGET is a JSON array of the feature vertices' [x, y, z] and OUT the map. "
                                 "OUT's format from its extension: .png (8-bit; 16-bit for 16-bit or float "
                                 "prototypes), .tif (16-bit; float for float prototypes), .exr (float); --bits "
                                 "overrides.");
  one_input(synthesize, "MODEL", "A model file (analyze)");
  synthesize->add_option("--points", args.points, "TARGET.pts (photos) or TARGET.json (UV maps)")->required();
  synthesize->add_option("-o", args.out, "The image (or map) to write")->required();
  args.detail.add_to(*synthesize);
  synthesize->add_option("--bits", args.bits, "Sample depth: 8, 16 or 32 (float)")->check(CLI::IsMember({"8", "16", "32"}));
  json(synthesize, "Print the output and the region weights as JSON");

  CLI::App* evaluate = command("evaluate", "leave-one-out (or in-sample) evaluation of both methods on a prototype set",
                               "Each non-neutral prototype synthesised from the others by both methods; writes "
                               "report.json, report.md, report.html (offline: table, charts, montages), <stem>.png "
                               "montages and figures.png.");
  one_input(evaluate, "PROTOTYPE_DIR", "A prototype set of at least 3 photos");
  evaluate->add_option("-o", args.out, "The report folder")->required();
  neutral(evaluate);
  evaluate->add_flag("--in-sample", args.in_sample, "One model of the whole set, each prototype at its own points "
                     "(what the model reproduces; ideally itself) instead of leave-one-out");
  no_equalize(evaluate);
  args.detail.add_to(*evaluate, {"method", "post_warp"});  // both methods are scored, post-warped
  json(evaluate, "Print report.json instead of report.md");

  CLI::App* info = command("info", "sizes, prototypes, regions and memory of a model",
                           "Optionally writes the model's region map over the neutral.");
  one_input(info, "MODEL", "A model file (analyze)");
  info->add_option("--regions-image", args.regions_image, "OUT.png: the region map over the neutral");
  json(info, "Print the summary as JSON");

  CLI::App* pyramid = command("pyramid", "steerable pyramid of an image's luminance",
                              "Writes every band (contrast-stretched), the lowpass and prints the reconstruction error.");
  one_input(pyramid, "IMAGE", "An image");
  pyramid->add_option("-o", args.out, "Output folder")->required();
  pyramid->add_option("--levels", args.levels, "Levels (default 3)")->check(in_range(1, 16));
  pyramid->add_option("--orientations", args.orientations, "Orientations per level (default 4)")->check(in_range(1, 16));

  CLI::App* version = command("version", "print the version", "Also: facesynth --version.");

  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
  if (argc >= 2 && argv[1][0] != '-' && std::find(names.begin(), names.end(), argv[1]) == names.end()) {
    const auto near = closest(argv[1], names);
    std::cerr << "facesynth: unknown command '" << argv[1] << "'" << (near ? " (did you mean " + *near + "?)" : "")
              << "; see 'facesynth --help'\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& request) {
    return app.exit(request);
  } catch (const CLI::CallForAllHelp& request) {
    return app.exit(request);
  } catch (const CLI::CallForVersion& request) {
    return app.exit(request);
  } catch (const CLI::ParseError& error) {
    std::string message = error.what();
    if (message == "A subcommand is required") message = "a command is required";
    std::cerr << "facesynth: " << message << "; see 'facesynth " << (argc >= 2 && argv[1][0] != '-' ? std::string(argv[1]) + " " : "")
              << "--help'\n";
    return 2;
  }
  try {
    for (CLI::App* sub : app.get_subcommands()) {
      const std::vector<std::string> extra = sub->remaining();
      if (!extra.empty()) throw UsageError(unexpected(*sub, extra.front()));
    }
    if (!one.empty()) args.inputs = {one};
    if (*landmarks) return run_landmarks(args);
    if (*align) return run_align(args);
    if (*analyze) return run_analyze(args);
    if (*synthesize) return run_synthesize(args);
    if (*evaluate) return run_evaluate(args);
    if (*info) return run_info(args);
    if (*pyramid) return run_pyramid(args);
    if (*version) {
      std::cout << "facesynth " << FACESYNTH_VERSION << "\n";
      return 0;
    }
    throw UsageError("a command is required");
  } catch (const UsageError& error) {
    std::cerr << "facesynth: " << error.what() << "\n";
    return 2;
  } catch (const std::exception& error) {
    std::cerr << "facesynth: " << error.what() << "\n";
    return 1;
  }
}
