// One online synthesis (issue 4 targets, one core): 1024 by 1024 RGB from 22 prototypes <= 16 ms, 512 by 512
// <= 4 ms, 2048 by 2048 single-channel displacement <= 60 ms. Each is timed whole (points in, post-warped
// image out, into a preallocated buffer) and without the post-warp (the expression in the neutral geometry),
// by both methods, at points between two prototypes. The figures are for one core
// (`taskset -c 1`); without it the calls use every core through OpenCV's thread pool.
// The prototypes are real: the 11 sample stills (scripts/install-deps) cropped to 576 by 576 and their 11
// mirror images, with dlib points found once at 512 and scaled; 2048: luminance of 4 stills (as a set of
// 4 displacement scans, like spacetime-faces). The models are analysed once per size, outside the timing.
#include <facesynth/face_layout.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/colour.h>
#include <facesynth/alignment.h>
#include <facesynth/model.h>
#include <facesynth/synthesis.h>

#include <benchmark/benchmark.h>
#include <map>
#include <opencv2/imgproc.hpp>

namespace {

using namespace facesynth;
namespace fs = std::filesystem;

std::shared_ptr<const Model> model_at(int size, int count, bool gray) {
  static std::map<std::tuple<int, int, bool>, std::shared_ptr<const Model>> cache;
  auto& model = cache[{size, count, gray}];
  if (model) return model;
  static const LandmarkDetector detector;
  std::vector<fs::path> faces;
  for (const auto& entry : fs::directory_iterator(FACESYNTH_SAMPLE_FACES))
    if (entry.path().filename().string().rfind("franck_", 0) == 0) faces.push_back(entry.path());
  std::sort(faces.begin(), faces.end());
  PrototypeSet set;
  for (int i = 0; i < count; ++i) {
    const bool mirror = i >= int(faces.size());
    const fs::path& path = faces[size_t(i) % faces.size()];
    cv::Mat image = read_image(path).pixels(cv::Rect(72, 0, 576, 576)).clone();
    if (mirror) cv::flip(image, image, 1);
    cv::Mat small;
    cv::resize(image, small, cv::Size(512, 512), 0, 0, cv::INTER_AREA);
    Prototype p;
    p.name = (mirror ? "mirror_" : "") + path.stem().string();
    p.points = detector.detect(small, p.name) * (size / 512.0);
    cv::resize(image, p.image, cv::Size(size, size), 0, 0, size < 576 ? cv::INTER_AREA : cv::INTER_CUBIC);
    if (gray) p.image = luminance(p.image), p.source_depth = CV_32F;
    set.prototypes.push_back(std::move(p));
  }
  set.metadata.symmetric_pairs = dlib68_symmetric_pairs();
  model = std::make_shared<const Model>(analyze(set, {}));
  return model;
}

void synthesize_between(benchmark::State& state, int size, int count, bool gray) {
  const auto model = model_at(size, count, gray);
  const Synthesizer synthesizer(model);
  SynthesisOptions options;
  options.method = state.range(0) ? SynthesisMethod::blendshape : SynthesisMethod::multilayer;
  options.post_warp = state.range(1) != 0;
  options.compensate_post_warp = state.range(1) != 2;
  const Points points = 0.4 * model->prototypes[1].points + 0.6 * model->prototypes[3].points;
  cv::Mat out(model->image_size, CV_32FC(model->channels));
  for (auto _ : state) {
    synthesizer.synthesize(points, options, out);
    benchmark::DoNotOptimize(out.data);
  }
  state.SetLabel(std::string(options.method == SynthesisMethod::blendshape ? "blendshape" : "multilayer") +
                 (options.post_warp ? (options.compensate_post_warp ? "" : ", post-warp uncompensated")
                                    : ", no post-warp"));
}

void BM_Synthesis512Rgb22(benchmark::State& state) { synthesize_between(state, 512, 22, false); }
void BM_Synthesis1024Rgb22(benchmark::State& state) { synthesize_between(state, 1024, 22, false); }
void BM_Synthesis2048Gray4(benchmark::State& state) { synthesize_between(state, 2048, 4, true); }

// The post-warp's two halves on the 512 and 1024 RGB and 2048 single-channel models, at the same points: 0 = the
// warp map (post_warp_bands: the inverse of the alignment TPS to these points, made whole into a reused buffer,
// bands in parallel), 1 = the Lanczos-4 resampling through it of what synthesis resamples: the one plane, or
// colour's luminance and its two half-size chroma planes (through the map's 2 by 2 means). (Synthesis makes
// the same map rows band by band just before resampling them, so its post-warp costs less than the two
// halves' sum; colour adds the recombination into RGB.)
void whole_post_warp_map(const Model& model, const Points& points, cv::Mat& map) {
  post_warp_bands(points, model.neutral_points, model.image_size, model.options.alignment).all_rows(map);
}

void post_warp_halves(benchmark::State& state, const std::shared_ptr<const Model>& model) {
  const Points points = 0.4 * model->prototypes[1].points + 0.6 * model->prototypes[3].points;
  cv::Mat map;
  whole_post_warp_map(*model, points, map);
  const auto random_plane = [](cv::Size size) {
    cv::Mat plane(size, CV_32FC1);
    cv::randu(plane, 0.0, 1.0);
    return plane;
  };
  const cv::Mat luma = random_plane(model->image_size);
  std::vector<cv::Mat> chroma;
  cv::Mat half_map, out, chroma_out;
  if (model->channels == 3) {
    for (int k = 0; k < 2; ++k) chroma.push_back(random_plane(chroma_size(model->image_size)));
    cv::resize(map, half_map, chroma_size(model->image_size), 0, 0, cv::INTER_AREA);  // 2 by 2 means
    half_map = 0.5 * half_map - cv::Scalar(0.25, 0.25);
  }
  for (auto _ : state) {
    if (state.range(0) == 0) {
      whole_post_warp_map(*model, points, map);  // in place
      benchmark::DoNotOptimize(map.data);
    } else {
      remap_image(luma, map, out);
      for (const cv::Mat& plane : chroma) remap_image(plane, half_map, chroma_out);
      benchmark::DoNotOptimize(out.data);
    }
  }
  state.SetLabel(state.range(0) == 0 ? "warp map" : "remap");
}

void BM_PostWarp512(benchmark::State& state) { post_warp_halves(state, model_at(512, 22, false)); }
void BM_PostWarp1024(benchmark::State& state) { post_warp_halves(state, model_at(1024, 22, false)); }
void BM_PostWarp2048Gray(benchmark::State& state) { post_warp_halves(state, model_at(2048, 4, true)); }

}  // namespace

BENCHMARK(BM_PostWarp512)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PostWarp1024)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PostWarp2048Gray)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
// Arguments: {method (0 multilayer, 1 blendshape), post-warp (1 on, 0 off, 2 on without multilayer's
// compensation of its resampling: post_warp_gain.h)}.
BENCHMARK(BM_Synthesis512Rgb22)->ArgsProduct({{0, 1}, {1, 0}})->Args({0, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Synthesis1024Rgb22)->ArgsProduct({{0, 1}, {1, 0}})->Args({0, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Synthesis2048Gray4)->ArgsProduct({{0, 1}, {1, 0}})->Args({0, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
