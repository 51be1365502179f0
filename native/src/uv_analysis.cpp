#include <facesynth/errors.h>
#include <facesynth/segmentation.h>
#include <facesynth/steerable_pyramid.h>
#include <facesynth/uv_analysis.h>
#include <facesynth/uv_maps.h>

#include <opencv2/imgproc.hpp>

namespace facesynth {
namespace {

// Cells outside every region (-1) take the region of a 4-neighbour, growing outwards until none is left.
void extend_regions_to_all_cells(cv::Mat& labels) {
  for (bool changed = true; changed;) {
    changed = false;
    const cv::Mat before = labels.clone();
    for (int r = 0; r < labels.rows; ++r)
      for (int c = 0; c < labels.cols; ++c) {
        if (before.at<int>(r, c) >= 0) continue;
        for (const cv::Point d : {cv::Point(-1, 0), cv::Point(1, 0), cv::Point(0, -1), cv::Point(0, 1)}) {
          const int y = r + d.y, x = c + d.x;
          if (y < 0 || x < 0 || y >= labels.rows || x >= labels.cols || before.at<int>(y, x) < 0) continue;
          labels.at<int>(r, c) = before.at<int>(y, x), changed = true;
          break;
        }
      }
  }
}

}  // namespace

Model analyze_uv_maps(const UvPrototypeSet& set, const AnalysisOptions& options, const ProgressCallback& progress) {
  check_options(analysis_option_fields(), options);
  const std::string where = set.folder.empty() ? std::string("UV analysis") : set.folder.string();
  validate_uv_prototype_set(set, where);
  const cv::Mat& neutral = set.maps[set.neutral_index];
  Model model;
  model.kind = ModelKind::uv_map;
  model.image_size = neutral.size();
  model.channels = neutral.channels();
  model.source_depth = CV_32F;
  model.layout = PyramidLayout{model.image_size, options.levels, options.orientations};
  model.layout.validate();
  model.grid = options.segmentation.grid;
  if (model.grid < 2 || model.grid > std::min(model.image_size.width, model.image_size.height))
    throw InvalidArgument(where + ": the grid (" + std::to_string(model.grid) + ") must be in [2, the map's smaller side]");
  model.options = options;
  model.options.mirror_for_segmentation = false;
  model.options.alignment.equalize_colours = false;
  const Eigen::Index N = set.feature_uv.rows();
  model.neutral_points.resize(N, 2);
  for (Eigen::Index p = 0; p < N; ++p) {  // uv_maps.h: texel centres at ((j + 0.5) / W, 1 - (i + 0.5) / H)
    model.neutral_points(p, 0) = set.feature_uv(p, 0) * model.image_size.width - 0.5;
    model.neutral_points(p, 1) = (1 - set.feature_uv(p, 1)) * model.image_size.height - 0.5;
  }
  model.point_names = set.point_names;
  model.neutral_index = int(set.neutral_index);
  model.face_mask = set.coverage.clone();
  cv::Mat filled_neutral = neutral.clone();
  push_pull_fill(filled_neutral, set.coverage);
  filled_neutral.convertTo(model.neutral_image, CV_16F);

  const size_t m = set.maps.size();
  const int F = model.layout.subband_count(), C = model.channels;
  std::vector<cv::Mat> cell_motions;
  for (size_t i = 0; i < m; ++i) {
    if (progress)
      progress(0.9 * double(i) / double(m), "decompose " + set.names[i] + " (" + std::to_string(i + 1) + "/" +
                                                std::to_string(m) + ")");
    ModelPrototype prototype;
    prototype.name = set.names[i];
    prototype.points = model.neutral_points;  // the same texels in every map
    prototype.aligned_points = model.neutral_points;
    prototype.head_pose << 1, 0, 0, 0, 1, 0;
    prototype.positions = set.positions[i];
    model.prototype_bytes += static_cast<long long>(set.maps[i].total()) * C;
    if (i != set.neutral_index)
      cell_motions.push_back(cell_motion(set.maps[i] - neutral, model.grid, set.coverage));
    cv::Mat filled = set.maps[i].clone();
    push_pull_fill(filled, set.coverage);
    std::vector<cv::Mat> components, layers;
    cv::split(filled, components);
    std::vector<std::vector<cv::Mat>> per_component(static_cast<size_t>(C));
    std::vector<std::vector<cv::Mat>> subbands(static_cast<size_t>(F - 1));
    for (int c = 0; c < C; ++c) {
      level_contributions(components[size_t(c)], model.layout, per_component[size_t(c)]);
      const SteerablePyramid pyramid(components[size_t(c)], model.layout.levels, model.layout.orientations);
      for (int f = 0; f + 1 < F; ++f) subbands[size_t(f)].push_back(pyramid.subband(f));
    }
    for (int g = 0; g < model.layout.layer_count(); ++g)
      for (int c = 0; c < C; ++c) {
        cv::Mat half;
        per_component[size_t(c)][size_t(g)].convertTo(half, CV_16F);
        prototype.layers.push_back(half);
      }
    for (int f = 0; f + 1 < F; ++f) prototype.sigma.push_back(cell_deviation(subbands[size_t(f)], model.grid));
    model.prototypes.push_back(std::move(prototype));
  }
  if (progress) progress(0.9, "segment");
  const cv::Mat cells = face_cells(model.face_mask, model.grid, 0.0);
  model.segmentation = segment_face(cell_motions, cells, model.neutral_points, model.image_size, options.segmentation);
  extend_regions_to_all_cells(model.segmentation.cell_labels);
  model.seams = set.seams;
  if (progress) progress(1.0, "done");
  return model;
}

}  // namespace facesynth
