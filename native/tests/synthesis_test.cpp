#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/synthesis.h>

#include <opencv2/imgproc.hpp>
#include <thread>

#include "sample_model.h"
#include "test_support.h"

namespace facesynth {
namespace {

std::shared_ptr<const Model> shared_model() {
  static const auto model = std::make_shared<const Model>(testing::small_model());
  return model;
}

const Synthesizer& synthesizer() {
  static const Synthesizer instance(shared_model());
  return instance;
}

double mean_abs_difference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  const cv::Scalar mean = cv::mean(difference, mask);
  return (mean[0] + mean[1] + mean[2]) / 3;
}

// Energy of the difference-of-Gaussians band (σ 0.5 minus σ 2) inside a mask: fine detail.
double detail_energy(const cv::Mat& image, const cv::Mat& mask) {
  cv::Mat gray = luminance(image), fine, coarse;
  cv::GaussianBlur(gray, fine, cv::Size(0, 0), 0.5);
  cv::GaussianBlur(gray, coarse, cv::Size(0, 0), 2.0);
  const cv::Mat band = fine - coarse;
  return cv::norm(band, cv::NORM_L2SQR, mask);
}

TEST(Synthesis, ReproducesTheNeutralAtItsOwnPoints) {
  const Model& model = *shared_model();
  cv::Mat out;
  synthesizer().synthesize(model.neutral_points, {}, out);
  ASSERT_EQ(out.size(), model.image_size);
  ASSERT_EQ(out.type(), CV_32FC3);
  const cv::Mat& neutral = testing::small_set().neutral().image;
  const cv::Mat& mask = model.face_mask;
  EXPECT_LT(mean_abs_difference(out, neutral, mask), 0.02);
  // The detail is the neutral's own, not a blur of it.
  EXPECT_GT(detail_energy(out, mask), 0.85 * detail_energy(neutral, mask));
}

cv::Mat aligned_prototype(const Model& model, int i) {
  std::vector<cv::Mat> planes;
  for (int c = 0; c < model.channels; ++c) planes.push_back(model.reassemble(i, c));
  cv::Mat aligned;
  cv::merge(planes, aligned);
  return aligned;
}

// The face mask's pixels whose distance to its outside is within [near, far) times the face's size.
cv::Mat face_band(const Model& model, double near, double far) {
  cv::Mat distance, band;
  cv::distanceTransform(model.face_mask, distance, cv::DIST_L2, 5);
  const double face = std::sqrt(double(cv::countNonZero(model.face_mask)));
  cv::inRange(distance, near * face + 1e-9, far * face, band);
  return band;
}

TEST(Synthesis, ReproducesEachPrototypeInTheNeutralGeometry) {
  // Over the whole face without the rim; inside it with the rim (which shows the neutral's skin).
  const Model& model = *shared_model();
  const cv::Mat inside = face_band(model, 0.15, 1.0);
  SynthesisOptions options;
  options.post_warp = false;
  SynthesisOptions rimless = options;
  rimless.rim_fraction = 0.0;
  for (int i = 0; i < int(model.prototypes.size()); ++i) {
    cv::Mat out, out_rimless;
    synthesizer().synthesize(model.prototypes[size_t(i)].points, options, out);
    synthesizer().synthesize(model.prototypes[size_t(i)].points, rimless, out_rimless);
    const cv::Mat aligned = aligned_prototype(model, i);
    EXPECT_LT(mean_abs_difference(out_rimless, aligned, model.face_mask), 0.02) << model.prototypes[size_t(i)].name;
    EXPECT_LT(mean_abs_difference(out, aligned, inside), 0.02) << model.prototypes[size_t(i)].name;
  }
}

TEST(Synthesis, TakesTheFaceSilhouetteFromTheNeutralOrAtItsPointsFromADominantPrototype) {
  // In the outer band of the face mask (jaw line, cheeks against the background) the prototypes' aligned
  // silhouettes disagree; halfway between two prototypes the output there is mostly the neutral's, whoever
  // gives the outside. The rim is whole cells: on this small model (grid 32) the default is 1 cell, which
  // the feathering (1.5 cells) half covers; 2 cells, the default's width on full-size stills at grid 64,
  // leave the neutral nearly alone. At a prototype's own points, where it dominates every region, the band
  // is still the neutral's by default, and its own with OutsideSource::dominant.
  const Model& model = *shared_model();
  const cv::Mat band = face_band(model, 0.0, 0.03);
  const cv::Mat neutral = aligned_prototype(model, model.neutral_index);
  SynthesisOptions options, dominant;
  options.post_warp = dominant.post_warp = false;
  dominant.outside = OutsideSource::dominant;
  const std::optional<double> rimless = 0.0, by_default = std::nullopt, two_cells = 0.14;  // rim fractions
  std::vector<int> others;
  for (int i = 0; i < int(model.prototypes.size()); ++i)
    if (i != model.neutral_index) others.push_back(i);
  for (size_t k = 0; k < others.size(); ++k) {
    const int a = others[k], b = others[(k + 1) % others.size()];
    const std::string pair = model.prototypes[size_t(a)].name + " and " + model.prototypes[size_t(b)].name;
    const Points halfway = 0.5 * (model.prototypes[size_t(a)].points + model.prototypes[size_t(b)].points);
    const double prototype_change = 0.5 * (mean_abs_difference(aligned_prototype(model, a), neutral, band) +
                                           mean_abs_difference(aligned_prototype(model, b), neutral, band));
    ASSERT_GT(prototype_change, 0.01) << pair;
    for (const SynthesisOptions& outside_options : {options, dominant})
      for (const auto& [rim, most] : {std::pair{rimless, 1.0}, std::pair{by_default, 0.3}, std::pair{two_cells, 0.12}}) {
        SynthesisOptions used_options = outside_options;
        used_options.rim_fraction = rim;
        cv::Mat out;
        synthesizer().synthesize(halfway, used_options, out);
        const double change = mean_abs_difference(out, neutral, band) / prototype_change;
        if (rim == rimless) EXPECT_GT(change, 0.4) << pair;  // the ghost (0.44-0.48)
        else EXPECT_LT(change, most) << pair << ", rim " << most;
      }
    const Points& own_points = model.prototypes[size_t(a)].points;
    const double own_change = mean_abs_difference(aligned_prototype(model, a), neutral, band);
    for (const auto& [rim, most] : {std::pair{by_default, 0.35}, std::pair{two_cells, 0.15}}) {
      SynthesisOptions used_options = options;
      used_options.rim_fraction = rim;
      cv::Mat out;
      synthesizer().synthesize(own_points, used_options, out);
      EXPECT_LT(mean_abs_difference(out, neutral, band) / own_change, most) << model.prototypes[size_t(a)].name;
    }
    cv::Mat own;
    synthesizer().synthesize(own_points, dominant, own);
    EXPECT_LT(mean_abs_difference(own, aligned_prototype(model, a), band) / own_change, 0.1)
        << model.prototypes[size_t(a)].name;
  }
}

TEST(Synthesis, ExtendsTheNeutralsFrameEdgeWhereTheHeadUncoversIt) {
  // A dominant prototype's aligned frame edge is not the neutral's (here the bottom rows: collar and sweater
  // where alignment put them; a laugh's hair at the top on the full-size stills). Where the post-warp moves the
  // head up and uncovers the frame's bottom, the outside extends the neutral's edge there, as with the
  // neutral's outside, not that prototype's; above it, the prototype gives the outside.
  const Model& model = *shared_model();
  const cv::Mat neutral = aligned_prototype(model, model.neutral_index);
  const int height = model.image_size.height, width = model.image_size.width;
  const cv::Rect bottom(0, height - 3, width, 3);
  int chosen = -1;
  double most = 0;  // the prototype whose aligned bottom rows differ most from the neutral's
  for (int i = 0; i < int(model.prototypes.size()); ++i) {
    if (i == model.neutral_index) continue;
    const double change = mean_abs_difference(aligned_prototype(model, i)(bottom), neutral(bottom), cv::Mat());
    if (change > most) most = change, chosen = i;
  }
  ASSERT_GT(most, 0.05);
  Points moved = model.prototypes[size_t(chosen)].points;
  moved.col(1).array() -= 0.35 * height;  // the head a third of the frame higher
  SynthesisOptions dominant;
  dominant.outside = OutsideSource::dominant;
  cv::Mat own_edge, neutral_edge;
  synthesizer().synthesize(moved, dominant, own_edge);
  synthesizer().synthesize(moved, {}, neutral_edge);
  // Output rows below where the post-warp puts the neutral frame's bottom row (and the edge fill's 4 px fade):
  // every position there reads past the frame.
  Points edge(width, 2);
  for (int x = 0; x < width; ++x) edge.row(x) << x, height - 1;
  const int first = int(std::ceil(post_warp_positions(model, moved, edge).col(1).maxCoeff())) + 5;
  ASSERT_LT(first, height - 10);
  const cv::Rect uncovered(0, first, width, height - first);
  const cv::Rect above(0, int(0.5 * height), width, int(0.2 * height));
  const double uncovered_change = mean_abs_difference(own_edge(uncovered), neutral_edge(uncovered), cv::Mat());
  const double above_change = mean_abs_difference(own_edge(above), neutral_edge(above), cv::Mat());
  std::printf("%s, head moved up: dominant against neutral outside %.4f uncovered, %.4f above\n",
              model.prototypes[size_t(chosen)].name.c_str(), uncovered_change, above_change);
  EXPECT_LT(uncovered_change, 0.005);
  EXPECT_GT(above_change, 0.02);
}

TEST(Synthesis, MultilayerKeepsMoreDetailThanBlendShape) {
  const Model& model = *shared_model();
  // Halfway between two expressions the blend shape mixes their detail away; multi-layer picks it.
  // (The sample stills are compressed video: 1.05-1.26 more fine-band energy over all six pairs.)
  SynthesisOptions blend;
  blend.method = SynthesisMethod::blendshape;
  for (size_t a = 0; a < 4; ++a)
    for (size_t b = a + 1; b < 4; ++b) {
      const Points halfway = 0.5 * (model.prototypes[a].points + model.prototypes[b].points);
      cv::Mat multilayer, blendshape;
      synthesizer().synthesize(halfway, {}, multilayer);
      synthesizer().synthesize(halfway, blend, blendshape);
      const double ratio = detail_energy(multilayer, model.face_mask) / detail_energy(blendshape, model.face_mask);
      EXPECT_GT(ratio, 1.03) << "prototypes " << a << " and " << b;
    }
}

TEST(Synthesis, IsSmoothAlongASmoothPathOfPoints) {
  // The largest per-step mean change along a path between two prototypes: within 3x the blend shape's.
  const Model& model = *shared_model();
  const Points& a = model.prototypes[1].points;
  const Points& b = model.prototypes[3].points;
  double largest[2] = {0, 0};
  for (int method = 0; method < 2; ++method) {
    SynthesisOptions options;
    options.method = method ? SynthesisMethod::blendshape : SynthesisMethod::multilayer;
    cv::Mat previous, current;
    for (int step = 0; step <= 40; ++step) {
      const double t = step / 40.0;
      synthesizer().synthesize((1 - t) * a + t * b, options, current);
      if (step > 0) largest[method] = std::max(largest[method], mean_abs_difference(current, previous, model.face_mask));
      current.copyTo(previous);
    }
  }
  RecordProperty("largest_step_multilayer", std::to_string(largest[0]));
  RecordProperty("largest_step_blendshape", std::to_string(largest[1]));
  EXPECT_LE(largest[0], 3 * largest[1]);
}

TEST(Synthesis, WritesIntoAPreallocatedBufferAndIsThreadSafe) {
  const Model& model = *shared_model();
  const Points target = 0.3 * model.prototypes[1].points + 0.7 * model.prototypes[2].points;
  cv::Mat serial;
  synthesizer().synthesize(target, {}, serial);
  cv::Mat buffer(model.image_size, CV_32FC3);
  const uchar* data = buffer.data;
  synthesizer().synthesize(target, {}, buffer);
  EXPECT_EQ(buffer.data, data);
  EXPECT_EQ(cv::norm(buffer, serial, cv::NORM_INF), 0.0);
  std::vector<cv::Mat> results(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) threads.emplace_back([&, t] { synthesizer().synthesize(target, {}, results[size_t(t)]); });
  for (auto& thread : threads) thread.join();
  for (const cv::Mat& r : results) EXPECT_EQ(cv::norm(r, serial, cv::NORM_INF), 0.0);
}

TEST(Synthesis, GivesTheSameFrameWhateverTheThreadPool) {
  // Each call spreads its rows over OpenCV's pool: a farm node with one core and an artist's workstation
  // with many must render the same frame, to the bit, by both methods.
  const Model& model = *shared_model();
  const Points target = 0.6 * model.prototypes[1].points + 0.4 * model.prototypes[3].points;
  const int threads = cv::getNumThreads();
  for (const SynthesisMethod method : {SynthesisMethod::multilayer, SynthesisMethod::blendshape}) {
    SynthesisOptions options;
    options.method = method;
    cv::Mat pooled, alone, wide;
    synthesizer().synthesize(target, options, pooled);
    cv::setNumThreads(1);
    synthesizer().synthesize(target, options, alone);
    cv::setNumThreads(7);  // more bands than this machine's cores, of uneven heights
    synthesizer().synthesize(target, options, wide);
    cv::setNumThreads(threads);
    EXPECT_EQ(cv::norm(alone, pooled, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(wide, pooled, cv::NORM_INF), 0.0);
  }
}

// Single-channel float "displacement maps" in a UV layout with 16 feature points: a smooth bulge that the
// points move, plus fine ridges (wrinkles) of each prototype's own, values far outside [0, 1].
TEST(Synthesis, KeepsTheFloatRangeOfDisplacementMaps) {
  testing::TemporaryFolder folder;
  const cv::Size size(160, 128);
  Points base(16, 2);
  for (int k = 0; k < 16; ++k) base.row(k) << 40 + 25 * (k % 4), 30 + 22 * (k / 4);
  std::vector<cv::Mat> maps;
  for (int i = 0; i < 4; ++i) {
    Points points = base;
    for (int k = 0; k < 16; ++k) points.row(k) += Eigen::RowVector2d(3.0 * std::sin(i + k), 3.0 * std::cos(2 * i + k));
    cv::Mat map(size, CV_32FC1);
    const Eigen::RowVector2d centre = points.colwise().mean();
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        const double r2 = (std::pow(x - centre.x(), 2) + std::pow(y - centre.y(), 2)) / 1500.0;
        map.at<float>(y, x) = float(-2.0 + 8.0 * std::exp(-r2) + 0.4 * std::sin(0.9 * x + 1.7 * i) * std::sin(0.7 * y));
      }
    write_image(folder.path() / ("p" + std::to_string(i) + ".exr"), map, CV_32F);
    write_pts(folder.path() / ("p" + std::to_string(i) + ".pts"), points);
    maps.push_back(map);
  }
  AnalysisOptions options;
  options.segmentation.grid = 16;
  options.levels = 2;
  const auto model = std::make_shared<const Model>(analyze(load_prototype_set(folder.path()), options));
  ASSERT_EQ(model->channels, 1);
  EXPECT_EQ(model->source_depth, CV_32F);
  const Synthesizer displacement(model);
  SynthesisOptions no_warp;
  no_warp.post_warp = false;
  cv::Mat out;
  displacement.synthesize(model->prototypes[0].points, no_warp, out);  // the neutral, in its own geometry
  ASSERT_EQ(out.type(), CV_32FC1);
  double low, high;
  cv::minMaxLoc(out, &low, &high);
  EXPECT_LT(low, -1.0);  // no clamping to [0, 1]
  EXPECT_GT(high, 5.0);
  EXPECT_LT(cv::mean(cv::abs(out - maps[0]), model->face_mask)[0], 0.05);
  // No rim for float maps (no silhouette in UV space): the default is the rimless synthesis, to the bit,
  // while a photo's rim would change this frame (between two prototypes: at one's own points the rim is its
  // own).
  const Points between = 0.5 * (model->prototypes[2].points + model->prototypes[1].points);
  cv::Mat by_default, rimless, with_rim;
  displacement.synthesize(between, no_warp, by_default);
  SynthesisOptions no_rim = no_warp, photo_rim = no_warp;
  no_rim.rim_fraction = 0.0, photo_rim.rim_fraction = kPhotoRimFraction;
  const Synthesizer synthesizer(model);
  synthesizer.synthesize(between, no_rim, rimless);
  synthesizer.synthesize(between, photo_rim, with_rim);
  EXPECT_EQ(cv::norm(by_default, rimless, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(with_rim, rimless, cv::NORM_INF), 0.1);
  testing::TemporaryFolder written;
  write_image(written.path() / "out.exr", out, CV_32F);
  EXPECT_EQ(cv::norm(read_image(written.path() / "out.exr").pixels, out, cv::NORM_INF), 0.0);
}

TEST(Synthesis, RefusesBadPoints) {
  const Model& model = *shared_model();
  cv::Mat out;
  EXPECT_THROW(synthesizer().synthesize(model.neutral_points.topRows(10), {}, out), InvalidArgument);
  Points bad = model.neutral_points;
  bad(3, 0) = std::nan("");
  EXPECT_THROW(synthesizer().synthesize(bad, {}, out), InvalidArgument);
  // A .pts typo or an empty dragged away: refused, naming the point and the limit, not a flat grey frame.
  Points far = model.neutral_points;
  far.row(5) << 1e30, -1e30;
  try {
    synthesizer().synthesize(far, {}, out);
    ADD_FAILURE() << "a point at (1e30, -1e30) was synthesised";
  } catch (const InvalidArgument& refused) {
    EXPECT_NE(std::string(refused.what()).find("point 5 (1e+30, -1e+30) lies far outside the"), std::string::npos)
        << refused.what();
    EXPECT_NE(std::string(refused.what()).find("x in ["), std::string::npos) << refused.what();
  }
  // A head moved partly out of the frame is a face, not a typo.
  const Points shifted = model.neutral_points.rowwise() + Eigen::RowVector2d(0.3 * model.image_size.width, 0);
  EXPECT_NO_THROW(synthesizer().synthesize(shifted, {}, out));
}

TEST(Synthesis, RefusesBadOptions) {
  const Model& model = *shared_model();
  cv::Mat out;
  const auto with = [](auto change) {
    SynthesisOptions options;
    change(options);
    return options;
  };
  EXPECT_THROW(synthesizer().synthesize(model.neutral_points, with([](auto& o) { o.blended_levels = -1; }), out), InvalidArgument);
  EXPECT_THROW(synthesizer().synthesize(model.neutral_points, with([](auto& o) { o.restored_levels = -1; }), out), InvalidArgument);
  EXPECT_THROW(synthesizer().synthesize(model.neutral_points, with([](auto& o) { o.restore_limit = 0.5; }), out), InvalidArgument);
  EXPECT_THROW(synthesizer().synthesize(model.neutral_points, with([](auto& o) { o.weight_floor = 1.0; }), out), InvalidArgument);
  EXPECT_NO_THROW(synthesizer().synthesize(model.neutral_points, with([](auto& o) { o.blended_levels = 16; }), out));
}

// Step 4b: halfway between two expressions a plain blend of the mid levels loses contrast; restoration
// gives it back, by at most restore_limit in deviation, and leaves a prototype at its own points alone.
TEST(Synthesis, EnergyRestorationGivesBackTheContrastABlendLoses) {
  const Model& model = *shared_model();
  SynthesisOptions restored, plain;
  plain.restored_levels = 0;
  restored.post_warp = plain.post_warp = false;
  for (size_t a = 0; a < 3; ++a) {
    const Points halfway = 0.5 * (model.prototypes[a].points + model.prototypes[a + 1].points);
    cv::Mat with, without;
    synthesizer().synthesize(halfway, restored, with);
    synthesizer().synthesize(halfway, plain, without);
    const double ratio = detail_energy(with, model.face_mask) / detail_energy(without, model.face_mask);
    RecordProperty("restored_energy_ratio_" + std::to_string(a), std::to_string(ratio));
    EXPECT_GT(ratio, 1.1) << "prototypes " << a << " and " << a + 1;
    EXPECT_LT(ratio, restored.restore_limit * restored.restore_limit);
  }
  const Points& own = model.prototypes[2].points;
  cv::Mat with, without;
  synthesizer().synthesize(own, restored, with);
  synthesizer().synthesize(own, plain, without);
  // Inside the rim, where the prototype is alone (the rim blends it with the neutral: that blend is restored).
  EXPECT_LT(mean_abs_difference(with, without, face_band(model, 0.15, 1.0)), 2e-3);
}

// Step 5's compensation (post_warp_gain.h): where the post-warp reads whole pixels (the neutral's own points)
// it changes nothing; at a prototype's own points, where the map reads between pixels, it gives the finest
// band back towards the photo's, and blend shape is left as it was.
TEST(Synthesis, PostWarpCompensationGivesTheFinestBandBackOnlyWhereTheResamplingTookIt) {
  const Model& model = *shared_model();
  SynthesisOptions compensated, plain;
  plain.compensate_post_warp = false;
  compensated.outside = plain.outside = OutsideSource::dominant;
  cv::Mat with, without;
  synthesizer().synthesize(model.neutral_points, compensated, with);
  synthesizer().synthesize(model.neutral_points, plain, without);
  EXPECT_EQ(cv::norm(with, without, cv::NORM_INF), 0.0);
  const auto finest = [](const cv::Mat& image, const cv::Mat& mask) {
    const cv::Mat gray = luminance(image);
    cv::Mat blurred;
    cv::GaussianBlur(gray, blurred, cv::Size(0, 0), 1.0);
    const cv::Mat band = gray - blurred;
    return cv::mean(band.mul(band), mask)[0];
  };
  for (size_t i = 0; i < model.prototypes.size(); ++i) {
    if (int(i) == model.neutral_index) continue;
    const ModelPrototype& p = model.prototypes[i];
    const cv::Mat mask = finest_band_mask(p.points, model.image_size);
    synthesizer().synthesize(p.points, compensated, with);
    synthesizer().synthesize(p.points, plain, without);
    // Lanczos-4 keeps 0.90-0.97 of this band in one resampling (finest_band_path): the gain is that much.
    const double gained = finest(with, mask) / finest(without, mask);
    RecordProperty("finest_band_gain_" + p.name, std::to_string(gained));
    EXPECT_GT(gained, 1.02) << p.name;
    EXPECT_LT(gained, 1.15) << p.name;
    SynthesisOptions blendshape = compensated, blendshape_plain = plain;
    blendshape.method = blendshape_plain.method = SynthesisMethod::blendshape;
    synthesizer().synthesize(p.points, blendshape, with);
    synthesizer().synthesize(p.points, blendshape_plain, without);
    EXPECT_EQ(cv::norm(with, without, cv::NORM_INF), 0.0) << p.name;
  }
}

// Step 2: the soft threshold leaves convex weights, drops the ones within the floor, and is continuous.
TEST(Synthesis, WeightFloorKeepsConvexContinuousWeights) {
  const Model& model = *shared_model();
  const Points& a = model.prototypes[1].points;
  const Points& b = model.prototypes[3].points;
  SynthesisOptions raw;
  raw.weight_floor = 0;
  Eigen::MatrixXd previous;
  for (int step = 0; step <= 200; ++step) {
    const Points points = (1 - step / 200.0) * a + (step / 200.0) * b;
    const Eigen::MatrixXd w = synthesizer().weights(points), unfloored = synthesizer().weights(points, raw);
    ASSERT_LT((w.rowwise().sum().array() - 1).abs().maxCoeff(), 1e-12);
    ASSERT_GE(w.minCoeff(), 0.0);
    for (Eigen::Index r = 0; r < w.rows(); ++r)
      for (Eigen::Index i = 0; i < w.cols(); ++i)
        if (unfloored(r, i) <= 0.02 && unfloored(r, i) < 0.5 * unfloored.row(r).maxCoeff()) ASSERT_EQ(w(r, i), 0.0);
    if (step > 0) EXPECT_LT((w - previous).cwiseAbs().maxCoeff(), 0.05) << "step " << step;
    previous = w;
  }
}

}  // namespace
}  // namespace facesynth
