// The model: everything online synthesis reads, produced once by the offline analysis (paper Fig. 1, left).
//
// Per prototype it keeps, instead of the 17 sub-bands of its steerable pyramid, the pyramid's *layers*:
// what the high-pass residual, each level and the lowpass contribute to the image when the pyramid
// collapses (steerable_pyramid.h, level_contributions). Collapse is linear, so synthesis can choose a tile of
// a level from a prototype by taking that prototype's layer there — no FFT at synthesis time — and a
// prototype (its luminance, for colour) is exactly the sum of its layers. Colour photos are decomposed on their luminance and keep
// their chroma beside the layers at half size (4:2:0, colour.h): detail is synthesised on luminance and
// the chroma blended, so detail never shifts hue, and a colour model holds and reads 1.5 planes where a
// per-channel one would hold 3. Three channels always mean colour, float files too (linear HDR photos):
// a 3-component vector map (XYZ displacement) goes through as three single-channel sets, so no component
// is kept at half size. Layers and chroma are float16, layers on the coarsest grid that keeps
// them 2x oversampled: for 3 levels 3.3 planes, 6.6 bytes per pixel (plus 1 for the chroma), within the
// budget of 8 times the 8-bit prototype bytes. The sub-bands themselves are kept only as their statistics:
// the standard deviation of every high sub-band in every grid cell, σ(P_i^f, k), on the luminance.
//
// Two kinds of model (ModelKind): photos (and height maps) in image space, analysed by `analyze` — aligned
// to the neutral, post-warped at synthesis, driven by 2-D feature points; and maps in a mesh's UV space
// (uv_analysis.h), already in correspondence — no alignment, no post-warp, driven by the feature vertices'
// 3-D positions. A UV map with three channels is a vector (an XYZ offset), not colour: each channel keeps its
// own full-size layers (layers[g * 3 + c]) and its statistics are those of the vector's length.
#pragma once

#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/option_table.h>
#include <facesynth/points.h>
#include <facesynth/progress.h>
#include <facesynth/prototype_set.h>
#include <facesynth/segmentation.h>
#include <facesynth/steerable_pyramid.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace facesynth {

struct AnalysisOptions {
  AlignmentOptions alignment;  // colour equalisation applies to 8/16-bit photos only, never to float maps
  SegmentationOptions segmentation;
  int levels = 3;
  int orientations = 4;
  bool mirror_for_segmentation = true;  // include mirrored prototypes in the correlation (paper §3.2)
};

// The table of AnalysisOptions (option_table.h): grid, regions (0: "auto"), levels and orientations, their
// ranges and defaults (the image's size limits them further: segmentation.h, steerable_pyramid.h). The CLI's
// analyze and pyramid flags, Model.analyze's keywords, the stub and the add-on's Grid and Regions are made from it.
const OptionTable<AnalysisOptions>& analysis_option_fields();

enum class ModelKind {
  photo,   // image space: alignment, post-warp, N by 2 points; 3 channels are colour
  uv_map,  // a mesh's UV space: in correspondence, N by 3 points; 3 channels are a vector
};

struct ModelPrototype {
  std::string name;
  Points points;             // N by 2, as given, in the prototype's own image
  Points aligned_points;     // N by 2, in the neutral frame with head motion removed
  Similarity head_pose;      // prototype image -> neutral frame
  Eigen::MatrixXd positions; // uv maps: N by 3, the feature vertices' positions (mesh space); photos: empty
  std::vector<cv::Mat> layers;  // layer_count × layer_planes(): layers[g * layer_planes() + c], of the luminance
                                // (colour), the one channel or each vector component: layout.layer_size(g), CV_16F
  std::vector<cv::Mat> chroma;  // colour: {U, V} (colour.h), each chroma_size(image_size) CV_16F; grey: none
  std::vector<cv::Mat> sigma;   // high sub-bands f in [0, subband_count - 1): G by G CV_32F, σ(P_i^f, k)
};

struct Model {
  ModelKind kind = ModelKind::photo;
  cv::Size image_size;       // the neutral's
  int channels = 0;          // 1 or 3
  int source_depth = CV_8U;  // of the prototype files: CV_8U, CV_16U or CV_32F
  PyramidLayout layout;
  int grid = 0;
  Points neutral_points;     // N by 2 (uv maps: the feature vertices' texel positions, for the regions)
  std::vector<std::pair<int, int>> symmetric_pairs;
  std::vector<std::string> point_names;
  int neutral_index = 0;
  cv::Mat neutral_image;     // H by W by C, CV_16F: the neutral as loaded (outside the face it is the output)
  cv::Mat face_mask;         // H by W CV_8U
  Segmentation segmentation;
  std::vector<ModelPrototype> prototypes;
  // UV maps: the layout's seams, S by 8 (uv_maps.h uv_seams; may be empty): synthesis stitches the two
  // sides of each (uv_maps.h SeamStitcher).
  Eigen::MatrixXd seams;
  long long prototype_bytes = 0;  // Σ H_i W_i C of the prototype images as 8-bit: the memory yardstick
  AnalysisOptions options;        // what the analysis ran with

  int point_count() const { return static_cast<int>(neutral_points.rows()); }
  // Coordinates per feature point that synthesis takes: 2 (photos) or 3 (uv maps).
  int point_dimensions() const { return kind == ModelKind::uv_map ? 3 : 2; }
  // Planes per pyramid layer: 3 for a vector map, else 1 (colour's chroma is kept beside).
  int layer_planes() const { return kind == ModelKind::uv_map ? channels : 1; }
  // What the pixels are, in words: "colour photo", "grey photo", "single-channel map", "vector map".
  // Which prototype is the neutral and why, one line (neutral_choice.h neutral_reason).
  std::string neutral_reason() const;
  std::string description() const;
  // A name for every point, for tools that show them: point_names when the set gave them, else the 68
  // layout's (face_layout.h), else point_<i>.
  std::vector<std::string> shown_point_names() const;
  // Bytes of pixel data held (layers, statistics, neutral, masks): what a loaded model keeps resident.
  long long resident_bytes() const;
  // A prototype's channel c reassembled from its layers and chroma (grey and luminance exact up to float16;
  // colour channels with their chroma at half size): H by W CV_32FC1.
  cv::Mat reassemble(int prototype, int channel) const;
};

// σ(P_i^f, k): the standard deviation of a sub-band in every cell of a G by G grid laid over it (cells
// scale with the band). bands: one H_f by W_f CV_32F band, or a vector's components (all of one size), whose
// length's deviation √ Σ_c σ_c² is taken. Out: G by G CV_32F.
cv::Mat cell_deviation(const std::vector<cv::Mat>& bands, int grid);

// The offline analysis of a loaded prototype set: alignment, colour equalisation, motion and segmentation,
// layers and statistics. Progress goes to `progress` (stages "align NAME (i/m)",
// "decompose NAME (i/m)", "segment", "done").
Model analyze(const PrototypeSet& set, const AnalysisOptions& options = {}, const ProgressCallback& progress = {});

}  // namespace facesynth
